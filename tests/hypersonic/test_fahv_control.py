"""fahv-afc / fahv-afc-noaux: the auxiliary systems against SciPy, and a short closed-loop
altitude step on the flexible vehicle (unsaturated), where both controllers must coincide."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fuzzyflight import scenarios
from fuzzyflight.core import metrics, sim
from fuzzyflight.hypersonic import AuxiliarySystems, NoCompensation
from fuzzyflight.hypersonic._controllers import AuxState
from fuzzyflight.hypersonic._metrics import saturation_times, summary, tracking_errors


def test_auxiliary_systems_match_scipy():
    k0, k1, k2, k3 = 1.3, 2.0, 0.7, 3.1
    aux = AuxiliarySystems(*(jnp.asarray(v) for v in (k0, k1, k2, k3)))
    s0 = AuxState(chi_V=jnp.asarray(0.4), chi=jnp.asarray([0.01, -0.02, 0.03]))
    g_V, dPhi, G_h, dde, dt = 24.0, -0.05, -0.1, 0.02, 0.01
    s1 = aux.step(s0, dPhi, g_V, dde, G_h, dt)

    def rhs(t, z):
        cV, c1, c2, c3 = z
        return [-k0 * cV + g_V * dPhi, -k1 * c1 + c2, -k2 * c2 + c3, -k3 * c3 + G_h * dde]

    ref = solve_ivp(rhs, (0, dt), [0.4, 0.01, -0.02, 0.03], rtol=1e-12, atol=1e-14).y[:, -1]
    np.testing.assert_allclose([float(s1.chi_V), *np.asarray(s1.chi)], ref, rtol=1e-9, atol=1e-12)
    # (χ̇1, χ̈1) of the chain
    d1, d2 = aux.chi1_derivatives(s0.chi)
    z = rhs(0, [0.0, 0.01, -0.02, 0.03])
    assert float(d1) == pytest.approx(z[1])
    assert float(d2) == pytest.approx(-k1 * z[1] + z[2])
    # the no-op part leaves χ at zero
    none = NoCompensation()
    zero = AuxState(chi_V=jnp.asarray(0.0), chi=jnp.zeros(3))
    out = none.step(zero, dPhi, g_V, dde, G_h, dt)
    assert float(out.chi_V) == 0.0 and np.all(np.asarray(out.chi) == 0.0)


@pytest.fixture(scope="module")
def small_step():
    """40 s, +100 ft altitude command on the flexible vehicle with wide limits (no saturation)."""
    d = scenarios.load("hypersonic-square-case2").resolved()
    d["time"]["duration"] = 40.0
    d["plant"]["params"].update(Phi_min=0.0, Phi_max=1.2, de_min=-0.5, de_max=0.5)
    d["reference"]["signals"]["h"] = [
        {"kind": "constant", "value": 85000.0},
        {"kind": "step", "value": 100.0, "t0": 0.0},
    ]
    sc = scenarios.from_dict(d)
    plant = sc.true_plant()
    return plant, {c: sim.simulate(plant, sc.controller(c), sc.setup(plant), 0) for c in ("fahv-afc", "fahv-afc-noaux")}


@pytest.mark.slow
def test_unsaturated_altitude_step_is_tracked(small_step):
    plant, runs = small_step
    tr = runs["fahv-afc"]
    assert str(tr.status) == "completed"
    sat = saturation_times(tr, plant)
    assert sat["sat_time_Phi"] == 0.0 and sat["sat_time_delta_e"] == 0.0
    err = tracking_errors(tr, final_window=5.0)
    # measured: peak 17 ft, final 12 ft (a steady offset the MLP term has not removed after 40 s;
    # 37 and 23 ft with the differentiators fed held samples)
    assert err["peak_e_h"] < 30.0  # ft, against the pre-filtered command (100-ft step)
    assert err["final_e_h"] < 20.0
    assert err["peak_e_V"] < 1.0  # ft/s, velocity held (measured 0.25)
    assert 85050.0 < tr["state.h"][-1] < 85140.0  # it climbed most of the 100 ft
    # the RMS of our helper equals the generic metric on the same signals
    assert err["rms_e_h"] == pytest.approx(float(metrics.rmse(tr.t, tr["state.h"], tr["tel.h_d"])), rel=1e-12)
    # the auxiliary states never left zero (nothing saturated)
    assert np.max(np.abs(tr["tel.chi_V"])) == 0.0 and np.max(np.abs(tr["tel.chi_1"])) == 0.0


@pytest.mark.slow
def test_noaux_is_the_same_controller_without_saturation(small_step):
    _, runs = small_step
    a, b = runs["fahv-afc"], runs["fahv-afc-noaux"]
    for s in ("state.h", "state.V", "cmd.delta_e", "cmd.Phi", "tel.vartheta_h"):
        np.testing.assert_allclose(a[s], b[s], rtol=0, atol=1e-9 * (1 + np.max(np.abs(a[s]))))
    assert set(summary(a, small_step[0])) >= {"rms_e_V", "final_e_h", "sat_time_Phi", "sat_time_delta_e"}


@pytest.mark.slow
def test_figures_and_table_hooks(small_step):
    import types

    from fuzzyflight.core import registry

    plant, runs = small_step
    sc = types.SimpleNamespace(true_plant=lambda: plant)
    result = types.SimpleNamespace(trajectories=runs, scenario=sc)
    (fig_hook,) = registry.figure_hook("fahv")
    figs = fig_hook(result)
    assert set(figs) == {"inputs", "velocity", "altitude", "angles", "flexible", "auxiliary", "adaptive"}
    # the input figure shows both limits of both actuators (dashed lines at the plant's bounds)
    ax_phi = figs["inputs"].axes[0]
    ys = sorted(float(line.get_ydata()[0]) for line in ax_phi.lines if line.get_linestyle() == "--")
    assert ys == pytest.approx([float(plant.Phi_min), float(plant.Phi_max)])
    (table_hook,) = registry.table_hook("fahv")
    (df,) = table_hook(result).values()
    assert list(df.index) == ["fahv-afc", "fahv-afc-noaux"]
    assert df.loc["fahv-afc", "sat_time_Phi"] == 0.0
