"""The measurement-noise generator (fuzzyflight.runtime.noise) against an independent reference and
standard statistical tests, and its use by the simulator."""

import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from fuzzyflight.core import sim
from fuzzyflight.runtime import noise as _noise

_M = (1 << 64) - 1


def _splitmix64_reference(seed: int, n: int) -> list[int]:
    """SplitMix64 written from its definition with Python integers (Steele et al. 2014)."""
    out, s = [], seed
    for _ in range(n):
        s = (s + 0x9E3779B97F4A7C15) & _M
        z = ((s ^ (s >> 30)) * 0xBF58476D1CE4E5B9) & _M
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _M
        out.append(z ^ (z >> 31))
    return out


def test_splitmix64_matches_the_published_stream():
    # the widely published first outputs of SplitMix64 seeded with 1234567
    published = [
        6457827717110365317,
        3203168211198807973,
        9817491932198370423,
        4593380528125082431,
        16408922859458223821,
    ]
    got = np.asarray(_noise.splitmix64(jnp.uint64(1234567), jnp.arange(5, dtype=jnp.uint64)))
    assert [int(v) for v in got] == published


@pytest.mark.parametrize("seed", [0, 1, 2**63 + 12345, _M])
def test_splitmix64_random_access_equals_the_sequential_reference(seed):
    idx = np.array([0, 1, 2, 99, 1000, 65535], dtype=np.uint64)
    ref = _splitmix64_reference(seed, int(idx.max()) + 1)
    got = np.asarray(_noise.splitmix64(jnp.uint64(seed), jnp.asarray(idx)))
    assert [int(v) for v in got] == [ref[int(i)] for i in idx]


def test_standard_normal_passes_distribution_and_independence_checks():
    n = 200_000
    x = np.asarray(_noise.standard_normal(jnp.uint64(987654321), jnp.arange(n, dtype=jnp.uint64)))
    assert x.dtype == np.float64 and np.all(np.isfinite(x))
    assert stats.kstest(x, "norm").pvalue > 1e-3
    assert abs(x.mean()) < 4.0 / np.sqrt(n)
    assert x.std() == pytest.approx(1.0, abs=4.0 * np.sqrt(2.0 / n))
    # tails: P(|x| > 3) = 0.0027 (binomial spread about 1.2e-4)
    assert np.mean(np.abs(x) > 3.0) == pytest.approx(2.0 * stats.norm.sf(3.0), abs=6e-4)
    # neighbouring numbers (the channels of one measurement, consecutive steps) are uncorrelated
    for lag in (1, 2, 12):
        assert abs(np.corrcoef(x[:-lag], x[lag:])[0, 1]) < 4.0 / np.sqrt(n)
    # two seeds give uncorrelated streams
    y = np.asarray(_noise.standard_normal(jnp.uint64(987654322), jnp.arange(n, dtype=jnp.uint64)))
    assert abs(np.corrcoef(x, y)[0, 1]) < 4.0 / np.sqrt(n)


def test_simulated_noise_is_white_with_the_configured_std_and_reproducible(make_scenario):
    sc = make_scenario(
        noise={"q": 0.05, "v": 0.01}, time={"duration": 20.0, "dt": 0.01, "control_period": 0.01, "log_period": 0.01}
    )
    plant = sc.true_plant()
    ctrl = sc.controller(sc.spec.controllers[0])
    batch = sim.simulate_batch(plant, ctrl, sc, [3, 4])
    n_q = batch.signals["meas.q"] - batch.signals["state.q"]
    n_v = batch.signals["meas.v"] - batch.signals["state.v"]
    N = n_q.shape[1]
    assert np.std(n_q) == pytest.approx(0.05, rel=0.05) and np.std(n_v) == pytest.approx(0.01, rel=0.05)
    assert abs(np.corrcoef(n_q[0], n_v[0])[0, 1]) < 4.0 / np.sqrt(N)  # channels independent
    assert abs(np.corrcoef(n_q[0], n_q[1])[0, 1]) < 4.0 / np.sqrt(N)  # seeds independent
    assert abs(np.corrcoef(n_q[0, :-1], n_q[0, 1:])[0, 1]) < 4.0 / np.sqrt(N)  # white in time
    again = sim.simulate(plant, ctrl, sc, 4)
    np.testing.assert_allclose(again.signals["meas.q"], batch.signals["meas.q"][1], rtol=0, atol=1e-12)


def test_standard_normal_is_the_inverse_normal_cdf_of_24_bit_uniforms():
    """n_i = Φ⁻¹(u_i), u_i = (⌊b_i / 2^40⌋ + ½)·2^-24, evaluated in float32: against scipy's
    float64 ``ndtri`` of the same u_i (the stream's bits from the reference implementation)."""
    from scipy.special import ndtri

    seed, n = 2**40 + 99, 50_000
    bits = np.array(_splitmix64_reference(seed, n), dtype=np.uint64)
    u = ((bits >> np.uint64(40)).astype(np.float64) + 0.5) * 2.0**-24
    ref = ndtri(u)
    got = np.asarray(_noise.standard_normal(jnp.uint64(seed), jnp.arange(n, dtype=jnp.uint64)))
    core = np.abs(ref) < 3.0
    assert np.max(np.abs(got - ref)[core] / np.abs(ref[core]).clip(1e-3)) < 1e-6
    assert np.max(np.abs(got - ref)) < 3e-5
    assert np.max(np.abs(got)) <= 5.42  # the 24-bit grid ends at Φ⁻¹(2^-25) = −5.42
