"""Seed 000: the quadrotor payload scenario and the paper's Table 2, ours next to the paper's.

    python examples/seed000_payload.py                   # the full on-path payload run (60 s)
    python examples/seed000_payload.py --duration 14     # shortened: payload on [2, 12) s

The full run is what ``fuzzyflight run quadrotor-payload-onpath`` does; the shortened one keeps
the scenario's plant, reference, noise and metric definitions and moves the payload events into
the shorter run (``fuzzyflight.quadrotor.position.short.short_payload``).
"""

from __future__ import annotations

import argparse

import pandas as pd

from fuzzyflight.experiments import run_scenario
from fuzzyflight.scenarios import load


def main(duration: float | None = None, controllers: tuple[str, ...] = ("aflc", "afflc")) -> dict[str, pd.DataFrame]:
    """Run the payload scenario for ``controllers``; returns the metrics table and Table 2."""
    if duration is None:
        sc = load("quadrotor-payload-onpath")
    else:
        from fuzzyflight.quadrotor.position.short import short_payload

        sc = short_payload(duration=duration)
    res = run_scenario(sc, list(controllers), noise_seeds=0)
    tables = {"metrics": res.metrics_wide(), **res.tables}
    for title, df in tables.items():
        print(f"\n{title}\n{df.to_string(index=False)}")
    return tables


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, help="shortened run [s] (default: the full scenario)")
    main(p.parse_args().duration)
