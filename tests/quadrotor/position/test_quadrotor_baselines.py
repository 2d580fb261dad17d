"""Seed 000, second pass: the paper's baselines and the metric definitions, on shortened copies
of the on-path payload scenario (payload on [2 s, 12 s), see ``_short.py``)."""

from __future__ import annotations

import dataclasses
import functools

import jax.numpy as jnp
import numpy as np
import pytest
from _short import T_OFF, T_ON, short_payload

from fuzzyflight.core import metrics as fm
from fuzzyflight.core.sim import simulate
from fuzzyflight.quadrotor.position.table3 import table3_cost
from fuzzyflight.tuning import evaluate_cost


@functools.cache
def run(controller: str, noise: bool = True, duration: float = 14.0, log_period: float | None = None):
    sc = short_payload(duration=duration, noise=noise, log_period=log_period)
    plant = sc.true_plant()
    tr = simulate(plant, sc.controller(controller), sc.setup(plant), 0)
    return tr, {m.metric: m.value for m in fm.evaluate(tr, sc.spec.metrics)}


def test_payload_window_rms_ranks_afflc_aflc_fl_nominal_with_margins():
    rms = {c: run(c)[1]["rmse_3d_payload"] for c in ("afflc", "aflc", "fl-nominal")}
    assert rms["afflc"] < 0.9 * rms["aflc"], rms
    assert rms["aflc"] < 0.5 * rms["fl-nominal"], rms


def test_fuzzy_linearization_settles_under_the_payload_and_nominal_fl_does_not():
    tr_f, m_f = run("flc")
    tr_n, m_n = run("fl-nominal")
    assert np.isfinite(m_f["settling_time_payload_z"]) and m_f["settling_time_payload_z"] < 0.8 * (T_OFF - T_ON)
    assert m_n["settling_time_payload_z"] == np.inf
    # nominal FL keeps e = g (m − m̄)/(m̄ k_pz) = 0.98 m; the fuzzy PI term removes it
    w = (tr_n.t >= T_OFF - 1.0) & (tr_n.t < T_OFF)
    assert tr_n["tel.e_z"][w].mean() == pytest.approx(9.81 * 2.0 / (2.0 * 10.0), rel=0.03)
    assert abs(tr_f["tel.e_z"][w].mean()) < 0.02


def test_sign_smc_chatters_at_least_ten_times_the_boundary_layer_smc_noise_free():
    # logged at the control rate: sign() chatters at up to 500 Hz, which a 100-Hz log aliases away
    bl = run("smc", noise=False, duration=4.0, log_period=0.001)[1]["rotor_ripple"]
    sg = run("smc-sign", noise=False, duration=4.0, log_period=0.001)[1]["rotor_ripple"]
    assert sg >= 10.0 * bl, (sg, bl)
    assert sg > 1.0  # rad/s: real chattering, not numerical noise


def test_ripple_metric_and_tuning_cost_term_agree_on_one_trajectory():
    tr, m = run("afflc")
    spec = table3_cost()
    sc = short_payload()
    # the cost's ripple term with the short scenario's windows, as the scenario's metric entry has them
    entry = next(e for e in sc.spec.metrics if e.kind == "rotor_ripple")
    term = next(t for t in spec.terms if t.kind == "rotor_ripple")
    term = type(term)(
        "rotor_ripple",
        term.signals,
        weight=1.0,
        t_start=entry.t_start,
        window=entry.window,
        cutoff_window=entry.cutoff_window,
    )
    spec = dataclasses.replace(spec, terms=(term,))
    names = list(tr.signals)
    res = spec.resolved(names)
    sig = {k: np.asarray(v)[None, :] for k, v in tr.signals.items()}
    cost, terms = evaluate_cost(res, tr.t, sig, np.zeros(1, dtype=np.int32), np.full(1, np.nan), 14.0)
    per_rotor = sum(m[f"rotor_ripple_Omega{i}"] for i in range(1, 5))
    assert float(terms[0, 0]) == pytest.approx(per_rotor, rel=1e-9)
    assert max(m[f"rotor_ripple_Omega{i}"] for i in range(1, 5)) == pytest.approx(m["rotor_ripple"], rel=1e-12)


