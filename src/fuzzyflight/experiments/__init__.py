"""Experiments over the core: run a scenario for several controllers and write a results folder."""

from ._run import FORMATS, RunResult, check_formats, check_output_folder, load_gains, manifest, run_scenario, write_results

__all__ = ["FORMATS", "RunResult", "check_formats", "check_output_folder", "load_gains", "manifest", "run_scenario", "write_results"]
