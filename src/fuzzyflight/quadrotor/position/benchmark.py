"""The quadrotor benchmark (``fuzzyflight benchmark quadrotor``; experiment ``benchmark-quadrotor``):
every position controller × every robustness scenario of :data:`CASES`, each cell a Monte Carlo
over noise seeds and sampled parameters, reported as a leaderboard. See ``docs/benchmark.md``.

Every case is the base scenario ``quadrotor-benchmark`` with one change, and every case has the
same program structure (a wind force, a payload event, an input-delay buffer and a noise level are
present in all of them, with zero effect where the case does not use them), so each controller is
compiled once; a cell is one vmapped batch. Replicate ``r`` of case ``i`` draws its
parameters from ``SeedSequence(seed, spawn_key=(i, r))`` and its noise seed from
``SeedSequence(seed, spawn_key=(r,))``: every controller meets the same draws (paired comparisons).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from typing import Any

import numpy as np
import pandas as pd

from fuzzyflight.core.errors import ConfigError

BASE = "quadrotor-benchmark"
#: metric that ranks the cells (median over completed runs) and its unit
RANK_METRIC = "rmse_3d_t5"
#: defaults of the wind-force and turbulence models (docs/assumptions.md)
K_DRAG = 0.25  # N·s/m
TURB_PERIOD = 0.01  # s
DRYDEN_H = 5.0  # m
DRYDEN_W20 = 15.0 * 0.514444  # m/s: "light" turbulence of MIL-F-8785C
DELAY = 0.02  # s
CVAR_LEVEL = 0.95


@dataclasses.dataclass(frozen=True)
class Case:
    """One robustness scenario: the base case with these changes (ranges are drawn per replicate,
    uniformly). Directions of wind and gusts are drawn uniformly in the horizontal plane."""

    name: str
    description: str
    mass_scale: tuple[float, float] = (1.0, 1.0)
    inertia_scale: tuple[float, float] = (1.0, 1.0)
    omega_max: float | None = None  # rad/s, true rotor-speed limit
    payload: float = 0.0  # kg added at payload_t
    payload_t: float = 15.0
    noise_scale: float = 1.0
    delay: float = 0.0
    wind_mean: tuple[float, float] = (0.0, 0.0)  # m/s
    gust: tuple[float, float] = (0.0, 0.0)  # m/s, peak of the 1-cosine gust
    gust_t0: float = 12.0
    gust_d: float = 1.0  # s, half-length
    turbulence: bool = False


CASES = (
    Case("nominal", "the base case: helix, nominal plant, sensor noise"),
    Case("wind-constant", "a constant horizontal wind of 2-4 m/s (random direction)", wind_mean=(2.0, 4.0)),
    Case("wind-gust", "a 1-cosine gust of 3-5 m/s peak, 2 s long, at 12 s (random direction)", gust=(3.0, 5.0)),
    Case(
        "turbulence",
        "Dryden turbulence (MIL-F-8785C light, h = 5 m) on a 2-4 m/s mean wind",
        wind_mean=(2.0, 4.0),
        turbulence=True,
    ),
    Case("sensor-noise", "five times the base case's sensor noise", noise_scale=5.0),
    Case("input-delay", "the rotor commands arrive 20 ms late", delay=DELAY),
    Case(
        "mismatch",
        "true mass 1.1-1.3 × and inertia 1.2-1.5 × the nominal",
        mass_scale=(1.1, 1.3),
        inertia_scale=(1.2, 1.5),
    ),
    Case("rotor-limit", "rotor speeds limited to 480 rad/s (1.21 × hover)", omega_max=480.0),
    Case("payload", "a 1 kg payload attached at 15 s", payload=1.0),
)


def _draw(rng, lo_hi):
    lo, hi = lo_hi
    return lo + (hi - lo) * rng.random()


def noise_seed(seed: int, r: int) -> int:
    """The noise seed of replicate ``r`` (shared by every case and controller)."""
    return int(np.random.SeedSequence(seed, spawn_key=(r,)).generate_state(1)[0] % (2**31))


def runs_of(sc, case: Case, i: int, runs: int, seed: int) -> tuple[Any, Any, Any, pd.DataFrame]:
    """The true plant (the seed's quadrotor, with the case's rotor limit) and the setup of case
    ``case`` (number ``i``; the wind is its dynamics disturbance, :func:`._environment.wind_channels`),
    the :class:`fuzzyflight.Batch` of its ``runs`` replicates (noise seeds, the plant parameters and
    the wind drawn for each), and one row per run describing it (case, replicate, noise seed, the
    drawn values)."""
    from fuzzyflight.core.run_setup import Events
    from fuzzyflight.core.sim import Batch

    from ._environment import Wind, dryden_samples, mil8785c_low_altitude, wind_channels

    base = sc.true_plant()
    setup = sc.setup(base)
    T = setup.timing.duration
    n_turb = int(math.ceil(T / TURB_PERIOD)) + 2
    dry = mil8785c_low_altitude(DRYDEN_H, DRYDEN_W20)
    drawn: dict[str, list] = {k: [] for k in ("m", "Ixx", "Iyy", "Izz", "mean", "gust", "turb")}
    rows = []
    for r in range(runs):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i, r)))
        ms, Is = _draw(rng, case.mass_scale), _draw(rng, case.inertia_scale)
        V, gust, chi = _draw(rng, case.wind_mean), _draw(rng, case.gust), 2.0 * math.pi * rng.random()
        e = np.array([math.cos(chi), math.sin(chi), 0.0])
        turb = np.zeros((n_turb, 3))
        if case.turbulence:  # u along the mean wind, v across it, w up
            uvw = dryden_samples(dry["sigma"], dry["L"], max(V, 0.1), TURB_PERIOD, n_turb, rng)[0]
            turb = np.outer(uvw[:, 0], e) + np.outer(uvw[:, 1], [-e[1], e[0], 0.0]) + np.outer(uvw[:, 2], [0, 0, 1.0])
        for k, v in zip(drawn, (base.m * ms, base.Ixx * Is, base.Iyy * Is, base.Izz * Is, V * e, gust * e, turb)):
            drawn[k].append(np.asarray(v))
        rows.append(
            dict(
                scenario=case.name,
                replicate=r,
                seed=noise_seed(seed, r),
                mass_scale=ms,
                inertia_scale=Is,
                payload=case.payload,
                wind=V,
                wind_dir=chi,
                gust=gust,
                delay=case.delay,
            )
        )
    wind = Wind(
        k_drag=np.asarray(K_DRAG),
        mean=np.zeros(3),
        gust=np.zeros(3),
        gust_t0=np.asarray(case.gust_t0),
        gust_d=np.asarray(case.gust_d),
        turb=np.zeros((n_turb, 3)),
        turb_T=TURB_PERIOD,
    )
    plant = base if case.omega_max is None else dataclasses.replace(base, omega_max=np.asarray(case.omega_max))
    ev = Events(params=("m",), ops=("add",), t=np.asarray([case.payload_t]), value=np.asarray([case.payload]))
    setup = dataclasses.replace(
        setup,
        events=ev,
        noise_std=np.asarray(setup.noise_std) * case.noise_scale,
        d_dynamics=wind_channels(plant, wind),
    )
    desc = pd.DataFrame(rows)
    batch = Batch(
        seeds=list(desc["seed"]),
        plant={k: np.stack(drawn[k]) for k in ("m", "Ixx", "Iyy", "Izz")},
        setup={f"d_dynamics.waves.0.wind.{k}": np.stack(drawn[k]) for k in ("mean", "gust", "turb")},
    )
    return plant, setup, batch, desc


def cell_runs(
    controllers: list[str], *, runs: int, seed: int = 0, cases=CASES, scenario=None, progress=None, store=None
) -> pd.DataFrame:
    """One row per run of every controller × case × replicate: ``run`` (the index of :class:`Cells`),
    the run's description, ``controller``, ``status`` (``completed``, ``non_finite``,
    ``out_of_bounds`` or ``error``), ``error``, ``t_fail`` and ``metric.<name>`` for every metric of
    the base scenario (NaN for a run that did not complete). ``scenario``: the base case (default:
    the built-in ``quadrotor-benchmark``; a variant with another time grid for convergence checks).
    ``store``: a campaign results folder (:class:`fuzzyflight.campaign.Store`) that keeps each
    finished cell's rows and is read instead of simulating them again.

    Each (controller, case) cell is one vmapped batch of ``runs`` runs; all of a controller's cells
    have one structure and one shape, so the controller's program is compiled once."""
    from fuzzyflight.campaign import Store
    from fuzzyflight.core.sim import batch_metrics
    from fuzzyflight.scenarios import load

    from ._environment import Delayed

    sc = load(BASE) if scenario is None else scenario
    cells = Cells(sc, tuple(controllers), tuple(cases), runs, seed)  # every input checked before compiling
    kept = Store.open(store, cells) if store else None
    done = set(kept.done_runs().tolist()) if kept is not None else set()
    groups: list = []
    Tc = sc.timing().control_period
    u0 = np.full(4, float(sc.nominal_plant().hover_speed()))
    metrics = _metric_names(sc)
    out = []
    for ci, name in enumerate(controllers):
        ctrl = None
        for i, case in enumerate(cases):
            index = cells.runs_of(ci, i)
            if done.issuperset(index.tolist()):
                continue
            if not groups:  # the draws of every case, once, when the first cell is simulated
                groups = [runs_of(sc, c, j, runs, seed) for j, c in enumerate(cases)]
            plant, setup, batch, desc = groups[i]
            ctrl = ctrl or sc.controller(name)
            df = desc.copy()
            df.insert(0, "controller", name)
            df.insert(0, "run", index)
            try:
                bm = batch_metrics(plant, Delayed.around(ctrl, case.delay, Tc, u0), setup, batch, sc.spec.metrics)
            except ConfigError as e:  # the controller cannot fly this case: a failed cell
                df["status"], df["error"], df["t_fail"] = "error", str(e), math.nan
                for m in metrics:
                    df[f"metric.{m}"] = math.nan
            else:
                status = bm.to_pandas()["status"].to_numpy()
                df["status"], df["error"], df["t_fail"] = status, "", np.asarray(bm.t_fail, dtype=float)
                for m in metrics:
                    df[f"metric.{m}"] = np.where(status == "completed", np.asarray(bm.values[m], dtype=float), math.nan)
            if kept is not None:
                kept.write(df)
            out.append(df)
        if progress is not None:
            progress(name)
    if kept is not None:
        return kept.load()
    return pd.concat(out, ignore_index=True)


