"""FAHV plant: trim against an independent recomputation, linearisation, open-loop trim hold,
actuator limits and lag, and the plugin registration."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from fuzzyflight.core import registry
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.hypersonic import FAHV, linearize, trim

DEG = np.pi / 180


@pytest.fixture(scope="module")
def rigid():
    return FAHV.from_config("rigid")


@pytest.fixture(scope="module")
def flexible():
    return FAHV.from_config("flexible")


def _rigid_numpy(alpha, Phi, de, V=7702.0808, h=85000.0):
    """Independent NumPy restatement of the Parker 2007 rigid model (coefficient table typed
    again here, not read from the plant) returning (V̇, γ̇, Q̇) in level flight."""
    m, Iyy, S, c, zT, g = 300.0, 5e5, 17.0, 17.0, 8.36, 32.17405
    q = 0.5 * 6.7429e-5 * np.exp(-(h - 85000.0) / 21358.0) * V**2
    CL = 4.6773 * alpha + 0.76224 * de - 1.8714e-2
    CD = 5.8224 * alpha**2 - 4.5315e-2 * alpha + 0.81993 * de**2 + 2.7699e-4 * de + 1.0131e-2
    CM = 6.2926 * alpha**2 + 2.1335 * alpha + 0.18979 - 1.2897 * de
    T = (
        (-3.7693e5 * Phi - 3.7225e4) * alpha**3
        + (2.6814e4 * Phi - 1.7277e4) * alpha**2
        + (3.5542e4 * Phi - 2.4216e3) * alpha
        + 6.3785e3 * Phi
        - 1.0090e2
    )
    L, D, M = q * S * CL, q * S * CD, zT * T + q * S * c * CM
    return np.array([(T * np.cos(alpha) - D) / m, (L + T * np.sin(alpha)) / (m * V) - g / V, M / Iyy])


def test_rigid_trim_matches_independent_recomputation(rigid):
    tr = trim(rigid, 7702.0808, 85000.0)
    assert tr.max_residual <= 1e-8
    # reference values (independent recomputation of the Parker model): α = 1.6446°, Φ = 0.26809, δe = 12.540°
    assert tr.alpha / DEG == pytest.approx(1.6446, abs=5e-4)
    assert tr.Phi == pytest.approx(0.26809, abs=5e-5)
    assert tr.delta_e / DEG == pytest.approx(12.540, abs=5e-3)
    assert tr.qbar == pytest.approx(2000.0, abs=0.05)
    # and SciPy's root finder on the NumPy restatement gives the same point
    z = fsolve(lambda z: _rigid_numpy(*z) * np.array([1.0, 1e3, 1.0]), [0.03, 0.25, 0.2], xtol=1e-14)
    np.testing.assert_allclose([tr.alpha, tr.Phi, tr.delta_e], z, rtol=1e-9, atol=1e-12)


def test_flexible_trim_residuals_and_static_modes(flexible):
    tr = trim(flexible)
    assert tr.max_residual <= 1e-8
    p = flexible
    N = np.asarray(p.modal_forces(tr.alpha, tr.delta_e))
    np.testing.assert_allclose(tr.eta, N / np.asarray(p.omegas()) ** 2, rtol=1e-12)
    # the coupling moves the trim, but only by a small amount (the assumed η coefficients are mild)
    rt = trim(dataclasses.replace(p, flex_coupling=jnp.asarray(0.0)))
    assert 0.01 < abs(tr.alpha - rt.alpha) / DEG < 0.3
    # a trim at another point also converges
    assert trim(p, 8200.0, 87000.0).max_residual <= 1e-8


def test_linearisation_short_period_and_phugoid(rigid):
    A, _ = linearize(rigid, trim(rigid))
    ev = np.linalg.eigvals(A[:5, :5])
    real = np.sort(ev[np.abs(ev.imag) < 1e-9].real)
    assert real[-1] == pytest.approx(1.694, abs=2e-3)  # unstable short period
    assert real[0] == pytest.approx(-1.764, abs=2e-3)
    ph = ev[ev.imag > 1e-6]
    assert ph.size == 1 and ph[0].imag == pytest.approx(0.0423, abs=5e-4) and ph[0].real < 0
    # the same A from central finite differences of the NumPy restatement (γ̇ row)
    tr = trim(rigid)
    eps = 1e-6
    dg = (_rigid_numpy(tr.alpha + eps, tr.Phi, tr.delta_e)[1] - _rigid_numpy(tr.alpha - eps, tr.Phi, tr.delta_e)[1]) / (
        2 * eps
    )
    assert A[2, 3] == pytest.approx(dg, rel=1e-6)  # ∂γ̇/∂θ = ∂γ̇/∂α at γ = 0


@pytest.mark.parametrize("coupling", [0.0, 1.0])
def test_linearised_flexible_modes_have_configured_frequency_and_damping(flexible, coupling):
    p = dataclasses.replace(
        flexible, flex_coupling=jnp.asarray(coupling), zeta2=jnp.asarray(0.05), omega1=jnp.asarray(18.0)
    )
    A, _ = linearize(p, trim(p))
    ev = np.linalg.eigvals(A)
    osc = ev[ev.imag > 5.0]
    wn, zeta = np.sort(np.abs(osc)), None
    order = np.argsort(np.abs(osc))
    zeta = -osc.real[order] / np.abs(osc)[order]
    want_w, want_z = np.array([18.0, 53.92, 109.1]), np.array([0.02, 0.05, 0.02])
    tol = 1e-9 if coupling == 0.0 else 2e-2  # exact when decoupled; the weak coupling shifts them slightly
    np.testing.assert_allclose(wn, want_w, rtol=tol)
    np.testing.assert_allclose(zeta, want_z, rtol=tol * 10 if coupling else tol, atol=0 if coupling == 0 else 2e-3)


def test_open_loop_trim_held_for_10_s(flexible):
    """The trim is an equilibrium of the full plant (actuator lag on): integrated 10 s with
    SciPy's adaptive RK45 (tight tolerances) the state stays at the trim."""
    p = dataclasses.replace(flexible, tau_Phi=jnp.asarray(0.05), tau_de=jnp.asarray(0.02))
    tr = trim(p)
    u = jnp.asarray([tr.Phi, tr.delta_e])
    f = jax.jit(lambda x: p.dynamics(0.0, x, u, jnp.zeros(0)))
    sol = solve_ivp(
        lambda t, x: np.asarray(f(jnp.asarray(x))), (0.0, 10.0), tr.state, rtol=1e-10, atol=1e-12, method="RK45"
    )
    dev = np.abs(sol.y[:, -1] - tr.state)
    assert dev[0] < 1e-3 and dev[1] < 1e-3  # V [ft/s], h [ft]
    assert np.max(dev[2:5]) < 1e-6  # γ, θ [rad], Q [rad/s]
    # while a 0.1° elevator offset leaves the trim (unstable short period): the check can fail
    u2 = u + jnp.asarray([0.0, 0.1 * DEG])
    f2 = jax.jit(lambda x: p.dynamics(0.0, x, u2, jnp.zeros(0)))
    sol2 = solve_ivp(lambda t, x: np.asarray(f2(jnp.asarray(x))), (0.0, 3.0), tr.state, rtol=1e-8, atol=1e-10)
    assert np.max(np.abs(sol2.y[2:5, -1] - tr.state[2:5])) > 1e-3


