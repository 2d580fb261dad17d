"""The benchmark's robustness models (docs/benchmark.md): Dryden turbulence against the analytic
variance and PSD of MIL-F-8785C, the 1-cosine gust, the input delay exact to the control period,
and the leaderboard: reproducible for a fixed seed, every cell filled, failures kept."""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.signal

import fuzzyflight as ff
from fuzzyflight.campaign import Store
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.quadrotor.position import _environment as env
from fuzzyflight.quadrotor.position import benchmark as bm


def test_mil8785c_low_altitude_parameters():
    p = env.mil8785c_low_altitude(50 * env.FT, 30 * env.KNOT)  # 50 ft, moderate turbulence
    base = 0.177 + 0.000823 * 50
    np.testing.assert_allclose(p["L"], np.array([50 / base**1.2] * 2 + [50]) * env.FT, rtol=1e-12)
    sw = 0.1 * 30 * env.KNOT
    np.testing.assert_allclose(p["sigma"], [sw / base**0.4] * 2 + [sw], rtol=1e-12)
    with pytest.raises(ConfigError, match="low-altitude"):
        env.mil8785c_low_altitude(2000 * env.FT, 1.0)


def _analytic_psd(sigma, L, V, order, w):
    """One-sided PSD in ω (∫₀^∞ Φ dω = σ²) of MIL-F-8785C."""
    x = (L * w / V) ** 2
    if order == 1:
        return sigma**2 * 2 * L / (math.pi * V) / (1 + x)
    return sigma**2 * L / (math.pi * V) * (1 + 3 * x) / (1 + x) ** 2


def test_dryden_variance_and_spectrum_within_sampling_error():
    sigma, L, V, T = np.array([1.5, 1.2, 0.8]), np.array([40.0, 30.0, 5.0]), 20.0, 0.02
    x = env.dryden_samples(sigma, L, V, T, 8192, np.random.default_rng(7), runs=32)
    for j, order in enumerate((1, 2, 2)):
        # variance: mean of the 32 independent runs' sample variances, within 4 standard errors
        v = x[:, :, j].var(axis=1)
        assert abs(v.mean() - sigma[j] ** 2) < 4 * v.std(ddof=1) / math.sqrt(len(v)), (j, v.mean(), sigma[j] ** 2)
        # spectrum: Welch (units²/Hz, one-sided in f) = 2π Φ(2πf), away from the lowest bins and aliasing
        f, S = scipy.signal.welch(x[:, :, j], fs=1 / T, nperseg=1024, axis=-1)
        S = S.mean(axis=0)
        band = (f >= 0.2) & (f <= 2.0)
        ref = 2 * math.pi * _analytic_psd(sigma[j], L[j], V, order, 2 * math.pi * f[band])
        ratio = S[band] / ref
        # 32 runs × 15 segments per bin: ≈ 4 % standard error per bin; the band average to ≈ 1 %
        assert np.all(np.abs(ratio - 1) < 0.2), (j, ratio.min(), ratio.max())
        assert abs(ratio.mean() - 1) < 0.04, (j, ratio.mean())


def test_dryden_filters_have_the_specified_spectrum():
    # |H(jω)|²/π of the state-space forming filters equals the PSD formula (exact, no sampling)
    for order, (sigma, L, V) in ((1, (1.5, 40.0, 20.0)), (2, (0.8, 5.0, 3.0))):
        A, B, C = env.dryden_filter(sigma, L, V, order)
        w = np.logspace(-2, 2, 50)
        H = np.array([(C @ np.linalg.solve(1j * wi * np.eye(len(A)) - A, B))[0, 0] for wi in w])
        np.testing.assert_allclose(np.abs(H) ** 2 / math.pi, _analytic_psd(sigma, L, V, order, w), rtol=1e-10)


def test_one_cosine_gust_profile():
    wind = env.Wind(
        k_drag=jnp.asarray(0.25),
        mean=jnp.zeros(3),
        gust=jnp.array([4.0, 0.0, 0.0]),
        gust_t0=jnp.asarray(2.0),
        gust_d=jnp.asarray(1.5),
        turb=jnp.zeros((10, 3)),
        turb_T=1.0,
    )
    t = np.linspace(0.0, 8.0, 161)
    v = np.asarray(jax.vmap(wind.velocity)(jnp.asarray(t)))[:, 0]
    tau = (t - 2.0) / 1.5
    ref = np.where((tau >= 0) & (tau <= 2), 2.0 * (1 - np.cos(np.pi * tau)), 0.0)
    np.testing.assert_allclose(v, ref, atol=1e-12)
    assert v.max() == pytest.approx(4.0) and float(wind.force(jnp.asarray(3.5))[0]) == pytest.approx(1.0)
    # the scenario format's gust term (a [[disturbances]] entry), written separately, is the same gust
    from fuzzyflight.core.signals import waveform

    term = waveform([{"kind": "gust", "value": 4.0, "t0": 2.0, "t1": 2.0 + 2 * 1.5}])
    np.testing.assert_allclose(np.asarray(jax.vmap(term)(jnp.asarray(t))), v, rtol=0, atol=1e-12)


def test_the_wind_force_is_the_runs_disturbance_on_the_plants_force_channels():
    from fuzzyflight.core.signals import names
    from fuzzyflight.scenarios import load

    sc = load(bm.BASE)
    case = next(c for c in bm.CASES if c.name == "turbulence")
    plant, setup, batch, desc = bm.runs_of(sc, case, bm.CASES.index(case), 2, 0)
    assert type(plant) is type(sc.true_plant())  # the seed's quadrotor itself, no wind plant
    idx = [names(plant.disturbance_signals).index(a) for a in ("F_x", "F_y", "F_z")]
    for r in range(2):  # run r's wind, as its batch sets it, against k_D·v_w(t) computed by hand
        leaves = {k.split(".")[-1]: v[r] for k, v in batch.setup.items()}
        assert set(batch.setup) == {f"d_dynamics.waves.0.wind.{k}" for k in ("mean", "gust", "turb")}
        wind = dataclasses.replace(setup.d_dynamics.waves[0].wind, **{k: jnp.asarray(v) for k, v in leaves.items()})
        d = dataclasses.replace(setup.d_dynamics, waves=(env.WindForce(wind=wind),))
        assert np.linalg.norm(leaves["mean"]) == pytest.approx(desc.wind[r], rel=1e-12)
        for t in (0.0, 3.3333, 12.5, 29.99):
            u = t / bm.TURB_PERIOD
            i = min(int(math.floor(u)), len(leaves["turb"]) - 2)
            turb = leaves["turb"][i] * (1 - (u - i)) + leaves["turb"][i + 1] * (u - i)
            want = np.zeros(setup.d_dynamics.size)
            want[idx] = bm.K_DRAG * (leaves["mean"] + turb)  # no gust in this case
            np.testing.assert_allclose(np.asarray(d(jnp.asarray(t))), want, rtol=1e-12, atol=1e-15)


def test_delay_shifts_the_command_by_exactly_the_configured_periods():
    from fuzzyflight.scenarios import load

    sc = load("quadrotor-benchmark")
    ctrl = sc.controller("pid")
    Tc = sc.timing().control_period
    u0 = np.full(4, 123.0)
    n = 7
    delayed = env.Delayed.around(ctrl, n * Tc, Tc, u0)
    ref = sc.reference()
    ys = 0.01 * np.random.default_rng(0).standard_normal((40, 12)) + np.r_[0, 0, 1.0, np.zeros(9)]

    def run(c):
        def body(s, k):
            t = k * Tc
            s, u, _ = c.step(s, t, jnp.asarray(ys)[k], ref(t), jax.random.key(0))
            return s, u

        return np.asarray(jax.lax.scan(body, c.init(jnp.asarray(ys[0]), ref(0.0)), jnp.arange(40))[1])

    u_inner, u_delayed = run(ctrl), run(delayed)
    np.testing.assert_array_equal(u_delayed[n:], u_inner[:-n])
    np.testing.assert_array_equal(u_delayed[:n], np.broadcast_to(u0, (n, 4)))
    with pytest.raises(ConfigError, match="whole number"):
        env.Delayed.around(ctrl, 2.5 * Tc, Tc, u0)
    with pytest.raises(ConfigError, match="whole number"):
        env.Delayed.around(ctrl, 64 * Tc, Tc, u0)


def test_benchmark_command_refuses_bad_input_before_simulating(capsys):
    from fuzzyflight.cli import main

    for argv, words in (
        (["benchmark", "nope"], "unknown benchmark 'nope'; registered: quadrotor"),
        (["benchmark", "quadrotor", "--runs", "0"], "--runs must be >= 1"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err
    with pytest.raises(ConfigError, match="unknown controller"):
        bm.cell_runs(["pid", "nope"], runs=1)
    with pytest.raises(ConfigError, match="runs must be"):
        bm.cell_runs(["pid"], runs=0)


@pytest.mark.slow
def test_leaderboard_is_reproducible_and_every_cell_is_filled(tmp_path):
    import pandas as pd

    cases = bm.CASES + (bm.Case("rotor-too-weak", "rotor limit below hover: every run falls", omega_max=300.0),)
    a = bm.cell_runs(["pid", "lqr"], runs=2, seed=3, cases=cases, store=tmp_path / "cells")
    b = bm.cell_runs(["pid", "lqr"], runs=2, seed=3, cases=cases)
    pd.testing.assert_frame_equal(a, b)
    assert a["run"].tolist() == list(range(2 * len(cases) * 2))  # controller, case, replicate
    # the store is a campaign results folder: one part per cell, read back by the campaign's reader
    store = Store(tmp_path / "cells")
    assert store.meta()["kind"] == "benchmark" and len(store.parts()) == 2 * len(cases)
    pd.testing.assert_frame_equal(ff.load_results(tmp_path / "cells"), a)
    # resumed: what the store holds is read back, not simulated, and is the same
    lost = store.parts()[:3]  # pid's first three cells
    kept = {p: p.stat().st_mtime_ns for p in store.parts()[3:]}
    for p in lost:
        p.unlink()
    pd.testing.assert_frame_equal(
        bm.cell_runs(["pid", "lqr"], runs=2, seed=3, cases=cases, store=tmp_path / "cells"), a
    )
    assert all(p.is_file() for p in lost) and {p: p.stat().st_mtime_ns for p in store.parts()[3:]} == kept
    with pytest.raises(ConfigError, match="another benchmark"):
        bm.cell_runs(["pid"], runs=2, seed=4, cases=cases, store=tmp_path / "cells")
    cells, overall = bm.leaderboard(a)
    assert len(cells) == 2 * len(cases) and set(overall["controller"]) == {"pid", "lqr"}
    weak = cells[cells["scenario"] == "rotor-too-weak"]
    assert (weak["failure rate"] == 1.0).all() and weak[f"{bm.RANK_METRIC} p50 [m]"].isna().all()
    ok = cells[cells["scenario"] != "rotor-too-weak"]
    assert (ok["failure rate"] == 0.0).all() and ok[f"{bm.RANK_METRIC} p50 [m]"].notna().all()
    # the disturbances act: gusts and turbulence cost at least 2 mm of tracking RMSE against the nominal
    # case (a 3-5 m/s gust is a 0.75-1.25 N force on 2 kg; pid: 0.1 → 3 mm, lqr: 9 → 12 mm)
    med = ok.set_index(["controller", "scenario"])[f"{bm.RANK_METRIC} p50 [m]"]
    for c in ("pid", "lqr"):
        assert med[(c, "wind-gust")] > med[(c, "nominal")] + 0.002, c
        assert med[(c, "turbulence")] > med[(c, "nominal")] + 0.002, c
    # another seed draws other parameters and noise
    c = bm.cell_runs(["pid"], runs=2, seed=4, cases=cases[:2])
    assert not np.allclose(c["metric.rmse_3d_t5"], a["metric.rmse_3d_t5"][: len(c)])


@pytest.mark.slow
def test_cells_on_a_dask_cluster_equal_the_local_cells(tmp_path, monkeypatch):
    import pandas as pd

    # the leaderboard test's runs and seed: pid's program is compiled already (here, and in the
    # suite's compilation cache, which the cluster's workers read)
    local = bm.cell_runs(["pid"], runs=2, seed=3)
    remote = bm.cells_on_dask(["pid"], runs=2, seed=3, dask="local", store=tmp_path / "cells")
    pd.testing.assert_frame_equal(local, remote)
    assert len(Store(tmp_path / "cells").parts()) == 1  # the task's rows, stored as it finished

    # all stored: read back, and no cluster is started
    def no_cluster(*a, **k):
        raise AssertionError("a cluster was started for cells already stored")

    monkeypatch.setattr("fuzzyflight.campaign.DaskBackend", no_cluster)
    pd.testing.assert_frame_equal(
        bm.cells_on_dask(["pid"], runs=2, seed=3, dask="local", store=tmp_path / "cells"), local
    )


@pytest.mark.slow
def test_delayed_closed_loop_applies_each_command_exactly_the_delay_later():
    from fuzzyflight.core.sim import simulate
    from fuzzyflight.quadrotor.position._model import rotor_speeds
    from fuzzyflight.scenarios import from_dict, load

    d = load(bm.BASE).resolved()
    d["time"]["duration"], d["controllers"], d["metrics"] = 2.0, ["pid"], []
    sc = from_dict(d)
    plant = sc.nominal_plant()
    u0 = np.full(4, float(plant.hover_speed()))
    tr = simulate(plant, env.Delayed.around(sc.controller("pid"), bm.DELAY, 0.001, u0), sc.setup(plant), 0)
    U = np.stack([tr[f"tel.U{i}"] for i in range(1, 5)], axis=-1)  # what the controller asked for at t
    asked = np.asarray(rotor_speeds(U, plant.b, plant.d, plant.omega_min, plant.omega_max))
    cmd = np.stack([tr[f"cmd.Omega{i}"] for i in range(1, 5)], axis=-1)  # what the plant got at t
    k = round(bm.DELAY / 0.01)  # log samples per delay
    # equal to the rounding of the allocation recomputed outside the loop; one sample off differs by ≫ 1e-12
    np.testing.assert_allclose(cmd[k:], asked[:-k], rtol=1e-12)
    assert np.abs(cmd[k + 1 :] - asked[: -k - 1]).max() > 1.0
    np.testing.assert_array_equal(cmd[:k], np.broadcast_to(u0, (k, 4)))
