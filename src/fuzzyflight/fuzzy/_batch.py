"""Batched Mamdani evaluation in a matmul-friendly layout (for large batches of inputs).

:func:`evaluate` vmaps the per-point evaluator.  For the MATLAB ``discrete`` convention with max
aggregation this module uses a formulation that XLA compiles to fused elementwise loops and dot
products, with the batch as the contiguous (vectorized) axis:

1. fuzzify every input term on the whole batch: μ_j (T_j, B);
2. clause values of all rules by a one-hot matmul: c_j = S_jᵀ μ_j (R, B) (no gathers), with NOT
   and "don't care" as constant affine maps;
3. firing w = weight · t-norm_j c_j (R, B), per-term activation h_t = max_{r→t} w_r (T, B) via a
   constant 0/1 mask;
4. aggregate μ(y_n) = max_t imp(h_t, M_tn) on (N, B) with the output MF samples M (T, N)
   precomputed once, and the centroid as one (2, N)·(N, B) product: [Σ y μ; Σ μ].

Other conventions and methods fall back to :func:`evaluate`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ._defuzz import empty_value
from ._mamdani import MamdaniSystem, evaluate
from ._system import clause_matrices, s_norm, t_norm

Array = jax.Array


def _fast_ok(s) -> bool:
    return (isinstance(s, MamdaniSystem) and s.convention == "discrete" and s.agg_method == "max"
            and s.defuzz_method == "centroid" and all(c >= 0 for r in s.rules for c in r.consequent))


@jax.jit
def _fast(s: MamdaniSystem, X: Array) -> Array:
    # X: (B, n_in)  ->  (B, n_out)
    sel, off, sgn = clause_matrices(s.rules, s.inputs)
    XT = X.T
    acc = None
    for j, v in enumerate(s.inputs):
        xj = jnp.clip(XT[j], v.range[0], v.range[1]) if s.clip_inputs else XT[j]
        mu = jnp.stack([mf(xj) for mf in v.terms])  # (T_j, B)
        c = off[j][:, None] + sgn[j][:, None] * (jnp.asarray(sel[j].T) @ mu)  # (R, B)
        if acc is None:
            acc = c
        else:
            conn_and = np.array([r.connective == "and" for r in s.rules])
            if conn_and.all():
                acc = t_norm(s.and_method, acc, c)
            elif not conn_and.any():
                acc = s_norm(s.or_method, acc, c)
            else:
                acc = jnp.where(conn_and[:, None], t_norm(s.and_method, acc, c), s_norm(s.or_method, acc, c))
    w = acc * s.weights[:, None]  # (R, B)
    outs = []
    for o, var in enumerate(s.outputs):
        lo, hi = var.range[0], var.range[1]
        T = len(var.terms)
        mask = np.zeros((T, len(s.rules)), dtype=bool)
        for r, rule in enumerate(s.rules):
            if rule.consequent[o]:
                mask[rule.consequent[o] - 1, r] = True
        used = np.flatnonzero(mask.any(axis=1))
        if used.size == 0:
            outs.append(jnp.full((X.shape[0],), empty_value(s.empty, lo, hi)))
            continue
        rows = [[w[r] for r in np.flatnonzero(mask[t])] for t in used]  # static slices, no gather
        h = [_reduce_max(rs) for rs in rows]
        y = var.universe(s.n_points)
        M = jnp.stack([var.terms[t](y) for t in used])  # (T', N)
        agg = None
        for t in range(len(h)):  # fused elementwise chain over the (B, N) tile
            it = jnp.minimum(h[t][:, None], M[t][None, :]) if s.imp_method == "min" else h[t][:, None] * M[t][None, :]
            agg = it if agg is None else jnp.maximum(agg, it)
        num = jnp.sum(agg * y[None, :], axis=1)  # reduce fusions: the (B, N) aggregate is never stored
        den = jnp.sum(agg, axis=1)
        ok = den > 0
        outs.append(jnp.where(ok, num / jnp.where(ok, den, 1.0), empty_value(s.empty, lo, hi)))
    return jnp.stack(outs, axis=-1)


def _reduce_max(rows):
    out = rows[0]
    for r in rows[1:]:
        out = jnp.maximum(out, r)
    return out


def evaluate_batch(s, X) -> Array:
    """Evaluate a system on a batch of inputs ``X`` (B, n_in) (or (B,) for one input) → (B, n_out).

    Same results as :func:`evaluate` (to rounding).  An alternative formulation kept for
    comparison: on the 2-core CPU it was measured *slower* than :func:`evaluate` (see
    ``docs/parts/performance-fuzzy.md``), so :func:`evaluate` remains the recommended path.
    """
    X = jnp.asarray(X, dtype=float)
    if X.ndim == 1 and len(s.inputs) == 1:
        X = X[:, None]
    if not _fast_ok(s) or X.ndim != 2:
        return evaluate(s, X)
    if X.shape[-1] != len(s.inputs):
        return evaluate(s, X)  # raises the shape error
    return _fast(s, X)
