"""Experiments over the core: run a scenario for several controllers and write a results folder."""

from ._run import TABLE_HOOKS, RunResult, load_gains, manifest, register_tables, run_scenario, write_results

__all__ = ["TABLE_HOOKS", "RunResult", "load_gains", "manifest", "register_tables", "run_scenario", "write_results"]
