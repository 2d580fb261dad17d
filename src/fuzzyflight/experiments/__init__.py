"""Experiments over the core: run a scenario for several controllers and write a results folder."""

from ._experiment import ExperimentReport, run_experiment
from ._run import (
    FORMATS,
    RunResult,
    check_formats,
    check_output_folder,
    load_gains,
    manifest,
    run_scenario,
    write_results,
)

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
    "write_results",
]
