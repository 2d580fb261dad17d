"""Membership functions against scikit-fuzzy 0.5.0 (independent implementation) and finite differences."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import skfuzzy
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzyflight import fuzzy as fz
from fuzzyflight.core.errors import ConfigError, UnknownNameError

X = np.linspace(-3.0, 3.0, 241)


def _sk(kind, p):
    args = [p[i] for i in fz.SKFUZZY_ORDER[kind]]
    f = getattr(skfuzzy, kind)
    if kind in ("trimf", "trapmf"):
        return f(X, np.asarray(args))
    return f(X, *args)


def _params(kind, draw):
    # no subnormal numbers: XLA on CPU flushes them to zero (b = 1e-308 is b = 0 there), NumPy does not
    u = lambda lo, hi: draw(st.floats(lo, hi, allow_nan=False, allow_subnormal=False))  # noqa: E731
    if kind in ("trimf", "trapmf", "pimf", "smf", "zmf"):
        n = {"trimf": 3, "trapmf": 4, "pimf": 4, "smf": 2, "zmf": 2}[kind]
        v = sorted(u(-2.5, 2.5) for _ in range(n))
        if kind in ("smf", "zmf", "pimf"):  # skfuzzy divides by (b - a)
            v = sorted(set(round(t, 3) for t in v))
            while len(v) < n:
                v.append(v[-1] + 0.5)
        return v
    if kind == "gaussmf":
        return [u(0.1, 2), u(-2, 2)]
    if kind == "gauss2mf":
        c1, c2 = sorted([u(-2, 2), u(-2, 2)])
        return [u(0.1, 2), c1, u(0.1, 2), c2]
    if kind == "gbellmf":
        return [u(0.2, 2), u(0.5, 4), u(-2, 2)]
    if kind == "sigmf":
        return [u(-8, 8), u(-2, 2)]
    # dsigmf/psigmf: a1 c1 a2 c2; choose c1 < c2 and equal positive slopes so f1 >= f2 (skfuzzy has no |.|)
    a = u(0.5, 8)
    c1, c2 = sorted([u(-2, 2), u(-2, 2)])
    return [a, c1, a if kind == "dsigmf" else -a, c2]


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(sorted(fz.MF_KINDS)), st.data())
def test_mf_matches_skfuzzy(kind, data):
    p = _params(kind, data.draw)
    ours = np.asarray(fz.membership(kind, p)(X))
    np.testing.assert_allclose(ours, _sk(kind, p), atol=1e-12, rtol=0)


def test_a_triangle_whose_peak_is_a_subnormal_number_peaks_at_zero():
    # found by the property test above: XLA on CPU flushes subnormal numbers to zero
    p = [0.0, 1.1125369292536007e-308, 1.0]
    assert float(fz.membership("trimf", p)(0.0)) == 1.0


def test_parameter_order_gauss_and_sigmoid():
    # MATLAB gaussmf [sigma c] vs skfuzzy gaussmf(x, mean, sigma); sigmf [a c] vs skfuzzy sigmf(x, b=centre, c=slope)
    np.testing.assert_allclose(fz.gaussmf(X, 0.5, 1.0), skfuzzy.gaussmf(X, 1.0, 0.5), atol=1e-15)
    np.testing.assert_allclose(fz.sigmf(X, 4.0, -1.0), skfuzzy.sigmf(X, -1.0, 4.0), atol=1e-15)
    m = fz.from_skfuzzy("gaussmf", 1.0, 0.5)
    assert m.kind == "gaussmf" and list(np.asarray(m.params)) == [0.5, 1.0]
    assert float(fz.gaussmf(1.0 + 0.5, 0.5, 1.0)) == pytest.approx(np.exp(-0.5))


def test_shoulders_and_peaks():
    assert float(fz.trimf(0.0, 0, 0, 1)) == 1.0 and float(fz.trimf(-0.1, 0, 0, 1)) == 0.0
    assert float(fz.trapmf(5.0, 0, 0, 3, 5)) == 0.0 and float(fz.trapmf(4.0, 0, 0, 3, 5)) == pytest.approx(0.5)
    assert float(fz.gbellmf(2.0, 1.0, 2.0, 2.0)) == 1.0
    # MATLAB dsigmf is |f1 - f2|
    assert float(fz.dsigmf(0.0, 5, 1, 5, -1)) == pytest.approx(abs(float(fz.sigmf(0.0, 5, 1) - fz.sigmf(0.0, 5, -1))))


@pytest.mark.parametrize(
    "kind,p,x",
    [
        ("trimf", [-1.0, 0.2, 1.5], 0.7),
        ("trapmf", [-1.0, -0.2, 0.4, 1.5], 0.9),
        ("gaussmf", [0.5, 0.1], 0.3),
        ("gauss2mf", [0.4, -0.2, 0.7, 0.3], 0.8),
        ("gbellmf", [0.8, 2.5, 0.1], 0.45),
        ("sigmf", [3.0, 0.2], 0.5),
        ("dsigmf", [4.0, -0.5, 4.0, 0.6], 0.1),
        ("psigmf", [4.0, -0.5, -3.0, 0.6], 0.1),
        ("smf", [-0.5, 0.9], 0.1),
        ("zmf", [-0.5, 0.9], 0.5),
        ("pimf", [-1.0, -0.3, 0.2, 1.1], 0.6),
    ],
)
def test_grad_matches_finite_differences(kind, p, x):
    p = jnp.asarray(p)
    f = lambda xx, pp: fz.membership(kind, np.asarray(p)).__class__(kind=kind, params=pp)(xx)  # noqa: E731
    gx, gp = jax.grad(f, argnums=(0, 1))(x, p)
    h = 1e-6
    assert float(gx) == pytest.approx(float((f(x + h, p) - f(x - h, p)) / (2 * h)), abs=1e-6)
    for i in range(p.shape[0]):
        e = jnp.zeros_like(p).at[i].set(h)
        fd = (f(x, p + e) - f(x, p - e)) / (2 * h)
        assert float(gp[i]) == pytest.approx(float(fd), abs=1e-6), (kind, i)


def test_bad_parameters():
    with pytest.raises(ConfigError, match=r"gaussmf takes 2 parameters \[sigma c\]"):
        fz.membership("gaussmf", [1, 2, 3])
    with pytest.raises(ConfigError, match="non-decreasing"):
        fz.membership("trimf", [2, 1, 3])
    with pytest.raises(UnknownNameError, match="unknown membership function type 'tri'"):
        fz.membership("tri", [0, 1, 2])
    with pytest.raises(ConfigError, match="sigma must be non-zero"):
        fz.membership("gaussmf", [0, 1])
