"""Reference derivatives against their closed forms."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core.reference import Setpoint, WaveformReference
from fuzzyflight.core.signals import waveform

A, F, PHI, SLOPE, T0 = 0.8, 0.3, 0.4, 0.25, 1.0


def _reference(order):
    waves = (
        waveform([{"kind": "sine", "amplitude": A, "frequency": F, "phase": PHI}]),
        waveform([{"kind": "constant", "value": 2.0}, {"kind": "ramp", "slope": SLOPE, "t0": T0}]),
    )
    return WaveformReference(names=("phi", "z"), units=("rad", "m"), waves=waves, order=order)


def _sine_derivative(t, k):
    w = 2 * np.pi * F
    return A * w**k * np.sin(w * t + PHI + k * np.pi / 2)


@pytest.mark.parametrize("order", [0, 1, 2, 4])
def test_waveform_derivatives_match_closed_forms(order):
    ref = _reference(order)
    for t in (0.3, 2.7):
        d = np.asarray(jax.jit(ref.derivatives)(jnp.asarray(t)))
        assert d.shape == (order + 1, 2)
        for k in range(order + 1):
            np.testing.assert_allclose(d[k, 0], _sine_derivative(t, k), rtol=1e-12, atol=1e-12)
            ramp = [2.0 + SLOPE * max(t - T0, 0.0), SLOPE * (t > T0)] + [0.0] * 3
            np.testing.assert_allclose(d[k, 1], ramp[k], rtol=0, atol=1e-12)
    out = ref(jnp.asarray(2.7))
    names = ["phi", "dphi", "d2phi", "d3phi", "d4phi"][: order + 1]
    assert [n for n in out if n.endswith("phi")] == names


def test_gust_term_and_its_derivatives_are_the_one_minus_cosine():
    a, t0, t1 = 3.0, 1.0, 3.0  # peak 3 at t = 2 s
    ref = WaveformReference(
        names=("u",), units=("m/s",), waves=(waveform([{"kind": "gust", "value": a, "t0": t0, "t1": t1}]),), order=2
    )
    w = 2 * np.pi / (t1 - t0)
    for t in (0.5, 1.0, 1.4, 2.0, 2.9, 3.0, 3.5):
        d = np.asarray(jax.jit(ref.derivatives)(jnp.asarray(t)))[:, 0]
        on = t0 <= t <= t1
        want = [
            0.5 * a * (1 - np.cos(w * (t - t0))),
            0.5 * a * w * np.sin(w * (t - t0)),
            0.5 * a * w**2 * np.cos(w * (t - t0)),
        ]
        np.testing.assert_allclose(d, np.where(on, want, 0.0), rtol=0, atol=1e-12)
    assert float(ref(jnp.asarray(2.0))["u"]) == pytest.approx(a, rel=1e-15)


def test_setpoint_derivatives_are_zero():
    ref = Setpoint(names=("x", "z"), units=("m", "m"), values=jnp.array([1.0, -2.0]), order=3)
    d = np.asarray(ref.derivatives(jnp.asarray(5.0)))
    np.testing.assert_array_equal(d, [[1.0, -2.0], [0, 0], [0, 0], [0, 0]])
