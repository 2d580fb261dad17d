"""Disturbance observers: constant and sinusoidal disturbances vs the gain's error bound."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.estimation import (
    discrete_do_from_model,
    discrete_do_init,
    discrete_do_step,
    nonlinear_do,
    nonlinear_do_estimate,
    nonlinear_do_init,
    nonlinear_do_step,
)

A = np.array([[1.0, 0.02], [-0.04, 0.99]])
B = np.array([[0.0], [0.02]])
G = np.array([[0.0], [1.0]])
R = np.array([0.0, 0.001])


def _run_discrete(ell, d_seq):
    do = discrete_do_from_model(A, B, G, F=np.array([[0.0, ell]]), R=R)

    def body(c, kd):
        x, st = c
        k, d = kd
        u = jnp.array([jnp.sin(0.05 * k)])
        st, dh = discrete_do_step(st, do, x, u)
        x_next = jnp.asarray(A) @ x + jnp.asarray(B) @ u + jnp.asarray(R) + jnp.asarray(G) @ d
        return (x_next, st), dh

    x0 = jnp.array([0.1, 0.0])
    ks = jnp.arange(d_seq.shape[0], dtype=jnp.float64)
    return np.asarray(jax.lax.scan(body, (x0, discrete_do_init(do, x0)), (ks, d_seq))[1])[:, 0]


@pytest.mark.parametrize("ell", [0.3, 0.6, 1.0])
def test_discrete_do_constant_and_sinusoid(ell):
    N = 400
    d_const = jnp.full((N, 1), 0.7)
    dh = _run_discrete(ell, d_const)
    # d̂(k+1) = (1 − ℓ) d̂(k) + ℓ d(k), d̂(0) = 0: error 0.7 (1 − ℓ)^k exactly
    np.testing.assert_allclose(0.7 - dh, 0.7 * (1 - ell) ** np.arange(N), atol=1e-12)
    a, Om = 0.5, 0.05
    k = np.arange(N)
    d = a * np.sin(Om * k)
    dh = _run_discrete(ell, jnp.asarray(d[:, None]))
    err = d - dh
    bound = 2 * a * np.sin(Om / 2) / ell
    steady = a * abs(np.exp(1j * Om) - 1) / abs(np.exp(1j * Om) - (1 - ell))
    tail = err[200:]
    assert np.max(np.abs(tail)) <= bound + 1e-12
    np.testing.assert_allclose(np.max(np.abs(tail)), steady, rtol=0.01)


def test_discrete_do_rejects_unstable_gain():
    with pytest.raises(ConfigError, match="spectral radius"):
        discrete_do_from_model(A, B, G, F=np.array([[0.0, 2.5]]))


def _f(x):
    return jnp.array([x[1], -2.0 * x[0] - 0.5 * x[1] - 0.3 * jnp.sin(x[0])])


def _g1(x):
    return jnp.array([[0.0], [1.0]])


def _g2(x):
    return jnp.array([[0.0], [1.0 + 0.2 * jnp.cos(x[0]) ** 2]])


def _run_nonlinear(do, dfun, T=12.0, dt=1e-3):
    def rhs(x, u, d):
        return _f(x) + _g1(x) @ u + _g2(x) @ d

    def body(c, t):
        x, z = c
        u = jnp.array([0.3 * jnp.sin(0.7 * t)])
        d = jnp.array([dfun(t)])
        dh = nonlinear_do_estimate(do, z, x)
        z = nonlinear_do_step(do, z, x, u, dt)
        k1 = rhs(x, u, d)
        k2 = rhs(x + 0.5 * dt * k1, u, jnp.array([dfun(t + 0.5 * dt)]))
        k3 = rhs(x + 0.5 * dt * k2, u, jnp.array([dfun(t + 0.5 * dt)]))
        k4 = rhs(x + dt * k3, u, jnp.array([dfun(t + dt)]))
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return (x, z), (dh[0], d[0], (do.L @ _g2(x))[0, 0])

    x0 = jnp.array([0.2, 0.0])
    ts = jnp.arange(0.0, T, dt)
    out = jax.lax.scan(body, (x0, nonlinear_do_init(do, x0)), ts)[1]
    return np.asarray(ts), *(np.asarray(o) for o in out)


def test_nonlinear_do_constant_and_sinusoid():
    ell = 5.0
    do = nonlinear_do(np.array([[0.0, ell]]), _f, _g1, _g2, x_check=np.zeros(2))
    t, dh, d, lg = _run_nonlinear(do, lambda t: 0.8)
    # ė = −L g2(x) e with L g2 ≥ ℓ: |e(t)| ≤ 0.8 e^{−ℓ t}, plus an O(dt) term from sampling x
    # (x is held over each 1 ms step; it leaves a residual below 2e-3 here)
    assert np.all(np.abs(d - dh) <= 0.8 * np.exp(-ell * t) + 2e-3)
    assert np.max(np.abs(d - dh)[t > 3.0]) < 5e-4
    a, w = 0.5, 2.0
    t, dh, d, lg = _run_nonlinear(do, lambda t: a * jnp.sin(w * t))
    tail = t > 6.0
    ell_min = lg.min()  # actual L g2 along the trajectory (≥ ℓ)
    assert ell_min >= ell - 1e-12
    bound = a * w / np.sqrt(ell_min**2 + w**2)  # steady amplitude for the slowest gain
    assert np.max(np.abs((d - dh)[tail])) <= bound * 1.01
    assert np.max(np.abs((d - dh)[tail])) >= 0.5 * a * w / np.sqrt(lg.max() ** 2 + w**2)


def test_nonlinear_do_rejects_non_hurwitz_gain():
    with pytest.raises(ConfigError, match="Hurwitz"):
        nonlinear_do(np.array([[0.0, -1.0]]), _f, _g1, _g2, x_check=np.zeros(2))
