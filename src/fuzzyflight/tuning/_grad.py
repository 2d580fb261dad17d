"""Gradient-based gain tuning: the gradient of the tuning cost with respect to the gains, through
the whole simulated closed loop (plant, controller, adaptive laws, measurement noise with fixed
seeds, several seeds per step), and optax's Adam and L-BFGS following it.

The cost is the one of :mod:`._cost` (the same metric plan, the same divergence penalty, the same
mean or max over scenarios × seeds), written as one JAX function of the gains: the closed loop of
:func:`fuzzyflight.runtime.fast_loop.grouped_closed_loop` with ``checkpoint=True`` (each log sample's block of control
periods is recomputed in the backward pass, so a 60-s run at 1 kHz keeps 6000 carries instead of
60 000 steps of residuals), ``vmap``-ed over the noise seeds, reduced by the metric plan. Where the
backward pass cannot be traced (a controller whose step runs a ``while_loop`` of data-dependent
length, as the MPC controllers' QP solver), the gradient is taken in forward mode instead
(``jax.jacfwd``: one tangent per gain through one forward pass; no residuals at all).

Bounds: the optimiser works on unconstrained ``z ∈ ℝⁿ``; a gain is ``x = D(σ(z))`` with σ the
logistic function and ``D`` the search space's map from the unit box (linear, or logarithmic for
``scale = "log"`` gains, :class:`~fuzzyflight.tuning.Dim`). Every candidate is strictly inside
its box; the start is the base controller's gains (σ⁻¹ of its unit-box point, clipped to
``[1e-6, 1 − 1e-6]``, so a gain on a bound starts 1e-6 inside it).

What the gradient sees (``NON_SMOOTH`` lists the kinds, with a smooth equivalent):

- ``settling_time`` and ``saturation_time`` count log samples: piecewise constant in the gains,
  their gradient is zero almost everywhere; the gradient follows only the other terms.
- ``overshoot``, ``ripple``, ``peak_to_peak``, ``rotor_ripple`` are maxima/minima: the gradient
  is that of the active sample (a subgradient).
- A ``sign()`` switching law (``smc-sign``) has zero derivative except at the switch: the
  gradient sees the controller's dependence on its gains away from the switching surface, not
  the chattering it causes; saturated actuators (clip) pass no gradient while saturated.
- A diverged run costs the penalty ``P·(2 − t_fail/T)``, piecewise constant in the gains: its
  gradient is set to zero; Adam then returns to the best point with half the step, L-BFGS's line
  search backtracks (:func:`gradient_tune`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..core.errors import ConfigError
from ..core.run_setup import log_columns, signal_table
from ..core.sim import Batch
from ..runtime.fast_loop import grouped_closed_loop
from ._cost import CostSpec, cost_plan
from ._space import SearchSpace

__all__ = ["GRADIENT_METHODS", "NON_SMOOTH", "ClosedLoopCost", "finite_difference_check"]

GRADIENT_METHODS = ("adam", "lbfgs")

#: Cost-term kinds whose gradient is zero almost everywhere, and a smooth kind to use instead.
NON_SMOOTH = {"settling_time": "itae", "saturation_time": "control_energy"}

_EDGE = 1e-6


def _physical(space: SearchSpace, u):
    """Unit-box point ``u`` (traced, ``(n,)``) to gain values, as :meth:`Dim.from_unit` (no clip)."""
    lo, hi = jnp.asarray(space.lower), jnp.asarray(space.upper)
    log = jnp.asarray([d.scale == "log" for d in space.dims])
    lin = lo + u * (hi - lo)
    llo, lhi = jnp.log(jnp.where(log, lo, 1.0)), jnp.log(jnp.where(log, hi, 2.0))
    return jnp.where(log, jnp.exp(llo + u * (lhi - llo)), lin)


def _with_gains(space: SearchSpace, base, x):
    """``base`` with its tuned gains replaced by the traced values ``x`` (``(n,)``)."""
    gains: dict[str, jax.Array] = {}
    for i, d in enumerate(space.dims):
        cur = gains.get(d.gain, jnp.asarray(getattr(base, d.gain), dtype=float))
        gains[d.gain] = cur.at[d.index].set(x[i]) if d.index else x[i]
    return dataclasses.replace(base, **gains)


def _rebuilt(space: SearchSpace, base) -> list[str]:
    """Tuned gains from which the controller's ``with_gains`` rebuilds other fields (e.g. an LQR gain
    designed by a Riccati solve when the controller is made): replacing the leaf alone, as the
    traced cost must, would not change them, so the gradient cannot follow such a gain."""
    out = []
    for gain in dict.fromkeys(d.gain for d in space.dims):
        i = next(j for j, d in enumerate(space.dims) if d.gain == gain)
        u = np.array(space.initial())
        u[i] = 0.5 if abs(u[i] - 0.5) > 0.1 else 0.9  # a clearly different admissible value
        g = space.gains(u)[gain]
        replaced = dataclasses.replace(base, **{gain: jnp.asarray(g, dtype=float)})
        built = base.with_gains(**{gain: g})
        a, b = jax.tree.leaves(replaced), jax.tree.leaves(built)
        if len(a) != len(b) or any(
            np.shape(p) != np.shape(q) or not np.array_equal(np.asarray(p), np.asarray(q)) for p, q in zip(a, b)
        ):
            out.append(gain)
    return out


class ClosedLoopCost:
    """The tuning cost as a differentiable function of the unconstrained coordinates ``z``.

    Parameters
    ----------
    space
        Search space (base controller of the main scenario).
    runs
        ``(scenario, plant, setup, base controller, resolved CostSpec)`` per scenario, main first.
    cost
        The cost (its aggregate, penalty).
    seeds
        Noise seeds of every evaluation.
    checkpoint
        Checkpoint each log block of the closed loop (bounded memory; default ``True``).
    mode
        ``"reverse"`` (one backward pass, any number of gains), ``"forward"`` (``jax.jacfwd``: n
        tangents carried through one forward pass, no residuals; works through the ``while_loop``
        of an iterative solver, e.g. the MPC controllers' QP) or ``"auto"`` (default: reverse
        unless its backward pass cannot be traced).
    """

    def __init__(
        self,
        space: SearchSpace,
        runs: list[tuple],
        cost: CostSpec,
        seeds: tuple[int, ...],
        *,
        checkpoint: bool = True,
        mode: str = "auto",
    ):
        self.space, self.cost, self.seeds = space, cost, tuple(int(s) for s in seeds)
        rebuilt = _rebuilt(space, space.controller)
        if rebuilt:
            raise ConfigError(
                f"controller {space.controller.name!r} rebuilds derived fields from "
                f"{', '.join(rebuilt)} outside JAX when its gains change: the gradient cannot "
                f"follow them; exclude them (a bounds file with exclude = [...]) or use a "
                f"derivative-free method (lahc, cma, ...)"
            )
        self.labels = cost.labels
        keys = Batch(seeds=np.asarray(self.seeds, dtype=np.int64)).keys
        parts = []
        for _sc, plant, setup, base, spec in runs:
            table = signal_table(plant, base, setup)
            units = {f"{g}.{n}": u for g, n, u, _ in table}
            plan = cost_plan(spec, units)
            parts.append((plant, setup, base, spec, plan, tuple(table)))
        P = cost.divergence_penalty

        def run_terms(x, plant, setup, base, plan, table, key):
            ctrl = _with_gains(space, base, x)
            out = grouped_closed_loop(plant, (ctrl,), setup, key, checkpoint=checkpoint)[0]
            cols = log_columns(out["logs"], table, only=plan.needed, xp=jnp)
            return plan(out["logs"]["t"], cols), out["status"], out["t_fail"]

        def costs(z):
            """Per-run costs ``(n_runs,)``, term values ``(n_runs, n_terms)``, diverged ``(n_runs,)``."""
            x = _physical(space, jax.nn.sigmoid(z))
            C, T, D = [], [], []
            for plant, setup, base, spec, plan, table in parts:
                vals, status, t_fail = jax.vmap(lambda k: run_terms(x, plant, setup, base, plan, table, k))(keys)
                w = jnp.asarray([t.weight for t in spec.terms])
                J = jnp.sum(jnp.where(w > 0, w * vals, 0.0), axis=-1)
                diverged = status != 0
                frac = jnp.clip(jnp.where(jnp.isfinite(t_fail), t_fail / setup.timing.duration, 0.0), 0.0, 1.0)
                ok = jnp.isfinite(J) & ~diverged
                c = jnp.where(ok, jnp.minimum(jnp.where(ok, J, 0.0), P), P * (2.0 - jnp.where(diverged, frac, 0.0)))
                C.append(c)
                T.append(jnp.where(jnp.isfinite(vals), vals, P))
                D.append(diverged | ~jnp.isfinite(J))
            return jnp.concatenate(C), jnp.concatenate(T), jnp.concatenate(D)

        def value(z):
            c, terms, bad = costs(z)
            agg = jnp.max(c) if cost.aggregate == "max" else jnp.mean(c)
            return agg, (jnp.mean(terms, axis=0), jnp.any(bad))

        def reverse(z):
            (v, (terms, bad)), g = jax.value_and_grad(value, has_aux=True)(z)
            return v, g, terms, bad

        def forward(z):  # n JVPs in one vmap: through loops reverse mode cannot transpose
            g, (v, (terms, bad)) = jax.jacfwd(lambda q: (lambda out: (out[0], out))(value(q)), has_aux=True)(z)
            return v, g, terms, bad

        if mode == "auto":
            try:  # tracing the backward pass is what fails (e.g. a QP solver's while_loop)
                jax.eval_shape(reverse, jnp.zeros(space.n))
                mode = "reverse"
            except ValueError as e:
                if "while_loop" not in str(e):
                    raise
                mode = "forward"
        if mode not in ("reverse", "forward"):
            raise ConfigError(f"mode must be 'auto', 'reverse' or 'forward', got {mode!r}")
        self.mode = mode
        grad_of = reverse if mode == "reverse" else forward

        @jax.custom_vjp
        def objective(z):
            return value(z)[0]

        def objective_fwd(z):
            v, g, _, bad = grad_of(z)
            return v, jnp.where(bad | ~jnp.isfinite(g), 0.0, g)

        def objective_bwd(g, ct):
            return (ct * g,)

        objective.defvjp(objective_fwd, objective_bwd)
        self.objective = objective  # the cost of z; its gradient is finite (zero for a diverged run)

        @jax.jit
        def value_and_grad(z):
            """Cost, gradient (0 for a diverged run), mean term values, diverged, gradient non-finite."""
            v, g, terms, bad = grad_of(z)
            nonfinite = ~bad & ~jnp.all(jnp.isfinite(g))
            return v, jnp.where(bad | nonfinite, 0.0, g), terms, bad, nonfinite

        self.value_and_grad = value_and_grad
        self.values = jax.jit(costs)

    # -- coordinates -----------------------------------------------------------------------
    def z_from_unit(self, u) -> np.ndarray:
        """Unconstrained coordinates of a unit-box point (clipped to ``[1e-6, 1 − 1e-6]``)."""
        u = np.clip(np.asarray(u, dtype=float), _EDGE, 1.0 - _EDGE)
        return np.log(u) - np.log1p(-u)

    @staticmethod
    def unit_from_z(z) -> np.ndarray:
        """The unit-box point of ``z`` (the logistic function)."""
        return 1.0 / (1.0 + np.exp(-np.asarray(z, dtype=float)))


def finite_difference_check(cost: ClosedLoopCost, z, *, step: float = 1e-4):
    """The gradient at ``z`` against central differences, one row per gain.

    The ``2n`` perturbed points ``z ± step·e_i`` are simulated in one ``vmap``-ed forward program.
    Returns a DataFrame: ``gain``, ``grad`` (reverse mode), ``fd`` (central difference),
    ``rel_error`` = |grad − fd| / max(|grad|, |fd|, 1e-12·|J|) (0 when both vanish).
    """
    import pandas as pd

    z = jnp.asarray(z, dtype=float)
    v, g, _, bad, nonfinite = cost.value_and_grad(z)
    if bool(nonfinite):
        raise ConfigError(
            "the gradient of this cost is not finite at the start point (reverse mode met 0·∞, "
            "e.g. the square root of a quantity clipped to 0)"
        )
    n = z.shape[0]
    E = jnp.eye(n) * step
    forward = jax.jit(jax.vmap(lambda q: cost.objective(q)))
    J = np.asarray(forward(jnp.concatenate([z + E, z - E])))
    fd = (J[:n] - J[n:]) / (2 * step)
    g = np.asarray(g)
    scale = np.maximum(np.maximum(np.abs(g), np.abs(fd)), 1e-12 * abs(float(v)))
    rel = np.where(scale > 0, np.abs(g - fd) / np.where(scale > 0, scale, 1.0), 0.0)
    return pd.DataFrame(dict(gain=cost.space.names, grad=g, fd=fd, rel_error=rel)), float(v), bool(bad)


def gradient_search(
    cost: ClosedLoopCost,
    u0,
    *,
    method: str = "adam",
    steps: int = 50,
    learning_rate: float = 0.05,
    record: Callable[..., None],
) -> dict[str, Any]:
    """Follow the gradient of ``cost`` from the unit-box point ``u0``.

    ``adam``: ``optax.adam(learning_rate)`` steps in ``z``; a step to a diverged candidate is
    undone (back to the best point, learning rate halved; after 10 halvings the search stops with
    status ``"diverged"``). ``lbfgs``: ``optax.lbfgs()`` with its zoom line search (which rejects
    the penalised cost of a diverged candidate like any increase).

    ``record(step, u, cost, terms, diverged)`` is called for the start (step 0) and every
    iteration; ``terms`` is ``None`` where the line search did not return them (L-BFGS).
    Raising ``KeyboardInterrupt`` in ``record`` stops the search (the caller keeps what was
    recorded). Returns ``{"status": "completed" | "diverged" | "stalled" | "nonfinite-gradient",
    "steps": k, "halvings": h}`` (``stalled``: the L-BFGS line search found no decrease;
    ``nonfinite-gradient``: a completed run whose gradient is NaN or infinite, e.g. √ of a
    quantity clipped to 0 in the model, where reverse mode gives 0·∞).
    """
    import optax

    if method not in GRADIENT_METHODS:
        raise ConfigError(f"unknown gradient method {method!r}; known: {', '.join(GRADIENT_METHODS)}")
    if not (math.isfinite(learning_rate) and learning_rate > 0):
        raise ConfigError(f"learning_rate must be a finite number > 0, got {learning_rate!r}")
    z = jnp.asarray(cost.z_from_unit(u0))
    v, g, terms, bad, nonfinite = cost.value_and_grad(z)
    record(0, cost.unit_from_z(z), float(v), np.asarray(terms), bool(bad))
    status, k, halvings = "completed", 0, 0
    if bool(bad):
        return {"status": "diverged", "steps": 0, "halvings": 0}
    if bool(nonfinite):
        return {"status": "nonfinite-gradient", "steps": 0, "halvings": 0}
    if method == "adam":
        opt = optax.inject_hyperparams(optax.adam)(learning_rate=learning_rate)
        state = opt.init(z)
        best = (float(v), z, g)
        update = jax.jit(opt.update)
        for k in range(1, int(steps) + 1):
            updates, state = update(g, state, z)
            z_new = z + updates
            v, g_new, terms, bad, nonfinite = cost.value_and_grad(z_new)
            record(k, cost.unit_from_z(z_new), float(v), np.asarray(terms), bool(bad))
            if bool(nonfinite):
                status = "nonfinite-gradient"
                break
            if bool(bad):  # undo the step, shorten the steps
                halvings += 1
                if halvings > 10:
                    status = "diverged"
                    break
                state.hyperparams["learning_rate"] = state.hyperparams["learning_rate"] * 0.5
                _, z, g = best
                continue
            z, g = z_new, g_new
            if float(v) < best[0]:
                best = (float(v), z, g)
        return {"status": status, "steps": k, "halvings": halvings}
    opt = optax.lbfgs()
    state = opt.init(z)
    vag = optax.value_and_grad_from_state(cost.objective)

    @jax.jit
    def lbfgs_step(z, state):
        v, g = vag(z, state=state)
        updates, state = opt.update(g, state, z, value=v, grad=g, value_fn=cost.objective)
        return optax.apply_updates(z, updates), state

    P = cost.cost.divergence_penalty
    last = float(v)
    for k in range(1, int(steps) + 1):
        z, state = lbfgs_step(z, state)
        v = float(optax.tree_utils.tree_get(state, "value"))
        record(k, cost.unit_from_z(z), v, None, v >= P)
        if not v < last:  # the line search found no decrease
            status = "stalled"
            break
        last = v
    return {"status": status, "steps": k, "halvings": 0}
