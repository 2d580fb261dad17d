"""Seed-001 plant and T-S model: torque limits by hand, each local model against the
Jacobian of the nonlinear flow, and the T-S blend against the nonlinear model at every
operating point."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.quadrotor.attitude import QuadrotorAttitude, rk4_flow, ts_model
from fuzzyflight.quadrotor.attitude._ts import OPERATING_VALUES

TS = 0.2
_flow40 = jax.jit(lambda x, u, J: rk4_flow(x, u, J, TS, n_sub=40))


def test_torque_limits_from_motor_range():
    p = QuadrotorAttitude.from_config()
    dw2 = 1100.0**2 - 805.0**2
    np.testing.assert_allclose(
        np.asarray(p.torque_limits()), [np.sqrt(2) * 0.255 * 5.84e-6 * dw2] * 2 + [2 * 1.168e-7 * dw2], rtol=1e-12
    )
    np.testing.assert_allclose(np.asarray(p.torque_limits()), [1.182, 1.182, 0.131], atol=2e-3)  # Table 2
    np.testing.assert_allclose(
        np.asarray(p.saturate(jnp.array([5.0, -5.0, 0.01]))), [p.torque_limits()[0], -p.torque_limits()[1], 0.01]
    )


def test_bad_plant_parameter_is_a_config_error():
    with pytest.raises(ConfigError):
        QuadrotorAttitude.from_config(Jxx=-1.0)


@jax.jit
def _flow_jacobians(phi, theta, J):
    x0 = jnp.array([phi, theta, 0.3, 0.0, 0.0, 0.0])
    f = lambda x, u: rk4_flow(x, u, J, TS, n_sub=40)  # noqa: E731
    return jax.jacfwd(f, 0)(x0, jnp.zeros(3)), jax.jacfwd(f, 1)(x0, jnp.zeros(3)), f(x0, jnp.zeros(3)), x0


@pytest.mark.parametrize("i", range(9))
def test_local_model_is_the_exact_linearisation_of_the_nonlinear_flow(i):
    J = jnp.array([0.029, 0.029, 0.055])
    m = ts_model(J, TS, float(np.pi / 8))
    phi, theta = list(itertools.product(OPERATING_VALUES, OPERATING_VALUES))[i]
    np.testing.assert_allclose(np.asarray(m.grid.centers[i]), [phi, theta])
    A, B, fx0, x0 = _flow_jacobians(phi, theta, J)
    np.testing.assert_allclose(np.asarray(m.A[i]), np.asarray(A), atol=1e-9)
    np.testing.assert_allclose(np.asarray(m.B[i]), np.asarray(B), atol=1e-9)
    # affine term: the model reproduces the flow at the operating point itself
    np.testing.assert_allclose(np.asarray(m.A[i] @ x0 + m.R[i]), np.asarray(fx0), atol=1e-12)


def test_ts_blend_equals_nonlinear_model_at_each_operating_point():
    J = jnp.array([0.029, 0.029, 0.055])
    # narrow memberships: at an operating point only its own rule fires
    m = ts_model(J, TS, 0.02)
    u = jnp.array([1e-4, -2e-4, 5e-5])
    for phi, theta in itertools.product(OPERATING_VALUES, OPERATING_VALUES):
        x = jnp.array([phi, theta, -0.2, 0.0, 0.0, 0.0])
        h = m.weights(x)
        assert abs(float(jnp.sum(h)) - 1.0) < 1e-14 and float(jnp.max(h)) > 1 - 1e-12
        A, B, R = m.blended(x)
        ts_next = A @ x + B @ u + R
        nl_next = _flow40(x, u, J)
        # linear in u; the nonlinear flow differs at second order in the induced rates (≈1e-7 rad)
        np.testing.assert_allclose(np.asarray(ts_next), np.asarray(nl_next), atol=1e-6)
    # the Table-3 width blends neighbours: the weights still sum to one everywhere
    wide = ts_model(J, TS, float(np.pi / 8))
    for z in np.random.default_rng(0).uniform(-1.2, 1.2, (20, 2)):
        assert abs(float(jnp.sum(wide.weights(jnp.array([z[0], z[1], 0, 0, 0, 0])))) - 1) < 1e-12


def test_bad_controller_configuration_is_a_config_error_before_compiling():
    from fuzzyflight.scenarios import load

    sc = load("attitude-tracking")
    with pytest.raises(ConfigError):
        sc.controller("smpc", Np=0.0)  # below the seed's floor N_p = 1
    with pytest.raises(ConfigError):
        sc.controller("smpc", Np=16.0)  # above the longest horizon built, 15
    with pytest.raises(ConfigError):
        sc.controller("do-afsmpc", ell=1.5)  # observer gain outside (0, 1]
    with pytest.raises(ConfigError):
        sc.controller("afsmpc", no_such_gain=1.0)
    assert set(sc.spec.controllers) == {"smpc", "afsmpc", "do-afsmpc"}
