"""Differentiators on known signals; Routh–Hurwitz and exponent rules by hand."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core.errors import ConfigError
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
    assert routh_hurwitz_stable([1, 3, 3, 1])  # (s+1)^3
    assert routh_hurwitz_stable([1, 4, 6, 4, 1])
    assert not routh_hurwitz_stable([1, 1, 1, 5])  # a2 a1 < a0 (2nd Routh column entry 1 - 5 < 0)
    assert not routh_hurwitz_stable([1, -1, 2])
    assert not routh_hurwitz_stable([1, 0, 1])  # marginal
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


# -- sampled input: zero-order against first-order hold (linear case, analytic references) ---------
_A4, _EPS4 = (1.0, 4.0, 6.0, 4.0), 0.04


def _run_sampled(d, T, n, f, linear_hold):
    """Feed the samples f(kT) one control period T apart; the estimates at the sample instants."""
    ts = jnp.arange(1, n + 1) * T

    def body(c, t):
        x, v_prev = c
        v = f(t)
        x = ft_diff_step(d, x, v, T, v_prev if linear_hold else None)
        return (x, v), x

    return np.asarray(ts), np.asarray(jax.lax.scan(body, (ft_diff_init(d, f(0.0)), f(0.0)), ts)[1])


def test_held_ramp_biases_the_highest_estimate_and_the_linear_hold_does_not():
    # v = c t: the continuous linear differentiator settles at x2 = c, x3 = x4 = 0 and
    # x1 − v = −(a2/a1) ε c. Held samples bias x4 by −a1 c T²/(12 ε⁴) (the aliased ripple of the
    # staircase: Euler–Maclaurin on the impulse response); the linear hold is exact for a ramp.
    c = 0.3
    d = ft_differentiator(_A4, eps=_EPS4, alpha=1.0, substeps=4)
    for T in (0.01, 0.005):
        _, held = _run_sampled(d, T, int(4.0 / T), lambda t: c * t, False)
        np.testing.assert_allclose(held[-1, 3], -_A4[0] * c * T**2 / (12 * _EPS4**4), rtol=0.03)
        t, lin = _run_sampled(d, T, int(4.0 / T), lambda t: c * t, True)
        assert abs(lin[-1, 3]) < 1e-9 and abs(lin[-1, 2]) < 1e-9
        np.testing.assert_allclose(lin[-1, 1], c, rtol=1e-9)
        np.testing.assert_allclose(lin[-1, 0] - c * t[-1], -_A4[1] / _A4[0] * _EPS4 * c, rtol=1e-6)


def test_linear_hold_matches_the_continuous_differentiator_on_a_sine():
    # steady state of the continuous linear differentiator: x_{i+1} = Im[(jω)^i a1/p(εjω) e^{jωt}],
    # p(σ) = σ⁴ + a4σ³ + a3σ² + a2σ + a1; sampled every 10 ms (4 ε = 0.16 s lag, ω ε = 0.08)
    w, T = 2.0, 0.01
    d = ft_differentiator(_A4, eps=_EPS4, alpha=1.0, substeps=2)
    s = 1j * w * _EPS4
    H = np.array(
        [(1j * w) ** i * _A4[0] / (s**4 + _A4[3] * s**3 + _A4[2] * s**2 + _A4[1] * s + _A4[0]) for i in range(4)]
    )
    errs = {}
    for hold in (False, True):
        t, x = _run_sampled(d, T, 400, lambda t: jnp.sin(w * t), hold)
        ref = np.imag(H[None, :] * np.exp(1j * w * t)[:, None])
        m = t > 2.0
        errs[hold] = np.max(np.abs(x[m] - ref[m]), axis=0) / np.max(np.abs(ref[m]), axis=0)
    assert np.all(errs[True] < 1e-3), errs[True]  # all four estimates
    assert errs[False][3] > 0.3  # held samples: the 3rd derivative is off
    assert errs[False][3] > 100 * errs[True][3]
