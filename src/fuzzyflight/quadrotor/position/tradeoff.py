"""The adaptive comparison done fairly: AFLC's constant γ swept against AFFLC's fuzzy γ(Z).

For each controller configuration the payload-window RMS (3-D, payload on) and the steady-state
standard deviation of the mass estimate m̂ (before the payload) are computed over several noise
seeds in ONE metrics-only batch (:func:`fuzzyflight.core.sim.batch_metrics`, the γ values and the
seeds vmapped together; no log reaches the host). The constant-γ points form a trade-off curve;
AFFLC is one more point on the same axes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from fuzzyflight.core.sim import Batch, batch_metrics
from fuzzyflight.scenarios import Scenario, load

#: Default constant γ values of the sweep (log-spaced around the seed's γ = 1).
GAMMAS = (0.25, 0.5, 0.75, 1.0, 1.4, 2.0, 2.8, 4.0)


def _metrics(sc: Scenario, t_on: float, t_off: float, std_window: tuple[float, float]):
    pos = ["state.x", "state.y", "state.z"]
    return [
        dict(
            kind="rmse",
            signals=pos,
            references=["ref.x", "ref.y", "ref.z"],
            t_start=t_on,
            t_end=t_off,
            per_signal=False,
            aggregate="norm",
            aggregate_name="rms_payload",
        ),
        dict(
            kind="signal_std",
            signals=["tel.m_hat"],
            t_start=std_window[0],
            t_end=std_window[1],
            per_signal=False,
            aggregate="max",
            aggregate_name="m_hat_std",
        ),
    ]


def gamma_tradeoff(
    scenario: Scenario | str = "quadrotor-payload-onpath",
    gammas: Sequence[float] = GAMMAS,
    seeds: Sequence[int] = tuple(range(8)),
    *,
    t_on: float = 30.0,
    t_off: float = 40.0,
    std_window: tuple[float, float] = (20.0, 30.0),
    afflc: dict | None = None,
) -> pd.DataFrame:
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
    batch = Batch(seeds=[s for _ in gammas for s in seeds], gains={"gamma": [float(g) for g in gammas for _ in seeds]})
    bm = batch_metrics(plant, base, setup, batch, specs)
    rows = [
        dict(
            controller="aflc",
            gamma=float(g),
            seed=s,
            rms_payload=float(bm.values["rms_payload"][i]),
            m_hat_std=float(bm.values["m_hat_std"][i]),
            status=int(bm.status[i]),
        )
        for i, (g, s) in enumerate((g, s) for g in gammas for s in seeds)
    ]
    fz = sc.controller("afflc")
    if afflc:
        fz = fz.with_gains(**afflc)
    bm = batch_metrics(plant, fz, setup, seeds, specs)
    rows += [
        dict(
            controller="afflc",
            gamma=float("nan"),
            seed=s,
            rms_payload=float(bm.values["rms_payload"][i]),
            m_hat_std=float(bm.values["m_hat_std"][i]),
            status=int(bm.status[i]),
        )
        for i, s in enumerate(seeds)
    ]
    return pd.DataFrame(rows)


def summary(df: pd.DataFrame) -> pd.DataFrame:
    """Median and range over the seeds of each configuration."""
    g = df.groupby(["controller", "gamma"], dropna=False)
    out = g.agg(
        rms_median=("rms_payload", "median"),
        rms_min=("rms_payload", "min"),
        rms_max=("rms_payload", "max"),
        std_median=("m_hat_std", "median"),
        std_min=("m_hat_std", "min"),
        std_max=("m_hat_std", "max"),
        seeds=("seed", "count"),
    )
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
    return dict(
        rms_afflc=float(f.rms_median),
        std_afflc=float(f.std_median),
        std_afflc_max=float(f.std_max),
        std_afflc_min=float(f.std_min),
        std_curve=float(np.interp(f.rms_median, x, y)) if inside else float("nan"),
        std_curve_min=float(np.interp(f.rms_median, x, lo)) if inside else float("nan"),
        std_curve_max=float(np.interp(f.rms_median, x, hi)) if inside else float("nan"),
    )


def tradeoff_figure(summ: pd.DataFrame, *, title: str = "AFLC constant γ vs AFFLC"):
    """Payload-window RMS against the m̂ std: the constant-γ curve (medians, seed ranges as error
    bars, γ labels) and AFFLC's point. Imports matplotlib only when called."""
    from fuzzyflight.report.style import new_figure

    fig = new_figure(figsize=(6.0, 4.2))
    ax = fig.subplots()
    c = summ[summ.controller == "aflc"].sort_values("gamma")
    ax.errorbar(
        c.rms_median,
        c.std_median,
        xerr=[c.rms_median - c.rms_min, c.rms_max - c.rms_median],
        yerr=[c.std_median - c.std_min, c.std_max - c.std_median],
        fmt="o-",
        color="tab:red",
        label="aflc, constant γ",
    )
    for r in c.itertuples():
        ax.annotate(
            f"γ={r.gamma:g}", (r.rms_median, r.std_median), textcoords="offset points", xytext=(4, 4), fontsize=8
        )
    f = summ[summ.controller == "afflc"]
    ax.errorbar(
        f.rms_median,
        f.std_median,
        xerr=[f.rms_median - f.rms_min, f.rms_max - f.rms_median],
        yerr=[f.std_median - f.std_min, f.std_max - f.std_median],
        fmt="s",
        color="tab:blue",
        ms=8,
        label="afflc, fuzzy γ(Z)",
    )
    ax.set_xlabel("payload-window RMS (m)")
    ax.set_ylabel("std of m̂ (kg)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig


def experiment(
    *,
    seeds: int = 8,
    gammas: Sequence[float] = GAMMAS,
    duration: float = 20.0,
    t_on: float = 8.0,
    t_off: float = 18.0,
    std_window: Sequence[float] = (2.0, 8.0),
):
    """The registered experiment ``gamma-tradeoff`` (``fuzzyflight experiment run gamma-tradeoff``).

    The on-path payload scenario shortened to ``duration`` s (:func:`~.short.short_payload`: payload
    on [``t_on``, ``t_off``)), default gains; AFLC at each constant γ of ``gammas`` and AFFLC, each
    over noise seeds ``0 … seeds−1``; m̂'s std over ``std_window`` [s] (steady flight before the
    payload by default). Every option is checked before anything is simulated.
    """
    from fuzzyflight.core.errors import ConfigError
    from fuzzyflight.experiments import ExperimentReport

    from ._controllers import AFLC
    from .short import short_payload

    def number(name, v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(f"experiment gamma-tradeoff: {name} must be a number, got {v!r}")
        return float(v)

    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= 64:
        raise ConfigError(f"experiment gamma-tradeoff: seeds must be an integer in [1, 64], got {seeds!r}")
    if isinstance(gammas, (str, bytes)) or not isinstance(gammas, Sequence) or not gammas:
        raise ConfigError(f"experiment gamma-tradeoff: gammas must be a non-empty list of numbers, got {gammas!r}")
    info = AFLC.parameters()["gamma"]
    gammas = tuple(number("each of gammas", g) for g in gammas)
    for g in gammas:
        info.check(g, source="experiment gamma-tradeoff", key="gammas")
    duration, t_on, t_off = number("duration", duration), number("t_on", t_on), number("t_off", t_off)
    if not 0.0 < t_on < t_off <= duration <= 600.0:
        raise ConfigError(
            f"experiment gamma-tradeoff: need 0 < t_on < t_off <= duration <= 600 s, got t_on = "
            f"{t_on:g}, t_off = {t_off:g}, duration = {duration:g}"
        )
    if isinstance(std_window, (str, bytes)) or not isinstance(std_window, Sequence) or len(std_window) != 2:
        raise ConfigError(f"experiment gamma-tradeoff: std_window must be [start, end] in s, got {std_window!r}")
    w = (number("std_window[0]", std_window[0]), number("std_window[1]", std_window[1]))
    if not 0.0 <= w[0] < w[1] <= duration:
        raise ConfigError(f"experiment gamma-tradeoff: need 0 <= std_window[0] < std_window[1] <= duration, got {w}")

    sc = short_payload(duration=duration, t_on=t_on, t_off=t_off)
    df = gamma_tradeoff(sc, gammas=gammas, seeds=range(seeds), t_on=t_on, t_off=t_off, std_window=w)
    summ = summary(df)
    eq = std_at_equal_rms(summ)
    curve = summ.rename(
        columns={
            "gamma": "γ",
            "rms_median": "RMS median (m)",
            "rms_min": "RMS min (m)",
            "rms_max": "RMS max (m)",
            "std_median": "std m̂ median (kg)",
            "std_min": "std m̂ min (kg)",
            "std_max": "std m̂ max (kg)",
        }
    )
    curve["γ"] = [("γ(Z)" if np.isnan(g) else g) for g in summ.gamma]
    at = pd.DataFrame(
        [
            {
                "AFFLC RMS median (m)": eq["rms_afflc"],
                "AFFLC std m̂ median (kg)": eq["std_afflc"],
                "AFFLC std m̂ max (kg)": eq["std_afflc_max"],
                "curve std m̂ at that RMS (kg)": eq["std_curve"],
                "curve std m̂ min (kg)": eq["std_curve_min"],
                "ratio curve / AFFLC": eq["std_curve"] / eq["std_afflc"],
            }
        ]
    )
    if not np.isfinite(eq["std_curve"]):
        at.attrs["notes"] = [
            (0, "curve std m̂ at that RMS (kg)", "AFFLC's RMS lies outside the constant-γ curve: widen gammas")
        ]
    failed = int((df.status != 0).sum())
    desc = (
        f"AFLC's constant γ ({', '.join(f'{g:g}' for g in gammas)}) against AFFLC's fuzzy γ(Z) on the on-path "
        f"payload scenario shortened to {duration:g} s (payload +2 kg on [{t_on:g}, {t_off:g}) s), default "
        f"gains, noise seeds 0–{seeds - 1}: payload-window RMS of the 3-D error against the std of the mass "
        f"estimate m̂ over {w[0]:g}–{w[1]:g} s; medians with [min, max] over the seeds."
        + (f" {failed} run(s) did not complete." if failed else "")
    )
    return ExperimentReport(
        title="seed 000 — AFLC constant γ against AFFLC (trade-off)",
        description=desc,
        tables={"Trade-off curve": curve, "At equal payload-window RMS": at},
        figures={
            "gamma_tradeoff": (
                tradeoff_figure(summ),
                "Payload-window RMS against the std of m̂: constant-γ "
                "AFLC (medians, seed ranges as bars) and AFFLC's point.",
            )
        },
        data={"runs": df},
    )
