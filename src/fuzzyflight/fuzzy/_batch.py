"""Batched Mamdani evaluation with the batch on the vectorized axis (for large batches of inputs).

For the ``discrete`` convention with the ``centroid`` defuzzifier (MATLAB Σyμ/Σμ; any AND/OR,
implication, aggregation, NOT in antecedents or consequents) :func:`evaluate_batch` never forms
the (B, N) aggregate.  Every quantity is a length-B vector (one lane per input):

1. fuzzify the used input terms and combine the clauses into firing strengths w_r (B,);
2. one activation level per implied piece, h_p (B,) (with max aggregation the rules sharing a
   consequent term merge into one piece, as in :func:`evaluate`);
3. walk the N output points in blocks of ``_POINTS`` with ``lax.scan``; inside a block the points
   are unrolled, so μ(y_j) = agg_p imp(h_p, M_pj) and the running sums Σ y_j μ_j, Σ μ_j are one
   fused elementwise loop over the batch, with the output MF samples M (P, N) as scalars;
4. the batch is processed in chunks of ``_CHUNK`` inputs (``lax.map``) so that the per-block
   vectors stay in cache.

Other conventions and defuzzifiers fall back to :func:`evaluate`.  Results agree with
:func:`evaluate` to rounding (the sums are accumulated in a different order).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ._defuzz import empty_value
from ._mamdani import MamdaniSystem
from ._system import evaluate, s_norm, t_norm

Array = jax.Array

_POINTS = 16  # output points unrolled per scan step
_CHUNK = 4096  # inputs per lax.map step


def _fast_ok(s) -> bool:
    return isinstance(s, MamdaniSystem) and s.convention == "discrete" and s.defuzz_method == "centroid"


def _firing(s: MamdaniSystem, XT: Array) -> list[Array]:
    """Weighted firing strength of every rule, each of shape (B,)."""
    mu: dict[tuple[int, int], Array] = {}

    def clause(j, a):
        k = (j, abs(a) - 1)
        if k not in mu:
            v = s.inputs[j]
            xj = jnp.clip(XT[j], v.range[0], v.range[1]) if s.clip_inputs else XT[j]
            mu[k] = v.terms[k[1]](xj)
        return 1.0 - mu[k] if a < 0 else mu[k]

    out = []
    for r, rule in enumerate(s.rules):
        acc = None
        for j, a in enumerate(rule.antecedent):
            if a == 0:
                continue
            c = clause(j, a)
            if acc is None:
                acc = c
            else:
                acc = t_norm(s.and_method, acc, c) if rule.connective == "and" else s_norm(s.or_method, acc, c)
        out.append(acc * s.weights[r])
    return out


def _pieces(s: MamdaniSystem, o: int, w: list[Array]) -> tuple[list[Array], list[int]]:
    """Activation levels (B,) and signed consequent terms of the implied pieces of output ``o``."""
    if s.agg_method != "max":
        idx = [r for r, rule in enumerate(s.rules) if rule.consequent[o] != 0]
        return [w[r] for r in idx], [s.rules[r].consequent[o] for r in idx]
    groups: dict[int, list[int]] = {}
    for r, rule in enumerate(s.rules):
        if rule.consequent[o] != 0:
            groups.setdefault(rule.consequent[o], []).append(r)
    keys = sorted(groups)
    levels = []
    for k in keys:
        h = w[groups[k][0]]
        for r in groups[k][1:]:
            h = jnp.maximum(h, w[r])
        levels.append(h)
    return levels, keys


def _centroid(s: MamdaniSystem, levels: list[Array], M: Array, y: Array) -> tuple[Array, Array]:
    """Σ_j y_j μ_j and Σ_j μ_j with μ_j = agg_p imp(h_p, M_pj); M (P, N) zero-padded to full blocks."""
    P, N = M.shape
    K = N // _POINTS
    Mb = M.reshape(P, K, _POINTS).transpose(1, 0, 2)  # (K, P, _POINTS)
    yb = y.reshape(K, _POINTS)

    def step(carry, blk):
        num, den = carry
        m, yk = blk
        for j in range(_POINTS):
            imp = [jnp.minimum(h, m[p, j]) if s.imp_method == "min" else h * m[p, j] for p, h in enumerate(levels)]
            if s.agg_method == "max":
                mu = imp[0]
                for v in imp[1:]:
                    mu = jnp.maximum(mu, v)
            elif s.agg_method == "sum":
                mu = imp[0]
                for v in imp[1:]:
                    mu = mu + v
            else:  # probor: 1 − Π(1 − imp), as in evaluate
                q = 1.0 - imp[0]
                for v in imp[1:]:
                    q = q * (1.0 - v)
                mu = 1.0 - q
            num = num + yk[j] * mu
            den = den + mu
        return (num, den), None

    zero = jnp.zeros_like(levels[0])
    (num, den), _ = jax.lax.scan(step, (zero, zero), (Mb, yb))
    return num, den


def _chunk(s: MamdaniSystem, X: Array) -> Array:
    # X: (C, n_in)  ->  (C, n_out)
    w = _firing(s, X.T)
    outs = []
    for o, var in enumerate(s.outputs):
        lo, hi = var.range[0], var.range[1]
        empty = empty_value(s.empty, lo, hi)
        levels, keys = _pieces(s, o, w)
        if not keys:  # no rule concludes on this output
            outs.append(jnp.full(X.shape[:1], empty, dtype=float))
            continue
        y = var.universe(s.n_points)
        rows = jnp.stack([var.terms[abs(k) - 1](y) for k in keys])
        neg = jnp.asarray([k < 0 for k in keys])[:, None]
        M = jnp.where(neg, 1.0 - rows, rows)
        pad = -s.n_points % _POINTS  # padded points have μ = 0 and y = 0 for every imp/agg method
        num, den = _centroid(s, levels, jnp.pad(M, ((0, 0), (0, pad))), jnp.pad(y, (0, pad)))
        ok = den > 0
        outs.append(jnp.where(ok, num / jnp.where(ok, den, 1.0), empty))
    return jnp.stack(outs, axis=-1)


@jax.jit
def _fast(s: MamdaniSystem, X: Array) -> Array:
    B = X.shape[0]
    if B <= _CHUNK:
        return _chunk(s, X)
    n = -(-B // _CHUNK)
    Xc = jnp.pad(X, ((0, n * _CHUNK - B), (0, 0)), mode="edge").reshape(n, _CHUNK, X.shape[1])
    out = jax.lax.map(lambda x: _chunk(s, x), Xc)
    return out.reshape(n * _CHUNK, -1)[:B]


def evaluate_batch(s, X) -> Array:
    """Evaluate a system on a batch of inputs ``X`` (B, n_in) (or (B,) for one input) → (B, n_out).

    Same results as :func:`evaluate` (to rounding, ≤ 1e-12 in the tests).  For the ``discrete``
    convention with the centroid defuzzifier it uses the batch-vectorized formulation of this
    module (faster than :func:`evaluate` on large batches, see ``docs/performance.md``); other
    systems are passed to :func:`evaluate`.
    """
    X = jnp.asarray(X, dtype=float)
    if X.ndim == 1 and len(s.inputs) == 1:
        X = X[:, None]
    if not _fast_ok(s) or X.ndim != 2 or X.shape[-1] != len(s.inputs) or X.shape[0] == 0:
        return evaluate(s, X)  # (also raises the shape error)
    return _fast(s, X)
