"""Plant and allocation: analytic checks (hover trim, allocation inverse, free fall, pure yaw,
gyroscopic signs, motor lag, presets, input validation)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.integrators import rk4_step
from fuzzyflight.quadrotor.position import Quadrotor6DOF, allocation, inverse_allocation, rotor_speeds
from fuzzyflight.scenarios import from_dict

ZERO_D = jnp.zeros(6)


def plant(**kw):
    return Quadrotor6DOF.from_config(**kw)


def trim_state(p, omega):
    return jnp.zeros(16).at[12:].set(omega)


@pytest.mark.parametrize(
    "preset, m, expected", [("bouabdallah", 2.0, 395.87), ("literal", 2.0, 125.19), ("bouabdallah", 4.0, 559.84)]
)
def test_hover_speed_matches_reference_sheet(preset, m, expected):
    p = plant(preset=preset, m=m)
    assert float(p.hover_speed()) == pytest.approx(expected, abs=0.01)


@pytest.mark.parametrize("preset", ["bouabdallah", "literal"])
@pytest.mark.parametrize("tau_m", [0.0, 0.03])
def test_hover_equilibrium_is_exact(preset, tau_m):
    p = plant(preset=preset, tau_m=tau_m, m=2.7)
    wh = p.hover_speed()
    x = trim_state(p, wh).at[0:3].set(jnp.array([1.0, -2.0, 3.0]))
    dx = p.dynamics(0.0, x, jnp.full(4, wh), ZERO_D)
    np.testing.assert_allclose(np.asarray(dx), 0.0, atol=1e-12)
    # and it stays there under RK4 for 1 s
    f = lambda t, x: p.dynamics(t, x, jnp.full(4, wh), ZERO_D)  # noqa: E731
    xs = jax.lax.fori_loop(0, 1000, lambda i, x: rk4_step(f, i * 1e-3, x, 1e-3), x)
    np.testing.assert_allclose(np.asarray(xs), np.asarray(x), atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(1e2, 1e6), min_size=4, max_size=4), st.sampled_from(["bouabdallah", "literal"]))
def test_allocation_inverse_is_identity(w2, preset):
    p = plant(preset=preset)
    w2 = jnp.asarray(w2)
    U = allocation(w2, p.b, p.d)
    np.testing.assert_allclose(np.asarray(inverse_allocation(U, p.b, p.d)), np.asarray(w2), rtol=1e-10, atol=1e-6)
    np.testing.assert_allclose(
        np.asarray(allocation(inverse_allocation(U, p.b, p.d), p.b, p.d)), np.asarray(U), rtol=1e-10, atol=1e-12
    )


def test_allocation_matrix_signs():
    b, d = 2.0, 0.5
    eye = jnp.eye(4)
    M = np.asarray(jnp.stack([allocation(eye[i], b, d) for i in range(4)], axis=1))
    expected = np.array([[b, b, b, b], [0, -b, 0, b], [-b, 0, b, 0], [-d, d, -d, d]])
    np.testing.assert_array_equal(M, expected)


def test_rotor_speeds_clip_to_limits():
    p = plant()
    om = rotor_speeds(jnp.array([1e4, 0.0, 0.0, 0.0]), p.b, p.d, p.omega_min, p.omega_max)
    np.testing.assert_allclose(np.asarray(om), float(p.omega_max))
    om = rotor_speeds(jnp.array([-5.0, 0.0, 0.0, 0.0]), p.b, p.d, 10.0, p.omega_max)
    np.testing.assert_allclose(np.asarray(om), 10.0)
    np.testing.assert_allclose(np.asarray(p.saturate(jnp.array([-1.0, 900.0, 5.0, 100.0]))), [0.0, 800.0, 5.0, 100.0])


def test_free_fall_is_analytic():
    p = plant()
    x0 = jnp.zeros(16).at[8].set(1.0)  # climbing at 1 m/s, rotors stopped
    f = lambda t, x: p.dynamics(t, x, jnp.zeros(4), ZERO_D)  # noqa: E731
    x = jax.lax.fori_loop(0, 2000, lambda i, x: rk4_step(f, i * 1e-3, x, 1e-3), x0)
    t = 2.0
    assert float(x[2]) == pytest.approx(1.0 * t - 0.5 * 9.81 * t**2, abs=1e-10)
    assert float(x[8]) == pytest.approx(1.0 - 9.81 * t, abs=1e-10)
    np.testing.assert_allclose(np.asarray(x)[[0, 1, 3, 4, 5, 6, 7, 9, 10, 11]], 0.0, atol=1e-14)


def test_pure_yaw_spins_up_without_translation_or_tilt():
    p = plant()
    U = jnp.array([float(p.m * p.g), 0.0, 0.0, 2e-3])
    om = rotor_speeds(U, p.b, p.d, p.omega_min, p.omega_max)
    np.testing.assert_allclose(np.asarray(allocation(om**2, p.b, p.d)), np.asarray(U), rtol=1e-10, atol=1e-14)
    f = lambda t, x: p.dynamics(t, x, om, ZERO_D)  # noqa: E731
    x = jax.lax.fori_loop(0, 1000, lambda i, x: rk4_step(f, i * 1e-3, x, 1e-3), jnp.zeros(16).at[12:].set(om))
    psi_dd = 2e-3 / float(p.Izz)
    assert float(x[5]) == pytest.approx(0.5 * psi_dd, rel=1e-9)
    assert float(x[11]) == pytest.approx(psi_dd, rel=1e-9)
    np.testing.assert_allclose(np.asarray(x)[[0, 1, 2, 3, 4, 6, 7, 8, 9, 10]], 0.0, atol=1e-12)


def test_gyroscopic_terms_have_opposite_signs():
    p = plant()
    wh = float(p.hover_speed())
    om = jnp.array([wh - 50, wh + 50, wh - 50, wh + 50])  # Ω_r = +200 rad/s (yaw torque too, ignored)
    x = jnp.zeros(16).at[9].set(0.1).at[10].set(0.2)  # φ̇ = 0.1, θ̇ = 0.2
    dx = p.dynamics(0.0, x, om, ZERO_D)
    c = p.coefficients()
    assert float(dx[9]) == pytest.approx(float(c["a2"] * 0.2 * 200.0), rel=1e-9)  # U2 = 0
    assert float(dx[10]) == pytest.approx(float(-c["a4"] * 0.1 * 200.0), rel=1e-9)  # U3 = 0


def test_motor_lag_is_first_order():
    p = plant(tau_m=0.05)
    u = jnp.full(4, 300.0)
    f = lambda t, x: p.dynamics(t, x, u, ZERO_D)  # noqa: E731
    x = jax.lax.fori_loop(0, 100, lambda i, x: rk4_step(f, i * 1e-3, x, 1e-3), jnp.zeros(16))
    np.testing.assert_allclose(np.asarray(x[12:]), 300.0 * (1 - np.exp(-0.1 / 0.05)), rtol=1e-8)


def test_bad_configuration_is_a_config_error():
    with pytest.raises(ConfigError, match="unknown preset"):
        plant(preset="swapped")
    with pytest.raises(ConfigError, match="outside its admissible range"):
        plant(m=-1.0)
    base = dict(
        name="bad",
        time=dict(duration=1.0, dt=0.001),
        plant=dict(name="quadrotor-6dof"),
        controllers=["afflc"],
        reference=dict(kind="helix"),
    )
    with pytest.raises(ConfigError, match="gamma_min = 3 exceeds gamma_max = 1"):  # the declared limit pair
        from_dict({**base, "controller": {"afflc": {"gamma_min": 3.0, "gamma_max": 1.0}}})
    with pytest.raises(ConfigError, match="gamma_max must exceed gamma_min"):  # an empty γ universe
        from_dict({**base, "controller": {"afflc": {"gamma_min": 1.0, "gamma_max": 1.0}}})
    with pytest.raises(ConfigError, match="rule_table"):
        from_dict({**base, "controller": {"afflc": {"rule_table": [2, 1, 0, 1]}}})
    with pytest.raises(ConfigError, match="unknown parameter"):
        from_dict({**base, "controller": {"smc": {"kp_z": 1.0}}, "controllers": ["smc"]})
