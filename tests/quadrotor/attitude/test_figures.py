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
        levels = sorted(
            float(ln.get_ydata()[0])
            for ln in ax.get_lines()
            if np.ptp(np.asarray(ln.get_ydata(), float)) == 0.0 and ln.get_label() != "smpc"
        )
        np.testing.assert_allclose(levels, [-lim, lim], rtol=1e-12)
    # the 1000 rad/s motor ceiling gives smaller limits than the Iris preset's 1100 rad/s
    assert np.all(lims < np.asarray(scenarios.load("attitude-disturbance").true_plant().torque_limits()))


def test_sensitivity_heatmap_shows_every_cell_in_grid_order():
    import pandas as pd

    from fuzzyflight.quadrotor.attitude._figures import sensitivity_heatmap

    alphas, gammas = (0.1, 0.5, 0.9), (0.3, 0.9)
    z = np.arange(6.0).reshape(3, 2) / 10.0
    df = pd.DataFrame(z, index=pd.Index(alphas, name="alpha"), columns=pd.Index(gammas, name="gamma"))
    ax = sensitivity_heatmap(df).axes[0]
    np.testing.assert_array_equal(np.asarray(ax.images[0].get_array()), z)
    labels = {(round(t.get_position()[1]), round(t.get_position()[0])): t.get_text() for t in ax.texts}
    assert labels[(2, 1)] == "0.500" and labels[(0, 0)] == "0.000" and len(labels) == 6
    assert [t.get_text() for t in ax.get_yticklabels()] == ["0.1", "0.5", "0.9"]
