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
        # the three force components read one wind: each gets the drawn values
        setup={
            f"d_dynamics.waves.{j}.wind.{k}": np.stack(drawn[k]) for j in range(3) for k in ("mean", "gust", "turb")
        },
    )
    return plant, setup, batch, desc


def cell_runs(
    controllers: list[str], *, runs: int, seed: int = 0, cases=CASES, scenario=None, progress=None, store=None
) -> pd.DataFrame:
    """One row per run of every controller × case × replicate: the run's description, ``controller``,
    ``status`` (``completed``, ``non_finite``, ``out_of_bounds`` or ``error``), ``error``, ``t_fail``
    and ``metric.<name>`` for every metric of the base scenario (NaN for a run that did not complete).
    ``scenario``: the base case (default: the built-in ``quadrotor-benchmark``; a variant with another
    time grid for convergence checks). ``store``: a folder that keeps each controller's rows
    (:class:`CellStore`) and is read instead of simulating them again.

    Each (controller, case) cell is one vmapped batch of ``runs`` runs; all of a controller's cells
    have one structure and one shape, so the controller's program is compiled once."""
    from fuzzyflight.core.sim import batch_metrics
    from fuzzyflight.scenarios import load

    from ._environment import Delayed

    if not (isinstance(runs, int) and runs >= 1):
        raise ConfigError(f"runs must be an integer >= 1, got {runs!r}")
    sc = load(BASE) if scenario is None else scenario
    for name in controllers:  # every name checked before anything is compiled
        sc.controller(name)
    kept = CellStore(store, sc, cases, runs, seed) if store else None
    todo = [n for n in controllers if kept is None or not kept.has(n)]
    groups = [runs_of(sc, c, i, runs, seed) for i, c in enumerate(cases)] if todo else []
    Tc = sc.timing().control_period
    u0 = np.full(4, float(sc.nominal_plant().hover_speed()))
    metrics = _metric_names(sc)
    out = []
    for name in controllers:
        if name not in todo:
            out.append(kept.load(name))
            if progress is not None:
                progress(name)
            continue
        ctrl = sc.controller(name)
        rows = []
        for case, (plant, setup, batch, desc) in zip(cases, groups):
            df = desc.copy()
            df.insert(0, "controller", name)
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
            rows.append(df)
        rows = pd.concat(rows, ignore_index=True)
        if kept is not None:
            kept.save(name, rows)
        out.append(rows)
        if progress is not None:
            progress(name)
    return pd.concat(out, ignore_index=True)


class CellStore:
    """A folder of finished controllers' rows (one Parquet file per controller and gains, written
    atomically) and ``benchmark.json``, the digest of what they answer (base scenario, cases, runs, seed): a
    benchmark interrupted and run again with the same folder simulates only the controllers not yet
    stored; a different benchmark is refused."""

    def __init__(self, folder, sc, cases, runs: int, seed: int):
        import hashlib
        import json
        from pathlib import Path

        self.folder, self.sc = Path(folder), sc
        what = {"scenario": sc.digest(), "cases": [dataclasses.asdict(c) for c in cases], "runs": runs, "seed": seed}
        digest = hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()
        meta = self.folder / "benchmark.json"
        if meta.exists():
            if json.loads(meta.read_text()).get("digest") != digest:
                raise ConfigError(
                    f"{self.folder} holds the runs of another benchmark (other scenario, cases, runs "
                    f"or seed); use another folder"
                )
        else:
            self.folder.mkdir(parents=True, exist_ok=True)
            meta.write_text(json.dumps({"digest": digest, **what}, indent=1))

    def _path(self, name: str):
        """``<name>-<gains digest>.parquet``: a controller whose gains changed is simulated again."""
        import hashlib
        import json

        ctrl = self.sc.controller(name)
        gains = {k: np.asarray(getattr(ctrl, k)).tolist() for k in ctrl.parameters()}
        return (
            self.folder
            / f"{name}-{hashlib.sha256(json.dumps(gains, sort_keys=True).encode()).hexdigest()[:12]}.parquet"
        )

    def has(self, name: str) -> bool:
        return self._path(name).exists()

    def load(self, name: str) -> pd.DataFrame:
        return pd.read_parquet(self._path(name))

    def save(self, name: str, rows: pd.DataFrame) -> None:
        import os

        tmp = self.folder / f".{name}.parquet.tmp"  # renamed into place: a stored file is complete
        rows.to_parquet(tmp, index=False)
        os.replace(tmp, self._path(name))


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
    With ``store``, controllers already stored are read, the others stored as their tasks finish."""
    from fuzzyflight.campaign import DaskBackend
    from fuzzyflight.scenarios import load

    kept = CellStore(store, load(BASE), CASES, runs, seed) if store else None
    todo = [n for n in controllers if kept is None or not kept.has(n)]
    got = {}
    if todo:
        from distributed import as_completed

        with DaskBackend(None if dask == "local" else dask) as be:
            futures = {be.client.submit(cell_runs, [name], runs=runs, seed=seed, pure=False): name for name in todo}
            for fut in as_completed(futures):
                got[futures[fut]] = fut.result()
                if kept is not None:
                    kept.save(futures[fut], got[futures[fut]])
    return pd.concat([got[n] if n in got else kept.load(n) for n in controllers], ignore_index=True)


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
    a folder that keeps each finished controller's runs (:class:`CellStore`: resumable)."""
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
    "CellStore",
    "cell_runs",
    "cells_on_dask",
    "experiment",
    "heatmap",
    "leaderboard",
    "runs_of",
]
