"""Experiments over the core: run a scenario for several controllers and write a results folder."""

from ._checks import FORMATS, check_formats, check_output_folder, check_sets_reach, load_gains, scenario_with
from ._experiment import ExperimentReport, run_experiment
from ._result import RunResult
from ._results_io import manifest, write_results
from ._run import run_scenario

__all__ = [
    "ExperimentReport",
    "run_experiment",
    "FORMATS",
    "RunResult",
    "check_formats",
    "check_output_folder",
    "load_gains",
    "manifest",
    "run_scenario",
    "scenario_with",
    "check_sets_reach",
    "write_results",
]
