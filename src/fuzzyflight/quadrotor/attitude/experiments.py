"""The registered experiments of seed 001 (``fuzzyflight experiment run NAME``): the studies of
:mod:`._experiments` as reports.

========================  ===================================================================
``attitude-readings``     Table 4 for every reading of the disturbance (:func:`.readings`)
``attitude-horizon``      fixed horizons against the adaptive one (:func:`.horizon_comparison`)
``attitude-mismatch``     ±20 % inertia draws (:func:`.mismatch_summary`)
``attitude-ablations``    do-afsmpc without each adaptive ingredient (:func:`.ablations`)
``attitude-sensitivity``  do-afsmpc over an α × γ grid (:func:`.sensitivity`)
========================  ===================================================================

The defaults are the full-length settings of ``docs/attitude.md``. Every option is checked, and
every scenario built, before anything is simulated. Every RMSE is over the whole run; every table
counts the runs that ``failed`` (out of ``runs``): a failed run is frozen at its failure, so its
RMSE is a finite number that describes no closed loop, and it stays in the medians.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from ...core.errors import ConfigError
from . import _experiments as _x

#: The seed's duration [s] (Table 4), the default of every experiment.
DURATION = 60.0
#: Axis names of the tables.
AXIS_NAMES = {"phi": "roll", "theta": "pitch", "psi": "yaw"}
#: Horizons of the fixed-horizon comparison (docs/attitude.md).
HORIZONS = (1, 3, 6, 10, 15)
#: The α × γ grid of the sensitivity (docs/attitude.md).
ALPHAS = (0.1, 0.3, 0.5, 0.7, 0.9)
GAMMAS = (0.3, 0.45, 0.6, 0.75, 0.9)


# -- option checks (each a one-line ConfigError that says what to fix) -----------------------
def _integer(exp: str, key: str, v, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
        raise ConfigError(f"experiment {exp}: {key} must be an integer in [{lo}, {hi}], got {v!r}")
    return int(v)


def _values(exp: str, key: str, v, what: str) -> tuple:
    if isinstance(v, (str, bytes)) or not isinstance(v, Sequence) or not v:
        raise ConfigError(f"experiment {exp}: {key} must be a non-empty list of {what}, got {v!r}")
    if len(set(map(repr, v))) != len(v):
        raise ConfigError(f"experiment {exp}: {key} lists a value twice: {list(v)!r}")
    return tuple(v)


def _gains(exp: str, key: str, v, controller: str, gain: str) -> tuple[float, ...]:
    """A list of values of ``controller``'s ``gain``, each inside its declared range."""
    from fuzzyflight.core import registry

    info = registry.controller(controller).parameters()[gain]
    out = []
    for g in _values(exp, key, v, f"{gain} values"):
        if isinstance(g, bool) or not isinstance(g, (int, float, np.integer, np.floating)):
            raise ConfigError(f"experiment {exp}: each of {key} must be a number, got {g!r}")
        info.check(g, source=f"experiment {exp}", key=key)
        out.append(float(g) if info.kind != "integer" else int(g))
    return tuple(out)


def _attitude_scenario(exp: str, scenario) -> None:
    from fuzzyflight import scenarios

    if not isinstance(scenario, str):
        raise ConfigError(f"experiment {exp}: scenario must be a scenario name, got {scenario!r}")
    try:
        plant = scenarios.load(scenario).spec.plant.name
    except ConfigError as e:
        raise ConfigError(f"experiment {exp}: scenario: {e}") from None
    if plant != "quadrotor-attitude":
        raise ConfigError(
            f"experiment {exp}: scenario must simulate quadrotor-attitude (an attitude-* scenario); "
            f"{scenario!r} simulates {plant}"
        )


