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
    """Lower Cholesky factor of ``P`` with a fallback.

    Returns ``(P_used, L, fired)``: if the plain factorisation fails (JAX gives
    NaN) or has a pivot below the floor, ``P`` is replaced by :func:`eig_clamp`
    of itself and factored again; ``fired`` (bool) says so.
    """
    P = symmetrise(P)
    L = jnp.linalg.cholesky(P)
    d = jnp.diagonal(L)
    floor = jnp.maximum(abs_floor, rel_floor * jnp.max(jnp.abs(jnp.diagonal(P))))
    ok = jnp.all(jnp.isfinite(L)) & jnp.all(d * d > floor)

    def fallback(_):
        Pc = eig_clamp(P, rel_floor, abs_floor)
        Lc = jnp.linalg.cholesky(Pc)
        # a clamped matrix can only fail through round-off: add diagonal jitter
        Lj = jnp.linalg.cholesky(Pc + jnp.eye(P.shape[0]) * 10 * jnp.maximum(abs_floor, rel_floor * jnp.max(jnp.abs(jnp.diagonal(Pc)))))
        Lc = jnp.where(jnp.all(jnp.isfinite(Lc)), Lc, Lj)
        return Pc, Lc

    P_used, L_used = jax.lax.cond(ok, lambda _: (P, L), fallback, None)
    return P_used, L_used, ~ok
