"""Guarded factorisations and small fixed-size linear algebra shared by the estimators.

The small-matrix routines (``chol_unrolled``, ``chol_solve``, ``forward_subst``, ``mm``,
``mmt``) are written as unrolled elementwise formulas over the matrix entries: each entry
``P[..., i, j]`` is an array of the leading (batch) shape, so one implementation serves a
single filter, a ``vmap``-ed batch and an explicitly batched array. On XLA CPU the batched
LAPACK calls (``potrf``, ``trsm``) and small batched ``dot``s run one matrix at a time,
whereas these formulas fuse into a few elementwise loops over the batch (measured:
docs/performance.md). They are meant for n ≲ 12 (the unrolled code grows as n³).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def symmetrise(P: jax.Array) -> jax.Array:
    """(P + Pᵀ)/2 over the last two axes."""
    return 0.5 * (P + jnp.swapaxes(P, -1, -2))


def mm(A: jax.Array, B: jax.Array) -> jax.Array:
    """A @ B over the last two axes as a broadcast product and a reduction (no ``dot``)."""
    return jnp.sum(A[..., :, :, None] * B[..., None, :, :], axis=-2)


def mmt(A: jax.Array, B: jax.Array) -> jax.Array:
    """A @ Bᵀ over the last two axes (no ``dot``)."""
    return jnp.sum(A[..., :, None, :] * B[..., None, :, :], axis=-1)


def mv(A: jax.Array, x: jax.Array) -> jax.Array:
    """A @ x, A (..., m, n), x (..., n) (no ``dot``)."""
    return jnp.sum(A * x[..., None, :], axis=-1)


def _stack(rows) -> jax.Array:
    return jnp.stack([jnp.stack(r, axis=-1) for r in rows], axis=-2)


def chol_unrolled(P: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Lower Cholesky factor of ``P`` (..., n, n) by the column algorithm, unrolled.

    Only the lower triangle of ``P`` is read. Returns ``(L, pivots)``, ``pivots`` (..., n)
    being the values whose square roots form the diagonal (``L_jj² = pivot_j``); a pivot
    ≤ 0 gives a NaN diagonal (no exception), so callers test the pivots.
    """
    n = P.shape[-1]
    a = [[P[..., i, j] for j in range(n)] for i in range(n)]
    zero = jnp.zeros_like(a[0][0])
    L = [[zero] * n for _ in range(n)]
    piv = []
    for j in range(n):
        s = a[j][j]
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        piv.append(s)
        d = jnp.sqrt(s)
        L[j][j] = d
        for i in range(j + 1, n):
            t = a[i][j]
            for k in range(j):
                t = t - L[i][k] * L[j][k]
            L[i][j] = t / d
    return _stack(L), jnp.stack(piv, axis=-1)


def forward_subst(L: jax.Array, b: jax.Array) -> jax.Array:
    """Solve L w = b for lower-triangular L (..., m, m); b (..., m, k) or (..., m) (unrolled)."""
    vec = b.ndim == L.ndim - 1
    if vec:
        b = b[..., None]
    m = L.shape[-1]
    w = []
    for i in range(m):
        t = b[..., i, :]
        for k in range(i):
            t = t - L[..., i, k, None] * w[k]
        w.append(t / L[..., i, i, None])
    w = jnp.stack(w, axis=-2)
    return w[..., 0] if vec else w


def back_subst_t(L: jax.Array, w: jax.Array) -> jax.Array:
    """Solve Lᵀ x = w for lower-triangular L (..., m, m); w (..., m, k) (unrolled)."""
    m = L.shape[-1]
    x = [None] * m
    for i in reversed(range(m)):
        t = w[..., i, :]
        for k in range(i + 1, m):
            t = t - L[..., k, i, None] * x[k]
        x[i] = t / L[..., i, i, None]
    return jnp.stack(x, axis=-2)


