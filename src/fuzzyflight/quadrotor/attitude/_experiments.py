"""Seed-001 experiments as plain functions: Table 4 (for the default and for every reading of
the disturbance), how often the adaptive parts move, the fixed-horizon comparison, the
mismatch family, the ablations and the α × γ sensitivity. Each returns a pandas DataFrame
(tests call them with short durations; docs/attitude.md gives the full-length commands). The
registered experiments ``attitude-readings``, ``attitude-horizon``, ``attitude-mismatch``,
``attitude-ablations`` and ``attitude-sensitivity`` (:mod:`.experiments`) report them.

Every RMSE is over the whole run. A run that fails (its state leaves the scenario's bounds, or
turns non-finite) is frozen at the start of its failing sample (:mod:`fuzzyflight.core.closed_loop`),
so its RMSE is a finite number that describes no closed loop: every summary carries ``failed``,
the number of its runs that did not complete (out of ``runs``)."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable

import numpy as np
import pandas as pd

from ... import scenarios
from ...core.run_setup import RunStatus
from ...core.sim import Batch, simulate_batch, stack

AXES = ("phi", "theta", "psi")
CONTROLLERS = ("smpc", "afsmpc", "do-afsmpc")

#: The readings of the seed's disturbance (docs/attitude.md), one scenario each: injection point
#: (torque, rate components ``accel`` or angle components of ẋ) × time base of k in the references
#: × start (at rest, or ``-onref``). The chosen default, torque in samples from rest, is
#: ``attitude-disturbance`` itself.
READINGS = tuple(
    "attitude-disturbance"
    if (inj, tb, start) == ("torque", "samples", "")
    else f"attitude-disturbance-{inj}-{tb}{start}"
    for inj in ("torque", "accel", "angle")
    for tb in ("samples", "seconds")
    for start in ("", "-onref")
)

#: Seed 001, Table 4: RMSE [rad] per axis, as printed.
PAPER_TABLE4 = {
    "smpc": (0.0412, 0.0518, 0.0453),
    "afsmpc": (0.0307, 0.0377, 0.0326),
    "do-afsmpc": (0.0269, 0.0291, 0.0301),
}


def _scenario(name, duration):
    sc = scenarios.load(name)
    if duration is not None:
        data = sc.spec.model_dump()
        data["time"]["duration"] = float(duration)
        sc = scenarios.from_dict(data, source=f"{name} (duration {duration} s)")
    return sc


def _seed_ids(seeds) -> np.ndarray:
    """Noise seeds ``0 … seeds−1`` for a count, else the seeds given."""
    if isinstance(seeds, (int, np.integer)):
        return np.arange(int(seeds))
    return np.asarray(seeds, dtype=np.int64).reshape(-1)


def rmse_axes(batch) -> np.ndarray:
    """Per-run, per-axis RMSE [rad] of a :class:`~fuzzyflight.core.trajectory.TrajectoryBatch`, (B, 3),
    over the whole run. A failed run's value is finite (its logs are frozen from its failure on):
    read it with the batch's ``status``."""
    return np.stack([np.sqrt(np.mean((batch[f"state.{a}"] - batch[f"ref.{a}"]) ** 2, axis=1)) for a in AXES], axis=1)


def failed_runs(batch) -> int:
    """How many runs of ``batch`` did not complete (status other than ``completed``)."""
    return int(np.sum(np.asarray(batch.status) != RunStatus.completed))


def run_batch(
    scenario: str, controller: str, seeds, *, duration=None, plants=None, per_run=None, chunk_size=None, **gains
):
    """Simulate ``controller`` (with ``gains``) on ``scenario`` for ``seeds`` (a count, or noise
    seeds); ``plants`` is an optional stacked batch of true plants (one per seed), ``per_run``
    optional gains with one value per seed (``{gain: values}``). ``chunk_size`` runs the batch
    in padded chunks of that many runs.

    Every batch varies the simulated plant and the controller from run to run (copies of the
    scenario's where nothing varies: numerically the same runs), so the batches of one controller
    with one duration and one size (or chunk size) share one compiled closed loop, whatever
    their gains, inertia draws or gain grids, on every scenario that differs only in values
    (``attitude-disturbance``, the other torque readings and ``attitude-mismatch`` share one)."""
    sc = _scenario(scenario, duration)
    ctrl = sc.controller(controller, **gains)
    plant = sc.true_plant()
    ids = _seed_ids(seeds)
    B = ids.size
    src = plants if plants is not None else stack([plant] * B)
    varied = {n: getattr(src, n) for n in plant.parameters()}
    per = {"Np": np.full(B, float(ctrl.Np)), **{k: np.asarray(v, dtype=float) for k, v in (per_run or {}).items()}}
    batch = Batch(seeds=ids, plant=varied, gains=per)
    return simulate_batch(plant, ctrl, sc.setup(plant), batch, chunk_size=chunk_size)