def _scenarios(exp: str, duration, names: Sequence[str]) -> float:
    """``duration`` checked, and each scenario of ``names`` built with it (a duration that is not
    a multiple of a scenario's log period fails here, with the scenario's own message)."""
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not 1.0 <= duration <= 600.0:
        raise ConfigError(f"experiment {exp}: duration must be a number of seconds in [1, 600], got {duration!r}")
    for n in names:
        _x._scenario(n, float(duration))
    return float(duration)


def _window(duration: float) -> str:
    return f"over the whole run (0–{duration:g} s)"


def _failures(df: pd.DataFrame, what: str = "run") -> str:
    n = int(df["failed"].sum())
    total = int(df["runs"].sum())
    return (
        f" {n} of {total} {what}s failed (left the scenario's bounds or turned non-finite; each counted in "
        "the medians at the RMSE of its run frozen at the failure, see the column 'failed')."
        if n
        else f" Every {what} completed."
    )


def _axes(df: pd.DataFrame) -> pd.DataFrame:
    """The per-axis columns (or the ``axis`` column's values) named roll, pitch, yaw."""
    out = df.rename(columns=AXIS_NAMES)
    if "axis" in out:
        out["axis"] = out["axis"].map(AXIS_NAMES)
    return out


def _log_bars(ax, labels, series: dict, ylabel: str, errors: dict | None = None) -> None:
    """Grouped bars (one group per label, one bar per series) on a log axis."""
    width = 0.8 / max(1, len(series))
    x = np.arange(len(labels))
    for j, (name, values) in enumerate(series.items()):
        yerr = None if errors is None else errors[name]
        ax.bar(x + (j - (len(series) - 1) / 2) * width, values, width, yerr=yerr, capsize=2, label=name)
    ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=7)
    ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.grid(True, axis="y", alpha=0.3)


# -- the experiments ---------------------------------------------------------------------------
def readings(*, seeds: int = 5, duration: float = DURATION, names: Sequence[str] = _x.READINGS):
    """The registered experiment ``attitude-readings``: Table 4 (smpc, afsmpc, do-afsmpc) for each
    reading of the seed's disturbance in ``names`` (:data:`~._experiments.READINGS`), noise
    seeds ``0 … seeds−1``, each run ``duration`` s: median per-axis RMSE with its range over
    the seeds, next to the paper's Table 4, and how often N_p and W change."""
    from fuzzyflight.experiments import ExperimentReport
    from fuzzyflight.report.style import new_figure

    exp = "attitude-readings"
    seeds = _integer(exp, "seeds", seeds, 1, 64)
    names = _values(exp, "names", names, "reading scenarios")
    for n in names:
        if n not in _x.READINGS:
            raise ConfigError(f"experiment {exp}: unknown reading {n!r} in names; known: {', '.join(_x.READINGS)}")
    duration = _scenarios(exp, duration, names)

    summ, runs = _x._readings(seeds, duration, names)
    short = {
        n: "torque-samples" if n == "attitude-disturbance" else n.removeprefix("attitude-disturbance-") for n in names
    }
    t = _axes(summ)
    t.insert(0, "reading", t.pop("scenario").map(short))
    t = t.rename(columns={"Np_moves": "N_p moves", "W_moves": "W moves"})
    t = t[["reading", "controller", "axis", "median", "paper", "min", "max", "N_p moves", "W moves", "failed", "runs"]]

    fig = new_figure(figsize=(max(6.0, 1.1 * len(names) + 3.0), 7.5))
    axs = fig.subplots(3, 1, sharex=True)
    for ax, (a, axis) in zip(axs, AXIS_NAMES.items()):
        rows = {
            c: summ[(summ.axis == a) & (summ.controller == c)].set_index("scenario").loc[list(names)]
            for c in _x.CONTROLLERS
        }
        med = {c: r["median"].to_numpy() for c, r in rows.items()}
        err = {c: [r["median"] - r["min"], r["max"] - r["median"]] for c, r in rows.items()}
        _log_bars(ax, [short[n] for n in names], med, f"{axis} RMSE [rad]", err)
        for j, c in enumerate(_x.CONTROLLERS):
            ax.axhline(_x.PAPER_TABLE4[c][list(AXIS_NAMES).index(a)], color=f"C{j}", ls="--", lw=0.8)
    axs[0].legend(fontsize=7, ncol=3)
    axs[0].set_title("median RMSE per reading (bars: range over seeds; dashed: the paper's Table 4)", fontsize=9)
    fig.tight_layout()
    return ExperimentReport(
        title="seed 001 — Table 4 for every reading of the disturbance",
        description=(
            f"smpc, afsmpc and do-afsmpc on {len(names)} reading(s) of the seed's disturbance "
            f"({', '.join(short[n] for n in names)}; docs/attitude.md, 'Readings of the disturbance'), "
            f"each run {duration:g} s, noise seeds 0–{seeds - 1}: per-axis RMSE [rad] {_window(duration)}, "
            "median with [min, max] over the seeds, next to the paper's Table 4; 'N_p moves' and 'W moves' "
            "are the fractions of control steps at which the horizon and the weight change."
            + _failures(t.drop_duplicates(["reading", "controller"]))
        ),
        tables={
            f"Table 4 per reading: RMSE [rad] {_window(duration)}, median and range over {seeds} seed(s)": t,
        },
        figures={
            "readings": (fig, "Median per-axis RMSE per reading and controller, seed ranges as bars, Table 4 dashed.")
        },
        data={"runs": _axes(runs)},
    )


