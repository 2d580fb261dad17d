"""Seed-001 closed loops: ranking under attitude-disturbance, every input and rate bound
over whole trajectories, and the mismatch family over 50 batched inertia draws.
Short runs (20 s at t_s = 0.2 s) and few seeds; full-length experiments are the functions
of fuzzyflight.quadrotor.attitude (docs/attitude.md).

Compile time dominates these tests, so every run goes through one compiled closed loop per
controller: attitude-mismatch is attitude-disturbance with batched true plants, so the
disturbance runs use the same path (a batch of copies of the nominal plant, numerically the
same runs) with the same duration and chunk size."""

import numpy as np
import pytest

from fuzzyflight import scenarios
from fuzzyflight.quadrotor.attitude import QuadrotorAttitude, mismatch_plants, rmse_axes, run_batch
from fuzzyflight.sim import stack

INPUTS = ("tau_phi", "tau_theta", "tau_psi")
DURATION = 20.0  # s
CHUNK = 10  # runs per compiled chunk (shared by every batch below)


@pytest.fixture(scope="module")
def disturbance_runs():
    nominal = scenarios.load("attitude-disturbance").true_plant()
    plants = stack([nominal, nominal])
    return {c: run_batch("attitude-disturbance", c, np.arange(2), duration=DURATION, plants=plants, chunk_size=CHUNK)
            for c in ("smpc", "afsmpc", "do-afsmpc")}


@pytest.mark.slow
def test_do_afsmpc_lowest_rmse_on_every_axis_under_disturbance(disturbance_runs):
    med = {c: np.median(rmse_axes(b), axis=0) for c, b in disturbance_runs.items()}
    for c, b in disturbance_runs.items():
        assert np.all(b.status == 0), c
    # do-afsmpc beats both others by at least 10 % on every axis
    assert np.all(med["do-afsmpc"] < 0.9 * med["afsmpc"])
    assert np.all(med["do-afsmpc"] < 0.9 * med["smpc"])
    # smpc is worse than do-afsmpc by at least 20 % on every axis
    assert np.all(med["smpc"] > 1.2 * med["do-afsmpc"])
    # the seed's "smpc highest" holds in 20 s only without a margin: afsmpc is never worse than
    # smpc by more than 2 %, and never the paper's 25–28 % better (0.4–6 % here; 11–16 % over the
    # seed's 60 s; docs/attitude.md, "Honest differences")
    ratio = med["afsmpc"] / med["smpc"]
    assert np.all(ratio < 1.02) and np.all(ratio > 0.85)


@pytest.mark.slow
def test_qp_respects_every_input_and_rate_bound_over_whole_trajectories(disturbance_runs):
    p = QuadrotorAttitude.from_config()
    u_max = np.asarray(p.torque_limits())
    du_max = np.array([0.709, 0.709, 0.709])
    for c, b in disturbance_runs.items():
        u = np.stack([b[f"cmd.{s}"] for s in INPUTS], axis=-1)  # (B, N, 3), one sample per control period
        assert np.all(np.abs(u) <= u_max + 1e-9), c
        du = np.diff(np.concatenate([np.zeros_like(u[:, :1]), u], axis=1), axis=1)
        assert np.all(np.abs(du) <= du_max + 1e-9), c
        assert np.all(b["tel.qp_status"] == 0), c
        # the bounds were really reached: the checks are not vacuous
        assert np.max(np.abs(u[..., 2])) > 0.99 * u_max[2]


@pytest.mark.slow
def test_mismatch_family_50_draws_do_afsmpc_ahead_on_median():
    n = 50
    plants = mismatch_plants(n, seed=0)
    J = np.stack([np.asarray(plants.Jxx), np.asarray(plants.Jyy), np.asarray(plants.Jzz)], axis=1)
    assert J.shape == (n, 3) and np.all(J / np.array([0.029, 0.029, 0.055]) >= 0.8 - 1e-12)
    assert np.all(J / np.array([0.029, 0.029, 0.055]) <= 1.2 + 1e-12)
    med, done = {}, {}
    for c in ("smpc", "do-afsmpc"):
        b = run_batch("attitude-mismatch", c, np.arange(n), duration=DURATION, plants=plants, chunk_size=CHUNK)
        assert len(b) == n
        done[c] = int(np.sum(b.status == 0))
        # a run that left its bounds is frozen there: its large RMSE counts against it
        med[c] = np.median(rmse_axes(b), axis=0)
    assert done["smpc"] == n
    # do-afsmpc lost 1 of the 50 draws (left the ±1.4 rad bounds; docs/attitude.md)
    assert done["do-afsmpc"] >= n - 2
    assert np.all(med["do-afsmpc"] < 0.9 * med["smpc"])
