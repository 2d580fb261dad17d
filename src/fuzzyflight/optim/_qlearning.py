"""Tabular Q-learning (Watkins 1989; Watkins & Dayan, Machine Learning 8:279–292, 1992;
Sutton & Barto, *Reinforcement Learning*, 2nd ed., 2018, eq. 6.8)::

    Q(s,a) ← Q(s,a) + α [ r + γ (1 − terminated) max_a' Q(s',a') − Q(s,a) ]

Bootstrapping continues on truncation (time limit) and stops only on true termination.
Behaviour policy: ε-greedy with random tie-breaking among the maximising actions, and
ε ← max(ε_min, decay·ε) (seed 001: ε₀ = 0.35, decay 0.997, ε_min = 0.02, α = 0.3, γ = 0.6).
Continuous states are discretised per dimension by bin edges (values are clipped into the
outer bins) and combined row-major into one state index.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.pytree import pytree_dataclass, replace, static
from fuzzyflight.runtime import threefry as _threefry

__all__ = ["Discretiser", "discretiser", "discretise", "QTable", "q_init", "q_select", "q_update", "q_decay"]


@pytree_dataclass
class Discretiser:
    """Per-dimension interior bin edges, padded with +inf to a common length.

    Attributes
    ----------
    edges : float64 (d, e)
        Sorted interior edges of each dimension (padding +inf).
    n_bins : tuple of int, static
        Bins per dimension (len(edges_i) + 1).
    """

    edges: jax.Array
    n_bins: tuple = static()

    @property
    def n_states(self) -> int:
        return int(np.prod(self.n_bins))


def discretiser(edges) -> Discretiser:
    """Build a :class:`Discretiser` from a list of 1-D interior edge arrays (strictly increasing).
    Bin j of a dimension holds ``edges[j−1] ≤ s < edges[j]``."""
    edges = [np.asarray(e, dtype=np.float64).reshape(-1) for e in edges]
    if not edges:
        raise ConfigError("at least one state dimension is needed")
    for i, e in enumerate(edges):
        if np.any(~np.isfinite(e)) or np.any(np.diff(e) <= 0):
            raise ConfigError(f"edges of dimension {i} must be finite and strictly increasing")
    width = max(1, max(len(e) for e in edges))
    pad = np.full((len(edges), width), np.inf)
    for i, e in enumerate(edges):
        pad[i, : len(e)] = e
    return Discretiser(jnp.asarray(pad), tuple(len(e) + 1 for e in edges))


def discretise(disc: Discretiser, s) -> jax.Array:
    """State index (int32 scalar) of a continuous state ``s`` (d,), row-major over dimensions."""
    s = jnp.asarray(s, dtype=jnp.float64)
    bins = jnp.sum(s[:, None] >= disc.edges, axis=1)
    idx = jnp.zeros((), jnp.int32)
    for i, nb in enumerate(disc.n_bins):
        idx = idx * nb + bins[i].astype(jnp.int32)
    return idx


@pytree_dataclass
class QTable:
    """Q-table and exploration state.

    Attributes
    ----------
    Q : float64 (n_states, n_actions)
    epsilon : float64 ()
    visits : int32 (n_states, n_actions)
    alpha, gamma, eps_decay, eps_min : float64 ()
    """

    Q: jax.Array
    epsilon: jax.Array
    visits: jax.Array
    alpha: jax.Array
    gamma: jax.Array
    eps_decay: jax.Array
    eps_min: jax.Array


def q_init(
    n_states: int,
    n_actions: int,
    *,
    alpha: float = 0.1,
    gamma: float = 0.9,
    epsilon: float = 0.1,
    eps_decay: float = 1.0,
    eps_min: float = 0.0,
    q0: float = 0.0,
) -> QTable:
    """New table filled with ``q0``; validates 0 < α ≤ 1, 0 ≤ γ ≤ 1, 0 ≤ ε_min ≤ ε ≤ 1, 0 < decay ≤ 1."""
    for name, v, ok in (
        ("n_states", n_states, int(n_states) == n_states and n_states >= 1),
        ("n_actions", n_actions, int(n_actions) == n_actions and n_actions >= 1),
        ("alpha", alpha, 0 < alpha <= 1),
        ("gamma", gamma, 0 <= gamma <= 1),
        ("epsilon", epsilon, 0 <= epsilon <= 1),
        ("eps_min", eps_min, 0 <= eps_min <= 1),
        ("eps_decay", eps_decay, 0 < eps_decay <= 1),
    ):
        if not ok:
            raise ConfigError(f"invalid Q-learning parameter {name}={v!r}")
    f = lambda v: jnp.asarray(float(v))  # noqa: E731
    return QTable(
        Q=jnp.full((int(n_states), int(n_actions)), float(q0)),
        epsilon=f(epsilon),
        visits=jnp.zeros((int(n_states), int(n_actions)), jnp.int32),
        alpha=f(alpha),
        gamma=f(gamma),
        eps_decay=f(eps_decay),
        eps_min=f(eps_min),
    )


def q_select(table: QTable, state, key: jax.Array) -> jax.Array:
    """ε-greedy action (int32): with probability ε uniform, else a uniformly random argmax.

    The draws are ``uniform(k1) < ε``, ``choice(k2, n, p=argmax mask)`` and
    ``randint(k3, (), 0, n)`` with ``(k1, k2, k3) = split(key, 3)``, bit for bit (tested against
    ``jax.random``), by :mod:`fuzzyflight.runtime.threefry`: ``jax.random`` runs each of its four
    calls as a small rolled loop on CPU, a noticeable part of a do-afsmpc control step."""
    keys = _threefry.split(key, 3)
    u = _threefry.uniform(keys[:2])
    row = table.Q[state]
    n = row.shape[0]
    best = row == jnp.max(row)
    p_cuml = jnp.cumsum(best / jnp.sum(best))
    # jax.random.choice with p; compare_all: one fused comparison, not a (rolled) binary search
    greedy = jnp.searchsorted(p_cuml, p_cuml[-1] * (1.0 - u[1]), method="compare_all")
    hi, lo = _threefry.bits64(_threefry.split(keys[2]))
    span = jnp.uint64(n)
    mult = (jnp.uint64(2**32) % span) * (jnp.uint64(2**32) % span) % span
    rand = ((hi % span) * mult + lo % span) % span  # jax.random.randint(0, n)
    return jnp.where(u[0] < table.epsilon, rand.astype(jnp.int32), greedy.astype(jnp.int32)).astype(jnp.int32)


def _q_select_reference(table: QTable, state, key: jax.Array) -> jax.Array:
    """The same draw written with ``jax.random.choice`` and ``randint`` (the definition
    :func:`q_select` is tested against)."""
    k1, k2, k3 = jax.random.split(key, 3)
    row = table.Q[state]
    best = row == jnp.max(row)
    greedy = jax.random.choice(k2, row.shape[0], p=best / jnp.sum(best))
    rand = jax.random.randint(k3, (), 0, row.shape[0])
    return jnp.where(jax.random.uniform(k1) < table.epsilon, rand, greedy).astype(jnp.int32)


def q_update(table: QTable, s, a, r, s_next, terminated=False) -> QTable:
    """One Q-learning update (eq. 6.8 of Sutton & Barto); also counts the visit."""
    target = r + table.gamma * (1.0 - jnp.asarray(terminated, jnp.float64)) * jnp.max(table.Q[s_next])
    q = table.Q[s, a]
    # selects, not .at[s, a]: under vmap a per-run index makes a scatter, which XLA:CPU expands
    # into a while loop over the batch
    cell = (jnp.arange(table.Q.shape[0])[:, None] == s) & (jnp.arange(table.Q.shape[1])[None, :] == a)
    return replace(
        table,
        Q=jnp.where(cell, q + table.alpha * (target - q), table.Q),
        visits=table.visits + cell.astype(table.visits.dtype),
    )


def q_decay(table: QTable) -> QTable:
    """ε ← max(ε_min, decay·ε)."""
    return replace(table, epsilon=jnp.maximum(table.eps_min, table.eps_decay * table.epsilon))
