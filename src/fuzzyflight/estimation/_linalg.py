"""Guarded factorisations shared by the estimators."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def symmetrise(P: jax.Array) -> jax.Array:
    """(P + Pᵀ)/2."""
    return 0.5 * (P + P.T)


def eig_clamp(P: jax.Array, rel_floor: float, abs_floor: float) -> jax.Array:
    """Nearest-in-spectrum PD matrix: eigenvalues clamped at
    ``max(abs_floor, rel_floor * max|eig|)``."""
    w, V = jnp.linalg.eigh(symmetrise(P))
    w = jnp.where(jnp.isfinite(w), w, 0.0)
    floor = jnp.maximum(abs_floor, rel_floor * jnp.max(jnp.abs(w)))
    w = jnp.maximum(w, floor)
    return symmetrise((V * w) @ V.T)


def guarded_cholesky(P: jax.Array, rel_floor: float, abs_floor: float) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Lower Cholesky factor of ``P`` with a jitter fallback.

    Returns ``(P_used, L, fired)``. If the plain factorisation fails (a pivot not above
    ``max(abs_floor, rel_floor·max|P_ii|)``), ``P`` is replaced by ``P + δI`` with the
    Gershgorin shift ``δ = max(0, maxᵢ(Σ_{j≠i}|P_ij| − P_ii)) + floor``, which makes it
    strictly diagonally dominant and hence positive definite, and factored again;
    ``fired`` (bool) says so. No eigendecomposition is involved: under ``vmap`` both
    branches run, and a batched 6×6 ``eigh`` costs ≈6.7 µs per matrix on CPU against
    ≈0.5 µs for a Cholesky (measured), which made an eigenvalue-clamp fallback dominate.
    """
    P = symmetrise(P)
    n = P.shape[0]
    floor = jnp.maximum(abs_floor, rel_floor * jnp.max(jnp.abs(jnp.diagonal(P))))
    L = jnp.linalg.cholesky(P)
    d = jnp.diagonal(L)
    ok = jnp.all(jnp.isfinite(L)) & jnp.all(d * d > floor)
    off = jnp.sum(jnp.abs(P), axis=1) - jnp.abs(jnp.diagonal(P))
    delta = jnp.maximum(0.0, jnp.max(off - jnp.diagonal(P))) + 10.0 * floor
    Pj = P + delta * jnp.eye(n)
    Lj = jnp.linalg.cholesky(Pj)
    P_used = jnp.where(ok, P, Pj)
    L_used = jnp.where(ok, L, Lj)
    return P_used, L_used, ~ok
