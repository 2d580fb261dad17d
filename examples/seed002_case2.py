"""Seed 002: the flexible hypersonic vehicle tracking the altitude square wave of case 2.

    python examples/seed002_case2.py                     # the full 400-s scenario
    python examples/seed002_case2.py --duration 20       # the first 20 s of it

Prints the scenario's metrics and the result table of the plugin (RMS, peak and final tracking
errors of V and h, time each actuator spends saturated).
"""

from __future__ import annotations

import argparse

import pandas as pd

from fuzzyflight.experiments import run_scenario
from fuzzyflight.scenarios import from_dict, load


def scenario(duration: float | None = None):
    """``hypersonic-square-case2``, ended at ``duration`` [s] if given."""
    sc = load("hypersonic-square-case2")
    if duration is None:
        return sc
    d = sc.resolved()
    d["time"]["duration"] = duration
    return from_dict(d, source=f"{sc.source} (first {duration:g} s)")


def main(duration: float | None = None) -> dict[str, pd.DataFrame]:
    """Run case 2 with ``fahv-afc``; returns the metrics table and the plugin's result table."""
    res = run_scenario(scenario(duration), ["fahv-afc"], noise_seeds=0)
    tables = {"metrics": res.metrics_wide(), **res.tables}
    for title, df in tables.items():
        print(f"\n{title}\n{df.to_string(index=False)}")
    return tables


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, help="shortened run [s] (default: the full scenario)")
    main(p.parse_args().duration)
