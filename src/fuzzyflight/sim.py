"""The simulator: a nested ``lax.scan`` over logged samples, control periods and
integration sub-steps.

Structure of one run (all inside one ``jit``)::

    for each chunk of C log samples (outer scan):           noise for the chunk drawn at once
      for each log sample i (scan, C):                      t = i * log_period
        for each control period k in the sample (n_cpl):    t_k = k * control_period
            y_k   = h(x_k) + d_out(t_k) + noise             measurement
            u_k   = controller.step(state, t_k, y_k, r(t_k))
            x_k+1 = n_sub fixed steps (RK4 or Euler) of dx/dt = f(x, sat(u_k) + d_in(t), d(t))
                    with u_k held (zero-order hold); the sub-steps are unrolled
        log (t_k, x_k, y_k, u_k, sat(u_k), r_k, telemetry_k, event-driven parameters) of the
        first control period

Run status is checked once per log sample (at the end of each block of ``n_cpl``
control periods, to keep the per-step cost low): a non-finite state, controller
state, command or telemetry sets ``non_finite``; a state outside the scenario's
bounds sets ``out_of_bounds``; ``t_fail`` is the end of the block in which it
happened. The run is then frozen at the start of that block, so the logs never
contain NaN and the other runs of a batch are unaffected.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ._pytree import pytree_dataclass, static
from .controller import Controller
from .plant import Plant
from .reference import Reference
from .signals import Waveform


class RunStatus(enum.IntEnum):
    """Outcome of one simulation run."""

    completed = 0
    non_finite = 1
    out_of_bounds = 2

    def __str__(self) -> str:
        return self.name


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


# -- run-time scenario objects (pytrees) --------------------------------------------------
@pytree_dataclass
class Timing:
    """Static time grid: ``control_period = n_sub·dt``, ``log_period = n_cpl·control_period``."""

    dt: float = static()
    n_sub: int = static()
    n_cpl: int = static()
    n_log: int = static()
    integrator: str = static("rk4")
    unroll: int = static(1)

    @property
    def control_period(self) -> float:
        return self.dt * self.n_sub

    @property
    def log_period(self) -> float:
        return self.control_period * self.n_cpl

    @property
    def duration(self) -> float:
        return self.log_period * self.n_log


@pytree_dataclass
class Events:
    """Parameter events: at time ``t[e]`` parameter ``params[e]`` is set/added/scaled by ``value[e]``.

    Events are applied in order of time; the plant seen by the dynamics during an
    integration step is the plant at the start of that step.
    """

    params: tuple[str, ...] = static(())
    ops: tuple[str, ...] = static(())
    t: jnp.ndarray = None
    value: jnp.ndarray = None

    def apply(self, plant: Plant, t: jnp.ndarray) -> Plant:
        if not self.params:
            return plant
        changes: dict[str, jnp.ndarray] = {}
        for e, (name, op) in enumerate(zip(self.params, self.ops)):
            cur = changes.get(name, getattr(plant, name))
            on = t >= self.t[e]
            v = self.value[e]
            new = {"set": v + 0.0 * cur, "add": cur + v, "scale": cur * v}[op]
            changes[name] = jnp.where(on, new, cur)
        return dataclasses.replace(plant, **changes)


@pytree_dataclass
class Channels:
    """Additive waveforms on some components of a vector of length ``size``."""

    size: int = static(0)
    index: tuple[int, ...] = static(())
    waves: tuple[Waveform, ...] = ()

    def __call__(self, t: jnp.ndarray, t_hold: jnp.ndarray | None = None) -> jnp.ndarray:
        out = jnp.zeros(self.size)
        for i, w in zip(self.index, self.waves):
            out = out.at[i].add(w(t, t_hold))
        return out


@pytree_dataclass
class Setup:
    """Everything a run needs besides the plant and the controller (see :mod:`fuzzyflight.scenarios`)."""

    timing: Timing
    reference: Reference
    x0: jnp.ndarray
    events: Events
    d_dynamics: Channels
    d_input: Channels
    d_output: Channels
    noise_std: jnp.ndarray
    lower: jnp.ndarray
    upper: jnp.ndarray
    has_noise: bool = static(False)


# -- the closed loop ---------------------------------------------------------------------
def _closed_loop(plant: Plant, controller: Controller, setup: Setup, key: jax.Array):
    T = setup.timing
    step = INTEGRATORS[T.integrator]
    dt, Tc = T.dt, T.control_period
    n_y = setup.noise_std.shape[0]

    def applied(p: Plant, t, u_cmd, t_hold=None):
        return p.saturate(u_cmd) + setup.d_input(t, t_hold)

    def integrate(x, k, u_cmd):
        def f_at(p, t0):
            return lambda t, x: p.dynamics(t, x, applied(p, t, u_cmd, t0), setup.d_dynamics(t, t0))

        def one(j, x):
            t = k * Tc + j * dt
            return step(f_at(setup.events.apply(plant, t), t), t, x, dt)

        if T.n_sub <= 16:
            for j in range(T.n_sub):
                x = one(j, x)
            return x
        return jax.lax.fori_loop(0, T.n_sub, one, x, unroll=8)

    def control(carry, noise, k_ctrl):
        x, cstate, k = carry
        t = k * Tc
        p = setup.events.apply(plant, t)
        y = p.output(x) + setup.d_output(t)
        if setup.has_noise:
            y = y + setup.noise_std * noise
        r = setup.reference(t)
        cstate, u_cmd, tel = controller.step(cstate, t, y, r, k_ctrl)
        record = dict(t=t, x=x, y=y, u_cmd=u_cmd, u=applied(p, t, u_cmd), r=r, tel=tel,
                      param={n: getattr(p, n) for n in set(setup.events.params)})
        return (integrate(x, k, u_cmd), cstate, k + 1), record

    k_noise_root, k_ctrl_root = jax.random.split(key)

    # random numbers are drawn for a chunk of C log blocks at once: one PRNG call per chunk
    # (per-call cost dominates for the few numbers a control period needs)
    C = max(c for c in range(1, min(T.n_log, max(1, 1024 // T.n_cpl)) + 1) if T.n_log % c == 0)

    def chunk_randomness(chunk):
        """Noise ``(C, n_cpl, n_y)`` and controller keys ``(C, n_cpl)`` for one chunk of log blocks."""
        noise = (jax.random.normal(jax.random.fold_in(k_noise_root, chunk), (C, T.n_cpl, n_y))
                 if setup.has_noise else jnp.zeros((C, T.n_cpl, 0)))
        keys = (jax.random.split(jax.random.fold_in(k_ctrl_root, chunk), (C, T.n_cpl))
                if controller.stochastic else jnp.broadcast_to(key, (C, T.n_cpl)))
        return noise, keys

    def _sum(tree):
        return sum(jnp.sum(leaf) for leaf in jax.tree.leaves(tree) if jnp.issubdtype(jnp.result_type(leaf), jnp.floating))

    def log_block(carry, randomness):
        """n_cpl control periods; the run status is checked once, at the end of the block."""
        (x, cstate, k), status, t_fail = carry
        noise, keys = randomness
        inner, record = control((x, cstate, k), noise[0], keys[0])
        if T.n_cpl - 1 <= T.unroll:  # straight-line code: no loop overhead between control steps
            for j in range(1, T.n_cpl):
                inner = control(inner, noise[j], keys[j])[0]
        else:
            inner, _ = jax.lax.scan(lambda c, nk: (control(c, *nk)[0], None), inner, (noise[1:], keys[1:]),
                                    unroll=T.unroll)
        x_new, cstate_new, k_new = inner
        # one reduction: a sum is finite iff every term is (NaN/inf propagate)
        finite = jnp.isfinite(x_new.sum() + _sum(cstate_new) + record["u_cmd"].sum() + _sum(record["tel"]))
        inside = jnp.all((x_new >= setup.lower) & (x_new <= setup.upper))
        fresh = jnp.where(finite, jnp.where(inside, RunStatus.completed, RunStatus.out_of_bounds),
                          RunStatus.non_finite)
        ok = status == RunStatus.completed
        status = jnp.where(ok, fresh, status)
        t_fail = jnp.where(ok & (fresh != RunStatus.completed), k_new * Tc, t_fail)
        go = status == RunStatus.completed
        x_out = jnp.where(go, x_new, x)
        cstate_out = jax.tree.map(lambda a, b: jnp.where(go, a, b), cstate_new, cstate)
        return ((x_out, cstate_out, k_new), status, t_fail), record

    x0 = setup.x0
    p0 = setup.events.apply(plant, 0.0)
    y0 = p0.output(x0) + setup.d_output(0.0)
    cstate0 = controller.init(y0, setup.reference(0.0))
    carry0 = ((x0, cstate0, jnp.asarray(0, dtype=jnp.int64)), jnp.asarray(RunStatus.completed, dtype=jnp.int32),
              jnp.asarray(jnp.nan))
    def chunk(carry, c):
        return jax.lax.scan(log_block, carry, chunk_randomness(c))

    ((x_final, _, _), status, t_fail), logs = jax.lax.scan(chunk, carry0, jnp.arange(T.n_log // C))
    logs = jax.tree.map(lambda a: a.reshape((T.n_log,) + a.shape[2:]), logs)
    return dict(logs=logs, x_final=x_final, status=status, t_fail=t_fail)


_run = jax.jit(_closed_loop)


@functools.lru_cache(maxsize=None)
def _batched(plant_axis, controller_axis, setup_axis):
    return jax.jit(jax.vmap(_closed_loop, in_axes=(plant_axis, controller_axis, setup_axis, 0)))


def _key(seed: int | jax.Array) -> jax.Array:
    if isinstance(seed, (int, np.integer)):
        return jax.random.key(int(seed))
    return seed


def simulate(plant: Plant, controller: Controller, setup: Any, seed: int | jax.Array = 0, *, name: str | None = None):
    """Simulate one closed-loop run.

    Parameters
    ----------
    plant
        The plant actually simulated (true parameters).
    controller
        A controller built from the nominal plant.
    setup
        A :class:`Setup`, or a :class:`fuzzyflight.scenarios.Scenario` (resolved against ``plant``).
    seed
        Integer seed or a ``jax.random`` key; the run is a deterministic function of it.
    name
        Label of the run in the trajectory (defaults to the controller's name).

    Returns
    -------
    fuzzyflight.trajectory.Trajectory
    """
    from .trajectory import Trajectory

    setup = _as_setup(setup, plant)
    out = jax.device_get(_run(plant, controller, setup, _key(seed)))
    return Trajectory.from_run(out, plant, controller, setup, name=name or controller.name)


def simulate_batch(
    plant: Plant,
    controller: Controller,
    setup: Any,
    seeds: int | list[int] | np.ndarray | jax.Array,
    *,
    batched_plant: bool = False,
    batched_controller: bool = False,
    batched_setup: bool = False,
    name: str | None = None,
):
    """Simulate a batch of runs with ``vmap`` over a leading batch axis.

    Parameters
    ----------
    seeds
        Number of runs (seeds ``0..B-1``), a sequence of integer seeds, or a batch of keys.
    batched_plant, batched_controller, batched_setup
        Whether ``plant``/``controller``/``setup`` carry a leading batch axis on every leaf
        (e.g. stacked with :func:`stack`), for parameter sweeps, Monte Carlo over
        parameters, or tuning several gain vectors at once.

    Returns
    -------
    fuzzyflight.trajectory.TrajectoryBatch
    """
    from .trajectory import TrajectoryBatch

    if isinstance(seeds, (int, np.integer)):
        seeds = np.arange(int(seeds))
    if isinstance(seeds, jax.Array) and jnp.issubdtype(seeds.dtype, jax.dtypes.prng_key):
        keys = seeds
    else:
        keys = jax.vmap(jax.random.key)(jnp.asarray(np.asarray(seeds, dtype=np.int64)))
    if not batched_setup:
        setup = _as_setup(setup, plant if not batched_plant else jax.tree.map(lambda a: a[0], plant))
    fn = _batched(0 if batched_plant else None, 0 if batched_controller else None, 0 if batched_setup else None)
    B = keys.shape[0]
    args = _shard((plant, controller, setup, keys), (batched_plant, batched_controller, batched_setup, True), B)
    out = jax.tree.map(lambda a: a[:B], jax.device_get(fn(*args)))
    return TrajectoryBatch.from_run(out, plant, controller, setup, name=name or controller.name)


def _shard(args: tuple, batched: tuple[bool, ...], B: int) -> tuple:
    """Split the batch axis over the local devices (one XLA host device per core on CPU, see
    ``fuzzyflight/__init__.py``); the batch is padded with copies of its last run to a multiple of
    the device count and the padding is dropped from the results."""
    devices = jax.local_devices()[:B]  # never more devices than runs
    n = len(devices)
    if n == 1:
        return args
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    pad = (-B) % n
    sharding = NamedSharding(Mesh(np.array(devices), ("batch",)), PartitionSpec("batch"))

    def place(a):
        if pad:
            a = jnp.concatenate([a, jnp.repeat(a[-1:], pad, axis=0)])
        return jax.device_put(a, sharding)

    return tuple(jax.tree.map(place, a) if b else a for a, b in zip(args, batched))


def stack(items: list[Any]) -> Any:
    """Stack a list of pytrees with identical structure along a new leading axis."""
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *items)


def _as_setup(setup: Any, plant: Plant) -> Setup:
    if isinstance(setup, Setup):
        return setup
    return setup.setup(plant)
