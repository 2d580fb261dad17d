"""What one closed-loop run computes: the definition, written for reading, not for speed.

One plant, one controller, one :class:`~fuzzyflight.core.run_setup.Setup`, one key. With
``T = setup.timing``, control period ``T_c = T.n_sub·T.dt`` and control step ``k``
(``t_k = k·T_c``)::

    y_k     = h(x_k) + d_out(t_k) + σ ∘ n_k                 measurement; n_k ~ N(0, I), numbers
                                                             k·n_y … k·n_y + n_y − 1 of the run's
                                                             noise stream (fuzzyflight.runtime.noise)
    (s_k+1, u_k, τ_k) = controller.step(s_k, t_k, y_k, r(t_k), key_k)
    x_k+1   = n_sub steps of dx/dt = f(t, x, sat(u_k) + d_in(t), d(t)), u_k held (zero-order hold)

The plant seen at ``t`` is the true plant with every event up to ``t`` applied; the controller
starts from ``s_0 = controller.init(h(x_0) + d_out(0), r(0))``. Each log sample ``i`` covers the
control steps ``i·n_cpl … (i+1)·n_cpl − 1`` and records the first of them: ``(t, x, y, u_cmd, u,
r, telemetry, event-driven parameters)``. After each log sample the run is checked: a non-finite
state, controller state, command or telemetry sets ``non_finite``, a state outside
``[lower, upper]`` sets ``out_of_bounds``; ``t_fail`` is the end of that sample, and from then on
the state and controller state stay at the start of the failing sample (so the logs hold no NaN).

The controller keys are :func:`controller_keys`. :mod:`fuzzyflight.runtime.fast_loop` computes
the same runs in the form that compiles and runs fast; ``tests/runtime/test_fast_loop.py``
checks it against :func:`closed_loop`.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from ..runtime import noise
from .controller import Controller
from .integrators import INTEGRATORS
from .plant import Plant
from .run_setup import RunStatus, Setup, Timing

__all__ = ["closed_loop", "controller_keys"]


def controller_keys(key: jax.Array, timing: Timing, stochastic: bool) -> jax.Array:
    """The controller's key of every control step, shape ``(n_log, n_cpl)``.

    A stochastic controller's keys are drawn ``timing.key_block`` log samples at a time from the
    second half of ``jax.random.split(key)``: block ``b`` is
    ``jax.random.split(fold_in(k_ctrl, b), (key_block, n_cpl))``. Any other controller gets the
    run's ``key`` at every step (it ignores it).
    """
    T, C = timing, timing.key_block
    if not stochastic:
        return jnp.broadcast_to(key, (T.n_log, T.n_cpl))
    k_ctrl = jax.random.split(key)[1]
    blocks = [jax.random.split(jax.random.fold_in(k_ctrl, b), (C, T.n_cpl)) for b in range(T.n_log // C)]
    return jnp.concatenate(blocks)


def closed_loop(plant: Plant, controller: Controller, setup: Setup, key: jax.Array) -> dict[str, Any]:
    """One run: ``dict(logs, x_final, status, t_fail)``; ``logs`` holds one record per log sample.

    Parameters
    ----------
    plant
        The true plant (its events are in ``setup``).
    controller
        The controller, built from the nominal plant.
    setup
        Time grid, reference, initial state, events, disturbances, noise and bounds.
    key
        The run's ``jax.random`` key; the run is a deterministic function of it.
    """
    T = setup.timing
    step = INTEGRATORS[T.integrator]
    seed = noise.noise_seed(jax.random.split(key)[0])
    n_y = setup.noise_std.shape[0]

    def measure(p, x, k, t):
        y = p.output(x) + setup.d_output(t)
        if setup.has_noise:
            y = y + setup.noise_std * noise.standard_normal(seed, k * n_y + jnp.arange(n_y, dtype=jnp.uint64))
        return y

    def substep(j, x, k, u_cmd):
        t_j = k * T.control_period + j * T.dt  # the plant, sat(u) and held disturbances at the substep's start
        p = setup.events.apply(plant, t_j)
        u_sat = p.saturate(u_cmd)
        return step(
            lambda t, x: p.dynamics(t, x, u_sat + setup.d_input(t, t_j), setup.d_dynamics(t, t_j)), t_j, x, T.dt
        )

    def control_step(carry, key_k):
        x, s, k = carry
        t = k * T.control_period
        p = setup.events.apply(plant, t)
        y = measure(p, x, k.astype(jnp.uint64), t)
        r = setup.reference(t)
        s, u_cmd, tel = controller.step(s, t, y, r, key_k)
        u = p.saturate(u_cmd) + setup.d_input(t)
        record = dict(
            t=t, x=x, y=y, u_cmd=u_cmd, u=u, r=r, tel=tel, param={n: getattr(p, n) for n in set(setup.events.params)}
        )
        x = jax.lax.fori_loop(0, T.n_sub, lambda j, x: substep(j, x, k, u_cmd), x)
        return (x, s, k + 1), jax.tree.map(lambda a: jnp.asarray(a, jnp.float64), record)

    def log_sample(carry, keys):
        (x, s, k), status, t_fail = carry
        (x_new, s_new, k_new), records = jax.lax.scan(control_step, (x, s, k), keys)
        record = jax.tree.map(lambda a: a[0], records)
        floats = [
            a
            for a in jax.tree.leaves((x_new, s_new, record["u_cmd"], record["tel"]))
            if jnp.issubdtype(jnp.result_type(a), jnp.floating)
        ]
        finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(a)) for a in floats]))
        inside = jnp.all((setup.lower <= x_new) & (x_new <= setup.upper))
        now = jnp.where(finite, jnp.where(inside, RunStatus.completed, RunStatus.out_of_bounds), RunStatus.non_finite)
        failing = (status == RunStatus.completed) & (now != RunStatus.completed)
        t_fail = jnp.where(failing, k_new * T.control_period, t_fail)
        status = jnp.where(status == RunStatus.completed, now, status)
        go = status == RunStatus.completed
        x, s = jax.tree.map(lambda new, old: jnp.where(go, new, old), (x_new, s_new), (x, s))
        return ((x, s, k_new), status, t_fail), record

    p0 = setup.events.apply(plant, 0.0)
    s0 = controller.init(p0.output(setup.x0) + setup.d_output(0.0), setup.reference(0.0))
    carry0 = (
        (setup.x0, s0, jnp.asarray(0, jnp.int64)),
        jnp.asarray(RunStatus.completed, jnp.int32),
        jnp.asarray(jnp.nan),
    )
    keys = controller_keys(key, T, controller.stochastic)
    ((x_final, _, _), status, t_fail), logs = jax.lax.scan(log_sample, carry0, keys)
    return dict(logs=logs, x_final=x_final, status=status, t_fail=t_fail)
