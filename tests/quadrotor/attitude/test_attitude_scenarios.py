"""Seed-001 closed loops: the Table-4 orderings under attitude-disturbance over the seed's 60 s,
every input and rate bound over whole trajectories, a case where the rate bound binds, and
the mismatch family over 50 batched inertia draws.

Compile time dominates these tests, so every 60-s run goes through one compiled closed loop per
controller: attitude-mismatch is attitude-disturbance with batched true plants, so the
disturbance runs use the same path (a batch of copies of the nominal plant, numerically the
same runs) with the same duration and chunk size."""

import numpy as np
import pytest

from fuzzyflight import scenarios
from fuzzyflight.core.sim import stack
from fuzzyflight.quadrotor.attitude import QuadrotorAttitude, mismatch_plants, rmse_axes, run_batch

INPUTS = ("tau_phi", "tau_theta", "tau_psi")
DURATION = 60.0  # s: the seed's duration of Table 4
SEEDS = 5
CHUNK = 10  # runs per compiled chunk (shared by every batch below)
DU_MAX = np.array([0.709, 0.709, 0.709])  # N·m per sample (seed)


def _du(b):
    """(B, N, 3) input changes per control period, the first from u(−1) = 0."""
    u = np.stack([b[f"cmd.{s}"] for s in INPUTS], axis=-1)
    return u, np.diff(np.concatenate([np.zeros_like(u[:, :1]), u], axis=1), axis=1)


@pytest.fixture(scope="module")
def disturbance_runs():
    nominal = scenarios.load("attitude-disturbance").true_plant()
    plants = stack([nominal] * SEEDS)
    return {
        c: run_batch("attitude-disturbance", c, np.arange(SEEDS), duration=DURATION, plants=plants, chunk_size=CHUNK)
        for c in ("smpc", "afsmpc", "do-afsmpc")
    }


@pytest.mark.slow
def test_table4_orderings_under_disturbance_over_60_s(disturbance_runs):
    r = {c: rmse_axes(b) for c, b in disturbance_runs.items()}  # (seeds, 3) per controller
    for c, b in disturbance_runs.items():
        assert np.all(b.status == 0), c
    # measured on seeds 0–4 (docs/attitude.md, Table 4): do-afsmpc 0.02–0.06 rad against
    # ≥ 0.11 for the two others, every seed; the margin 0.5 is several times the seed spread
    assert np.all(r["do-afsmpc"].max(axis=0) < 0.5 * r["afsmpc"].min(axis=0))
    assert np.all(r["do-afsmpc"].max(axis=0) < 0.5 * r["smpc"].min(axis=0))
    # afsmpc below smpc on roll on every seed (measured 0.1407–0.1484 against 0.1546–0.1549;
    # yaw 0.1164–0.1266 against 0.1279–0.1346 is too close for a margin, pitch overlaps)
    assert r["afsmpc"][:, 0].max() < 0.99 * r["smpc"][:, 0].min()


@pytest.mark.slow
def test_adaptive_parts_act_under_disturbance(disturbance_runs):
    for c in ("afsmpc", "do-afsmpc"):
        Np, W = disturbance_runs[c]["tel.Np"], disturbance_runs[c]["tel.W"]
        # the horizon and the weight move in a real share of the steps, not pinned at a bound
        assert np.mean(np.diff(Np, axis=1) != 0) > 0.02, c
        assert np.mean(np.diff(W, axis=1) != 0) > 0.1, c
        assert len(np.unique(Np)) >= 3, c


@pytest.mark.slow
def test_qp_respects_every_input_and_rate_bound_over_whole_trajectories(disturbance_runs):
    p = QuadrotorAttitude.from_config()
    u_max = np.asarray(p.torque_limits())
    for c, b in disturbance_runs.items():
        u, du = _du(b)  # one sample per control period
        assert np.all(np.abs(u) <= u_max + 1e-9), c
        assert np.all(np.abs(du) <= DU_MAX + 1e-9), c
        assert np.all(b["tel.qp_status"] == 0), c
        # the bounds were really reached: the checks are not vacuous
        assert np.max(np.abs(u[..., 2])) > 0.99 * u_max[2]


@pytest.mark.slow
def test_rate_bound_binds_and_holds_at_every_step():
    # smpc (the plain QP) and do-afsmpc (the QP in u_c with its bounds shifted by d̂)
    for c in ("smpc", "do-afsmpc"):
        b = run_batch("attitude-rate-bound", c, np.arange(2))
        assert np.all(b.status == 0), c
        assert np.all(b["tel.qp_status"] == 0), c
        _, du = _du(b)
        # held at every step of both runs (the applied input, not only the QP's solution)
        assert np.all(np.abs(du) <= DU_MAX + 1e-9), c
        # and active: the roll torque changes by the full bound at some step of every run
        assert np.all(np.max(np.abs(du[..., 0]), axis=1) > DU_MAX[0] - 1e-6), c


@pytest.mark.slow
def test_mismatch_family_50_draws_do_afsmpc_ahead_on_median():
    n = 50
    plants = mismatch_plants(n, seed=0)
    J = np.stack([np.asarray(plants.Jxx), np.asarray(plants.Jyy), np.asarray(plants.Jzz)], axis=1)
    assert J.shape == (n, 3) and np.all(J / np.array([0.029, 0.029, 0.055]) >= 0.8 - 1e-12)
    assert np.all(J / np.array([0.029, 0.029, 0.055]) <= 1.2 + 1e-12)
    med, done = {}, {}
    for label, c, gains in (
        ("smpc", "smpc", {}),
        ("do-afsmpc", "do-afsmpc", {}),
        ("do-afsmpc, N_p fixed", "do-afsmpc", {"dN": 0.0}),
    ):
        b = run_batch("attitude-mismatch", c, np.arange(n), duration=DURATION, plants=plants, chunk_size=CHUNK, **gains)
        assert len(b) == n
        done[label] = int(np.sum(b.status == 0))
        # a run that left its bounds is frozen there: its large RMSE counts against it
        med[label] = np.median(rmse_axes(b), axis=0)
    assert done["smpc"] == n
    # the observer itself is robust to ±20 % inertias: with the horizon fixed every draw completes;
    # the seed's shrinking horizon loses draws with a light roll axis (docs/attitude.md)
    assert done["do-afsmpc, N_p fixed"] == n
    assert np.all(med["do-afsmpc, N_p fixed"] < 0.5 * med["smpc"])
    assert np.all(med["do-afsmpc"] < 0.5 * med["smpc"])