def _concurrently(calls: list[tuple[str, Callable]]) -> list:
    """The results of the thunks of ``calls`` (``(program, fn)`` pairs), in order: the first
    call of each program in parallel threads (as many as CPU cores), then the others. Calls
    of one program (one controller on one kind of scenario) share its compiled closed loop;
    XLA compiles and runs without the GIL, so distinct programs compile at the same time."""
    first: dict[str, int] = {}
    for i, (k, _) in enumerate(calls):
        first.setdefault(k, i)
    heads = list(first.values())
    out: list = [None] * len(calls)
    workers = min(len(heads), os.cpu_count() or 1)
    if workers > 1:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(workers) as pool:
            for i, r in zip(heads, pool.map(lambda i: calls[i][1](), heads)):
                out[i] = r
    else:
        for i in heads:
            out[i] = calls[i][1]()
    for i, (_, fn) in enumerate(calls):
        if i not in heads:
            out[i] = fn()
    return out


def _runs(batch, seeds, **labels) -> pd.DataFrame:
    """One row per run of ``batch``: ``labels``, the noise seed, the per-axis RMSE [rad] over the
    whole run, their norm ``total``, the run's status and ``t_fail`` [s] (NaN when completed)."""
    r = rmse_axes(batch)
    ids = _seed_ids(seeds)
    st = np.asarray(batch.status)
    return pd.DataFrame(
        dict(
            **{k: [v] * len(r) for k, v in labels.items()},
            seed=ids,
            **{a: r[:, i] for i, a in enumerate(AXES)},
            total=np.linalg.norm(r, axis=1),
            status=[RunStatus(int(s)).name for s in st],
            t_fail=np.where(st == RunStatus.completed, np.nan, np.asarray(batch.t_fail, dtype=float)),
        )
    )


def adaptation(batch) -> dict:
    """How often the adaptive parts act in a batch: the fractions of control steps at which
    N_p and W change, and at which they sit on a bound of their range (over all runs)."""
    Np, W = np.asarray(batch["tel.Np"]), np.asarray(batch["tel.W"])
    return dict(
        Np_moves=float(np.mean(np.diff(Np, axis=1) != 0)),
        W_moves=float(np.mean(np.diff(W, axis=1) != 0)),
        Np_at_bound=float(np.mean((Np <= Np.min()) | (Np >= Np.max()))) if np.ptp(Np) else 1.0,
        W_at_bound=float(np.mean((W <= W.min()) | (W >= W.max()))) if np.ptp(W) else 1.0,
    )


def _table4(scenario: str, seeds: int, duration) -> tuple[pd.DataFrame, pd.DataFrame]:
    """:func:`table4` and its runs (:func:`_runs`, one row per controller and seed)."""
    rows, runs = [], []
    batches = _concurrently([(c, lambda c=c: run_batch(scenario, c, seeds, duration=duration)) for c in CONTROLLERS])
    for c, b in zip(CONTROLLERS, batches):
        r = rmse_axes(b)
        moves = adaptation(b) if c != "smpc" else dict.fromkeys(("Np_moves", "W_moves"), np.nan)
        failed = failed_runs(b)
        for i, a in enumerate(AXES):
            rows.append(
                dict(
                    scenario=scenario,
                    controller=c,
                    axis=a,
                    median=np.median(r[:, i]),
                    min=r[:, i].min(),
                    max=r[:, i].max(),
                    paper=PAPER_TABLE4[c][i],
                    Np_moves=moves["Np_moves"],
                    W_moves=moves["W_moves"],
                    failed=failed,
                    runs=len(r),
                )
            )
        runs.append(_runs(b, seeds, scenario=scenario, controller=c))
    return pd.DataFrame(rows), pd.concat(runs, ignore_index=True)


def table4(scenario: str = "attitude-disturbance", seeds: int = 10, duration=None) -> pd.DataFrame:
    """Median (min–max) per-axis RMSE over noise seeds for the three controllers, next to Table 4,
    with the fractions of :func:`adaptation` (NaN for the fixed ``smpc``) and the runs that
    ``failed`` out of ``runs``."""
    return _table4(scenario, seeds, duration)[0]


def _readings(seeds: int, duration, names) -> tuple[pd.DataFrame, pd.DataFrame]:
    parts = [_table4(n, seeds, duration) for n in names]
    return pd.concat([p[0] for p in parts], ignore_index=True), pd.concat([p[1] for p in parts], ignore_index=True)