def horizon(
    *,
    seeds: int = 5,
    duration: float = DURATION,
    horizons: Sequence[int] = HORIZONS,
    scenario: str = "attitude-tracking",
):
    """The registered experiment ``attitude-horizon``: ``smpc`` with each fixed N_p of
    ``horizons`` against the adaptive horizon (``afsmpc`` with W fixed, and the full
    ``afsmpc``) on ``scenario``, noise seeds ``0 … seeds−1``, each run ``duration`` s."""
    from fuzzyflight.experiments import ExperimentReport
    from fuzzyflight.report.style import new_figure

    exp = "attitude-horizon"
    seeds = _integer(exp, "seeds", seeds, 1, 64)
    horizons = _gains(exp, "horizons", horizons, "smpc", "Np")
    _attitude_scenario(exp, scenario)
    duration = _scenarios(exp, duration, [scenario])

    summ, runs = _x._horizon_comparison(seeds, duration, horizons, scenario)
    t = _axes(summ)
    fig = new_figure(figsize=(7.0, 4.2))
    ax = fig.subplots()
    _log_bars(ax, list(t.horizon), {c: t[c].to_numpy() for c in ("roll", "pitch", "yaw", "total")}, "median RMSE [rad]")
    ax.legend(fontsize=7, ncol=4)
    ax.set_title(f"{scenario}: fixed N_p (smpc) against the adaptive horizon (afsmpc)", fontsize=9)
    fig.tight_layout()
    return ExperimentReport(
        title="seed 001 — fixed horizons against the adaptive one",
        description=(
            f"{scenario}, each run {duration:g} s, noise seeds 0–{seeds - 1}: smpc with N_p fixed at "
            f"{', '.join(str(h) for h in horizons)}; 'adaptive, W fixed' is afsmpc with Q-learning off (the "
            "horizon rule alone, on the AUKF), 'adaptive' the full afsmpc. Median per-axis RMSE [rad] "
            f"{_window(duration)} over the seeds; 'total' is the median of ‖(roll, pitch, yaw)‖." + _failures(t)
        ),
        tables={f"Fixed and adaptive horizons: median RMSE [rad] {_window(duration)}, {seeds} seed(s)": t},
        figures={"horizons": (fig, "Median RMSE per axis and total, fixed horizons and the adaptive one (log scale).")},
        data={"runs": _axes(runs)},
    )


