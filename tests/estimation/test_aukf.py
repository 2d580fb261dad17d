"""Adaptive UKF: R̂ converges to the true R on a linear-Gaussian simulation; PD kept."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.estimation import adaptive_noise, aukf_init, aukf_step, merwe_scaled_sigma_points, ukf_init

DT = 0.1
F = jnp.array([[1.0, DT], [0.0, 1.0]])
H = jnp.array([[1.0, 0.0]])
Q_TRUE = jnp.array([[DT**3 / 3, DT**2 / 2], [DT**2 / 2, DT]]) * 0.01
R_TRUE = 0.04
PTS = merwe_scaled_sigma_points(2, 0.5, 2.0, 0.0)


def _simulate(n, seed):
    rng = np.random.default_rng(seed)
    Lq = np.linalg.cholesky(np.asarray(Q_TRUE))
    x = np.array([0.0, 1.0])
    zs = []
    for _ in range(n):
        x = np.asarray(F) @ x + Lq @ rng.normal(size=2)
        zs.append([x[0] + np.sqrt(R_TRUE) * rng.normal()])
    return jnp.asarray(np.array(zs))


@jax.jit
def _run(st, zs, cfg):
    def body(st, z):
        st = aukf_step(st, z, lambda x: F @ x, lambda x: H @ x, PTS, cfg)
        return st, (st.R[0, 0], jnp.min(jnp.linalg.eigvalsh(st.R)), jnp.min(jnp.linalg.eigvalsh(st.Q)))

    return jax.lax.scan(body, st, zs)


def _start(cfg, R0, Q0):
    return aukf_init(ukf_init(jnp.array([0.0, 1.0]), jnp.eye(2), PTS, 1), R0, Q0, cfg)


def test_sage_husa_R_converges_to_true_R():
    zs = _simulate(4000, 0)
    cfg = adaptive_noise("sage_husa", b=0.999)
    st, (r, rmin, _) = _run(_start(cfg, jnp.eye(1) * 1.0, Q_TRUE), zs, cfg)
    r = np.asarray(r)
    np.testing.assert_allclose(np.mean(r[2000:]), R_TRUE, rtol=0.1)
    assert abs(r[-1] - R_TRUE) < 0.25 * R_TRUE
    assert np.all(np.asarray(rmin) > 0)


def test_covariance_matching_R_converges():
    zs = _simulate(4000, 1)
    cfg = adaptive_noise("covariance_matching", window=200)
    st, (r, rmin, _) = _run(_start(cfg, jnp.eye(1) * 1.0, Q_TRUE), zs, cfg)
    np.testing.assert_allclose(np.mean(np.asarray(r)[1000:]), R_TRUE, rtol=0.15)
    assert np.all(np.asarray(rmin) > 0)


def test_joint_R_Q_estimation_stays_positive_definite_with_guard():
    zs = _simulate(1500, 2)
    # a tiny R0 makes ε εᵀ − P_zz indefinite early on: the clamp must fire and keep R̂, Q̂ PD
    for method in ("sage_husa", "covariance_matching"):
        cfg = adaptive_noise(method, estimate="RQ", b=0.97, window=10)
        st, (r, rmin, qmin) = _run(_start(cfg, jnp.eye(1) * 1e-6, Q_TRUE * 1e-3), zs, cfg)
        assert int(st.clamped) > 0
        assert np.all(np.asarray(rmin) > 0) and np.all(np.asarray(qmin) > 0)
        assert np.all(np.isfinite(np.asarray(st.ukf.x)))


def test_config_errors():
    with pytest.raises(ConfigError, match="forgetting factor"):
        adaptive_noise(b=1.0)
    with pytest.raises(ConfigError, match="method"):
        adaptive_noise("kalman")
    cfg = adaptive_noise()
    with pytest.raises(ConfigError, match="R0 must be"):
        _start(cfg, jnp.eye(2), Q_TRUE)
