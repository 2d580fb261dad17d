"""Seed-001 figures: the torque panels carry the simulated airframe's torque limits."""

import types

import matplotlib
import numpy as np

from fuzzyflight import scenarios
from fuzzyflight.quadrotor.attitude._figures import figures

matplotlib.use("Agg")


class _FakeTrajectory:
    """Enough of a Trajectory for the figure hook: zeros on every signal."""

    def __init__(self, name):
        self.name = name
        self.t = np.linspace(0.0, 1.0, 6)

    def __getitem__(self, signal):
        return np.zeros_like(self.t)


def test_torque_panels_draw_the_plants_limits():
    sc = scenarios.load("attitude-disturbance")
    # a scenario with a different airframe value: the lines must follow the simulated plant
    data = sc.spec.model_dump()
    data["plant"]["true_params"] = {"omega_max": 1000.0}
    sc = scenarios.from_dict(data)
    lims = np.asarray(sc.true_plant().torque_limits())
    result = types.SimpleNamespace(scenario=sc, trajectories={"smpc": _FakeTrajectory("smpc")})
    figs = figures(result)
    axes = figs["torques"].axes
    assert len(axes) == 3
    for ax, lim in zip(axes, lims):
        levels = sorted(float(ln.get_ydata()[0]) for ln in ax.get_lines()
                        if np.ptp(np.asarray(ln.get_ydata(), float)) == 0.0 and ln.get_label() != "smpc")
        np.testing.assert_allclose(levels, [-lim, lim], rtol=1e-12)
    # the 1000 rad/s motor ceiling gives smaller limits than the Iris preset's 1100 rad/s
    assert np.all(lims < np.asarray(scenarios.load("attitude-disturbance").true_plant().torque_limits()))