def mismatch(*, draws: int = 50, draw_seed: int = 0, duration: float = DURATION):
    """The registered experiment ``attitude-mismatch``: ``draws`` true plants with Jxx, Jyy, Jzz
    each scaled by U[0.8, 1.2] (random generator seeded ``draw_seed``; draw ``i`` has noise seed
    ``i``) on ``attitude-mismatch``, each run ``duration`` s, the three controllers keeping
    the nominal inertias: median and quartiles of the per-axis RMSE over the draws."""
    from fuzzyflight.experiments import ExperimentReport
    from fuzzyflight.report.style import new_figure

    exp = "attitude-mismatch"
    draws = _integer(exp, "draws", draws, 1, 500)
    draw_seed = _integer(exp, "draw_seed", draw_seed, 0, 2**32 - 1)
    duration = _scenarios(exp, duration, ["attitude-mismatch"])

    summ, runs = _x._mismatch_summary(draws, draw_seed, duration)
    t = _axes(summ).rename(columns={"n": "runs"})
    t = t[["controller", "axis", "median", "q25", "q75", "failed", "runs"]]
    fig = new_figure(figsize=(6.5, 4.2))
    ax = fig.subplots()
    for j, c in enumerate(_x.CONTROLLERS):
        r = runs[runs.controller == c]
        ok = r.status == "completed"
        ax.scatter(r.Jxx_factor[ok], r.total[ok], s=14, color=f"C{j}", label=c)
        if (~ok).any():
            ax.scatter(r.Jxx_factor[~ok], r.total[~ok], s=40, marker="x", color=f"C{j}", label=f"{c}, failed")
    ax.set_yscale("log")
    ax.set_xlabel("true Jxx / nominal")
    ax.set_ylabel(f"total RMSE [rad], 0–{duration:g} s")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("inertia draws: total RMSE per draw (×: failed, frozen at its failure)", fontsize=9)
    fig.tight_layout()
    return ExperimentReport(
        title="seed 001 — model mismatch (±20 % inertias)",
        description=(
            f"attitude-mismatch, {draws} draws of the true Jxx, Jyy, Jzz each scaled by U[0.8, 1.2] (seed "
            f"{draw_seed}; draw i has noise seed i), each run {duration:g} s; the controllers keep the nominal "
            f"inertias. Per-axis RMSE [rad] {_window(duration)}: median and quartiles over the draws."
            + _failures(t.drop_duplicates("controller"), "draw")
        ),
        tables={f"Model mismatch: RMSE [rad] {_window(duration)}, median and quartiles over {draws} draw(s)": t},
        figures={"mismatch": (fig, "Total RMSE of each draw against its roll inertia, failed draws marked ×.")},
        data={"runs": _axes(runs)},
    )