@dataclasses.dataclass(frozen=True)
class Cells:
    """The runs of a benchmark, indexed for a campaign results store
    (:meth:`fuzzyflight.campaign.Store.open`): controller ``c`` (its position in ``controllers``),
    case ``i``, replicate ``r`` is run ``(c · n_cases + i) · runs + r``. Its digest is that of the
    base scenario (gains included), the controllers, the cases, ``runs`` and ``seed``: a benchmark
    interrupted and run again into the same folder simulates only the cells not yet stored, and
    another benchmark is refused."""

    scenario: Any
    controllers: tuple[str, ...]
    cases: tuple[Case, ...]
    runs: int
    seed: int

    def __post_init__(self):
        if not (isinstance(self.runs, int) and self.runs >= 1):
            raise ConfigError(f"runs must be an integer >= 1, got {self.runs!r}")
        if len(set(self.controllers)) != len(self.controllers) or not self.controllers:
            raise ConfigError(f"controllers must be a non-empty list without repeats, got {list(self.controllers)}")
        for name in self.controllers:  # every name checked before anything is compiled
            self.scenario.controller(name)

    def runs_of(self, c: int, i: int) -> np.ndarray:
        """The run indices of controller ``c``'s cell of case ``i``."""
        first = (c * len(self.cases) + i) * self.runs
        return np.arange(first, first + self.runs, dtype=np.int64)

    def _what(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario.digest(),
            "controllers": list(self.controllers),
            "cases": [dataclasses.asdict(c) for c in self.cases],
            "runs": self.runs,
            "seed": self.seed,
        }

    def digest(self) -> str:
        import hashlib
        import json

        return hashlib.sha256(json.dumps(self._what(), sort_keys=True).encode()).hexdigest()

    def manifest(self) -> dict[str, Any]:
        return dict(
            kind="benchmark",
            name=f"benchmark-quadrotor ({self.scenario.name})",
            digest=self.digest(),
            n_runs=len(self.controllers) * len(self.cases) * self.runs,
            per_case=self.runs,
            **{k: v for k, v in self._what().items() if k != "scenario"},
            scenario=dict(source=self.scenario.source, data=self.scenario.resolved()),
        )


