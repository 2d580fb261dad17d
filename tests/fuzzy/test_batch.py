"""evaluate_batch (batch-vectorized discrete centroid) agrees with evaluate."""

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzyflight import fuzzy as fz
from fuzzyflight.fuzzy import _batch
from fuzzyflight.quadrotor.position import afflc_gamma  # a real system from a vehicle

from .conftest import tipping
from .test_mamdani import random_system

TOL = 1e-12


def _inputs(fis, n, rng):
    lo = np.array([float(v.range[0]) for v in fis.inputs])
    hi = np.array([float(v.range[1]) for v in fis.inputs])
    span = hi - lo
    return jnp.asarray(rng.uniform(lo - 0.2 * span, hi + 0.2 * span, (n, len(lo))))  # some outside the range


def test_tipping_golden_and_chunked_batch(rng):
    fis = tipping()
    X = jnp.concatenate([jnp.array([[6.5, 9.8]]), _inputs(fis, 2 * _batch._CHUNK + 17, rng)])  # 3 chunks, padded
    out = fz.evaluate_batch(fis, X)
    assert out.shape == (X.shape[0], 1)
    assert float(out[0, 0]) == pytest.approx(19.952539, abs=5e-7)
    np.testing.assert_allclose(out, fz.evaluate(fis, X), atol=TOL, rtol=0)


@pytest.mark.parametrize(
    "kw",
    [
        dict(imp_method="prod", agg_method="sum", and_method="prod", or_method="probor"),
        dict(agg_method="probor", or_method="bsum", clip_inputs=False, n_points=37),
    ],
)
def test_tipping_methods(kw, rng):
    fis = tipping(**kw)
    X = _inputs(fis, 64, rng)
    np.testing.assert_allclose(fz.evaluate_batch(fis, X), fz.evaluate(fis, X), atol=TOL, rtol=0)


def test_falls_back_to_evaluate(rng):
    X = _inputs(tipping(), 16, rng)
    for fis in (tipping(convention="skfuzzy", n_points=26), tipping(defuzz_method="bisector")):
        assert not _batch._fast_ok(fis)
        np.testing.assert_array_equal(fz.evaluate_batch(fis, X), fz.evaluate(fis, X))
    gamma = afflc_gamma()
    z = jnp.linspace(-1.5, 1.5, 9)
    np.testing.assert_allclose(fz.evaluate_batch(gamma, z), fz.evaluate(gamma, z), atol=TOL, rtol=0)  # (B,) input


def test_empty_aggregate_and_unused_output():
    fis = fz.mamdani(
        [("x", (0, 1), {"A": ("trimf", [0, 0, 0.5])})],
        [("y", (2, 4), {"B": ("trimf", [2, 3, 4])}), ("z", (-1, 0), {"C": ("trimf", [-1, -0.5, 0])})],
        ["if x is A then y is B"],
    )
    x = jnp.array([0.1, 0.9])
    out = np.asarray(fz.evaluate_batch(fis, x))  # midpoint (default) where nothing fires / no rule concludes
    np.testing.assert_allclose(out, fz.evaluate(fis, x), atol=TOL, rtol=0)
    assert out[1, 0] == 3.0 and out[0, 1] == out[1, 1] == -0.5
    assert np.isnan(np.asarray(fz.evaluate_batch(fis.replace(empty="nan"), x))[1:, :]).all()


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    random_system(),
    st.sampled_from(["min", "prod"]),
    st.sampled_from(["max", "sum", "probor"]),
    st.sampled_from(["min", "prod"]),
    st.booleans(),
    st.integers(0, 2**32 - 1),
)
def test_random_systems_match_evaluate(sysdef, imp, agg, and_method, negate, seed):
    ins, outs, rules, n_points, _ = sysdef
    if negate:  # NOT in a consequent (discrete convention only)
        ante, cons, w, conn = rules[0]
        rules = [(ante, [-c for c in cons], w, conn)] + rules[1:]
    fis = fz.mamdani(
        ins, outs, rules, n_points=n_points, imp_method=imp, agg_method=agg, and_method=and_method, empty="nan"
    )
    X = _inputs(fis, 33, np.random.default_rng(seed))
    np.testing.assert_allclose(fz.evaluate_batch(fis, X), fz.evaluate(fis, X), atol=TOL, rtol=0)
