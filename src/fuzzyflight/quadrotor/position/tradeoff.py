"""The adaptive comparison done fairly: AFLC's constant γ swept against AFFLC's fuzzy γ(Z).

For each controller configuration the payload-window RMS (3-D, payload on) and the steady-state
standard deviation of the mass estimate m̂ (before the payload) are computed over several noise
seeds in ONE metrics-only batch (controllers stacked with :func:`fuzzyflight.sim.stack`, vmapped
together with the seeds; no log reaches the host). The constant-γ points form a trade-off curve;
AFFLC is one more point on the same axes.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from fuzzyflight.scenarios import Scenario, load
from fuzzyflight.sim import simulate_batch, stack

#: Default constant γ values of the sweep (log-spaced around the seed's γ = 1).
GAMMAS = (0.25, 0.5, 0.75, 1.0, 1.4, 2.0, 2.8, 4.0)


def _metrics(sc: Scenario, t_on: float, t_off: float, std_window: tuple[float, float]):
    pos = ["state.x", "state.y", "state.z"]
    return [
        dict(kind="rmse", signals=pos, references=["ref.x", "ref.y", "ref.z"], t_start=t_on, t_end=t_off,
             per_signal=False, aggregate="norm", aggregate_name="rms_payload"),
        dict(kind="signal_std", signals=["tel.m_hat"], t_start=std_window[0], t_end=std_window[1],
             per_signal=False, aggregate="max", aggregate_name="m_hat_std"),
    ]


def gamma_tradeoff(scenario: Scenario | str = "quadrotor-payload-onpath", gammas: Sequence[float] = GAMMAS,
                   seeds: Sequence[int] = tuple(range(8)), *, t_on: float = 30.0, t_off: float = 40.0,
                   std_window: tuple[float, float] = (20.0, 30.0), afflc: dict | None = None) -> pd.DataFrame:
    """One row per (configuration, seed): ``controller, gamma, seed, rms_payload [m], m_hat_std [kg]``.

    ``gamma`` is ``nan`` for AFFLC (configured from the scenario, updated by ``afflc``). All runs are
    one batch per controller class (AFLC stacked over γ × seeds; AFFLC over seeds).
    """
    sc = load(scenario) if isinstance(scenario, str) else scenario
    plant = sc.true_plant()
    setup = sc.setup(plant)
    specs = _metrics(sc, t_on, t_off, std_window)
    seeds = [int(s) for s in seeds]
    base = sc.controller("aflc")
    ctrls = [base.with_gains(gamma=float(g)) for g in gammas for _ in seeds]
    bm = simulate_batch(plant, stack(ctrls), setup, [s for _ in gammas for s in seeds], batched_controller=True,
                        metrics=specs)
    rows = [dict(controller="aflc", gamma=float(g), seed=s, rms_payload=float(bm.values["rms_payload"][i]),
                 m_hat_std=float(bm.values["m_hat_std"][i]), status=int(bm.status[i]))
            for i, (g, s) in enumerate((g, s) for g in gammas for s in seeds)]
    fz = sc.controller("afflc")
    if afflc:
        fz = fz.with_gains(**afflc)
    bm = simulate_batch(plant, fz, setup, seeds, metrics=specs)
    rows += [dict(controller="afflc", gamma=float("nan"), seed=s, rms_payload=float(bm.values["rms_payload"][i]),
                  m_hat_std=float(bm.values["m_hat_std"][i]), status=int(bm.status[i])) for i, s in enumerate(seeds)]
    return pd.DataFrame(rows)


def summary(df: pd.DataFrame) -> pd.DataFrame:
    """Median and range over the seeds of each configuration."""
    g = df.groupby(["controller", "gamma"], dropna=False)
    out = g.agg(rms_median=("rms_payload", "median"), rms_min=("rms_payload", "min"),
                rms_max=("rms_payload", "max"), std_median=("m_hat_std", "median"),
                std_min=("m_hat_std", "min"), std_max=("m_hat_std", "max"), seeds=("seed", "count"))
    return out.reset_index()


def std_at_equal_rms(summ: pd.DataFrame) -> dict[str, float]:
    """AFFLC's median RMS, the constant-γ curve's m̂ std interpolated at that RMS (linear in
    log γ order, i.e. along the curve sorted by RMS), and AFFLC's own m̂ std with its range.
    ``nan`` interpolation where AFFLC's RMS lies outside the curve."""
    c = summ[summ.controller == "aflc"].sort_values("rms_median")
    f = summ[summ.controller == "afflc"].iloc[0]
    x, y = c.rms_median.to_numpy(), c.std_median.to_numpy()
    inside = x[0] <= f.rms_median <= x[-1]
    lo, hi = c.std_min.to_numpy(), c.std_max.to_numpy()
    return dict(rms_afflc=float(f.rms_median), std_afflc=float(f.std_median), std_afflc_max=float(f.std_max),
                std_afflc_min=float(f.std_min),
                std_curve=float(np.interp(f.rms_median, x, y)) if inside else float("nan"),
                std_curve_min=float(np.interp(f.rms_median, x, lo)) if inside else float("nan"),
                std_curve_max=float(np.interp(f.rms_median, x, hi)) if inside else float("nan"))


def tradeoff_figure(summ: pd.DataFrame, *, title: str = "AFLC constant γ vs AFFLC"):
    """Payload-window RMS against the m̂ std: the constant-γ curve (medians, seed ranges as error
    bars, γ labels) and AFFLC's point. Imports matplotlib only when called."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    c = summ[summ.controller == "aflc"].sort_values("gamma")
    ax.errorbar(c.rms_median, c.std_median, xerr=[c.rms_median - c.rms_min, c.rms_max - c.rms_median],
                yerr=[c.std_median - c.std_min, c.std_max - c.std_median], fmt="o-", color="tab:red",
                label="aflc, constant γ")
    for r in c.itertuples():
        ax.annotate(f"γ={r.gamma:g}", (r.rms_median, r.std_median), textcoords="offset points", xytext=(4, 4),
                    fontsize=8)
    f = summ[summ.controller == "afflc"]
    ax.errorbar(f.rms_median, f.std_median, xerr=[f.rms_median - f.rms_min, f.rms_max - f.rms_median],
                yerr=[f.std_median - f.std_min, f.std_max - f.std_median], fmt="s", color="tab:blue", ms=8,
                label="afflc, fuzzy γ(Z)")
    ax.set_xlabel("payload-window RMS [m]")
    ax.set_ylabel("std of m̂ [kg]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig
