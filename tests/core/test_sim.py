"""Simulator core against analytic solutions: RK4 order, zero-order hold, events,
disturbances, batching and run status."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.metrics import BatchMetrics
from fuzzyflight.core.run_setup import RunStatus
from fuzzyflight.core.sim import Batch, batch_metrics, simulate, simulate_batch
from fuzzyflight.runtime import fast_loop


def _free_oscillator_error(make_scenario, dt, integrator="rk4"):
    sc = make_scenario(
        time={"duration": 4.0, "dt": dt, "control_period": 0.1, "log_period": 0.1, "integrator": integrator},
        initial_state={"q": 1.0, "v": 0.5},
    )
    plant = sc.true_plant()
    tr = simulate(plant, sc.controller("state-feedback"), sc)
    q_exact, v_exact = plant.free_response(tr.t, 1.0, 0.5)
    return np.max(np.abs(tr["state.q"] - np.asarray(q_exact)) + np.abs(tr["state.v"] - np.asarray(v_exact)))


def test_rk4_global_error_falls_16x_when_step_halves(make_scenario):
    e1 = _free_oscillator_error(make_scenario, 0.05)
    e2 = _free_oscillator_error(make_scenario, 0.025)
    e3 = _free_oscillator_error(make_scenario, 0.0125)
    assert 1e-9 < e2 < e1 < 1e-4
    assert 14.0 < e1 / e2 < 18.0
    assert 14.0 < e2 / e3 < 18.0


def test_euler_is_first_order(make_scenario):
    e1 = _free_oscillator_error(make_scenario, 0.01, "euler")
    e2 = _free_oscillator_error(make_scenario, 0.005, "euler")
    assert 1.8 < e1 / e2 < 2.2


@pytest.mark.parametrize("dt", [0.025, 0.01, 0.1 / 7])  # 4 sub-steps unrolled; 10 and 7 in the sub-step loop
def test_zero_order_hold_matches_discrete_time_solution(make_scenario, dt):
    """Double integrator under u_k = u0 − K x_k held for T: x_{k+1} = (A_d − B_d K) x_k + B_d u0 exactly
    (RK4 is exact for the quadratic motion within a hold interval), however many sub-steps."""
    T, m = 0.1, 2.0
    K = np.array([[3.0, 1.5]])
    u0 = 0.7
    sc = make_scenario(
        plant={"name": "double-integrator", "params": {"m": m}},
        time={"duration": 3.0, "dt": dt, "control_period": T, "log_period": T},
        controller={"state-feedback": {"K": K.tolist(), "u0": [u0]}},
        initial_state={"q": 1.0, "v": -0.5},
    )
    tr = simulate(sc.true_plant(), sc.controller("state-feedback"), sc)
    Ad = np.array([[1.0, T], [0.0, 1.0]])
    Bd = np.array([[T**2 / 2], [T]]) / m
    x = np.array([1.0, -0.5])
    expected = []
    for _ in range(len(tr.t)):
        expected.append(x.copy())
        u = u0 - K @ x
        x = Ad @ x + (Bd @ u)
    expected = np.array(expected)
    np.testing.assert_allclose(tr["state.q"], expected[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr["state.v"], expected[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr["cmd.u"], u0 - expected @ K[0], rtol=0, atol=1e-12)
    # the command changes only at control instants: the held value is constant between them
    assert np.unique(np.round(np.diff(tr.t), 12)).tolist() == [T]


def test_log_decimation_keeps_every_nth_control_sample(make_scenario):
    kw = dict(plant={"name": "double-integrator"}, controller={"state-feedback": {"K": [[1.0, 1.0]]}})
    fine = make_scenario(time={"duration": 2.0, "dt": 0.01, "control_period": 0.02, "log_period": 0.02}, **kw)
    coarse = make_scenario(time={"duration": 2.0, "dt": 0.01, "control_period": 0.02, "log_period": 0.1}, **kw)
    a = simulate(fine.true_plant(), fine.controller("state-feedback"), fine)
    b = simulate(coarse.true_plant(), coarse.controller("state-feedback"), coarse)
    assert len(b.t) == 20 and len(a.t) == 100
    np.testing.assert_allclose(b["state.q"], a["state.q"][::5], atol=1e-14)
    np.testing.assert_allclose(b.x_final, a.x_final, atol=1e-14)


def test_mass_event_and_dynamics_disturbance_follow_analytic_motion(make_scenario):
    """Constant disturbance force F on a double integrator whose mass doubles at t = 1 s:
    q = F t²/(2 m) up to 1 s, then the acceleration halves."""
    sc = make_scenario(
        plant={"name": "double-integrator", "params": {"m": 1.0}},
        time={"duration": 2.0, "dt": 0.01, "control_period": 0.01, "log_period": 0.01},
        initial_state={},
        events=[{"t": 1.0, "param": "m", "scale": 2.0}],
        disturbances=[{"channel": "dynamics.F_d", "kind": "constant", "value": 1.0}],
    )
    tr = simulate(sc.true_plant(), sc.controller("state-feedback"), sc)
    t = tr.t
    q = np.where(t <= 1.0, t**2 / 2, 0.5 + (t - 1.0) + 0.25 * (t - 1.0) ** 2)
    np.testing.assert_allclose(tr["state.q"], q, atol=1e-12)
    np.testing.assert_array_equal(tr["param.m"], np.where(t >= 1.0, 2.0, 1.0))


def test_input_and_output_disturbances(make_scenario):
    sc = make_scenario(
        plant={"name": "double-integrator"},
        initial_state={},
        disturbances=[
            {"channel": "input.u", "kind": "step", "value": 2.0, "t0": 0.5},
            {"channel": "output.q", "kind": "constant", "value": 0.3},
        ],
    )
    tr = simulate(sc.true_plant(), sc.controller("state-feedback"), sc)
    t = tr.t
    np.testing.assert_allclose(tr["state.q"], np.where(t > 0.5, (t - 0.5) ** 2, 0.0), atol=1e-12)
    np.testing.assert_allclose(tr["meas.q"] - tr["state.q"], 0.3, atol=1e-15)
    np.testing.assert_allclose(tr["input.u"], np.where(t >= 0.5, 2.0, 0.0))


def test_saturation_is_applied_and_logged(make_scenario):
    sc = make_scenario(
        plant={"name": "damped-oscillator", "params": {"u_max": 1.0}},
        controller={"state-feedback": {"K": [[50.0, 0.0]]}},
    )
    tr = simulate(sc.true_plant(), sc.controller("state-feedback"), sc)
    assert tr["cmd.F"][0] == pytest.approx(-50.0)
    assert tr["input.F"][0] == pytest.approx(-1.0)
    assert np.max(np.abs(tr["input.F"])) <= 1.0


def test_batched_equals_sequential_with_noise(make_scenario):
    sc = make_scenario(noise={"q": 0.05, "v": 0.01}, controller={"state-feedback": {"K": [[5.0, 2.0]]}})
    plant, ctrl = sc.true_plant(), sc.controller("state-feedback")
    seeds = [0, 1, 7]
    batch = simulate_batch(plant, ctrl, sc, seeds)
    for i, s in enumerate(seeds):
        single = simulate(plant, ctrl, sc, s)
        np.testing.assert_allclose(batch.run(i)["state.q"], single["state.q"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.run(i)["meas.q"], single["meas.q"], rtol=0, atol=1e-12)
    # noise realisations differ between seeds, and a seed reproduces itself
    assert not np.allclose(batch.run(0)["meas.q"], batch.run(1)["meas.q"])
    np.testing.assert_array_equal(simulate(plant, ctrl, sc, 7)["meas.q"], single["meas.q"])
    # measurement noise has the configured standard deviation
    noise = batch.signals["meas.q"] - batch.signals["state.q"]
    assert np.std(noise) == pytest.approx(0.05, rel=0.1)


def test_batched_controllers_equal_sequential(make_scenario):
    sc = make_scenario()
    plant = sc.true_plant()
    gains = [[[1.0, 0.5]], [[4.0, 1.0]], [[9.0, 3.0]]]
    ctrls = [sc.controller("state-feedback", K=k) for k in gains]
    batch = simulate_batch(plant, sc.controller("state-feedback"), sc, Batch(seeds=[0, 0, 0], gains={"K": gains}))
    for i, c in enumerate(ctrls):
        np.testing.assert_allclose(batch.run(i)["state.q"], simulate(plant, c, sc)["state.q"], rtol=0, atol=1e-12)
    assert not np.allclose(batch.run(0)["state.q"], batch.run(2)["state.q"])


def test_batched_setup_values_equal_runs_of_the_edited_setups(make_scenario):
    """Initial states, noise levels (from a noise-free scenario) and a disturbance waveform's
    amplitude varied per run == single runs of setups with those values written in."""
    import dataclasses

    sc = make_scenario(disturbances=[{"channel": "input.F", "kind": "step", "value": 0.5, "t0": 1.0}])
    plant, ctrl = sc.true_plant(), sc.controller("state-feedback")
    setup = sc.setup(plant)
    x0 = np.array([[1.0, 0.0], [0.5, -0.2], [0.0, 0.3]])
    noise = np.array([[0.0, 0.0], [0.05, 0.01], [0.1, 0.0]])
    wave = setup.d_input.waves[0]
    amp = np.stack([np.asarray(wave.a) * k for k in (1.0, -2.0, 0.0)])
    batch = simulate_batch(
        plant, ctrl, setup, Batch(seeds=[4, 5, 6], setup={"x0": x0, "noise_std": noise, "d_input.waves.0.a": amp})
    )
    for i, seed in enumerate([4, 5, 6]):
        d_input = dataclasses.replace(setup.d_input, waves=(dataclasses.replace(wave, a=jnp.asarray(amp[i])),))
        one = dataclasses.replace(
            setup, x0=jnp.asarray(x0[i]), noise_std=jnp.asarray(noise[i]), d_input=d_input, has_noise=True
        )
        single = simulate(plant, ctrl, one, seed)
        for sig in ("state.q", "meas.q", "input.F"):
            np.testing.assert_allclose(batch.run(i)[sig], single[sig], rtol=0, atol=1e-12)
    assert np.array_equal(batch.run(0)["meas.q"], batch.run(0)["state.q"])  # zero noise in run 0
    assert not np.allclose(batch.run(1)["meas.q"], batch.run(1)["state.q"])
    # only the leaves the batch sets carry the run axis; the others (reference, bounds, the
    # waveform's times) are shared by the runs and computed once
    from fuzzyflight.runtime.batch import BatchedLeaves

    b = Batch(seeds=[4, 5, 6], setup={"x0": x0, "d_input.waves.0.a": amp})
    (_, _, edited), (_, _, axes) = b.apply(plant, ctrl, setup)
    assert isinstance(axes, BatchedLeaves) and sum(axes.mask) == 2
    assert edited.x0.shape == (3, 2) and edited.d_input.waves[0].a.shape == (3, *wave.a.shape)
    assert edited.lower is setup.lower and edited.d_input.waves[0].t0 is wave.t0
    in_axes = axes.in_axes()
    assert (in_axes.x0, in_axes.d_input.waves[0].a, in_axes.lower, in_axes.d_input.waves[0].t0) == (0, 0, None, None)


def test_run_status_detected_and_other_runs_unaffected(make_scenario):
    sc = make_scenario(
        plant={"name": "unstable-first-order"},
        initial_state={},
        time={"duration": 5.0, "dt": 0.01, "control_period": 0.01, "log_period": 0.05},
        controller={"state-feedback": {"K": 0.0}},
    )
    cls = type(sc.true_plant())
    plants = [cls(a=jnp.asarray(a)) for a in (-1.0, 400.0, 2.0)]
    batch = simulate_batch(
        sc.true_plant(), sc.controller("state-feedback"), sc, Batch(seeds=[0, 0, 0], plant={"a": [-1.0, 400.0, 2.0]})
    )
    assert batch.status.tolist() == [RunStatus.completed, RunStatus.non_finite, RunStatus.completed]
    # the exploding run stops early and its logs stay finite: RK4 multiplies s by
    # g = 1 + ah + (ah)²/2 + (ah)³/6 + (ah)⁴/24 per step (ah = 4), so s overflows float64 at
    # t = ln(1.8e308) h / ln g; detection is at the end of that log period (0.05 s)
    g = 1 + 4 + 8 + 64 / 6 + 256 / 24
    t_overflow = np.log(np.finfo(float).max) * 0.01 / np.log(g)
    assert t_overflow - 0.05 < batch.t_fail[1] <= t_overflow + 0.05 + 1e-9  # (stages overflow a step early)
    assert np.all(np.isfinite(batch.signals["state.s"]))
    # the stable run equals its own single simulation
    single = simulate(plants[0], sc.controller("state-feedback"), sc)
    np.testing.assert_allclose(batch.run(0)["state.s"], single["state.s"], atol=1e-12)
    np.testing.assert_allclose(single["state.s"], np.exp(-single.t), rtol=1e-9)


def test_out_of_bounds_status_and_freeze(make_scenario):
    sc = make_scenario(
        plant={"name": "unstable-first-order"},
        initial_state={},
        bounds={"s": [-5.0, 5.0]},
        controller={"state-feedback": {"K": 0.0}},
        time={"duration": 3.0, "dt": 0.01, "control_period": 0.01, "log_period": 0.01},
    )
    tr = simulate(sc.true_plant(), sc.controller("state-feedback"), sc)
    assert tr.status == RunStatus.out_of_bounds and str(tr.status) == "out_of_bounds"
    # e^t leaves [-5, 5] at t = ln 5
    assert tr.t_fail == pytest.approx(np.log(5.0), abs=0.011)
    assert np.max(tr["state.s"]) <= 5.0
    after = tr.t > tr.t_fail + 0.02
    assert np.ptp(tr["state.s"][after]) == 0.0


def test_metrics_only_batch_equals_metrics_of_the_full_logs():
    """Chunked metrics-only batch (logs never leave the jit) == metrics of the kept logs, run by run."""
    from fuzzyflight.scenarios import load

    sc = load("oscillator-regulation")  # noisy: every seed differs
    plant, ctrl = sc.true_plant(), sc.controller("state-feedback")
    seeds = [3, 1, 4, 1, 5]
    bm = batch_metrics(plant, ctrl, sc, seeds, sc.spec.metrics, chunk_size=2)  # chunks 2 + 2 + 1 (padded)
    assert isinstance(bm, BatchMetrics) and len(bm) == 5
    full = simulate_batch(plant, ctrl, sc, seeds)
    for i in range(5):
        rows = {r.metric: r for r in full.run(i).metrics(sc.spec.metrics)}
        assert list(rows) == list(bm.names)
        for n in bm.names:
            np.testing.assert_allclose(bm.values[n][i], rows[n].value, rtol=1e-12, atol=1e-15)
            assert bm.units[n] == rows[n].unit
    assert np.ptp(bm.values["rmse_q"]) > 0 and bm.values["rmse_q"][1] == bm.values["rmse_q"][3]  # same seed
    df = bm.to_pandas()
    assert list(df.columns[:3]) == ["run", "status", "t_fail"] and set(df.status) == {"completed"}
    kept = full.metrics(sc.spec.metrics)  # the same metrics from the kept logs, on the host
    np.testing.assert_allclose(kept.values["ripple_q"], bm.values["ripple_q"], rtol=1e-12)


def test_metrics_only_batch_with_batched_plants_reports_status_and_t_fail(make_scenario):
    sc = make_scenario(
        plant={"name": "unstable-first-order"},
        initial_state={},
        time={"duration": 5.0, "dt": 0.01, "control_period": 0.01, "log_period": 0.05},
        controller={"state-feedback": {"K": 0.0}},
        metrics=[{"kind": "peak_to_peak", "signals": ["state.s"]}],
    )
    plant, ctrl = sc.true_plant(), sc.controller("state-feedback")
    batch = Batch(seeds=[0, 0, 0], plant={"a": [-1.0, 400.0, -2.0]})
    bm = batch_metrics(plant, ctrl, sc, batch, sc.spec.metrics, chunk_size=2)
    full = simulate_batch(plant, ctrl, sc, batch)
    assert (
        bm.status.tolist() == full.status.tolist() == [RunStatus.completed, RunStatus.non_finite, RunStatus.completed]
    )
    np.testing.assert_array_equal(np.isnan(bm.t_fail), [True, False, True])
    assert bm.t_fail[1] == full.t_fail[1] and not bm.completed[1]
    for i in range(3):
        assert bm.values["peak_to_peak_s"][i] == pytest.approx(np.ptp(full.signals["state.s"][i]), rel=1e-12)


def test_batch_arguments_are_checked(make_scenario):
    sc = make_scenario()
    plant, ctrl = sc.true_plant(), sc.controller("state-feedback")
    with pytest.raises(ConfigError, match="at least one run"):
        Batch(seeds=[])
    with pytest.raises(ConfigError, match="leading axis of 2"):
        Batch(seeds=2, plant={"a": [1.0, 2.0, 3.0]})
    with pytest.raises(ConfigError, match="unknown parameter 'zz'"):
        simulate_batch(plant, ctrl, sc, Batch(seeds=2, plant={"zz": [1.0, 2.0]}))
    with pytest.raises(ConfigError, match="unknown gain 'zz'"):
        simulate_batch(plant, ctrl, sc, Batch(seeds=2, gains={"zz": [1.0, 2.0]}))
    with pytest.raises(ConfigError, match="has shape"):
        simulate_batch(plant, ctrl, sc, Batch(seeds=2, setup={"x0": [1.0, 2.0]}))
    with pytest.raises(ConfigError, match="'has_noise' is not a leaf"):
        simulate_batch(plant, ctrl, sc, Batch(seeds=2, setup={"has_noise": [1.0, 2.0]}))
    with pytest.raises(ConfigError, match="chunk_size"):
        batch_metrics(plant, ctrl, sc, 2, [{"kind": "peak_to_peak", "signals": ["state.q"]}], chunk_size=0)
    with pytest.raises(ConfigError, match="no signal named 'zz'"):
        batch_metrics(plant, ctrl, sc, 2, [{"kind": "peak_to_peak", "signals": ["zz"]}])


def test_controllers_flown_together_equal_each_flown_alone(make_scenario):
    # one program for several controllers (what `run` compiles per device): the plant's output
    # and integration are vectorised over the controllers, the noise and the keys are shared,
    # and each run keeps its own status: one leaves its bounds while the others fly on
    sc = make_scenario(
        noise={"q": 0.05, "v": 0.01},
        bounds={"q": [-3.0, 3.0]},
        time={"duration": 4.0, "dt": 0.005, "control_period": 0.01, "log_period": 0.02},
        reference={"kind": "setpoint", "values": {"q": 0.5}, "units": {"q": "m"}},
        controller={"state-feedback": {"K": [[5.0, 2.0]]}, "pd": {"kp": 20.0, "kd": 6.0}},
    )
    plant = sc.true_plant()
    setup = sc.setup(plant)
    ctrls = (sc.controller("state-feedback"), sc.controller("pd"), sc.controller("state-feedback", K=[[-30.0, 0.0]]))
    key = jax.random.key(3)
    together = jax.jit(fast_loop.grouped_closed_loop)(plant, ctrls, setup, key)
    assert [int(o["status"]) for o in together] == [RunStatus.completed, RunStatus.completed, RunStatus.out_of_bounds]
    for ctrl, out in zip(ctrls, together):
        alone = jax.jit(fast_loop.closed_loop_one)(plant, ctrl, setup, key)
        assert jax.tree.structure(out) == jax.tree.structure(alone)
        assert int(out["status"]) == int(alone["status"])
        np.testing.assert_array_equal(out["t_fail"], alone["t_fail"])
        for a, b in zip(jax.tree.leaves(out), jax.tree.leaves(alone)):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    # packed logs (what `run` brings to the host) unpack to the same bits
    packed = jax.jit(functools.partial(fast_loop.grouped_closed_loop, packed_logs=True))(plant, ctrls, setup, key)
    for ctrl, out, p in zip(ctrls, together, packed):
        assert np.asarray(p["logs"]).ndim == 2  # (n_log, F): one array
        logs = fast_loop.log_layout(plant, ctrl, setup).unpack(np.asarray(p["logs"]))
        assert jax.tree.structure(logs) == jax.tree.structure(out["logs"])
        for a, b in zip(jax.tree.leaves(logs), jax.tree.leaves(out["logs"])):
            np.testing.assert_array_equal(a, b)
    # the runs differ, and the noise is the same for all: y − x is one realisation
    n0 = np.asarray(together[0]["logs"]["y"]) - np.asarray(together[0]["logs"]["x"])
    n1 = np.asarray(together[1]["logs"]["y"]) - np.asarray(together[1]["logs"]["x"])
    np.testing.assert_allclose(n0, n1, atol=1e-12)
    assert not np.allclose(together[0]["logs"]["x"], together[1]["logs"]["x"])
