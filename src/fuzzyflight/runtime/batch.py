"""Running a batched program in chunks, sharded over the local devices."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["run_in_chunks", "concat", "pad"]


def run_in_chunks(fn, args: tuple, batched: tuple[bool, ...], B: int, chunk: int) -> list[dict]:
    """Run ``fn`` on consecutive chunks of ``chunk`` runs (the last one padded, so ``fn`` is
    compiled once) and bring each chunk's outputs to the host before the next starts."""
    out = []
    for i in range(0, B, chunk):
        n = min(chunk, B - i)
        part = tuple(jax.tree.map(lambda a: pad(a[i : i + n], chunk), a) if b else a for a, b in zip(args, batched))
        res = jax.device_get(fn(*_shard(part, batched, chunk)))
        out.append(jax.tree.map(lambda a: a[:n], res))
    return out


def concat(parts: list[dict]) -> dict:
    return parts[0] if len(parts) == 1 else jax.tree.map(lambda *xs: np.concatenate(xs), *parts)


def pad(a, size: int):
    """``a`` with its last row repeated up to ``size`` rows."""
    k = a.shape[0]
    return a if k == size else jnp.concatenate([a, jnp.repeat(a[-1:], size - k, axis=0)])


def _shard(args: tuple, batched: tuple[bool, ...], B: int) -> tuple:
    """Split the batch axis over the local devices (several XLA host devices on CPU after
    :func:`fuzzyflight.configure`); the batch is padded with copies of its last run to a multiple
    of the device count (the caller drops the padding from the results)."""
    devices = jax.local_devices()[:B]  # never more devices than runs
    n = len(devices)
    if n == 1:
        return args
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    extra = (-B) % n
    sharding = NamedSharding(Mesh(np.array(devices), ("batch",)), PartitionSpec("batch"))

    def place(a):
        return jax.device_put(pad(a, B + extra), sharding)

    return tuple(jax.tree.map(place, a) if b else a for a, b in zip(args, batched))