def _metric_names(sc) -> list[str]:
    from fuzzyflight.core.metrics import MetricPlan
    from fuzzyflight.core.run_setup import signal_table

    plant = sc.true_plant()
    setup = sc.setup(plant)
    table = signal_table(plant, sc.controller(sc.spec.controllers[0]), setup)
    return list(MetricPlan(sc.spec.metrics, {f"{g}.{n}": u for g, n, u, _ in table}).names)


def leaderboard(df: pd.DataFrame, level: float = CVAR_LEVEL) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(cells, overall)`` from :func:`cell_runs`'s rows, with the campaign's statistics
    (:func:`fuzzyflight.campaign.summary`: medians and CVaR over the completed runs).

    A cell is ranked within its scenario by its failure rate, then by its median tracking RMSE; the
    overall rank orders the controllers by their mean rank over the scenarios."""
    from fuzzyflight.campaign import summary

    s = summary(df, level=level)
    cv = f"cvar{round(level * 100):d}"
    wide = s.pivot_table(index=["scenario", "controller"], columns="metric", values=["p50", cv], sort=False)
    first = s.drop_duplicates(["scenario", "controller"]).set_index(["scenario", "controller"])
    cells = pd.DataFrame(
        {
            "scenario": [k[0] for k in first.index],
            "controller": [k[1] for k in first.index],
            "failure rate": (first["failed"] / first["runs"]).to_numpy(),
            f"{RANK_METRIC} p50 [m]": wide[("p50", RANK_METRIC)].reindex(first.index).to_numpy(),
            f"{RANK_METRIC} CVaR{round(level * 100)} [m]": wide[(cv, RANK_METRIC)].reindex(first.index).to_numpy(),
            "rotor_ripple p50 [rad/s]": wide[("p50", "rotor_ripple")].reindex(first.index).to_numpy(),
            "control_energy p50 [rad²/s]": wide[("p50", "control_energy")].reindex(first.index).to_numpy(),
            "runs": first["runs"].to_numpy(),
        }
    )
    key = cells["failure rate"] * 1e6 + cells[f"{RANK_METRIC} p50 [m]"].fillna(np.inf).clip(upper=1e5)
    cells["rank"] = key.groupby(cells["scenario"]).rank(method="min").astype(int)
    ov = cells.groupby("controller", sort=False).agg(mean_rank=("rank", "mean"), failure_rate=("failure rate", "mean"))
    ov = ov.reset_index().rename(columns={"mean_rank": "mean rank", "failure_rate": "failure rate"})
    pivot = cells.pivot(index="controller", columns="scenario", values=f"{RANK_METRIC} p50 [m]")
    failed = cells.pivot(index="controller", columns="scenario", values="failure rate")
    for c in cells["scenario"].unique():  # a cell whose every run failed reads "failed"
        v, f = pivot.loc[ov["controller"], c].to_numpy(), failed.loc[ov["controller"], c].to_numpy()
        ov[f"{c} p50 [m]"] = [("failed" if fi == 1.0 else vi) for vi, fi in zip(v, f)]
    ov.insert(0, "rank", ov["mean rank"].rank(method="min").astype(int))
    return cells, ov.sort_values(["rank", "controller"]).reset_index(drop=True)


def heatmap(cells: pd.DataFrame):
    """Figure: median tracking RMSE (log colour) of every controller × scenario; failed runs marked."""
    from matplotlib.figure import Figure

    col = f"{RANK_METRIC} p50 [m]"
    scen = list(dict.fromkeys(cells["scenario"]))
    ctrl = list(dict.fromkeys(cells["controller"]))
    v = cells.pivot(index="controller", columns="scenario", values=col).loc[ctrl, scen].to_numpy(dtype=float)
    fr = cells.pivot(index="controller", columns="scenario", values="failure rate").loc[ctrl, scen].to_numpy()
    fig = Figure(figsize=(1.0 + 0.9 * len(scen), 0.9 + 0.4 * len(ctrl)), layout="constrained")
    ax = fig.add_subplot()
    im = ax.imshow(np.log10(np.where(np.isfinite(v), v, np.nan)), cmap="viridis_r", aspect="auto")
    for i in range(len(ctrl)):
        for j in range(len(scen)):
            txt = "fail" if not np.isfinite(v[i, j]) else f"{v[i, j] * 1e3:.3g}"
            if np.isfinite(v[i, j]) and fr[i, j] > 0:
                txt += f"\n{fr[i, j]:.0%} fail"
            dark = np.isfinite(v[i, j]) and im.norm(np.log10(v[i, j])) > 0.5  # viridis_r: dark for large values
            ax.text(j, i, txt, ha="center", va="center", fontsize=6, color="w" if dark else "k")
    ax.set_xticks(range(len(scen)), scen, rotation=30, ha="right")
    ax.set_yticks(range(len(ctrl)), ctrl)
    fig.colorbar(im, ax=ax, label="log10 median RMSE [m] (cells: mm)")
    return fig


def cells_on_dask(controllers: list[str], *, runs: int, seed: int, dask: str, store=None) -> pd.DataFrame:
    """:func:`cell_runs` with one task per controller on a Dask cluster (the campaign's
    :class:`~fuzzyflight.campaign.DaskBackend`: ``dask = "local"`` starts a LocalCluster, else the
    scheduler's address); the rows are those of a local run (every draw is a function of the seed).
    With ``store`` (a campaign results folder), cells already stored are read, each controller's
    rows stored as its task finishes."""
    from fuzzyflight.campaign import DaskBackend, Store
    from fuzzyflight.scenarios import load

    cells = Cells(load(BASE), tuple(controllers), CASES, runs, seed)
    kept = Store.open(store, cells) if store else None
    done = set(kept.done_runs().tolist()) if kept is not None else set()
    todo = [
        (c, name)
        for c, name in enumerate(controllers)
        if not all(done.issuperset(cells.runs_of(c, i).tolist()) for i in range(len(CASES)))
    ]
    got = {}
    if todo:
        from distributed import as_completed

        with DaskBackend(None if dask == "local" else dask) as be:
            futures = {
                be.client.submit(cell_runs, [name], runs=runs, seed=seed, pure=False): (c, name) for c, name in todo
            }
            for fut in as_completed(futures):
                c, name = futures[fut]
                rows = fut.result()
                rows["run"] += cells.runs_of(c, 0)[0]  # the task's rows are indexed as a benchmark of one
                got[name] = rows
                if kept is not None:
                    kept.write(rows[~rows["run"].isin(list(done))])
    if kept is not None:
        return kept.load()
    return pd.concat([got[n] for n in controllers], ignore_index=True)


def experiment(
    *,
    quick: bool = False,
    runs: int | None = None,
    seed: int = 0,
    controllers: list[str] | None = None,
    dask: str = "",
    store: str = "",
):
    """The benchmark as an experiment report: leaderboard, cells, every run; ``quick`` = 3 runs per
    cell (default 20); ``controllers`` default: the base scenario's list (all of them); ``dask``:
    ``"local"`` or a scheduler address to fly the controllers as tasks of a Dask cluster; ``store``:
    a campaign results folder that keeps each finished cell's runs (:class:`Cells`: resumable)."""
    from fuzzyflight.experiments import ExperimentReport
    from fuzzyflight.scenarios import load

    sc = load(BASE)
    names = list(controllers) if controllers is not None else list(sc.spec.controllers)
    n = int(runs) if runs is not None else (3 if quick else 20)
    t0, done = time.perf_counter(), []

    def progress(name):  # one line per controller on a terminal
        done.append(name)
        if sys.stderr.isatty():
            print(
                f"benchmark: {name} done ({len(done)}/{len(names)}, {time.perf_counter() - t0:.0f} s)",
                file=sys.stderr,
                flush=True,
            )

    if dask:
        for name in names:  # checked before a cluster starts
            sc.controller(name)
        df = cells_on_dask(names, runs=n, seed=int(seed), dask=str(dask), store=store or None)
    else:
        df = cell_runs(names, runs=n, seed=int(seed), progress=progress, store=store or None)
    cells, overall = leaderboard(df)
    T = sc.timing().duration
    desc = (
        f"Every controller × every robustness scenario on the seed-000 quadrotor ({BASE}: the helix for "
        f"{T:g} s), {n} runs per cell (noise seeds and sampled parameters, the same for every controller). "
        f"{RANK_METRIC}: 3-D tracking RMSE over [5 s, {T:g} s]; rotor_ripple: high-passed rotor-speed RMS over "
        f"[5 s, {T:g} s] without [event − 0.25 s, event + 3 s]; control_energy: ∫ΣΩ_i² dt over [0, {T:g} s]. "
        f"Medians and CVaR{round(CVAR_LEVEL * 100)} over the completed runs; a cell is ranked by its failure "
        f"rate, then its median RMSE; the overall rank by the mean rank."
    )
    return ExperimentReport(
        title="Quadrotor benchmark leaderboard",
        description=desc,
        tables={"Leaderboard": overall, "Cells": cells},
        figures={"heatmap": (heatmap(cells), "median tracking RMSE per controller and scenario")},
        data={"runs": df},
    )


__all__ = [
    "BASE",
    "CASES",
    "Case",
    "Cells",
    "cell_runs",
    "cells_on_dask",
    "experiment",
    "heatmap",
    "leaderboard",
    "runs_of",
]
