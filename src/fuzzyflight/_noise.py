"""White Gaussian measurement noise from a counter-based generator (random access, no state).

The ``i``-th number of a run is element ``i`` of the SplitMix64 stream of the run's 64-bit noise
seed ``s`` (Steele, Lea & Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014)::

    z_i  = s + (i + 1) · 0x9E3779B97F4A7C15            (mod 2^64)
    b_i  = mix64(z_i)                                    (two xor-shift-multiply rounds)
    u_i  = (⌊b_i / 2^11⌋ + 1/2) · 2^-53                  ∈ (0, 1), 53 random bits
    n_i  = √2 · erf⁻¹(2 u_i − 1)                         ~ N(0, 1)

with ``i = k · n_y + j`` for output ``j`` at control step ``k``. Each number is a pure function
of ``(s, i)``, so the noise does not depend on how runs are batched or chunked. The simulator
draws the numbers of a chunk of control steps in one call (``fuzzyflight.sim``); ``jax.random``'s
Threefry cost 1.7–2.7× more per number on CPU and added 3–4 s of XLA compile time to every closed
loop (see docs/performance.md, measurement noise). ``s`` itself comes from the run's
``jax.random`` key, so seeds keep their meaning.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from fuzzyflight import _threefry

__all__ = ["noise_seed", "splitmix64", "standard_normal"]

_U = jnp.uint64
_GAMMA = 0x9E3779B97F4A7C15
_M1 = 0xBF58476D1CE4E5B9
_M2 = 0x94D049BB133111EB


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
    u = ((splitmix64(seed, index) >> _U(11)).astype(jnp.float64) + 0.5) * 2.0 ** -53
    return jnp.sqrt(2.0) * jax.lax.erf_inv(2.0 * u - 1.0)