def ablations(*, seeds: int = 5, duration: float = DURATION, scenario: str = "attitude-disturbance"):
    """The registered experiment ``attitude-ablations``: do-afsmpc with each ingredient of its
    adaptive part switched off (:data:`~._experiments.ABLATIONS`) on ``scenario``, noise seeds
    ``0 … seeds−1``, each run ``duration`` s: median per-axis and total RMSE."""
    from fuzzyflight.experiments import ExperimentReport
    from fuzzyflight.report.style import new_figure

    exp = "attitude-ablations"
    seeds = _integer(exp, "seeds", seeds, 1, 64)
    _attitude_scenario(exp, scenario)
    duration = _scenarios(exp, duration, [scenario])

    summ, runs = _x._ablations(seeds, duration, scenario)
    t = _axes(summ)
    fig = new_figure(figsize=(7.0, 4.0))
    ax = fig.subplots()
    y = np.arange(len(t))
    ax.barh(y, t.total, color="tab:blue")
    ax.axvline(float(t.total.iloc[0]), color="k", ls="--", lw=0.8, label="full")
    ax.set_yticks(y, list(t.variant), fontsize=7)
    ax.invert_yaxis()
    lo, hi = float(t.total.min()), float(t.total.max())
    ax.set_xlim(lo - 0.2 * (hi - lo + 1e-9) - 0.02 * lo, hi + 0.2 * (hi - lo + 1e-9) + 0.02 * hi)
    ax.set_xlabel(f"median total RMSE [rad], 0–{duration:g} s")
    ax.legend(fontsize=7)
    ax.set_title(f"do-afsmpc ablations on {scenario}", fontsize=9)
    fig.tight_layout()
    return ExperimentReport(
        title="seed 001 — ablations of do-afsmpc",
        description=(
            f"do-afsmpc on {scenario}, each run {duration:g} s, noise seeds 0–{seeds - 1}, with one ingredient "
            "of its adaptive part switched off per row (the gains in docs/attitude.md, 'Ablations'). Median "
            f"per-axis RMSE [rad] {_window(duration)} over the seeds; 'total' is the median of "
            "‖(roll, pitch, yaw)‖." + _failures(t)
        ),
        tables={f"Ablations of do-afsmpc: median RMSE [rad] {_window(duration)}, {seeds} seed(s)": t},
        figures={
            "ablations": (fig, "Median total RMSE of do-afsmpc with each ingredient off; dashed: the full controller.")
        },
        data={"runs": _axes(runs)},
    )


def sensitivity(
    *,
    seeds: int = 2,
    duration: float = DURATION,
    alphas: Sequence[float] = ALPHAS,
    gammas: Sequence[float] = GAMMAS,
    scenario: str = "attitude-disturbance",
):
    """The registered experiment ``attitude-sensitivity``: do-afsmpc over the grid of Q-learning
    rates ``alphas`` × discounts ``gammas`` on ``scenario``, noise seeds ``0 … seeds−1`` per
    cell, each run ``duration`` s: the median total RMSE per cell, with its range."""
    from fuzzyflight.experiments import ExperimentReport

    from ._figures import sensitivity_heatmap

    exp = "attitude-sensitivity"
    seeds = _integer(exp, "seeds", seeds, 1, 64)
    alphas = _gains(exp, "alphas", alphas, "do-afsmpc", "alpha")
    gammas = _gains(exp, "gammas", gammas, "do-afsmpc", "gamma")
    _attitude_scenario(exp, scenario)
    duration = _scenarios(exp, duration, [scenario])

    cells, runs = _x._sensitivity(alphas, gammas, seeds, duration, scenario)
    heat = _x._median_grid(cells, alphas, gammas)
    grid = pd.DataFrame(heat.to_numpy(), columns=[f"γ = {g:g}" for g in gammas])
    grid.insert(0, "α", alphas)
    t = cells.rename(columns={"alpha": "α", "gamma": "γ"})
    return ExperimentReport(
        title="seed 001 — sensitivity of do-afsmpc to α and γ",
        description=(
            f"do-afsmpc on {scenario}, each run {duration:g} s, with the Q-learning rate α ∈ "
            f"{{{', '.join(f'{a:g}' for a in alphas)}}} and the discount γ ∈ "
            f"{{{', '.join(f'{g:g}' for g in gammas)}}}, "
            f"noise seeds 0–{seeds - 1} per cell, all cells one batch: total RMSE [rad] (‖per-axis RMSE‖) "
            f"{_window(duration)}, median over the seeds (the grid; lower is better) and its range per cell."
            + _failures(t)
        ),
        tables={
            f"α × γ: median total RMSE [rad] {_window(duration)}, {seeds} seed(s) per cell": grid,
            f"α × γ cells: total RMSE [rad] {_window(duration)}, median and range, failed runs": t,
        },
        figures={"sensitivity": (sensitivity_heatmap(heat), "Median total RMSE of do-afsmpc over the α × γ grid.")},
        data={"runs": _axes(runs).rename(columns={"alpha": "α", "gamma": "γ"})},
    )
