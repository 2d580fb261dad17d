"""The simulator: a nested ``lax.scan`` over logged samples, control periods and
integration sub-steps.

Structure of one run (all inside one ``jit``)::

    for each chunk of C log samples (outer scan):           controller keys for the chunk drawn at once
      for each log sample i (scan, C):                      t = i * log_period
        for each control period k in the sample (n_cpl):    t_k = k * control_period
            y_k   = h(x_k) + d_out(t_k) + σ·n_k             measurement, n_k from fuzzyflight._noise (a kernel of its own)
            u_k   = controller.step(state, t_k, y_k, r(t_k))
            x_k+1 = n_sub fixed steps (RK4 or Euler) of dx/dt = f(x, sat(u_k) + d_in(t), d(t))
                    with u_k held (zero-order hold); up to 4 sub-steps unrolled, more in a rolled loop
        log (t_k, x_k, y_k, u_k, sat(u_k), r_k, telemetry_k, event-driven parameters) of the
        first control period

Run status is checked once per log sample (at the end of each block of ``n_cpl``
control periods, to keep the per-step cost low): a non-finite state, controller
state, command or telemetry sets ``non_finite``; a state outside the scenario's
bounds sets ``out_of_bounds``; ``t_fail`` is the end of the block in which it
happened. The run is then frozen at the start of that block, so the logs never
contain NaN and the other runs of a batch are unaffected.

Batches (:func:`simulate_batch`) ``vmap`` this function over a leading batch axis of seeds (and
optionally of plants, controllers or setups) and shard that axis over the local devices (see
:func:`fuzzyflight.configure`). With ``metrics=...`` the metrics of each run are computed inside
the same ``jit`` (:class:`fuzzyflight.metrics.MetricPlan`) and runs are processed ``chunk_size``
at a time: only a :class:`~fuzzyflight.metrics.BatchMetrics` reaches the host, and at most one
chunk of logs exists at once.

The run command flies a group of controllers in one loop (``_closed_loop`` takes a tuple): the
same plant, setup, noise and keys, the plant's output and integration vectorised over their
states, a status and a freeze per controller; its logs leave the loops packed, one vector per
controller and log sample (:func:`log_layout` unpacks them).
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from . import _noise, _threefry
from ._devices import computed_once, gc_paused
from ._devices import jit as _jit
from .controller import Controller
from .errors import ConfigError
from .metrics import BatchMetrics, MetricOptions, MetricPlan, default_chunk_size
from .plant import Plant
from .setup import Channels, Events, RunStatus, Setup, Timing, log_columns, signal_table  # noqa: F401
from .trajectory import Trajectory, TrajectoryBatch

if TYPE_CHECKING:
    from .scenarios import Scenario

__all__ = ["simulate", "simulate_batch", "stack", "rk4_step", "euler_step", "INTEGRATORS"]

# Channels, Events, RunStatus and Timing stay importable from here for earlier code; they are
# defined in fuzzyflight.setup.

# -- integrators ------------------------------------------------------------------------
def rk4_step(f, t, x, h):
    """Classical fourth-order Runge–Kutta step of ``dx/dt = f(t, x)`` with step ``h``."""
    k1 = f(t, x)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = f(t + h, x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def euler_step(f, t, x, h):
    """Explicit Euler step of ``dx/dt = f(t, x)`` with step ``h``."""
    return x + h * f(t, x)


INTEGRATORS = {"rk4": rk4_step, "euler": euler_step}


# -- the closed loop ---------------------------------------------------------------------
def _closed_loop(plant: Plant, controllers: tuple[Controller, ...], setup: Setup, key: jax.Array, *,
                 packed_logs: bool = False, checkpoint: bool = False):
    """Runs of N controllers against the same plant, setup and noise, in one loop.

    Returns one ``dict(logs, x_final, status, t_fail)`` per controller, each what a run of that
    controller alone gives (to round-off: for N > 1 the plant's output and integration are
    vectorised over the N states, so they are one copy in the program instead of N; the payload
    scenario's six closed loops compiled 6.4 s apart and 3.7 s together). With one controller
    the program is that of the controller alone: nothing is stacked.

    ``packed_logs``: each controller's logs as one ``(n_log, F)`` array (:func:`log_layout`
    unpacks it) instead of one array per signal. Each logged signal is stacked by both scans,
    reshaped and moved by the batching, a kernel every time: packed, the payload scenario's
    group of three controllers has 322 kernels instead of 496 and compiles in 3.1 s of CPU
    instead of 3.8, with the same run time. For logs that go to the host (a few runs); a large
    batch whose metrics read the logs in the same program is faster per signal (1000 payload
    runs: 12.4 s per signal, 16.3 s packed and unpacked in the program: strided reads).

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

        # a few substeps are unrolled; more run in a rolled loop: the 10 RK4 substeps of the
        # attitude scenarios, unrolled, were 40 copies of the plant in the program and half its
        # compile time (batched do-afsmpc closed loop: trace + compile 7.5 → 4.8 s, same run
        # time); unrolled twice, 24 more kernels than rolled, for no measurable run time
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
            # fused into their consumers, XLA:CPU drew them once per consumer (2× the CPU time per
            # vehicle-step); drawn for 1000 steps at once, the transposes and copies to the scan's
            # layout cost 10 % more than this. Every controller sees the same noise.
            n_k = computed_once(_noise.standard_normal(seed, k.astype(jnp.uint64) * n_y + channel), t)
            ys = tuple(y + setup.noise_std * n_k for y in ys)
        r = setup.reference(t)
        stepped = [c.step(cs, t, y, r, k_ctrl) for c, cs, y in zip(controllers, cstates, ys)]
        cstates = tuple(o[0] for o in stepped)
        u_cmds = tuple(o[1] for o in stepped)
        param = {n: getattr(p, n) for n in set(setup.events.params)}
        records = tuple(dict(t=t, x=x, y=y, u_cmd=u_cmd, u=applied(p.saturate(u_cmd), t), r=r, tel=o[2], param=param)
                        for x, y, u_cmd, o in zip(xs, ys, u_cmds, stepped))
        return (each(lambda x, u: integrate(x, k, u), xs, u_cmds), cstates, k + 1), records

    templates = [_record_template(plant, c, setup) for c in controllers]
    layouts = [_LogLayout(tp) for tp in templates] if packed_logs else None

    # controller keys are split for a chunk of C log blocks at once: one PRNG call per chunk
    # (per-call cost dominates for the few keys a control period needs); every controller gets
    # the same keys (a non-stochastic one ignores them)
    C = max(c for c in range(1, min(T.n_log, max(1, 1024 // T.n_cpl)) + 1) if T.n_log % c == 0)

    def chunk_keys(chunk):
        """Controller keys ``(C, n_cpl)`` for one chunk of log blocks."""
        if any(c.stochastic for c in controllers):
            return _threefry.split(_threefry.fold_in(k_ctrl_root, chunk), (C, T.n_cpl))
        return jnp.broadcast_to(key, (C, T.n_cpl))

    def _sum(tree):
        return sum(jnp.sum(leaf) for leaf in jax.tree.leaves(tree) if jnp.issubdtype(jnp.result_type(leaf), jnp.floating))

    def log_block(carry, k_ctrl):
        """n_cpl control periods; the run status is checked once, at the end of the block."""
        (xs, cstates, k), statuses, t_fails = carry
        # ONE copy of the control period in the program (tracing the logged period separately
        # doubled compile time); the first period's record is put into the carry by a
        # conditional on the shared step counter, which runs faster than stacking every
        # period's record as scan outputs or selecting it at every period (payload loop: ≈ 5 %)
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
        for x, x_new, cs, cs_new, record, status, t_fail in zip(xs, xs_new, cstates, cstates_new, records, statuses,
                                                               t_fails):
            # one reduction: a sum is finite iff every term is (NaN/inf propagate)
            finite = jnp.isfinite(x_new.sum() + _sum(cs_new) + record["u_cmd"].sum() + _sum(record["tel"]))
            # lower ≤ x ≤ upper as a float max (exact: a − b ≤ 0 iff a ≤ b); see fuzzyflight.metrics.count
            inside = jnp.max(jnp.maximum(setup.lower - x_new, x_new - setup.upper)) <= 0.0
            fresh = jnp.where(finite, jnp.where(inside, RunStatus.completed, RunStatus.out_of_bounds),
                              RunStatus.non_finite)
            ok = status == RunStatus.completed
            status = jnp.where(ok, fresh, status)
            t_fail = jnp.where(ok & (fresh != RunStatus.completed), k_new * Tc, t_fail)
            go = status == RunStatus.completed
            out.append((jnp.where(go, x_new, x), jax.tree.map(lambda a, b: _select(go, a, b), cs_new, cs), status,
                        t_fail))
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
    carry0 = ((xs0, cstates0, jnp.asarray(0, dtype=jnp.int64)), *_like(((status0,) * N, (jnp.asarray(jnp.nan),) * N),
                                                                        seed))

    block = jax.checkpoint(log_block) if checkpoint else log_block

    def chunk(carry, c):
        return jax.lax.scan(block, carry, chunk_keys(c))

    ((xs_final, _, _), statuses, t_fails), logs = jax.lax.scan(chunk, carry0, jnp.arange(T.n_log // C))
    logs = jax.tree.map(lambda a: a.reshape((T.n_log,) + a.shape[2:]), logs)
    return tuple(dict(logs=lg, x_final=x, status=st, t_fail=tf) for lg, x, st, tf in zip(logs, xs_final, statuses, t_fails))


def _closed_loop_one(plant: Plant, controller: Controller, setup: Setup, key: jax.Array):
    """The run of one controller: ``dict(logs, x_final, status, t_fail)``."""
    return _closed_loop(plant, (controller,), setup, key)[0]


def _record_template(plant: Plant, controller: Controller, setup: Setup) -> dict:
    """Zeros shaped like one logged record, from the contracts (tracing the control period for
    them doubled the tracing)."""
    n_y, n_u = setup.noise_std.shape[0], len(plant.input_signals)
    return dict(t=jnp.zeros(()), x=jnp.zeros_like(setup.x0), y=jnp.zeros(n_y), u_cmd=jnp.zeros(n_u),
                u=jnp.zeros(n_u), r=setup.reference(jnp.zeros(())),
                tel={s.name: jnp.zeros(()) for s in controller.telemetry_signals},
                param={n: jnp.zeros_like(jnp.asarray(getattr(plant, n), dtype=float))
                       for n in set(setup.events.params)})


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
            out.append(packed[..., i:i + n].reshape(packed.shape[:-1] + shape))
            i += n
        return jax.tree.unflatten(self.tree, out)


def log_layout(plant: Plant, controller: Controller, setup: Setup) -> _LogLayout:
    """The layout of ``controller``'s packed logs (``_closed_loop(..., packed_logs=True)``)."""
    return _LogLayout(jax.eval_shape(_record_template, plant, controller, setup))


def _like(tree, anchor):
    """``tree`` unchanged, but batched wherever ``anchor`` is (under ``vmap``). A scan whose
    initial carry is unbatched while its body makes it batched is traced again until the
    batching settles; for the three nested scans of a run under ``vmap`` that re-traced the
    control period 8 times and was most of the tracing time."""
    same = jnp.all(anchor == anchor)
    return jax.tree.map(lambda a: _select(same, a, a), tree)


def _select(pred, a, b):
    """``jnp.where(pred, a, b)`` for a scalar ``pred`` and ``a``, ``b`` of one shape and dtype,
    as one ``lax.select``: ``jnp.where`` is a nested ``jit`` that is traced, batched and lowered
    on its own, and the tree maps of a closed loop call it hundreds of times."""
    return jax.lax.select(jnp.broadcast_to(pred, jnp.shape(a)), a, b)


_run = _jit(_closed_loop_one)


@functools.lru_cache(maxsize=None)
def _batched(plant_axis, controller_axis, setup_axis):
    return _jit(jax.vmap(_closed_loop_one, in_axes=(plant_axis, controller_axis, setup_axis, 0)))


@functools.lru_cache(maxsize=64)
def _batched_metrics(plant_axis, controller_axis, setup_axis, plan: MetricPlan, table):
    """The batched closed loop reduced, inside the same ``jit``, to the plan's metrics: the logs
    of the batch never leave the computation."""

    def one(plant, controller, setup, key):
        out = _closed_loop_one(plant, controller, setup, key)
        cols = log_columns(out["logs"], table, only=plan.needed, xp=jnp)
        return dict(values=plan(out["logs"]["t"], cols), status=out["status"], t_fail=out["t_fail"])

    return _jit(jax.vmap(one, in_axes=(plant_axis, controller_axis, setup_axis, 0)))


def log_bytes(setup: Setup, table) -> int:
    """Bytes of the logs of one run (float64, every signal of ``table`` and the time) of a
    metrics-only batch: what bounds its chunk size."""
    return 8 * setup.timing.n_log * (len(table) + 1)


def _key(seed: int | jax.Array) -> jax.Array:
    if isinstance(seed, (int, np.integer)):
        return jax.random.key(int(seed))
    return seed


def simulate(plant: Plant, controller: Controller, setup: "Setup | Scenario", seed: int | jax.Array = 0, *,
             name: str | None = None) -> Trajectory:
    """Simulate one closed-loop run.

    Parameters
    ----------
    plant
        The plant actually simulated (true parameters).
    controller
        A controller built from the nominal plant.
    setup
        A :class:`~fuzzyflight.setup.Setup`, or a :class:`~fuzzyflight.scenarios.Scenario`
        (its :meth:`~fuzzyflight.scenarios.Scenario.setup` for ``plant``).
    seed
        Integer seed or a ``jax.random`` key; the run is a deterministic function of it.
    name
        Label of the run in the trajectory (defaults to the controller's name).
    """
    setup = _as_setup(setup, plant)
    table = signal_table(plant, controller, setup)
    setup.timing.check_size(len(table), 1)
    with gc_paused():
        out = jax.device_get(_run(plant, controller, setup, _key(seed)))
    return Trajectory.from_run(out, table, name=name or controller.name,
                               meta={"plant": plant.name, "controller": controller.name})


def simulate_batch(
    plant: Plant,
    controller: Controller,
    setup: "Setup | Scenario",
    seeds: int | Sequence[int] | np.ndarray | jax.Array,
    *,
    batched_plant: bool = False,
    batched_controller: bool = False,
    batched_setup: bool = False,
    name: str | None = None,
    metrics: Sequence[MetricOptions | Mapping[str, Any]] | MetricPlan | None = None,
    keep_logs: bool | None = None,
    chunk_size: int | None = None,
) -> TrajectoryBatch | BatchMetrics:
    """Simulate a batch of runs with ``vmap`` over a leading batch axis.

    Parameters
    ----------
    seeds
        Number of runs (seeds ``0..B-1``), a sequence of integer seeds, or a batch of keys.
    batched_plant, batched_controller, batched_setup
        Whether ``plant``/``controller``/``setup`` carry a leading batch axis on every leaf
        (e.g. stacked with :func:`stack`), for parameter sweeps, Monte Carlo over
        parameters, or tuning several gain vectors at once.
    metrics
        Metric entries (:class:`~fuzzyflight.metrics.MetricOptions`, ``[[metrics]]``-shaped
        dicts, or a :class:`~fuzzyflight.metrics.MetricPlan`): return their values as a
        :class:`~fuzzyflight.metrics.BatchMetrics` instead of the trajectories.
    keep_logs
        With ``metrics``: also keep the logs (``BatchMetrics.batch``). Default: ``False`` with
        ``metrics`` (the logs never reach the host), ``True`` without (which requires it).
    chunk_size
        Runs simulated per call; at most one chunk of logs exists at a time. Default: the whole
        batch when the logs are kept, else :func:`fuzzyflight.metrics.default_chunk_size`
        (256 runs per device, fewer where their logs would exceed 1 GiB).

    Returns
    -------
    TrajectoryBatch, or BatchMetrics when ``metrics`` is given.
    """
    keys = _keys(seeds)
    B = int(keys.shape[0])
    if B < 1:
        raise ConfigError("a batch needs at least one run")
    first = jax.tree.map(lambda a: a[0], plant) if batched_plant else plant
    if not batched_setup:
        setup = _as_setup(setup, first)
    elif not isinstance(setup, Setup):
        raise ConfigError("batched_setup=True needs a stacked Setup (fuzzyflight.sim.stack of Setup objects)")
    ctrl0 = jax.tree.map(lambda a: a[0], controller) if batched_controller else controller
    setup0 = jax.tree.map(lambda a: a[0], setup) if batched_setup else setup
    table = signal_table(first, ctrl0, setup0)
    keep = (metrics is None) if keep_logs is None else bool(keep_logs)
    if keep:  # every run's logs at once; a metrics-only batch holds one chunk of them at a time
        setup0.timing.check_size(len(table), B)
    if metrics is None and not keep:
        raise ConfigError("keep_logs=False needs metrics=... (there would be nothing to return)")
    if chunk_size is not None and (int(chunk_size) != chunk_size or chunk_size < 1):
        raise ConfigError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    plan = None
    if metrics is not None:
        units = {f"{g}.{n}": u for g, n, u, _ in table}
        plan = metrics if isinstance(metrics, MetricPlan) else MetricPlan(metrics, units)
        missing = [s for s in plan.needed if s not in units]
        if missing:
            raise ConfigError(f"the metric plan reads signals this run does not log: {', '.join(missing)}")
    axes = (0 if batched_plant else None, 0 if batched_controller else None, 0 if batched_setup else None)
    flags = (batched_plant, batched_controller, batched_setup, True)
    args = (plant, controller, setup, keys)
    meta = {"plant": first.name, "controller": ctrl0.name}
    if keep:
        chunk = B if chunk_size is None else int(chunk_size)
        with gc_paused():
            out = _concat(_chunks(_batched(*axes), args, flags, B, chunk))
        tb = TrajectoryBatch.from_run(out, table, name=name or ctrl0.name, meta=meta)
        return tb if plan is None else _batch_metrics(plan, tb.t, tb.signals, tb.status, tb.t_fail, batch=tb)
    n_dev = len(jax.local_devices())
    chunk = int(chunk_size) if chunk_size is not None else default_chunk_size(log_bytes(setup0, table), n_dev, B)
    with gc_paused():
        out = _concat(_chunks(_batched_metrics(*axes, plan, tuple(table)), args, flags, B, min(chunk, B)))
    return BatchMetrics(plan.names, plan.rows(out["values"]), plan.units, np.asarray(out["status"]),
                        np.asarray(out["t_fail"]))


def _batch_metrics(plan: MetricPlan, t, signals, status, t_fail, batch=None) -> BatchMetrics:
    return BatchMetrics(plan.names, plan.rows(plan.batch(t, signals)), plan.units, np.asarray(status),
                        np.asarray(t_fail), batch)


def _keys(seeds) -> jax.Array:
    if isinstance(seeds, (int, np.integer)):
        seeds = np.arange(int(seeds))
    if isinstance(seeds, jax.Array) and jnp.issubdtype(seeds.dtype, jax.dtypes.prng_key):
        return seeds
    return jax.vmap(jax.random.key)(jnp.asarray(np.asarray(seeds, dtype=np.int64)))


def _chunks(fn, args: tuple, batched: tuple[bool, ...], B: int, chunk: int) -> list[dict]:
    """Run ``fn`` on consecutive chunks of ``chunk`` runs (the last one padded, so ``fn`` is
    compiled once) and bring each chunk's outputs to the host before the next starts."""
    out = []
    for i in range(0, B, chunk):
        n = min(chunk, B - i)
        part = tuple(jax.tree.map(lambda a: _pad(a[i:i + n], chunk), a) if b else a for a, b in zip(args, batched))
        res = jax.device_get(fn(*_shard(part, batched, chunk)))
        out.append(jax.tree.map(lambda a: a[:n], res))
    return out


def _concat(parts: list[dict]) -> dict:
    return parts[0] if len(parts) == 1 else jax.tree.map(lambda *xs: np.concatenate(xs), *parts)


def _pad(a, size: int):
    """``a`` with its last row repeated up to ``size`` rows."""
    k = a.shape[0]
    return a if k == size else jnp.concatenate([a, jnp.repeat(a[-1:], size - k, axis=0)])


def _shard(args: tuple, batched: tuple[bool, ...], B: int) -> tuple:
    """Split the batch axis over the local devices (several XLA host devices on CPU after
    :func:`fuzzyflight.configure`); the batch is padded with copies of its last run to a multiple
    of the device count (the caller drops the padding from the results)."""
    devices = jax.local_devices()[:B]  # never more devices than runs
    n = len(devices)
    if n == 1:
        return args
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    pad = (-B) % n
    sharding = NamedSharding(Mesh(np.array(devices), ("batch",)), PartitionSpec("batch"))

    def place(a):
        return jax.device_put(_pad(a, B + pad), sharding)

    return tuple(jax.tree.map(place, a) if b else a for a, b in zip(args, batched))


def stack(items: list[Any]) -> Any:
    """Stack a list of pytrees with identical structure along a new leading axis."""
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *items)


def _as_setup(setup: "Setup | Scenario", plant: Plant) -> Setup:
    if isinstance(setup, Setup):
        return setup
    if not callable(getattr(setup, "setup", None)):
        raise ConfigError(f"expected a fuzzyflight Setup or Scenario, got {type(setup).__name__}")
    return setup.setup(plant)
