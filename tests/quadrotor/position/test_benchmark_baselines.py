"""The benchmark baselines (docs/benchmark.md): their designs against independent references
(SciPy's Riccati and Lyapunov solvers, the matrix exponential, a hand linearisation), and every
baseline stabilising hover and tracking the helix in the nominal case."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

from fuzzyflight.core import metrics as fm
from fuzzyflight.core.sim import simulate
from fuzzyflight.quadrotor.position import _baselines as bl
from fuzzyflight.scenarios import from_dict, load

BASELINES = ("pid", "lqr", "lqt", "geometric", "mrac", "backstepping", "adrc", "fuzzy-pd")


def _hand_model(p):
    """Hover linearisation written from the equations of docs/quadrotor.md (ψ = 0)."""
    A = np.zeros((12, 12))
    A[0:6, 6:12] = np.eye(6)
    A[6, 4], A[7, 3] = p.g, -p.g  # ẍ = g θ, ÿ = −g φ
    B = np.zeros((12, 4))
    B[8, 0], B[9, 1], B[10, 2], B[11, 3] = 1 / p.m, p.l / p.Ixx, p.l / p.Iyy, 1 / p.Izz
    return A, B


def test_lqr_gain_is_the_riccati_solution_of_the_linearised_model():
    sc = load("quadrotor-benchmark")
    p = sc.nominal_plant()
    ctrl = sc.controller("lqr")
    A, B = _hand_model(jax.tree.map(float, p))
    A_lin, B_lin, Uh = bl.hover_linearisation(p)
    np.testing.assert_allclose(A_lin, A, atol=1e-9)
    np.testing.assert_allclose(B_lin, B, rtol=1e-9, atol=1e-12)
    assert Uh[0] == pytest.approx(float(p.m * p.g))
    xm = np.array([0.1] * 3 + [0.2] * 3 + [0.5] * 3 + [2.0] * 3)  # the declared Bryson maxima
    um = np.array([10.0, 2.0, 2.0, 0.1])
    P = scipy.linalg.solve_continuous_are(A, B, np.diag(xm**-2.0), np.diag(um**-2.0))
    K = np.diag(um**2) @ B.T @ P
    np.testing.assert_allclose(np.asarray(ctrl.K), K, rtol=1e-8, atol=1e-10)
    assert np.max(np.linalg.eigvals(A - B @ K).real) < -0.1
    # LQT shares the gain; a changed weight re-solves the Riccati equation
    np.testing.assert_array_equal(np.asarray(sc.controller("lqt").K), np.asarray(ctrl.K))
    heavier = ctrl.with_gains(x_pos=0.05)
    assert not np.allclose(np.asarray(heavier.K), np.asarray(ctrl.K))


def test_lqt_reference_is_a_trajectory_of_the_linear_model():
    # ẋ_r = A x_r + B u_r for a helix (the command-generator tracker's condition), derivatives by jvp
    sc = load("quadrotor-benchmark")
    ctrl = sc.controller("lqt")
    ref = sc.reference()
    A, B = _hand_model(jax.tree.map(float, sc.nominal_plant()))
    for t in (0.3, 4.0, 11.0):
        x_r, u_r = ctrl.reference_state(ref(jnp.asarray(t)))
        dx_r = jax.jvp(lambda s: ctrl.reference_state(ref(s))[0], (jnp.asarray(t),), (jnp.asarray(1.0),))[1]
        np.testing.assert_allclose(np.asarray(dx_r), A @ np.asarray(x_r) + B @ np.asarray(u_r), atol=1e-10)


def test_mrac_lyapunov_row_matches_scipy():
    for kp, kd in ((9.0, 6.0), (2.0, 0.5), (100.0, 20.0)):
        A = np.array([[0.0, 1.0], [-kp, -kd]])
        P = scipy.linalg.solve_continuous_lyapunov(A.T, -np.eye(2))
        np.testing.assert_allclose(bl.lyapunov_pd_row(kp, kd), P[1], rtol=1e-12)


def test_eso_discretisation_is_the_exact_zero_order_hold():
    w, dt = 60.0, 1e-3
    L = np.array([3 * w, 3 * w**2, w**3])
    A = np.diag([1.0, 1.0], 1)
    F = A - np.outer(L, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(F).real), [-w] * 3, rtol=1e-4)  # triple pole at −w_o
    Phi, Gu, Gy = (np.asarray(m) for m in bl.eso_matrices(w, dt))
    np.testing.assert_allclose(Phi, scipy.linalg.expm(F * dt), rtol=1e-8, atol=1e-12)
    # Γ = ∫₀^dt e^{Fs} ds · G by quadrature (independent of the augmented-matrix exponential)
    s = np.linspace(0.0, dt, 2001)
    integral = np.trapezoid(np.stack([scipy.linalg.expm(F * si) for si in s]), s, axis=0)
    np.testing.assert_allclose(Gu, integral @ [0.0, 1.0, 0.0], rtol=1e-6, atol=1e-15)
    np.testing.assert_allclose(Gy, integral @ L, rtol=1e-6)


def test_geometric_rotation_is_the_plants_thrust_direction():
    ang = jnp.array([0.2, -0.3, 0.7])
    R = np.asarray(bl.rotation_zyx(ang))
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
    (sp, st, ss), (cp, ct, cs) = np.sin(ang), np.cos(ang)
    # the plant's thrust direction (docs/quadrotor.md): R e3
    np.testing.assert_allclose(R[:, 2], [cp * st * cs + sp * ss, cp * st * ss - sp * cs, cp * ct], atol=1e-15)


def test_fuzzy_pd_is_the_design_pd_at_the_rule_nodes():
    # F = e_n + ė_n at the rule nodes of the linear region, so a = k_p e + k_d ė, k_p = w², k_d = 2 w there
    table = bl.fuzzy_pd_table()
    w, E = 3.0, 1.0
    DE = w * w * E / (2 * w)
    for en in (-0.5, 0.0, 0.5):
        for den in (-0.5, 0.0, 0.5):
            if abs(en + den) <= 0.5:
                a = float(bl.fuzzy_pd(table, w, E, jnp.asarray(en * E), jnp.asarray(den * DE), 0.0))
                assert a == pytest.approx(w * w * en * E + 2 * w * den * DE, abs=1e-9), (en, den)
    # between the nodes the min-max centroid is steeper near zero, and it saturates below K_u
    a = float(bl.fuzzy_pd(table, w, E, jnp.asarray(0.025), jnp.asarray(0.0), 0.0))
    assert 1.2 < a / (w * w * 0.025) < 1.6
    assert float(bl.fuzzy_pd(table, w, E, jnp.asarray(5.0), jnp.asarray(5.0), 0.0)) == pytest.approx(
        w * w * E * 5 / 6, rel=0.01
    )  # the centroid of PB clipped to the universe: 5/6


@functools.cache
def _short(duration, hover):
    d = load("quadrotor-benchmark").resolved()
    d["time"]["duration"] = duration
    d["controllers"] = ["pid"]
    if hover:  # a set-point at (0, 0, 1 m) as a helix of radius 0: the same program as the helix
        d["reference"].update(radius=0.0, climb_rate=0.0)
    return from_dict(d)


@pytest.mark.slow
@pytest.mark.parametrize("name", BASELINES)
def test_baseline_stabilises_hover_and_tracks_the_helix(name):
    sc = load("quadrotor-benchmark")
    plant = sc.true_plant()
    ctrl = sc.controller(name)
    hover, helix = _short(8.0, True), _short(8.0, False)
    out = {}
    for what, s in (("hover", hover), ("helix", helix)):
        tr = simulate(plant, ctrl, s.setup(plant), 0)
        assert tr.status.name == "completed", (name, what)
        out[what] = tr, {m.metric: m.value for m in fm.evaluate(tr, s.spec.metrics)}
    tr, m = out["hover"]
    last = tr.t >= 6.0
    err = np.sqrt(tr["state.x"][last] ** 2 + tr["state.y"][last] ** 2 + (tr["state.z"][last] - 1.0) ** 2)
    # from 1 m below to within 3 cm and still closing (MRAC's disturbance estimate, driven off by the
    # climb, returns with a time constant of tens of seconds; the others are within 1 cm)
    assert err.max() < (0.03 if name == "mrac" else 0.01), (name, err.max())
    assert err[-1] <= max(err[0], 0.002), (name, err[0], err[-1])  # still closing, or within 2 mm
    assert np.abs(tr["state.phi"][last]).max() < 0.01 and np.abs(tr["state.theta"][last]).max() < 0.01
    _, m = out["helix"]
    # the start is 1.4 m off the path; after 5 s every baseline is on it to within 5 cm RMS
    assert m["rmse_3d_t5"] < 0.05, (name, m["rmse_3d_t5"])
