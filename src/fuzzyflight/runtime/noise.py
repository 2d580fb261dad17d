"""White Gaussian measurement noise from a counter-based generator (random access, no state).

The ``i``-th number of a run is element ``i`` of the SplitMix64 stream of the run's 64-bit noise
seed ``s`` (Steele, Lea & Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014)::

    z_i  = s + (i + 1) · 0x9E3779B97F4A7C15            (mod 2^64)
    b_i  = mix64(z_i)                                    (two xor-shift-multiply rounds)
    v_i  = 2 ⌊b_i / 2^40⌋ + 1 − 2^24                     odd integer in (−2^24, 2^24), 24 random bits
    n_i  = √2 · erf⁻¹(v_i · 2^-24)                       ~ N(0, 1), in float32, returned as float64

with ``i = k · n_y + j`` for output ``j`` at control step ``k``; ``v_i · 2^-24 = 2 u_i − 1`` for
``u_i = (⌊b_i / 2^40⌋ + 1/2) · 2^-24``, exact in float32. The inverse is evaluated in single
precision: within 8e-7 relative of Φ⁻¹(u_i) for |n_i| < 3 and 6e-6 in the tails, which end at
|n_i| = 5.42 (P = 6e-8). XLA:CPU vectorises the float32 ``erf⁻¹`` and its ``log`` but calls libm
once per float64 number, hence single precision. Each number is a pure function of ``(s, i)``,
so the noise does not depend on how runs are batched or chunked; it is cheaper per number than
``jax.random``'s Threefry normals on CPU and a much smaller program (docs/performance.md).
``s`` itself comes from the run's
``jax.random`` key, so seeds keep their meaning.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from fuzzyflight.runtime import threefry as _threefry

__all__ = ["noise_seed", "splitmix64", "standard_normal"]

_U = jnp.uint64
_GAMMA = 0x9E3779B97F4A7C15
_M1 = 0xBF58476D1CE4E5B9
_M2 = 0x94D049BB133111EB
_SQRT2 = 1.4142135623730951


def noise_seed(key: jax.Array) -> jax.Array:
    """The 64-bit noise seed ``s`` of a run: ``jax.random.bits(key, (), uint64)``."""
    return _threefry.bits64(key)


def splitmix64(seed: jax.Array, index: jax.Array) -> jax.Array:
    """Element ``index`` (0-based, ``uint64``) of the SplitMix64 stream of ``seed``."""
    z = jnp.asarray(seed, _U) + (jnp.asarray(index, _U) + _U(1)) * _U(_GAMMA)
    z = (z ^ (z >> _U(30))) * _U(_M1)
    z = (z ^ (z >> _U(27))) * _U(_M2)
    return z ^ (z >> _U(31))


def standard_normal(seed: jax.Array, index: jax.Array) -> jax.Array:
    """Standard normal numbers ``n_index`` of the stream of ``seed`` (float64, shape of ``index``)."""
    v = (splitmix64(seed, index) >> _U(40)).astype(jnp.int32) * 2 + (1 - 2**24)
    x = v.astype(jnp.float32) * jnp.float32(2.0**-24)  # 2u − 1, exact
    return (jnp.float32(_SQRT2) * jax.lax.erf_inv(x)).astype(jnp.float64)
