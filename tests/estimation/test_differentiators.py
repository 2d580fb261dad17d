"""Differentiators on known signals; Routh–Hurwitz and exponent rules by hand."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.errors import ConfigError
from fuzzyflight.estimation import (
    ft_diff_init,
    ft_diff_step,
    ft_differentiator,
    homogeneous_exponents,
    levant_differentiator,
    levant_init,
    levant_step,
    routh_hurwitz_stable,
)


@jax.jit
def _run_ft(d, dt, ts):
    def body(x, t):
        x = ft_diff_step(d, x, jnp.sin(t), dt)
        return x, x
    return jax.lax.scan(body, ft_diff_init(d, 0.0), ts)[1]


def _ft_errors(eps, alpha, dt=1e-3, T=7.0):
    d = ft_differentiator([1.0, 3.0, 3.0], eps=eps, alpha=alpha)
    ts = jnp.arange(0.0, T, dt)
    xs = np.asarray(_run_ft(d, dt, ts))
    t = np.asarray(ts) + dt
    m = t > 4.0
    return (np.max(np.abs(xs[m, 0] - np.sin(t[m]))), np.max(np.abs(xs[m, 1] - np.cos(t[m]))))


def test_linear_case_error_matches_high_gain_theory():
    # α = 1: x1 = a1 v / p(εs), p(σ) = σ³ + a3σ² + a2σ + a1, so x1 − v ≈ −(a2/a1) ε v̇ and
    # x2 − v̇ ≈ −(a2/a1) ε v̈: amplitude 3ε for v = sin t with a = (1, 3, 3).
    for eps in (0.1, 0.05, 0.025):
        e1, e2 = _ft_errors(eps, 1.0)
        np.testing.assert_allclose(e1, 3 * eps, rtol=0.03)
        np.testing.assert_allclose(e2, 3 * eps, rtol=0.03)


def test_nonlinear_case_error_shrinks_with_eps():
    errs = [_ft_errors(eps, 0.9) for eps in (0.1, 0.05, 0.025)]
    for (a1, a2), (b1, b2) in zip(errs, errs[1:]):
        assert b1 < a1 / 1.8 and b2 < a2 / 1.8  # O(ε): halving ε roughly halves the error
    assert errs[-1][1] < 0.08


def test_routh_hurwitz_and_exponents():
    assert routh_hurwitz_stable([1, 3, 3, 1])          # (s+1)^3
    assert routh_hurwitz_stable([1, 4, 6, 4, 1])
    assert not routh_hurwitz_stable([1, 1, 1, 5])      # a2 a1 < a0 (2nd Routh column entry 1 - 5 < 0)
    assert not routh_hurwitz_stable([1, -1, 2])
    assert not routh_hurwitz_stable([1, 0, 1])         # marginal
    for c in ([1, 2, 3, 1], [1, 0.5, 2, 0.3, 0.1], [1, 1, 4, 1, 2]):
        assert routh_hurwitz_stable(c) == bool(np.all(np.roots(c).real < 0))
    a = homogeneous_exponents(3, 0.9)
    assert a[2] == 0.9
    np.testing.assert_allclose(a[1], 0.9 * 1.0 / (2 * 1.0 - 0.9))
    np.testing.assert_allclose(a[0], a[1] * a[2] / (2 * a[2] - a[1]))
    with pytest.raises(ConfigError, match="Routh-Hurwitz"):
        ft_differentiator([5.0, 1.0, 1.0], eps=0.1)
    ft_differentiator([5.0, 1.0, 1.0], eps=0.1, check_gains=False)
    with pytest.raises(ConfigError, match="eps"):
        ft_differentiator([1.0, 3.0, 3.0], eps=0.0)
    with pytest.raises(ConfigError, match="alpha"):
        ft_differentiator([1.0, 3.0, 3.0], eps=0.1, alpha=1.5)


@jax.jit
def _run_levant(d, dt, ts):
    def body(z, t):
        z = levant_step(d, z, jnp.sin(t), dt)
        return z, z
    return jax.lax.scan(body, levant_init(d, 0.0), ts)[1]


def test_levant_recovers_derivatives_and_improves_with_step():
    d = levant_differentiator(2, L=2.0)
    errs = []
    for dt in (1e-3, 2.5e-4):
        ts = jnp.arange(0.0, 8.0, dt)
        zs = np.asarray(_run_levant(d, dt, ts))
        t = np.asarray(ts) + dt
        m = t > 4.0
        errs.append((np.max(np.abs(zs[m, 1] - np.cos(t[m]))), np.max(np.abs(zs[m, 2] + np.sin(t[m])))))
    assert errs[1][0] < 0.01 and errs[1][1] < 0.1
    assert errs[1][0] < errs[0][0] and errs[1][1] < errs[0][1]
    with pytest.raises(ConfigError):
        levant_differentiator(2, L=-1.0)
