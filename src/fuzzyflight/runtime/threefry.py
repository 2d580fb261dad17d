"""``jax.random``'s key operations for its default Threefry-2x32 keys, written out in
elementwise ``jnp`` operations: same keys and bits (tested), a few fused kernels instead of
rolled loops.

Threefry-2x32 with 20 rounds (Salmon, Moraes, Dror & Shaw, "Parallel random numbers: as easy
as 1, 2, 3", SC 2011) of a key ``(k0, k1)`` at a counter ``(c0, c1)`` (``uint32`` words)::

    ks = (k0, k1, k0 ^ k1 ^ 0x1BD11BDA);  x = (c0 + ks0, c1 + ks1)
    round r = 0..19:  x0 += x1;  x1 = rotl(x1, R[r mod 8]) ^ x0
    after rounds 4s - 1 (s = 1..5):  x0 += ks[s mod 3];  x1 += ks[(s + 1) mod 3] + s

with R = (13, 15, 26, 6, 17, 29, 16, 24). With its default (partitionable) Threefry,
``jax.random`` makes the ``i``-th key of ``split`` and ``fold_in(key, i)`` from the counter
``(0, i)``, and the 64 bits of ``bits(key, (), uint64)`` from ``(0, 0)`` as ``x0 · 2^32 + x1``.

On CPU ``jax.random`` lowers Threefry as a rolled loop of small kernels (a short compile for
large draws), which costs more than the arithmetic where a few numbers are drawn: the key
splits at the start of every closed loop and the ε-greedy draw in every seed-001 control
step. Keys of other generators, and all keys when ``jax_threefry_partitionable`` is off
(``jax.random`` then counts differently), go to ``jax.random``'s own operations (``bits64`` and
``uniform`` then vmap them over the keys, and generators such as ``rbg`` are not
vmap-invariant); legacy ``uint32`` key data is read as a key of the default generator, as
``jax.random`` reads it; the keys returned are typed.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

__all__ = ["threefry2x32", "split", "fold_in", "bits64", "uniform"]

_U32 = jnp.uint32
_R = (13, 15, 26, 6, 17, 29, 16, 24)


def _rotl(v, r: int):
    return (v << _U32(r)) | (v >> _U32(32 - r))


def threefry2x32(k0, k1, c0, c1) -> tuple[jax.Array, jax.Array]:
    """The two output words of Threefry-2x32-20 of the key ``(k0, k1)`` at the counter
    ``(c0, c1)`` (uint32 arrays, broadcast together)."""
    ks = (k0, k1, k0 ^ k1 ^ _U32(0x1BD11BDA))
    x0, x1 = c0 + ks[0], c1 + ks[1]
    for s in range(1, 6):
        for r in range(4):
            x0 = x0 + x1
            x1 = _rotl(x1, _R[(4 * (s - 1) + r) % 8]) ^ x0
        x0 = x0 + ks[s % 3]
        x1 = x1 + ks[(s + 1) % 3] + _U32(s)
    return x0, x1


def _typed(key) -> jax.Array:
    """A typed key array (legacy ``uint32`` key data is wrapped with the default generator)."""
    return key if jnp.issubdtype(key.dtype, jax.dtypes.prng_key) else jax.random.wrap_key_data(key)


def _threefry_key(key) -> bool:
    """A key this module computes like ``jax.random``: Threefry, in its partitionable mode."""
    return str(jax.random.key_impl(key)) == "threefry2x32" and bool(jax.config.jax_threefry_partitionable)  # type: ignore[attr-defined]


def _words(key):
    d = jax.random.key_data(key)
    return d[..., 0], d[..., 1]


def _at(key, counter) -> jax.Array:
    """The keys made from the counters ``(0, counter)`` of a single ``key``."""
    k0, k1 = _words(key)
    x0, x1 = threefry2x32(k0, k1, jnp.zeros_like(counter), counter)
    return jax.random.wrap_key_data(jnp.stack([x0, x1], axis=-1))


def split(key: jax.Array, shape: int | tuple[int, ...] = 2) -> jax.Array:
    """``jax.random.split(key, shape)`` of a single key."""
    shape = (shape,) if isinstance(shape, int) else tuple(shape)
    key = _typed(key)
    if not _threefry_key(key) or math.prod(shape) >= 2**32:
        return jax.random.split(key, shape)
    return _at(key, jnp.arange(math.prod(shape), dtype=_U32).reshape(shape))


def fold_in(key: jax.Array, data) -> jax.Array:
    """``jax.random.fold_in(key, data)`` of a single key and a scalar ``data`` (below 2^32)."""
    key = _typed(key)
    if not _threefry_key(key):
        return jax.random.fold_in(key, data)
    return _at(key, jnp.asarray(data).astype(_U32))


def bits64(key: jax.Array) -> jax.Array:
    """``jax.random.bits(k, (), uint64)`` of every key ``k`` of the key array ``key``."""
    key = _typed(key)
    if not _threefry_key(key):
        flat = jax.vmap(lambda k: jax.random.bits(k, (), jnp.uint64))(key.reshape(-1))
        return flat.reshape(key.shape)
    k0, k1 = _words(key)
    x0, x1 = threefry2x32(k0, k1, _U32(0), _U32(0))
    return (x0.astype(jnp.uint64) << jnp.uint64(32)) | x1.astype(jnp.uint64)


def uniform(key: jax.Array) -> jax.Array:
    """``jax.random.uniform(k)`` (float64 on [0, 1)) of every key ``k`` of the key array ``key``:
    the 52 high bits of :func:`bits64` as the mantissa of a number in [1, 2), minus 1."""
    one = jnp.asarray(1.0, jnp.float64).view(jnp.uint64)
    return jax.lax.bitcast_convert_type((bits64(key) >> jnp.uint64(12)) | one, jnp.float64) - 1.0
