"""Seed-001 experiments as plain functions: Table 4 (for the default and for every reading of
the disturbance), how often the adaptive parts move, the fixed-horizon comparison, the
mismatch family, the ablations and the α × γ sensitivity. Each returns a pandas DataFrame
(tests call them with short durations; docs/attitude.md gives the full-length commands)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from ... import scenarios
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


def rmse_axes(batch) -> np.ndarray:
    """Per-run, per-axis RMSE [rad] of a :class:`~fuzzyflight.core.trajectory.TrajectoryBatch`, (B, 3)."""
    return np.stack([np.sqrt(np.mean((batch[f"state.{a}"] - batch[f"ref.{a}"]) ** 2, axis=1)) for a in AXES], axis=1)


def run_batch(scenario: str, controller: str, seeds, *, duration=None, plants=None, chunk_size=None, **gains):
    """Simulate ``controller`` on ``scenario`` for ``seeds`` (noise seeds); ``plants`` is an
    optional stacked batch of true plants (one per seed). ``chunk_size`` runs the batch in
    padded chunks of that many runs: batches of any size (and scenarios that differ only in
    values) then share one compiled closed loop."""
    sc = _scenario(scenario, duration)
    ctrl = sc.controller(controller, **gains)
    plant = sc.true_plant()
    varied = {} if plants is None else {n: getattr(plants, n) for n in plant.parameters()}
    return simulate_batch(plant, ctrl, sc.setup(plant), Batch(seeds=seeds, plant=varied), chunk_size=chunk_size)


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


def table4(scenario: str = "attitude-disturbance", seeds: int = 10, duration=None) -> pd.DataFrame:
    """Median (min–max) per-axis RMSE over noise seeds for the three controllers, next to Table 4,
    with the fractions of :func:`adaptation` (NaN for the fixed ``smpc``)."""
    rows = []
    for c in CONTROLLERS:
        b = run_batch(scenario, c, seeds, duration=duration)
        r = rmse_axes(b)
        moves = adaptation(b) if c != "smpc" else dict.fromkeys(("Np_moves", "W_moves"), np.nan)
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
                )
            )
    return pd.DataFrame(rows)


def readings(seeds: int = 5, duration=None, names=READINGS) -> pd.DataFrame:
    """:func:`table4` for every reading of the disturbance (:data:`READINGS`), one frame."""
    return pd.concat([table4(n, seeds, duration) for n in names], ignore_index=True)


def horizon_comparison(
    seeds: int = 5, duration=None, horizons=(1, 3, 6, 10, 15), scenario: str = "attitude-tracking"
) -> pd.DataFrame:
    """``smpc`` with fixed N_p against the adaptive horizon: ``afsmpc`` with W fixed (the
    horizon rule alone on top of the AUKF) and the full ``afsmpc``. Median RMSE per axis and
    the median of ‖(roll, pitch, yaw)‖ ("total")."""
    runs = [(f"fixed {Np}", "smpc", dict(Np=float(Np))) for Np in horizons]
    runs += [
        ("adaptive, W fixed (afsmpc)", "afsmpc", ABLATIONS["no Q-learning (W fixed)"]),
        ("adaptive (afsmpc)", "afsmpc", {}),
    ]
    rows = []
    for label, c, gains in runs:
        r = rmse_axes(run_batch(scenario, c, seeds, duration=duration, **gains))
        rows.append(
            dict(
                horizon=label,
                **{a: np.median(r[:, i]) for i, a in enumerate(AXES)},
                total=np.median(np.linalg.norm(r, axis=1)),
            )
        )
    return pd.DataFrame(rows)


def mismatch_plants(n: int, seed: int = 0, spread: float = 0.2, scenario: str = "attitude-mismatch"):
    """``n`` true plants with Jxx, Jyy, Jzz each scaled by U[1 − spread, 1 + spread] (stacked)."""
    sc = scenarios.load(scenario)
    base = sc.true_plant()
    rng = np.random.default_rng(seed)
    f = rng.uniform(1.0 - spread, 1.0 + spread, (n, 3))
    return stack([dataclasses.replace(base, Jxx=base.Jxx * a, Jyy=base.Jyy * b, Jzz=base.Jzz * c) for a, b, c in f])


def mismatch_summary(n: int = 50, seed: int = 0, duration=None) -> pd.DataFrame:
    """Median and quartiles of the per-axis RMSE over ``n`` inertia draws (one batch per controller)."""
    plants = mismatch_plants(n, seed)
    rows = []
    for c in CONTROLLERS:
        r = rmse_axes(run_batch("attitude-mismatch", c, np.arange(n), duration=duration, plants=plants))
        for i, a in enumerate(AXES):
            rows.append(
                dict(
                    controller=c,
                    axis=a,
                    median=np.median(r[:, i]),
                    q25=np.quantile(r[:, i], 0.25),
                    q75=np.quantile(r[:, i], 0.75),
                    n=n,
                )
            )
    return pd.DataFrame(rows)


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


def ablations(seeds: int = 5, duration=None, scenario: str = "attitude-disturbance") -> pd.DataFrame:
    """Median per-axis RMSE of do-afsmpc with each ablation of :data:`ABLATIONS`."""
    rows = []
    for label, gains in ABLATIONS.items():
        r = rmse_axes(run_batch(scenario, "do-afsmpc", seeds, duration=duration, **gains))
        rows.append(
            dict(
                variant=label,
                **{a: np.median(r[:, i]) for i, a in enumerate(AXES)},
                total=np.median(np.linalg.norm(r, axis=1)),
            )
        )
    return pd.DataFrame(rows)


def sensitivity(
    alphas=(0.1, 0.3, 0.5, 0.7, 0.9),
    gammas=(0.3, 0.45, 0.6, 0.75, 0.9),
    seeds: int = 3,
    duration=None,
    scenario: str = "attitude-disturbance",
) -> pd.DataFrame:
    """Median total RMSE (‖per-axis RMSE‖) of do-afsmpc over an α × γ grid, one batched run
    (controllers with different gains vmapped together). Rows α, columns γ."""
    sc = _scenario(scenario, duration)
    grid = [(a, g) for a in alphas for g in gammas]
    gains = {k: [v for point in grid for v in [point[j]] * seeds] for j, k in enumerate(("alpha", "gamma"))}
    plant = sc.true_plant()
    seed_ids = np.tile(np.arange(seeds), len(grid))
    batch = simulate_batch(plant, sc.controller("do-afsmpc"), sc.setup(plant), Batch(seeds=seed_ids, gains=gains))
    tot = np.linalg.norm(rmse_axes(batch), axis=1).reshape(len(grid), seeds)
    med = np.median(tot, axis=1).reshape(len(alphas), len(gammas))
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
