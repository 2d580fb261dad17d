"""Defuzzification of an aggregated output set on a discretized universe.

Three integration conventions are offered (see ``docs/fuzzy.md``):

``"discrete"`` (default, MATLAB ``evalfis``)
    Σ yₖ μₖ / Σ μₖ over the N universe points (N = 101 by default).
``"skfuzzy"``
    scikit-fuzzy 0.5.0 ``CrispValueCalculator.find_memberships`` + ``defuzz``: the universe is
    augmented with the points where each term's sampled MF crosses its activation (cut) level,
    and the centroid of the piecewise-linear interpolant through those points is exact
    (trapezoids; ``skfuzzy/defuzzify/defuzz.py::centroid``).
``"exact"``
    Exact centroid of the aggregate of the piecewise-linear interpolants of the sampled MFs:
    additionally inserts the intersections between different clipped terms, so for MFs that are
    piecewise linear with corners on the universe (trimf/trapmf) it is the exact continuous
    centroid.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

Array = jax.Array

CONVENTIONS = ("discrete", "skfuzzy", "exact")
DEFUZZ_METHODS = ("centroid", "bisector", "mom", "som", "lom")
EMPTY_POLICIES = ("midpoint", "nan", "zero", "lower", "upper")


def _safe_div(num, den):
    ok = den != 0
    return jnp.where(ok, num / jnp.where(ok, den, 1.0), 0.0)


def empty_value(policy: str, lo, hi):
    """Output used when the aggregate is empty (total membership 0)."""
    return {"midpoint": 0.5 * (lo + hi), "nan": jnp.nan, "zero": 0.0, "lower": lo, "upper": hi}[policy]


def _maxima(points, mu, method, tol=1e-12, unique=False):
    m = jnp.max(mu)
    at = mu >= m - tol * jnp.maximum(m, 1.0)
    if unique:  # sorted points with duplicates: count each location once (np.union1d in skfuzzy)
        at = at & jnp.concatenate([jnp.array([True]), points[1:] != points[:-1]])
    if method == "mom":
        return jnp.sum(jnp.where(at, points, 0.0)) / jnp.sum(at)
    if method == "som":
        return jnp.min(jnp.where(at, points, jnp.inf))
    return jnp.max(jnp.where(at, points, -jnp.inf))


def defuzz_discrete(y: Array, mu: Array, method: str) -> tuple[Array, Array]:
    """Defuzzify samples ``mu`` at points ``y`` (MATLAB discrete sums). Returns (value, total)."""
    total = jnp.sum(mu)
    if method == "centroid":
        val = _safe_div(jnp.dot(y, mu), total)
    elif method == "bisector":
        c = jnp.cumsum(mu)
        k = jnp.argmax(c >= 0.5 * total)
        val = y[k]
    else:
        val = _maxima(y, mu, method)
    return val, total


def piecewise_points(y: Array, samples: Array, levels: Array, imp: str, agg: str, convention: str):
    """Evaluation points and aggregate values for the piecewise-linear conventions.

    Parameters
    ----------
    y
        Universe, shape (N,).
    samples
        Output MF samples of each implied piece, shape (P, N).
    levels
        Activation level of each piece, shape (P,).
    imp, agg
        Implication (``min``/``prod``) and aggregation (``max``/``sum``).
    convention
        ``"skfuzzy"`` (own cut crossings) or ``"exact"`` (also piece intersections).

    Returns
    -------
    x, mu
        Arrays of shape (N−1, K): sorted points inside each universe segment and the
        aggregate there (the aggregate is linear between consecutive points).
    """
    m0, m1 = samples[:, :-1], samples[:, 1:]  # (P, S)
    d = m1 - m0
    h = levels[:, None]
    if imp == "min":
        a, b = m0, d
    else:
        a, b = h * m0, h * d
    S = y.shape[0] - 1
    cands = [jnp.zeros((1, S)), jnp.ones((1, S))]
    if imp == "min":
        # crossing of each piece with its own cut level (skfuzzy _interp_universe_fast test)
        cross = ((m0 >= h) != (m1 >= h)) & (h > 0)
        s = _safe_div(h - m0, d)
        cands.append(jnp.where(cross, s, 0.0))
    if convention == "exact" and agg == "max":
        if imp == "min":  # line i meets the cut level of piece j
            sij = _safe_div(h[None, :, 0, None] - a[:, None, :], b[:, None, :])  # (P, P, S)
            cands.append(sij.reshape(-1, S))
        P = a.shape[0]
        if P > 1:  # line i meets line j
            sij = _safe_div(a[None, :, :] - a[:, None, :], b[:, None, :] - b[None, :, :])
            iu = jnp.triu_indices(P, 1)
            cands.append(sij[iu[0], iu[1]])
    inner = jnp.concatenate(cands[2:], axis=0) if len(cands) > 2 else jnp.zeros((0, S))
    inner = jnp.where((inner > 0) & (inner < 1), inner, 0.0)  # invalid -> duplicate of 0 (zero width)
    s_all = jnp.sort(jnp.concatenate([cands[0], inner, cands[1]], axis=0), axis=0)  # (K, S)
    vals = a[:, None, :] + b[:, None, :] * s_all[None, :, :]  # (P, K, S)
    if imp == "min":
        vals = jnp.minimum(h[:, :, None], vals)
    mu = jnp.max(vals, axis=0) if agg == "max" else jnp.sum(vals, axis=0)
    x = y[:-1][None, :] + s_all * (y[1:] - y[:-1])[None, :]
    return x.T, mu.T


def defuzz_piecewise(x: Array, mu: Array, method: str, exact_mom: bool = False) -> tuple[Array, Array]:
    """Defuzzify the piecewise-linear aggregate through points ``x`` (S, K) (exact trapezoids).

    ``mom`` is the mean of the maximizing *points* (scikit-fuzzy) unless ``exact_mom``, which
    takes the mean of the maximizing set by length (the midpoint of a single plateau).
    """
    x0, x1 = x[:, :-1], x[:, 1:]
    u0, u1 = mu[:, :-1], mu[:, 1:]
    dx = x1 - x0
    area = 0.5 * dx * (u0 + u1)
    total = jnp.sum(area)
    if method == "centroid":
        moment = dx * (u0 * (2 * x0 + x1) + u1 * (x0 + 2 * x1)) / 6.0
        return _safe_div(jnp.sum(moment), total), total
    if method == "bisector":
        fa = area.reshape(-1)
        fx0, fdx, fu0, fu1 = x0.reshape(-1), dx.reshape(-1), u0.reshape(-1), u1.reshape(-1)
        c = jnp.cumsum(fa)
        k = jnp.argmax(c >= 0.5 * total)
        rem = 0.5 * total - (c[k] - fa[k])  # area still needed inside sub-segment k
        ua, slope = fu0[k], _safe_div(fu1[k] - fu0[k], fdx[k])
        # solve ua t + slope t^2 / 2 = rem for t in [0, dx]
        disc = jnp.maximum(ua**2 + 2.0 * slope * rem, 0.0)
        t = _safe_div(2.0 * rem, ua + jnp.sqrt(disc))  # stable root, also for slope = 0
        return fx0[k] + jnp.clip(t, 0.0, fdx[k]), total
    if method == "mom" and exact_mom:
        # mean of the maximizing set by measure (plateaus), falling back to the point mean
        m = jnp.max(mu)
        tol = 1e-12 * jnp.maximum(m, 1.0)
        flat = (u0 >= m - tol) & (u1 >= m - tol)
        width = jnp.sum(jnp.where(flat, dx, 0.0))
        mid = _safe_div(jnp.sum(jnp.where(flat, dx * (x0 + x1) / 2, 0.0)), width)
        return jnp.where(width > 0, mid, _maxima(x.reshape(-1), mu.reshape(-1), method, unique=True)), total
    return _maxima(x.reshape(-1), mu.reshape(-1), method, unique=True), total
