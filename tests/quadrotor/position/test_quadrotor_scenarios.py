"""Closed-loop scenario tests: tracking, adaptation, nominal FL's steady-state altitude error,
rotor limits and the payload-scenario rankings (with margins)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from fuzzyflight.experiments._run import RunResult
from fuzzyflight.quadrotor.position._figures import quadrotor_figures
from fuzzyflight.quadrotor.position._tables import table2
from fuzzyflight.scenarios import load

T_ON, T_OFF = 30.0, 40.0


def err3(tr):
    return np.sqrt(sum((tr[f"state.{a}"] - tr[f"ref.{a}"]) ** 2 for a in "xyz"))


def at(tr, sig, t):
    return float(tr[sig][np.searchsorted(tr.t, t) - 1])


def test_all_runs_complete_and_track_the_helix(payload):
    for name, (tr, _) in payload.items():
        assert tr.completed, name
        e = err3(tr)
        before = (tr.t >= 5.0) & (tr.t < T_ON)
        assert e[before].max() < 0.05, name
        assert e[tr.t >= 5.0].max() < 1.2, name  # bounded, including fl-nominal's payload offset


def test_adaptive_mass_estimate_converges_after_each_event(payload):
    for name in ("aflc", "afflc"):
        tr, m = payload[name]
        assert abs(at(tr, "tel.m_hat", T_OFF - 0.05) - 4.0) < 0.05, name
        assert abs(at(tr, "tel.m_hat", 59.9) - 2.0) < 0.05, name
        assert abs(at(tr, "tel.m_hat", T_ON - 0.05) - 2.0) < 0.05, name
        assert m["mass_settling_on"] < 5.0 and m["mass_settling_off"] < 5.0, name
        # altitude recovers: no steady-state error once m̂ has converged
        w = (tr.t >= T_OFF - 3.0) & (tr.t < T_OFF)
        assert np.abs(tr["tel.e_z"][w]).mean() < 0.01, name


def test_nominal_fl_shows_the_altitude_error_its_nominal_mass_implies(payload):
    tr, _ = payload["fl-nominal"]
    assert np.all(tr["tel.m_hat"] == 2.0)
    kp, g, m, m0 = 10.0, 9.81, 4.0, 2.0
    e_ss = g * (m / m0 - 1.0) / kp  # (m0/m)(g + kp e) = g
    w = (tr.t >= T_OFF - 3.0) & (tr.t < T_OFF)
    assert tr["tel.e_z"][w].mean() == pytest.approx(e_ss, rel=0.02)
    w0 = (tr.t >= T_ON - 3.0) & (tr.t < T_ON)
    assert abs(tr["tel.e_z"][w0].mean()) < 0.005


def test_rotor_speeds_stay_inside_their_limits(payload):
    for name, (tr, _) in payload.items():
        for i in range(1, 5):
            for g in ("input", "cmd"):
                om = tr[f"{g}.Omega{i}"]
                assert om.min() >= 0.0 and om.max() <= 800.0, (name, g, i)


def test_payload_rankings_with_margins(payload):
    m = {n: v[1] for n, v in payload.items()}
    assert m["afflc"]["rmse_3d_payload"] < 0.6 * m["fl-nominal"]["rmse_3d_payload"]
    assert m["afflc"]["rotor_ripple"] < 0.5 * m["smc"]["rotor_ripple"]


def test_fuzzy_gain_is_small_near_zero_error_and_large_after_the_payload(payload):
    tr, _ = payload["afflc"]
    steady = (tr.t >= 20.0) & (tr.t < T_ON)
    after = (tr.t >= T_ON) & (tr.t < T_ON + 1.0)
    assert tr["tel.gamma"][steady].mean() < 0.5
    assert tr["tel.gamma"][after].max() > 1.2


def test_table2_and_figures_from_the_payload_runs(payload):
    sc = load("quadrotor-payload")
    rows = [
        dict(scenario=sc.name, controller=n, metric=k, value=v, unit="")
        for n, (_, m) in payload.items()
        for k, v in m.items()
    ]
    res = RunResult(
        scenario=sc,
        seed=0,
        trajectories={n: tr for n, (tr, _) in payload.items()},
        metrics=pd.DataFrame(rows),
        controllers={n: sc.controller(n) for n in payload},
    )
    t = table2(res)
    assert list(t.metric[:3]) == ["settling time", "peak overshoot", "RMS tracking error (whole run)"]
    assert list(t.metric[3:8]) == [
        "RMS tracking error (t ≥ 5 s)",
        "RMS tracking error (30–40 s)",
        "RMS tracking error (30–45 s)",
        "rotor speed ripple (high-pass RMS)",
        "rotor speed ripple (peak-to-peak)",
    ]
    assert t.loc[2, "afflc paper"] == 0.023 and t.loc[4, "afflc paper"] == 0.023
    assert t.loc[2, "afflc"] == pytest.approx(payload["afflc"][1]["rmse_3d"])
    assert t.loc[4, "afflc"] == pytest.approx(payload["afflc"][1]["rmse_3d_payload"])
    figs = quadrotor_figures(res)  # drawn when saved: each value draws its figure
    for draw, caption in figs.values():
        f = draw()
        assert isinstance(f, plt.Figure) and f.axes and caption
        plt.close(f)
    assert {
        "path_3d",
        "tracking",
        "inputs",
        "attitude",
        "gamma",
        "mass_estimate",
        "membership",
        "gamma_curve",
        "gamma_surface",
    } <= set(figs)
    # the report's figures: the quadrotor's tracking and inputs replace the generic ones (same
    # signals), which are not drawn; nothing else plots the rotor speeds
    from fuzzyflight.report import default_figures

    every = default_figures(res)
    for f, _ in every.values():
        plt.close(f)
    assert every["tracking"][1] == figs["tracking"][1] and every["inputs"][1] == figs["inputs"][1]
    assert list(every)[:2] == ["tracking", "inputs"]
    assert sum("Ω1" in ax.get_ylabel() for f, _ in every.values() for ax in f.axes) == 1
    # figures only where they apply: γ and m̂ only for the adaptive controllers, no γ system without afflc
    res.controllers.pop("afflc")
    figs = quadrotor_figures(res)
    assert not {"membership", "gamma_curve", "gamma_surface"} & set(figs)


def test_mass_step_3_to_5_kg(qrun):
    for name in ("aflc", "afflc"):
        tr, m = qrun("quadrotor-mass-step", name)
        assert tr.completed
        assert abs(at(tr, "tel.m_hat", 24.9) - 5.0) < 0.05, name
        assert m["mass_settling_on"] < 5.0, name