def readings(seeds: int = 5, duration=None, names=READINGS) -> pd.DataFrame:
    """:func:`table4` for every reading of the disturbance (:data:`READINGS`), one frame."""
    return _readings(seeds, duration, names)[0]


def _horizon_comparison(seeds: int, duration, horizons, scenario: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    runs = [(f"fixed {Np}", "smpc", dict(Np=float(Np))) for Np in horizons]
    runs += [
        ("adaptive, W fixed (afsmpc)", "afsmpc", ABLATIONS["no Q-learning (W fixed)"]),
        ("adaptive (afsmpc)", "afsmpc", {}),
    ]
    rows, per_run = [], []
    batches = _concurrently(
        [(c, lambda c=c, g=gains: run_batch(scenario, c, seeds, duration=duration, **g)) for _, c, gains in runs]
    )
    for (label, c, _), b in zip(runs, batches):
        r = rmse_axes(b)
        rows.append(
            dict(
                horizon=label,
                **{a: np.median(r[:, i]) for i, a in enumerate(AXES)},
                total=np.median(np.linalg.norm(r, axis=1)),
                failed=failed_runs(b),
                runs=len(r),
            )
        )
        per_run.append(_runs(b, seeds, horizon=label, controller=c))
    return pd.DataFrame(rows), pd.concat(per_run, ignore_index=True)


def horizon_comparison(
    seeds: int = 5, duration=None, horizons=(1, 3, 6, 10, 15), scenario: str = "attitude-tracking"
) -> pd.DataFrame:
    """``smpc`` with fixed N_p against the adaptive horizon: ``afsmpc`` with W fixed (the
    horizon rule alone on top of the AUKF) and the full ``afsmpc``. Median RMSE per axis and
    the median of ‖(roll, pitch, yaw)‖ ("total"), with the runs that ``failed``."""
    return _horizon_comparison(seeds, duration, horizons, scenario)[0]


def mismatch_plants(n: int, seed: int = 0, spread: float = 0.2, scenario: str = "attitude-mismatch"):
    """``n`` true plants with Jxx, Jyy, Jzz each scaled by U[1 − spread, 1 + spread] (stacked)."""
    sc = scenarios.load(scenario)
    base = sc.true_plant()
    rng = np.random.default_rng(seed)
    f = rng.uniform(1.0 - spread, 1.0 + spread, (n, 3))
    return stack([dataclasses.replace(base, Jxx=base.Jxx * a, Jyy=base.Jyy * b, Jzz=base.Jzz * c) for a, b, c in f])


def _mismatch_summary(n: int, seed: int, duration) -> tuple[pd.DataFrame, pd.DataFrame]:
    plants = mismatch_plants(n, seed)
    base = scenarios.load("attitude-mismatch").true_plant()
    factors = {f"{J}_factor": np.asarray(getattr(plants, J)) / float(getattr(base, J)) for J in ("Jxx", "Jyy", "Jzz")}
    rows, per_run = [], []
    batches = _concurrently(
        [(c, lambda c=c: run_batch("attitude-mismatch", c, n, duration=duration, plants=plants)) for c in CONTROLLERS]
    )
    for c, b in zip(CONTROLLERS, batches):
        r = rmse_axes(b)
        failed = failed_runs(b)
        for i, a in enumerate(AXES):
            rows.append(
                dict(
                    controller=c,
                    axis=a,
                    median=np.median(r[:, i]),
                    q25=np.quantile(r[:, i], 0.25),
                    q75=np.quantile(r[:, i], 0.75),
                    n=n,
                    failed=failed,
                )
            )
        d = _runs(b, np.arange(n), controller=c).rename(columns={"seed": "draw"})
        for j, (k, v) in enumerate(factors.items()):
            d.insert(2 + j, k, v)
        per_run.append(d)
    return pd.DataFrame(rows), pd.concat(per_run, ignore_index=True)


def mismatch_summary(n: int = 50, seed: int = 0, duration=None) -> pd.DataFrame:
    """Median and quartiles of the per-axis RMSE over ``n`` inertia draws (one batch per
    controller; draw ``i`` has noise seed ``i``), with the draws that ``failed`` out of ``n``."""
    return _mismatch_summary(n, seed, duration)[0]


#: Ablations of do-afsmpc: gains that switch one ingredient off.
ABLATIONS = {
    "full": {},
    "no adaptive horizon (N_p = 6 fixed)": {"dN": 0.0},
    "no Q-learning (W fixed)": {"beta": 0.0, "epsilon": 0.0, "eps_min": 0.0},
    "no r_t (w1 = 0)": {"w1": 0.0},
    "no r_s (w2 = 0)": {"w2": 0.0},
    "no r_i (w3 = 0)": {"w3": 0.0},
    "no r_v, volatility (c_v = 0)": {"c_v": 0.0},
    "no r_p (c_p = 0)": {"c_p": 0.0},
}


def _ablations(seeds: int, duration, scenario: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    rows, per_run = [], []
    for label, gains in ABLATIONS.items():
        b = run_batch(scenario, "do-afsmpc", seeds, duration=duration, **gains)
        r = rmse_axes(b)
        rows.append(
            dict(
                variant=label,
                **{a: np.median(r[:, i]) for i, a in enumerate(AXES)},
                total=np.median(np.linalg.norm(r, axis=1)),
                failed=failed_runs(b),
                runs=len(r),
            )
        )
        per_run.append(_runs(b, seeds, variant=label))
    return pd.DataFrame(rows), pd.concat(per_run, ignore_index=True)


def ablations(seeds: int = 5, duration=None, scenario: str = "attitude-disturbance") -> pd.DataFrame:
    """Median per-axis RMSE of do-afsmpc with each ablation of :data:`ABLATIONS`, with the runs
    that ``failed``."""
    return _ablations(seeds, duration, scenario)[0]


def _sensitivity(alphas, gammas, seeds: int, duration, scenario: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The grid of :func:`sensitivity` as rows ``alpha, gamma, median, min, max, failed, runs``
    (total RMSE over the seeds of each cell), and the runs."""
    grid = [(a, g) for a in alphas for g in gammas]
    per_run = {k: [point[j] for point in grid for _ in range(seeds)] for j, k in enumerate(("alpha", "gamma"))}
    seed_ids = np.tile(np.arange(seeds), len(grid))
    # in chunks of one cell: the compiled closed loop of every other do-afsmpc batch of `seeds` runs
    batch = run_batch(scenario, "do-afsmpc", seed_ids, duration=duration, per_run=per_run, chunk_size=seeds)
    runs = _runs(batch, seed_ids)
    runs.insert(0, "alpha", per_run["alpha"])
    runs.insert(1, "gamma", per_run["gamma"])
    tot = runs.total.to_numpy().reshape(len(grid), seeds)
    bad = (runs.status != RunStatus.completed.name).to_numpy().reshape(len(grid), seeds)
    cells = pd.DataFrame(
        dict(
            alpha=[a for a, _ in grid],
            gamma=[g for _, g in grid],
            median=np.median(tot, axis=1),
            min=tot.min(axis=1),
            max=tot.max(axis=1),
            failed=bad.sum(axis=1),
            runs=seeds,
        )
    )
    return cells, runs


def sensitivity(
    alphas=(0.1, 0.3, 0.5, 0.7, 0.9),
    gammas=(0.3, 0.45, 0.6, 0.75, 0.9),
    seeds: int = 3,
    duration=None,
    scenario: str = "attitude-disturbance",
) -> pd.DataFrame:
    """Median total RMSE (‖per-axis RMSE‖) of do-afsmpc over an α × γ grid, one batch
    (controllers with different gains vmapped together, one cell per chunk). Rows α, columns γ
    (the runs that failed per cell: ``fuzzyflight experiment run attitude-sensitivity``)."""
    return _median_grid(_sensitivity(alphas, gammas, seeds, duration, scenario)[0], alphas, gammas)


def _median_grid(cells: pd.DataFrame, alphas, gammas) -> pd.DataFrame:
    """The cells' medians of :func:`_sensitivity` as a grid: rows α, columns γ."""
    med = cells["median"].to_numpy().reshape(len(alphas), len(gammas))
    return pd.DataFrame(med, index=pd.Index(alphas, name="alpha"), columns=pd.Index(gammas, name="gamma"))


def tables(result) -> dict:
    """Report hook: per-axis RMSE of the runs in ``result`` next to Table 4."""
    rows = []
    for name, traj in result.trajectories.items():
        if name not in PAPER_TABLE4:
            continue
        for i, a in enumerate(AXES):
            e = np.asarray(traj[f"state.{a}"]) - np.asarray(traj[f"ref.{a}"])
            rows.append(dict(controller=name, axis=a, rmse=float(np.sqrt(np.mean(e**2))), paper=PAPER_TABLE4[name][i]))
    return {"Table 4: RMSE [rad], ours vs paper": pd.DataFrame(rows)} if rows else {}


__all__ = [
    "ABLATIONS",
    "PAPER_TABLE4",
    "READINGS",
    "ablations",
    "adaptation",
    "failed_runs",
    "horizon_comparison",
    "readings",
    "mismatch_plants",
    "mismatch_summary",
    "rmse_axes",
    "run_batch",
    "sensitivity",
    "table4",
    "tables",
]
