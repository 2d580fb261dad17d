"""The closed loop of :mod:`fuzzyflight.core.closed_loop`, in the form that compiles and runs fast.

Same runs as the definition (``tests/runtime/test_fast_loop.py`` checks each layer against it),
built differently:

* **grouped controllers**: :func:`grouped_closed_loop` flies N controllers against the same
  plant, setup, noise and keys in one program; the plant's output and integration are
  vectorised over the N states (one copy of the plant in the program instead of N), with a
  status and a freeze per controller;
* **nested scans**: an outer scan over chunks of C log samples (the controller keys of a chunk
  drawn at once), a scan over the log samples of a chunk, a scan over the ``n_cpl`` control
  periods of a sample; the run status is checked once per log sample, as the definition does;
* **the logged-record conditional**: one copy of the control period in the program; the first
  period of each sample is kept by a ``lax.cond`` on the step counter instead of stacking every
  period's record;
* **packed logs** (``packed_logs=True``): each record as one float64 vector per sample
  (:func:`log_layout` unpacks it);
* **rolled substeps**: more than four integration substeps run in a ``fori_loop``;
* **noise as a kernel of its own** (:func:`fuzzyflight.runtime.devices.computed_once`);
* **batching hints** (``_like``): the carries are batched from the start under ``vmap``, so the
  scans are traced once;
* **checkpointing** (``checkpoint=True``): each log sample's block of periods is a
  ``jax.checkpoint`` for reverse-mode gradients.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..core.controller import Controller
from ..core.integrators import INTEGRATORS
from ..core.plant import Plant
from ..core.run_setup import RunStatus, Setup
from . import noise as _noise
from . import threefry as _threefry
from .devices import computed_once

__all__ = ["grouped_closed_loop", "closed_loop_one", "log_layout"]


# -- the closed loop ---------------------------------------------------------------------
def grouped_closed_loop(
    plant: Plant,
    controllers: tuple[Controller, ...],
    setup: Setup,
    key: jax.Array,
    *,
    packed_logs: bool = False,
    checkpoint: bool = False,
):
    """Runs of N controllers against the same plant, setup and noise, in one loop.

    Returns one ``dict(logs, x_final, status, t_fail)`` per controller, each what a run of that
    controller alone gives (to round-off: for N > 1 the plant's output and integration are
    vectorised over the N states, so they are one copy in the program instead of N). With one
    controller the program is that of the controller alone: nothing is stacked.

    ``packed_logs``: each controller's logs as one ``(n_log, F)`` array (:func:`log_layout`
    unpacks it) instead of one array per signal. Each logged signal is stacked by both scans,
    reshaped and moved by the batching, a kernel every time: packed, the program has fewer
    kernels and compiles faster, with the same run time. For logs that go to the host (a few
    runs); a large batch whose metrics read the logs in the same program is faster unpacked
    (strided reads).

    ``checkpoint``: each block of ``n_cpl`` control periods (one log sample) is a
    ``jax.checkpoint``: reverse-mode differentiation keeps only the carry at every log sample
    and recomputes the block's periods, integration stages and measurements in the backward
    pass, so the memory of a gradient grows with the log samples, not with the control periods
    and sub-steps (:mod:`fuzzyflight.tuning`). Off by default: the program is then unchanged.
    """
    T = setup.timing
    step = INTEGRATORS[T.integrator]
    dt, Tc = T.dt, T.control_period
    n_y = setup.noise_std.shape[0]
    N = len(controllers)

    def each(f, *args):
        """``f`` applied to the i-th element of each tuple in ``args``, for every controller i."""
        if N == 1:
            return (f(*(a[0] for a in args)),)
        out = jax.vmap(f)(*(jax.tree.map(lambda *v: jnp.stack(v), *a) for a in args))
        return tuple(jax.tree.map(lambda v: v[i], out) for i in range(N))

    def applied(u_sat, t, t_hold=None):
        """What the plant receives: the saturated command plus the input disturbance."""
        return u_sat + setup.d_input(t, t_hold)

    def integrate(x, k, u_cmd):
        def f_at(p, t0):
            u_sat = p.saturate(u_cmd)  # held over the substep: traced once, not once per stage
            return lambda t, x: p.dynamics(t, x, applied(u_sat, t, t0), setup.d_dynamics(t, t0))

        def one(j, x):
            t = k * Tc + j * dt
            return step(f_at(setup.events.apply(plant, t), t), t, x, dt)

        # a few substeps are unrolled; more run in a rolled loop: unrolled, ten RK4 substeps are
        # forty copies of the plant in the program, and most of its compile time, for the same
        # run time
        if T.n_sub <= 4:
            for j in range(T.n_sub):
                x = one(j, x)
            return x
        return jax.lax.fori_loop(0, T.n_sub, one, x)

    k_noise_root, k_ctrl_root = _threefry.split(key)  # = jax.random.split, without its rolled loops
    seed = _noise.noise_seed(k_noise_root)
    channel = jnp.arange(n_y, dtype=jnp.uint64)

    def control(carry, k_ctrl):
        xs, cstates, k = carry
        t = k * Tc
        p = setup.events.apply(plant, t)
        ys = each(lambda x: p.output(x) + setup.d_output(t), xs)
        if setup.has_noise:
            # numbers k·n_y … k·n_y + n_y − 1 of the run's stream, drawn by a kernel of their own:
            # fused into their consumers, XLA:CPU would draw them once per consumer. Every
            # controller sees the same noise.
            n_k = computed_once(_noise.standard_normal(seed, k.astype(jnp.uint64) * n_y + channel), t)
            ys = tuple(y + setup.noise_std * n_k for y in ys)
        r = setup.reference(t)
        stepped = [c.step(cs, t, y, r, k_ctrl) for c, cs, y in zip(controllers, cstates, ys)]
        cstates = tuple(o[0] for o in stepped)
        u_cmds = tuple(o[1] for o in stepped)
        param = {n: getattr(p, n) for n in set(setup.events.params)}
        records = tuple(
            dict(t=t, x=x, y=y, u_cmd=u_cmd, u=applied(p.saturate(u_cmd), t), r=r, tel=o[2], param=param)
            for x, y, u_cmd, o in zip(xs, ys, u_cmds, stepped)
        )
        return (each(lambda x, u: integrate(x, k, u), xs, u_cmds), cstates, k + 1), records

    templates = [_record_template(plant, c, setup) for c in controllers]
    layouts = [_LogLayout(tp) for tp in templates] if packed_logs else None

    # controller keys are split for a block of C log samples at once (the definition's key
    # schedule): one PRNG call per block; every controller gets the same keys (a non-stochastic
    # one ignores them)
    C = T.key_block

    def chunk_keys(chunk):
        """Controller keys ``(C, n_cpl)`` for one chunk of log blocks."""
        if any(c.stochastic for c in controllers):
            return _threefry.split(_threefry.fold_in(k_ctrl_root, chunk), (C, T.n_cpl))
        return jnp.broadcast_to(key, (C, T.n_cpl))

    def _sum(tree):
        return sum(
            jnp.sum(leaf) for leaf in jax.tree.leaves(tree) if jnp.issubdtype(jnp.result_type(leaf), jnp.floating)
        )

    def log_block(carry, k_ctrl):
        """n_cpl control periods; the run status is checked once, at the end of the block."""
        (xs, cstates, k), statuses, t_fails = carry

        # ONE copy of the control period in the program (a separately traced logged period
        # doubles the compile time); the first period's record is put into the carry by a
        # conditional on the shared step counter, which runs faster than stacking every
        # period's record as scan outputs or selecting it at every period
        def period(c, k_ctrl):
            inner, rec = c
            inner, new = control(inner, k_ctrl)
            new = jax.tree.map(lambda a, b: a.astype(b.dtype), new, rec)
            if T.n_cpl == 1:  # every period is logged
                return (inner, new), None
            return (inner, jax.lax.cond(inner[2] == k + 1, lambda: new, lambda: rec)), None

        rec0 = []
        for tp, status in zip(templates, statuses):
            r0 = jax.tree.map(jnp.zeros_like, tp)
            # what depends on the run is batched from the start; t, r and param stay shared
            rec0.append({**r0, **_like({g: r0[g] for g in ("x", "y", "u_cmd", "u", "tel")}, status)})
        (inner, records), _ = jax.lax.scan(period, ((xs, cstates, k), tuple(rec0)), k_ctrl, unroll=T.unroll)
        xs_new, cstates_new, k_new = inner
        out = []
        for x, x_new, cs, cs_new, record, status, t_fail in zip(
            xs, xs_new, cstates, cstates_new, records, statuses, t_fails
        ):
            # one reduction: a sum is finite iff every term is (NaN/inf propagate)
            finite = jnp.isfinite(x_new.sum() + _sum(cs_new) + record["u_cmd"].sum() + _sum(record["tel"]))
            # lower ≤ x ≤ upper as a float max (exact: a − b ≤ 0 iff a ≤ b); see fuzzyflight.core.metrics.count
            inside = jnp.max(jnp.maximum(setup.lower - x_new, x_new - setup.upper)) <= 0.0
            fresh = jnp.where(
                finite, jnp.where(inside, RunStatus.completed, RunStatus.out_of_bounds), RunStatus.non_finite
            )
            ok = status == RunStatus.completed
            status = jnp.where(ok, fresh, status)
            t_fail = jnp.where(ok & (fresh != RunStatus.completed), k_new * Tc, t_fail)
            go = status == RunStatus.completed
            out.append(
                (jnp.where(go, x_new, x), jax.tree.map(lambda a, b: _select(go, a, b), cs_new, cs), status, t_fail)
            )
        if layouts:
            records = tuple(lay.pack(r) for lay, r in zip(layouts, records))
        xs_out, cstates_out, statuses, t_fails = zip(*out)
        return ((xs_out, cstates_out, k_new), statuses, t_fails), records

    x0 = setup.x0
    p0 = setup.events.apply(plant, 0.0)
    y0 = p0.output(x0) + setup.d_output(0.0)
    cstates0 = tuple(c.init(y0, setup.reference(0.0)) for c in controllers)
    status0 = jnp.asarray(RunStatus.completed, dtype=jnp.int32)
    # the states, controller states and statuses are batched from the start; the step counter k
    # stays shared by the batch, so t, r(t) and the events are evaluated once per step
    xs0, cstates0 = _like(((x0,) * N, cstates0), seed)
    carry0 = (
        (xs0, cstates0, jnp.asarray(0, dtype=jnp.int64)),
        *_like(((status0,) * N, (jnp.asarray(jnp.nan),) * N), seed),
    )

    block = jax.checkpoint(log_block) if checkpoint else log_block

    def chunk(carry, c):
        return jax.lax.scan(block, carry, chunk_keys(c))

    ((xs_final, _, _), statuses, t_fails), logs = jax.lax.scan(chunk, carry0, jnp.arange(T.n_log // C))
    logs = jax.tree.map(lambda a: a.reshape((T.n_log,) + a.shape[2:]), logs)
    return tuple(
        dict(logs=lg, x_final=x, status=st, t_fail=tf) for lg, x, st, tf in zip(logs, xs_final, statuses, t_fails)
    )


def closed_loop_one(plant: Plant, controller: Controller, setup: Setup, key: jax.Array):
    """The run of one controller: ``dict(logs, x_final, status, t_fail)``."""
    return grouped_closed_loop(plant, (controller,), setup, key)[0]


def _record_template(plant: Plant, controller: Controller, setup: Setup) -> dict:
    """Zeros shaped like one logged record, from the contracts (tracing the control period for
    them doubled the tracing)."""
    n_y, n_u = setup.noise_std.shape[0], len(plant.input_signals)
    return dict(
        t=jnp.zeros(()),
        x=jnp.zeros_like(setup.x0),
        y=jnp.zeros(n_y),
        u_cmd=jnp.zeros(n_u),
        u=jnp.zeros(n_u),
        r=setup.reference(jnp.zeros(())),
        tel={s.name: jnp.zeros(()) for s in controller.telemetry_signals},
        param={n: jnp.zeros_like(jnp.asarray(getattr(plant, n), dtype=float)) for n in set(setup.events.params)},
    )


class _LogLayout:
    """Where each signal of a logged record sits in its packed float64 vector."""

    def __init__(self, template):
        leaves, self.tree = jax.tree.flatten(template)
        self.shapes = [tuple(jnp.shape(leaf)) for leaf in leaves]
        self.sizes = [int(np.prod(s, dtype=int)) for s in self.shapes]

    def pack(self, record):
        """The record as one vector ``(F,)`` (every leaf is float64)."""
        return jnp.concatenate([jnp.ravel(leaf) for leaf in jax.tree.leaves(record)])

    def unpack(self, packed):
        """The logs as the record's tree; ``packed`` is ``(..., F)`` (NumPy: views, no copy)."""
        out, i = [], 0
        for shape, n in zip(self.shapes, self.sizes):
            out.append(packed[..., i : i + n].reshape(packed.shape[:-1] + shape))
            i += n
        return jax.tree.unflatten(self.tree, out)


def log_layout(plant: Plant, controller: Controller, setup: Setup) -> _LogLayout:
    """The layout of ``controller``'s packed logs (``grouped_closed_loop(..., packed_logs=True)``)."""
    return _LogLayout(jax.eval_shape(_record_template, plant, controller, setup))


def _like(tree, anchor):
    """``tree`` unchanged, but batched wherever ``anchor`` is (under ``vmap``). A scan whose
    initial carry is unbatched while its body makes it batched is traced again until the
    batching settles; for the three nested scans of a run under ``vmap`` that re-traces the
    control period several times."""
    same = jnp.all(anchor == anchor)
    return jax.tree.map(lambda a: _select(same, a, a), tree)


def _select(pred, a, b):
    """``jnp.where(pred, a, b)`` for a scalar ``pred`` and ``a``, ``b`` of one shape and dtype,
    as one ``lax.select``: ``jnp.where`` is a nested ``jit`` that is traced, batched and lowered
    on its own, and the tree maps of a closed loop call it hundreds of times."""
    return jax.lax.select(jnp.broadcast_to(pred, jnp.shape(a)), a, b)