def chol_solve(L: jax.Array, b: jax.Array) -> jax.Array:
    """Solve (L Lᵀ) x = b, b (..., m, k), by forward and back substitution (unrolled)."""
    return back_subst_t(L, forward_subst(L, b))


def eig_clamp(P: jax.Array, rel_floor: float, abs_floor: float) -> jax.Array:
    """Nearest-in-spectrum PD matrix: eigenvalues clamped at
    ``max(abs_floor, rel_floor * max|eig|)``."""
    w, V = jnp.linalg.eigh(symmetrise(P))
    w = jnp.where(jnp.isfinite(w), w, 0.0)
    floor = jnp.maximum(abs_floor, rel_floor * jnp.max(jnp.abs(w), axis=-1, keepdims=True))
    w = jnp.maximum(w, floor)
    return symmetrise(mmt(V * w[..., None, :], V))


FACTORS = ("unrolled", "lapack")


def _cholesky(P: jax.Array, factor: str) -> tuple[jax.Array, jax.Array]:
    """(L, pivots) by :func:`chol_unrolled` or by LAPACK (``potrf``; pivots = diag(L)²,
    NaN when the factorisation fails)."""
    if factor == "unrolled":
        return chol_unrolled(P)
    L = jnp.linalg.cholesky(P)
    d = jnp.diagonal(L, axis1=-2, axis2=-1)
    return L, d * d


def guarded_cholesky(
    P: jax.Array, rel_floor: float, abs_floor: float, factor: str = "unrolled"
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Lower Cholesky factor of ``P`` (..., n, n) with a jitter fallback.

    Returns ``(P_used, L, fired)``. If the plain factorisation fails (a pivot not above
    ``max(abs_floor, rel_floor·max|P_ii|)``, or a non-finite factor), ``P`` is replaced by
    ``P + δI`` with the Gershgorin shift ``δ = max(0, maxᵢ(Σ_{j≠i}|P_ij| − P_ii)) + 10·floor``,
    which makes it strictly diagonally dominant and hence positive definite, and factored
    again; ``fired`` (bool, leading shape) says so. For one matrix the fallback is a
    ``lax.cond`` branch (run only when needed); under ``vmap`` both factorisations run. No
    eigendecomposition: a batched 6×6 ``eigh`` is far slower on CPU.

    ``factor`` (static) chooses the factorisation: ``"unrolled"`` (:func:`chol_unrolled`,
    elementwise formulas: fastest for large ``vmap`` batches on CPU, ≈ 50 small kernels for
    a guarded 6×6) or ``"lapack"`` (one ``potrf`` call per factorisation: fewer kernels,
    faster to compile and for a single filter; batched, LAPACK runs one matrix at a time).
    Both test the same pivots L_jj².
    """
    P = symmetrise(P)
    n = P.shape[-1]
    diag = jnp.diagonal(P, axis1=-2, axis2=-1)
    floor = jnp.maximum(abs_floor, rel_floor * jnp.max(jnp.abs(diag), axis=-1))
    L, piv = _cholesky(P, factor)
    ok = jnp.all(jnp.isfinite(L), axis=(-2, -1)) & jnp.all(piv > floor[..., None], axis=-1)

    def jittered():
        off = jnp.sum(jnp.abs(P), axis=-1) - jnp.abs(diag)
        delta = jnp.maximum(0.0, jnp.max(off - diag, axis=-1)) + 10.0 * floor
        Pj = P + delta[..., None, None] * jnp.eye(n)
        Lj, _ = _cholesky(Pj, factor)
        return jnp.where(ok[..., None, None], P, Pj), jnp.where(ok[..., None, None], L, Lj)

    if ok.ndim == 0:  # one matrix: the fallback runs only when needed (under vmap a cond is a select anyway)
        P_used, L_used = jax.lax.cond(ok, lambda: (P, L), jittered)
    else:
        P_used, L_used = jittered()
    return P_used, L_used, ~ok
