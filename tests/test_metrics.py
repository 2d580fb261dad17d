"""Metrics against analytic values."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzyflight import metrics as M

t = np.linspace(0.0, 10.0, 10001)


def test_rmse_per_axis_and_combined():
    y = np.stack([np.full_like(t, 3.0), np.full_like(t, 4.0)], axis=-1)
    assert float(M.rmse(t, y[:, 0], 0.0)) == pytest.approx(3.0)
    assert float(M.rmse(t, y, np.zeros_like(y))) == pytest.approx(5.0)
    # window: sin over whole periods has rms 1/sqrt(2)
    assert float(M.rmse(t, np.sin(2 * np.pi * t), 0.0, t_start=2.0, t_end=8.0)) == pytest.approx(2**-0.5, rel=1e-3)


def test_settling_time_first_order_step():
    tau = 0.5
    y = 1.0 - np.exp(-t / tau)
    # |e| = e^{-t/tau} <= 0.02 from t = tau ln 50
    assert float(M.settling_time(t, y, np.ones_like(t), band=0.02)) == pytest.approx(tau * np.log(50), abs=2e-3)
    assert float(M.settling_time(t, y, np.ones_like(t), band=0.1, relative=False)) == pytest.approx(
        tau * np.log(10), abs=2e-3)
    assert np.isinf(float(M.settling_time(t, np.zeros_like(t), np.ones_like(t))))


def test_overshoot_second_order():
    zeta, wn = 0.3, 4.0
    wd = wn * np.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    expected = np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))
    assert float(M.overshoot(t, y, np.ones_like(t))) == pytest.approx(expected, rel=1e-4)
    # approaching from above: overshoot measured downwards
    assert float(M.overshoot(t, 2 - y, np.ones_like(t))) == pytest.approx(expected, rel=1e-4)
    assert float(M.overshoot(t, 1 - np.exp(-t), np.ones_like(t))) == 0.0


def test_steady_state_error_energy_variation():
    assert float(M.steady_state_error(t, 1.0 + 0.1 * (t > 9), np.ones_like(t), window=0.5)) == pytest.approx(0.1)
    u = np.sin(2 * np.pi * t)
    assert float(M.control_energy(t[:-1], u[:-1])) == pytest.approx(5.0, rel=1e-3)  # ∫ sin² over 10 periods
    assert float(M.total_variation(t, u)) == pytest.approx(40.0, rel=1e-3)  # 4 A per period


def test_ripple_removes_slow_trend():
    u = 100.0 + 2.0 * t + 0.5 * np.sin(2 * np.pi * 20 * t)
    assert 12.5 < float(M.peak_to_peak(t, u, t_start=2, t_end=8)) <= 13.0
    assert float(M.ripple(t, u, window=0.5, t_start=2, t_end=8)) == pytest.approx(1.0, abs=0.02)


def test_saturation_time_and_estimation_error():
    u = 2 * np.sin(2 * np.pi * 0.1 * t)  # |u| > 1 for 2/3 of the time
    assert float(M.saturation_time(t, u, lower=-1.0, upper=1.0)) == pytest.approx(10 * 2 / 3, abs=0.01)
    applied = np.clip(u, -1, 1)
    assert float(M.saturation_time(t, u, u_applied=applied)) == pytest.approx(10 * 2 / 3, abs=0.01)
    assert float(M.estimation_error(t, np.full_like(t, 2.5), np.full_like(t, 2.0))) == pytest.approx(0.5)


def test_evaluate_names_units_and_aggregates(make_scenario):
    from fuzzyflight.sim import simulate

    sc = make_scenario(
        controller={"state-feedback": {"K": [[6.0, 3.0]], "u0": [0.0]}},
        metrics=[
            {"kind": "rmse", "signals": ["state.q", "state.v"], "references": ["ref.q", "ref.dq"],
             "aggregate": "norm", "aggregate_name": "rmse_2d"},
            {"kind": "control_energy", "name": "energy", "signals": ["input.F"]},
            {"kind": "peak_to_peak", "signals": ["state.q", "state.v"], "per_signal": False, "aggregate": "max",
             "aggregate_name": "worst_ptp"},
        ],
        reference={"kind": "setpoint", "values": {"q": 0.0}, "units": {"q": "m"}},
    )
    tr = simulate(sc.true_plant(), sc.controller("state-feedback"), sc)
    rows = {r.metric: r for r in M.evaluate(tr, sc.spec.metrics)}
    assert set(rows) == {"rmse_q", "rmse_v", "rmse_2d", "energy_F", "worst_ptp"}
    assert rows["rmse_q"].unit == "m" and rows["rmse_v"].unit == "m/s" and rows["energy_F"].unit == "(N)^2·s"
    assert rows["rmse_2d"].value == pytest.approx(np.hypot(rows["rmse_q"].value, rows["rmse_v"].value), rel=1e-12)
    assert rows["worst_ptp"].value == pytest.approx(max(np.ptp(tr["state.q"]), np.ptp(tr["state.v"])))