def test_rotor_ripple_is_the_rms_of_the_high_passed_signal_without_events():
    from fuzzyflight.quadrotor.position._metrics import rotor_ripple, rotor_ripple_ptp

    t = np.arange(0.0, 20.0, 0.01)
    A = 3.0
    f = 5.0 / 0.51  # Hz: five periods in the 51-sample moving average, so its output is the trend alone
    payload = np.where(t >= 10.0, 2.0, 0.0)
    u = 400.0 + 5.0 * t + 60.0 * (payload > 0) + A * np.sin(2 * np.pi * f * t)  # trend + jump + ripple
    v = float(rotor_ripple(t, u, (payload,), transient=1.0, cutoff_window=0.5, t_start=1.0, t_end=19.0))
    assert v == pytest.approx(A / np.sqrt(2.0), rel=1e-3)  # the jump at 10 s and the trend are removed
    # the peak-to-peak variant sees 2A in each event-free segment
    assert float(rotor_ripple_ptp(t, u - 5.0 * t, (payload,), transient=1.0, t_start=1.0)) == pytest.approx(
        2 * A, rel=1e-2
    )
    # without the event list the jump leaks into the high-passed signal
    assert float(rotor_ripple(t, u, (), transient=1.0, cutoff_window=0.5, t_start=1.0, t_end=19.0)) > 1.5 * v


@pytest.mark.slow
def test_afflc_against_the_constant_gamma_tradeoff_curve_over_eight_seeds():
    """At AFFLC's payload-window RMS, interpolated on AFLC's constant-γ curve, compare the m̂ std.

    The honest result (docs/quadrotor.md §9): in steady flight before the payload AFFLC's m̂ is
    quieter than the constant-γ curve at equal RMS (its γ is small at small Z), by more than the
    seeds' spread."""
    from fuzzyflight.quadrotor.position.tradeoff import gamma_tradeoff, std_at_equal_rms, summary

    sc = short_payload(duration=10.0, t_on=4.0, t_off=10.0)
    df = gamma_tradeoff(sc, gammas=(0.75, 1.0, 1.6, 2.5), seeds=range(8), t_on=4.0, t_off=10.0, std_window=(1.0, 4.0))
    assert (df.status == 0).all()
    s = summary(df)
    c = s[s.controller == "aflc"].sort_values("gamma")
    assert np.all(np.diff(c.rms_median) < 0)  # a larger constant γ tracks the payload better ...
    r = std_at_equal_rms(s)
    assert np.isfinite(r["std_curve"])  # AFFLC's RMS lies on the curve's range
    # ... and AFFLC's m̂ is quieter at equal RMS, with a margin over both spreads
    assert r["std_afflc_max"] < 0.8 * r["std_curve_min"], r


def test_text_scenario_has_the_payload_torque_profile_and_the_yaw_reference():
    from fuzzyflight.scenarios import load

    sc = load("quadrotor-payload-text")
    plant = sc.true_plant()
    setup = sc.setup(plant)
    tau = 2.0 * 9.81 * 0.02  # m_p g r [N·m]
    for t, want in ((29.0, 0.0), (35.0, tau), (41.0, tau / 2), (41.5, tau / 4), (43.0, 0.0), (55.0, 0.0)):
        d = np.asarray(setup.d_dynamics(jnp.asarray(t)))
        assert d[4] == pytest.approx(want, abs=1e-9), t  # tau_theta
        assert np.all(d[[0, 1, 2, 3, 5]] == 0.0)
    assert float(setup.x0[5]) == 0.5 and float(sc.reference()(0.0)["psi"]) == 0.5
    steps = [e for e in sc.spec.events if e.t >= 40.0]
    assert len(steps) == 10 and sum(e.add for e in steps) == pytest.approx(-2.0)
