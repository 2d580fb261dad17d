"""fuzzyflight.runtime.fastmath.sincos (a vectorisable sine and cosine) against numpy's libm."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.runtime.fastmath import sincos


def _ulps(got, ref):
    return np.abs(got - ref) / np.spacing(np.abs(ref))


@pytest.mark.parametrize("span", [1.6, 50.0, 1e5])
def test_within_two_ulp_of_libm(span):
    x = np.random.default_rng(7).uniform(-span, span, 400_000)
    s, c = jax.jit(sincos)(x)
    s, c = np.asarray(s), np.asarray(c)
    assert _ulps(s, np.sin(x)).max() <= 2.0 and _ulps(c, np.cos(x)).max() <= 2.0
    # most results are the correctly rounded ones
    assert np.mean(s == np.sin(x)) > 0.7 and np.mean(c == np.cos(x)) > 0.7


def test_quadrant_boundaries_and_special_values():
    k = np.arange(-40, 41)
    x = np.concatenate(
        [k * np.pi / 2, k * np.pi / 4, np.nextafter(k * np.pi / 2, np.inf), [0.0, -0.0, 1e-300, -5e-324]]
    )
    s, c = (np.asarray(v) for v in sincos(x))
    tol = 2.3e-16 * np.maximum(1.0, np.abs(x) / 10)  # the reduction's error grows with |x|
    assert np.all(np.abs(s - np.sin(x)) <= tol) and np.all(np.abs(c - np.cos(x)) <= tol)
    assert s[-2] == 1e-300 and c[-2] == 1.0  # sin x = x below the first series term
    s, c = sincos(jnp.array([np.nan, np.inf, -np.inf]))
    assert np.all(np.isnan(s)) and np.all(np.isnan(c))


def test_derivatives_are_cos_and_minus_sin():
    x = jnp.linspace(-7.0, 7.0, 29)
    ds = jax.vmap(jax.grad(lambda v: sincos(v)[0]))(x)
    dc = jax.vmap(jax.grad(lambda v: sincos(v)[1]))(x)
    np.testing.assert_allclose(ds, np.cos(np.asarray(x)), rtol=0, atol=4.5e-16)
    np.testing.assert_allclose(dc, -np.sin(np.asarray(x)), rtol=0, atol=4.5e-16)
    d2 = jax.vmap(jax.grad(jax.grad(lambda v: sincos(v)[0])))(x)  # second order through the custom rule
    np.testing.assert_allclose(d2, -np.sin(np.asarray(x)), rtol=0, atol=4.5e-16)


def test_shapes_dtype_and_vmap():
    x = jnp.arange(12.0).reshape(3, 4) / 3
    s, c = sincos(x)
    assert s.shape == c.shape == (3, 4) and s.dtype == c.dtype == jnp.float64
    sv, cv = jax.vmap(sincos)(x)
    np.testing.assert_array_equal(sv, s)
    np.testing.assert_array_equal(cv, c)
