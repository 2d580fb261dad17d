"""``fahv-afc`` as a sampled controller: its results converge in the control period, and the
altitude auxiliary system (41) decides between recovery and departure when the elevator
saturates in ``hypersonic-step-elevator``.

Convergence: the rigid vehicle with the controller's model exact, no limits, no actuator lag,
an altitude square command, 20 s. With held differentiator inputs the peak altitude error was
a function of the control period T (tens of ft at 10 ms, about 13 ft at 5 ms); with the
first-order hold the 10-ms and 5-ms runs agree.
"""

from __future__ import annotations

import numpy as np
import pytest

from fuzzyflight import scenarios
from fuzzyflight.core import sim
from fuzzyflight.hypersonic._metrics import saturation_times, tracking_errors


def _rigid_exact(period):
    d = scenarios.load("hypersonic-square-case1").resolved()
    d["time"].update(duration=20.0, control_period=period, dt=min(0.005, period))
    d["plant"]["preset"] = "rigid"
    d["plant"]["params"].update(Phi_min=0.0, Phi_max=5.0, de_min=-1.5, de_max=1.5, tau_Phi=0.0, tau_de=0.0)
    sc = scenarios.from_dict(d)
    plant = sc.true_plant()
    tr = sim.simulate(plant, sc.controller("fahv-afc"), sc.setup(plant), 0)
    assert str(tr.status) == "completed"
    assert saturation_times(tr, plant) == {"sat_time_Phi": 0.0, "sat_time_delta_e": 0.0}
    return tracking_errors(tr, final_window=5.0)


@pytest.mark.slow
def test_altitude_error_converges_in_the_control_period():
    coarse, fine = _rigid_exact(0.01), _rigid_exact(0.005)
    # the +700-ft command is tracked to a fraction of a foot at both periods (held samples: ≈ 77 ft
    # peak at 10 ms against ≈ 13 ft at 5 ms), and the two periods agree within 15 %
    assert fine["peak_e_h"] < 1.0 and coarse["peak_e_h"] < 1.0
    for k in ("rms_e_h", "peak_e_h"):
        assert coarse[k] == pytest.approx(fine[k], rel=0.15), k
    assert coarse["peak_e_V"] < 0.01 and fine["peak_e_V"] < 0.01  # ft/s: V is held


@pytest.fixture(scope="module")
def elevator_runs():
    d = scenarios.load("hypersonic-step-elevator").resolved()
    d["time"]["duration"] = 15.0
    sc = scenarios.from_dict(d)
    plant = sc.true_plant()
    return plant, {c: sim.simulate(plant, sc.controller(c), sc.setup(plant), 0) for c in ("fahv-afc", "fahv-afc-noaux")}


@pytest.mark.slow
def test_auxiliary_system_41_recovers_a_saturated_elevator(elevator_runs):
    plant, runs = elevator_runs
    aux, noaux = runs["fahv-afc"], runs["fahv-afc-noaux"]
    de_max = float(plant.de_max)
    # with (41): the elevator command is beyond its limit for more than a second, then back inside;
    # the pitch rate stays small
    assert str(aux.status) == "completed"
    assert saturation_times(aux, plant)["sat_time_delta_e"] > 1.0
    t = np.asarray(aux.t)
    assert np.all(np.asarray(aux["cmd.delta_e"])[t > 8.0] < de_max)
    assert np.max(np.abs(aux["state.Q"])) < 0.05
    assert np.max(np.abs(aux["tel.chi_1"])) > 0.0  # the auxiliary system was driven
    # without it: the same vehicle and limits depart within seconds, the command winds up
    assert str(noaux.status) != "completed" and noaux.t_fail < 10.0
    assert np.max(np.abs(noaux["cmd.delta_e"])) > 10 * de_max
