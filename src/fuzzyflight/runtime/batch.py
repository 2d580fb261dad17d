"""Running a batched program in chunks, sharded over the local devices."""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["BatchedLeaves", "run_in_chunks", "concat", "pad"]


@dataclasses.dataclass(frozen=True)
class BatchedLeaves:
    """Which leaves of a pytree argument carry the batch axis (``mask``, in the order of
    ``jax.tree.leaves``); the others are shared by every run and stay unbatched, so ``vmap``
    computes what depends only on them once per batch instead of once per run. Hashable: a key of
    the compiled programs."""

    treedef: Any
    mask: tuple[bool, ...]

    @classmethod
    def of(cls, base, edited) -> "BatchedLeaves":
        """The leaves of ``edited`` that are not those of ``base`` (the same objects)."""
        old, (new, treedef) = jax.tree.leaves(base), jax.tree.flatten(edited)
        return cls(treedef, tuple(n is not o for n, o in zip(new, old)))

    def in_axes(self):
        """The ``vmap`` axes: 0 at the batched leaves, None at the shared ones."""
        return jax.tree.unflatten(self.treedef, [0 if m else None for m in self.mask])

    def map(self, f, tree):
        leaves = jax.tree.leaves(tree)
        return jax.tree.unflatten(self.treedef, [f(a) if m else a for a, m in zip(leaves, self.mask)])


Batched = bool | BatchedLeaves


def _map(f, arg, batched: Batched):
    """``f`` applied to the batched leaves of ``arg`` (all of them for ``True``)."""
    if isinstance(batched, BatchedLeaves):
        return batched.map(f, arg)
    return jax.tree.map(f, arg) if batched else arg


def run_in_chunks(fn, args: tuple, batched: tuple[Batched, ...], B: int, chunk: int) -> list[dict]:
    """Run ``fn`` on consecutive chunks of ``chunk`` runs (the last one padded, so ``fn`` is
    compiled once) and bring each chunk's outputs to the host before the next starts."""
    out = []
    for i in range(0, B, chunk):
        n = min(chunk, B - i)
        part = tuple(_map(lambda a: pad(a[i : i + n], chunk), a, b) for a, b in zip(args, batched))
        res = jax.device_get(fn(*_shard(part, batched, chunk)))
        out.append(jax.tree.map(lambda a: a[:n], res))
    return out


def concat(parts: list[dict]) -> dict:
    return parts[0] if len(parts) == 1 else jax.tree.map(lambda *xs: np.concatenate(xs), *parts)


def pad(a, size: int):
    """``a`` with its last row repeated up to ``size`` rows."""
    k = a.shape[0]
    return a if k == size else jnp.concatenate([a, jnp.repeat(a[-1:], size - k, axis=0)])


def _shard(args: tuple, batched: tuple[Batched, ...], B: int) -> tuple:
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

    return tuple(_map(place, a, b) for a, b in zip(args, batched))