def test_actuators_limits_lag_and_rate(flexible):
    p = dataclasses.replace(
        flexible,
        Phi_min=jnp.asarray(0.1),
        Phi_max=jnp.asarray(0.3),
        de_min=jnp.asarray(-0.2),
        de_max=jnp.asarray(0.25),
        tau_Phi=jnp.asarray(0.5),
        tau_de=jnp.asarray(0.1),
        rate_de=jnp.asarray(0.2),
    )
    np.testing.assert_allclose(np.asarray(p.saturate(jnp.asarray([0.9, -1.0]))), [0.3, -0.2])
    x = jnp.asarray(trim(p).state)
    u = p.saturate(jnp.asarray([0.9, 0.25]))
    dx = np.asarray(p.dynamics(0.0, x, u, jnp.zeros(0)))
    assert dx[11] == pytest.approx((0.3 - float(x[11])) / 0.5, rel=1e-12)  # first-order lag
    assert dx[12] == pytest.approx(0.2, rel=1e-12)  # rate-limited
    # without lag the clipped command acts directly and the actuator states do not move
    p0 = dataclasses.replace(p, tau_Phi=jnp.asarray(0.0), tau_de=jnp.asarray(0.0))
    d0 = np.asarray(p0.dynamics(0.0, x, u, jnp.zeros(0)))
    assert d0[11] == 0.0 and d0[12] == 0.0
    assert not np.allclose(d0[:5], np.asarray(p.dynamics(0.0, x, u, jnp.zeros(0)))[:5])


def test_registry_and_config_errors():
    assert registry.plant("fahv") is FAHV
    assert {"fahv-afc", "fahv-afc-noaux"} <= set(registry.controllers())
    assert {"hypersonic-square-case1", "hypersonic-square-case2", "hypersonic-square-case3", "hypersonic-step"} <= set(
        registry.scenario_names()
    )
    with pytest.raises(ConfigError, match="flex_coupling"):
        FAHV.from_config(flex_coupling=2.0)
    with pytest.raises(ConfigError, match="tau_de"):
        FAHV.from_config(tau_de=-0.1)
