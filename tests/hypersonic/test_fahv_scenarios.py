"""The seed's scenarios, shortened to the part where the property shows.

Square command (cases 1–3, first 130 s: the +700-ft step at 0 s and the −1400-ft swing at
100 s, where Φ saturates for tens of seconds): the tracking errors stay bounded while an
actuator is saturated. Case 3 (no auxiliary systems) is *not* worse in tracking on this plant
(the saturation is the same physical limit either way); what the auxiliary systems change is
how far the desired control laws wind up beyond the limits — asserted with a margin.
``hypersonic-step`` (first 200 s): converges under the ±10 % coefficient perturbation.
"""

from __future__ import annotations

import numpy as np
import pytest

from fuzzyflight import scenarios
from fuzzyflight.core import sim
from fuzzyflight.hypersonic._metrics import summary


def _run(name, controller, duration):
    d = scenarios.load(name).resolved()
    d["time"]["duration"] = duration
    sc = scenarios.from_dict(d)
    plant = sc.true_plant()
    tr = sim.simulate(plant, sc.controller(controller), sc.setup(plant), 0)
    return plant, tr


@pytest.fixture(scope="module")
def square():
    runs = {
        "case1": _run("hypersonic-square-case1", "fahv-afc", 130.0),
        "case2": _run("hypersonic-square-case2", "fahv-afc", 130.0),
        "case3": _run("hypersonic-square-case3", "fahv-afc-noaux", 130.0),
    }
    return {k: (p, tr, summary(tr, p)) for k, (p, tr) in runs.items()}


def _while_saturated(plant, tr):
    """Samples where a command is outside its limits."""
    c = np.stack([tr["cmd.Phi"], tr["cmd.delta_e"]])
    lo = np.array([[float(plant.Phi_min)], [float(plant.de_min)]])
    hi = np.array([[float(plant.Phi_max)], [float(plant.de_max)]])
    return np.any((c < lo - 1e-12) | (c > hi + 1e-12), axis=0)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["case1", "case2"])
def test_square_errors_bounded_while_saturated(square, case):
    plant, tr, m = square[case]
    assert str(tr.status) == "completed"
    sat = _while_saturated(plant, tr)
    # saturation really occurs: Φ for > 10 s (measured: case 1 ≈ 45 s, case 2 ≈ 20 s of 130 s)
    assert m["sat_time_Phi"] > 10.0
    e_h = np.abs(tr["state.h"] - tr["tel.h_d"])
    e_V = np.abs(tr["state.V"] - tr["tel.V_d"])
    # bounded while saturated, against the 1400-ft / 0-ft/s swings (measured peaks ≈ 19 ft, 5 ft/s;
    # ≈ 160 ft with the differentiators fed held samples)
    assert np.max(e_h[sat]) < 40.0
    assert np.max(e_V[sat]) < 10.0
    # γ, Q stay in a small band around level flight (no departure)
    assert np.max(np.abs(tr["state.Q"])) < 0.05
    assert np.max(np.abs(tr["state.gamma"])) < 0.05


@pytest.mark.slow
def test_case2_wider_limits_saturate_less_than_case1(square):
    assert square["case2"][2]["sat_time_Phi"] < 0.8 * square["case1"][2]["sat_time_Phi"]


@pytest.mark.slow
def test_case3_tracks_alike_but_winds_the_commands_up(square):
    _, tr1, m1 = square["case1"]
    _, tr3, m3 = square["case3"]
    assert str(tr3.status) == "completed"
    # same limits, same plant: the tracking errors agree within 10 % (the seed's "case 3 can't
    # track" is NOT reproduced; see docs/hypersonic.md)
    for k in ("rms_e_h", "rms_e_V", "peak_e_h"):
        assert m3[k] == pytest.approx(m1[k], rel=0.1)
    # without the auxiliary systems the desired Φ winds far beyond its limits
    assert m3["excess_Phi"] > 5.0 * m1["excess_Phi"]


@pytest.mark.slow
def test_step_converges_under_perturbation():
    plant, tr = _run("hypersonic-step", "fahv-afc", 200.0)
    assert str(tr.status) == "completed"
    m = summary(tr, plant)
    # the simulated vehicle is perturbed, the controller's model is nominal
    assert float(plant.C_M_a) == pytest.approx(1.1 * 2.1335) and float(plant.c_e) == pytest.approx(0.9 * -1.2897)
    assert m["sat_time_Phi"] > 5.0  # Φ saturates during the speed-up
    # final (last 20 s) errors against the raw commands 8200 ft/s, 87 000 ft
    assert m["final_ref_e_h"] < 5.0  # ft, of a 2000-ft step
    assert m["final_ref_e_V"] < 2.0  # ft/s, of a 500-ft/s step
    assert abs(float(tr["state.V"][-1]) - 8200.0) < 2.0 and abs(float(tr["state.h"][-1]) - 87000.0) < 10.0
