"""Seed 001: Table 4 (per-axis RMSE of SMPC, AFSMPC and DO-AFSMPC), ours next to the paper's.

    python examples/seed001_table4.py                                     # 60 s, 5 noise seeds
    python examples/seed001_table4.py --duration 4 --seeds 1 --controllers do-afsmpc

Each controller runs the ``attitude-disturbance`` scenario over the noise seeds in one vectorised
batch (``fuzzyflight.quadrotor.attitude.run_batch``); the cells are the median RMSE over the seeds
and its range. ``fuzzyflight.quadrotor.attitude.table4`` is the same table with the adaptation
statistics (docs/attitude.md).
"""

from __future__ import annotations

import argparse

import numpy as np
import pandas as pd

from fuzzyflight.quadrotor.attitude import PAPER_TABLE4, rmse_axes, run_batch

AXES = ("roll", "pitch", "yaw")


def main(duration: float | None = 60.0, seeds: int = 5, controllers=tuple(PAPER_TABLE4)) -> pd.DataFrame:
    """Table 4 on ``attitude-disturbance``: one row per controller and axis (median, range, paper)."""
    rows = []
    for c in controllers:
        r = rmse_axes(run_batch("attitude-disturbance", c, seeds, duration=duration))  # (seeds, 3) [rad]
        for i, axis in enumerate(AXES):
            rows.append(
                dict(
                    controller=c,
                    axis=axis,
                    median=float(np.median(r[:, i])),
                    min=float(r[:, i].min()),
                    max=float(r[:, i].max()),
                    paper=PAPER_TABLE4[c][i],
                )
            )
    t = pd.DataFrame(rows)
    t["ours / paper"] = t["median"] / t["paper"]
    print(t.to_string(index=False))
    return t


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0, help="run length [s] (default 60)")
    p.add_argument("--seeds", type=int, default=5, help="noise seeds (default 5)")
    p.add_argument("--controllers", default=",".join(PAPER_TABLE4), help="comma-separated (default all three)")
    a = p.parse_args()
    main(a.duration, a.seeds, tuple(a.controllers.split(",")))
