"""Late Acceptance Hill Climbing (LAHC) over box-bounded real vectors.

Reference: E. K. Burke and Y. Bykov, "The Late Acceptance Hill-Climbing
Heuristic", European Journal of Operational Research 258(1):70-78, 2017
(technical report CSM-192, University of Stirling, 2012).

Variant (``variant="2017"``, the default; also the form of the ``lahc``
package by Gunnstein, which cites the 2017 paper): with current cost ``C``,
candidate cost ``C*`` and history slot ``v = I mod L``,

* accept if ``C* < f[v]`` or ``C* <= C`` (sideways moves are accepted);
* after the decision, ``f[v] <- C`` only if ``C < f[v]`` (a slot never rises).

``variant="2008"`` is the technical-report form: accept if ``C* <= f[v]`` or
``C* <= C`` and always overwrite ``f[v] <- C``. With ``L = 1`` both are greedy
hill climbing (a strictly worse candidate is never accepted).

Several independent chains run at once: every array carries a leading chain
axis ``K`` so that one batched evaluation of the ``K`` candidates serves all.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.pytree import pytree_dataclass, replace, static

__all__ = ["LAHCState", "LAHCResult", "lahc_init", "lahc_propose", "lahc_accept", "lahc_minimize"]

_VARIANTS = ("2017", "2008")
_NEIGHBOURS = ("one", "all")


@pytree_dataclass
class LAHCState:
    """State of ``K`` LAHC chains over ``n``-dimensional box-bounded vectors.

    Attributes
    ----------
    x : float64 (K, n)
        Current solutions.
    cost : float64 (K,)
        Current costs ``C``.
    history : float64 (K, L)
        Late-acceptance cost lists ``f``.
    iteration : int64 ()
        Iteration counter ``I`` (shared by all chains).
    idle : int64 (K,)
        Consecutive iterations whose candidate was not strictly better than ``C``.
    best_x : float64 (K, n)
        Best solution seen by each chain.
    best_cost : float64 (K,)
        Its cost.
    n_accepted : int64 (K,)
        Number of accepted candidates.
    lower, upper : float64 (n,)
        Box bounds.
    step : float64 (n,)
        Standard deviation of the Gaussian neighbour move per coordinate.
    history_length : int, static
        ``L``.
    variant : {"2017", "2008"}, static
        Acceptance/update rule, see the module docstring.
    neighbour : {"one", "all"}, static
        ``"one"`` perturbs one random coordinate per move, ``"all"`` every coordinate.
    """

    x: jax.Array
    cost: jax.Array
    history: jax.Array
    iteration: jax.Array
    idle: jax.Array
    best_x: jax.Array
    best_cost: jax.Array
    n_accepted: jax.Array
    lower: jax.Array
    upper: jax.Array
    step: jax.Array
    history_length: int = static()
    variant: str = static("2017")
    neighbour: str = static("one")

    @property
    def n_chains(self) -> int:
        return self.x.shape[0]


def _clean_cost(c: jax.Array) -> jax.Array:
    """Non-finite costs count as +inf, so they are never accepted."""
    c = jnp.asarray(c, dtype=jnp.float64)
    return jnp.where(jnp.isfinite(c), c, jnp.inf)


def lahc_init(
    x0,
    cost0,
    bounds,
    *,
    history_length: int,
    step_fraction: float | np.ndarray = 0.1,
    variant: str = "2017",
    neighbour: str = "one",
) -> LAHCState:
    """Create the state of one or several LAHC chains.

    Parameters
    ----------
    x0 : array_like (n,) or (K, n)
        Initial solution(s); a 1-D ``x0`` gives one chain. Clipped into the box.
    cost0 : array_like () or (K,)
        Cost of ``x0`` (evaluate it yourself, e.g. in the same batch).
    bounds : tuple (lower, upper) of array_like (n,)
        Box, ``lower < upper`` elementwise, finite.
    history_length : int
        ``L >= 1``; runtime to convergence grows roughly linearly with ``L``.
    step_fraction : float or array_like (n,)
        Neighbour standard deviation as a fraction of ``upper - lower``.
    variant : {"2017", "2008"}
    neighbour : {"one", "all"}

    Raises
    ------
    ConfigError
        On bad shapes, bounds, ``L`` or names.
    """
    if variant not in _VARIANTS:
        raise ConfigError(f"LAHC variant must be one of {_VARIANTS}, got {variant!r}")
    if neighbour not in _NEIGHBOURS:
        raise ConfigError(f"LAHC neighbour must be one of {_NEIGHBOURS}, got {neighbour!r}")
    if int(history_length) != history_length or history_length < 1:
        raise ConfigError(f"history_length L must be an integer >= 1, got {history_length!r}")
    lower, upper = (np.asarray(b, dtype=np.float64) for b in bounds)
    x0 = np.asarray(x0, dtype=np.float64)
    if x0.ndim == 1:
        x0 = x0[None, :]
    if x0.ndim != 2:
        raise ConfigError(f"x0 must have shape (n,) or (K, n), got {x0.shape}")
    n = x0.shape[1]
    if lower.shape != (n,) or upper.shape != (n,):
        raise ConfigError(f"bounds must be two arrays of shape ({n},), got {lower.shape} and {upper.shape}")
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(lower < upper)):
        raise ConfigError("bounds must be finite with lower < upper in every coordinate")
    frac = np.broadcast_to(np.asarray(step_fraction, dtype=np.float64), (n,))
    if not np.all(frac > 0):
        raise ConfigError("step_fraction must be > 0")
    c0 = np.broadcast_to(np.asarray(cost0, dtype=np.float64), (x0.shape[0],))
    K, L = x0.shape[0], int(history_length)
    x0 = np.clip(x0, lower, upper)
    c0 = _clean_cost(c0)
    return LAHCState(
        x=jnp.asarray(x0),
        cost=c0,
        history=jnp.broadcast_to(c0[:, None], (K, L)),
        iteration=jnp.zeros((), jnp.int64),
        idle=jnp.zeros((K,), jnp.int64),
        best_x=jnp.asarray(x0),
        best_cost=c0,
        n_accepted=jnp.zeros((K,), jnp.int64),
        lower=jnp.asarray(lower),
        upper=jnp.asarray(upper),
        step=jnp.asarray(frac * (upper - lower)),
        history_length=L,
        variant=variant,
        neighbour=neighbour,
    )


@jax.jit
def lahc_propose(state: LAHCState, key: jax.Array) -> jax.Array:
    """Draw one neighbour per chain: Gaussian move, then clip into the box.

    Parameters
    ----------
    state : LAHCState
    key : jax.random key

    Returns
    -------
    candidates : float64 (K, n)
    """
    K, n = state.x.shape
    k1, k2 = jax.random.split(key)
    noise = jax.random.normal(k1, (K, n), dtype=jnp.float64) * state.step
    if state.neighbour == "one":
        j = jax.random.randint(k2, (K,), 0, n)
        noise = noise * jax.nn.one_hot(j, n, dtype=jnp.float64)
    return jnp.clip(state.x + noise, state.lower, state.upper)


@jax.jit
def lahc_accept(state: LAHCState, candidates: jax.Array, costs: jax.Array) -> LAHCState:
    """Apply the late-acceptance rule to one candidate per chain.

    Parameters
    ----------
    state : LAHCState
    candidates : float64 (K, n)
    costs : float64 (K,)
        Their costs; NaN/inf are treated as +inf (rejected).

    Returns
    -------
    LAHCState
    """
    c_new = _clean_cost(costs)
    C = state.cost
    v = state.iteration % state.history_length
    f_v = state.history[:, v]
    if state.variant == "2017":
        accept = (c_new < f_v) | (c_new <= C)
    else:
        accept = (c_new <= f_v) | (c_new <= C)
    idle = jnp.where(c_new >= C, state.idle + 1, 0)
    x = jnp.where(accept[:, None], candidates, state.x)
    C_after = jnp.where(accept, c_new, C)
    if state.variant == "2017":
        f_new = jnp.where(C_after < f_v, C_after, f_v)
    else:
        f_new = C_after
    history = state.history.at[:, v].set(f_new)
    better = C_after < state.best_cost
    return replace(
        state,
        x=x,
        cost=C_after,
        history=history,
        iteration=state.iteration + 1,
        idle=idle,
        best_x=jnp.where(better[:, None], x, state.best_x),
        best_cost=jnp.where(better, C_after, state.best_cost),
        n_accepted=state.n_accepted + accept.astype(jnp.int64),
    )


@jax.jit
def _split_propose(state: LAHCState, key: jax.Array) -> tuple[jax.Array, jax.Array]:
    key, sub = jax.random.split(key)
    return key, lahc_propose(state, sub)


@pytree_dataclass
class LAHCResult:
    """Result of :func:`lahc_minimize`.

    Attributes
    ----------
    x : float64 (n,)
        Best solution over all chains.
    cost : float64 ()
        Its cost.
    state : LAHCState
        Final state of all chains (``state.best_x``/``best_cost`` per chain).
    best_trace : float64 (n_iter, K)
        Best cost of each chain after each iteration.
    n_evaluations : int, static
        Cost evaluations (rows) used, including the initial ones.
    """

    x: jax.Array
    cost: jax.Array
    state: LAHCState
    best_trace: jax.Array
    n_evaluations: int = static()


def lahc_minimize(
    cost_fn: Callable,
    x0,
    bounds,
    *,
    key: jax.Array | int = 0,
    history_length: int = 50,
    n_iter: int = 1000,
    n_chains: int | None = None,
    batched: bool = True,
    step_fraction: float = 0.1,
    variant: str = "2017",
    neighbour: str = "one",
    min_iter: int | None = None,
    idle_fraction: float | None = None,
) -> LAHCResult:
    """Minimise ``cost_fn`` over a box with one or several LAHC chains.

    Parameters
    ----------
    cost_fn : callable
        ``batched=True``: maps float64 (K, n) to (K,) (one call per iteration serves
        all chains; it may be a jitted, vmapped simulation or any Python code).
        ``batched=False``: maps (n,) to a scalar and is called once per chain.
    x0 : array_like (n,) or (K, n)
        Start(s). With ``n_chains`` given and a 1-D ``x0``, every chain starts from it.
    bounds : (lower, upper)
    key : jax.random key or int seed
    history_length : int
        ``L``.
    n_iter : int
        Maximum number of iterations (each evaluates ``K`` candidates).
    n_chains : int, optional
        ``K``; default is ``x0.shape[0]`` for 2-D ``x0`` else 1.
    step_fraction, variant, neighbour
        See :func:`lahc_init`.
    min_iter, idle_fraction : optional
        Stop early once ``I > min_iter`` and, in every chain, the idle count exceeds
        ``idle_fraction * I`` (the ``lahc`` package's rule; defaults there are 1e5 and 0.02).

    Returns
    -------
    LAHCResult
    """
    if int(n_iter) != n_iter or n_iter < 0:
        raise ConfigError(f"n_iter must be a non-negative integer, got {n_iter!r}")
    x0 = np.asarray(x0, dtype=np.float64)
    if n_chains is not None:
        if n_chains < 1:
            raise ConfigError(f"n_chains must be >= 1, got {n_chains}")
        if x0.ndim == 1:
            x0 = np.broadcast_to(x0, (n_chains, x0.shape[0]))
        elif x0.shape[0] != n_chains:
            raise ConfigError(f"x0 has {x0.shape[0]} rows but n_chains={n_chains}")
    if isinstance(key, int):
        key = jax.random.PRNGKey(key)
    lower, upper = (np.asarray(b, dtype=np.float64) for b in bounds)
    x_init = np.clip(np.atleast_2d(x0), lower, upper)

    def evaluate(X) -> np.ndarray:
        if batched:
            c = np.asarray(cost_fn(X), dtype=np.float64).reshape(-1)
        else:
            c = np.array([float(cost_fn(row)) for row in np.asarray(X)])
        if c.shape != (X.shape[0],):
            raise ConfigError(f"cost_fn returned shape {c.shape}, expected ({X.shape[0]},)")
        return c

    c0 = evaluate(jnp.asarray(x_init))
    state = lahc_init(
        x_init,
        c0,
        (lower, upper),
        history_length=history_length,
        step_fraction=step_fraction,
        variant=variant,
        neighbour=neighbour,
    )
    trace = []
    n_eval = x_init.shape[0]
    for _ in range(n_iter):
        key, cand = _split_propose(state, key)
        state = lahc_accept(state, cand, evaluate(cand))
        n_eval += state.n_chains
        trace.append(state.best_cost)
        if min_iter is not None and idle_fraction is not None:
            it = int(state.iteration)
            if it > min_iter and bool(jnp.all(state.idle > idle_fraction * it)):
                break
    i = int(jnp.argmin(state.best_cost))
    best_trace = jnp.stack(trace) if trace else jnp.zeros((0, state.n_chains))
    return LAHCResult(
        x=state.best_x[i], cost=state.best_cost[i], state=state, best_trace=best_trace, n_evaluations=n_eval
    )
