"""Simulating closed-loop runs: one run (:func:`simulate`) or a batch (:func:`simulate_batch`).

What one run computes is defined in :mod:`fuzzyflight.core.closed_loop`; the program actually
compiled is the equivalent fast form of :mod:`fuzzyflight.runtime.fast_loop`, batched with
``vmap`` over a leading axis of seeds (and optionally of plants, controllers or setups) and
sharded over the local devices (see :func:`fuzzyflight.configure`). With ``metrics=...`` the
metrics of each run are computed inside the same ``jit``
(:class:`fuzzyflight.core.metrics.MetricPlan`) and runs are processed ``chunk_size`` at a time:
only a :class:`~fuzzyflight.core.metrics.BatchMetrics` reaches the host, and at most one chunk of
logs exists at once.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import jax
import jax.numpy as jnp
import numpy as np

from ..runtime.batch import concat, run_in_chunks
from ..runtime.devices import gc_paused
from ..runtime.devices import jit as _jit
from ..runtime.fast_loop import closed_loop_one
from .controller import Controller
from .errors import ConfigError
from .metrics import BatchMetrics, MetricOptions, MetricPlan, default_chunk_size
from .plant import Plant
from .run_setup import Setup, log_columns, signal_table
from .trajectory import Trajectory, TrajectoryBatch

if TYPE_CHECKING:
    from ..scenarios import Scenario

__all__ = ["simulate", "simulate_batch", "stack"]


_run = _jit(closed_loop_one)


@functools.cache
def _batched(plant_axis, controller_axis, setup_axis):
    return _jit(jax.vmap(closed_loop_one, in_axes=(plant_axis, controller_axis, setup_axis, 0)))


@functools.lru_cache(maxsize=64)
def _batched_metrics(plant_axis, controller_axis, setup_axis, plan: MetricPlan, table):
    """The batched closed loop reduced, inside the same ``jit``, to the plan's metrics: the logs
    of the batch never leave the computation."""

    def one(plant, controller, setup, key):
        out = closed_loop_one(plant, controller, setup, key)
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


def simulate(
    plant: Plant,
    controller: Controller,
    setup: "Setup | Scenario",
    seed: int | jax.Array = 0,
    *,
    name: str | None = None,
) -> Trajectory:
    """Simulate one closed-loop run.

    Parameters
    ----------
    plant
        The plant actually simulated (true parameters).
    controller
        A controller built from the nominal plant.
    setup
        A :class:`~fuzzyflight.core.run_setup.Setup`, or a :class:`~fuzzyflight.scenarios.Scenario`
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
    return Trajectory.from_run(
        out, table, name=name or controller.name, meta={"plant": plant.name, "controller": controller.name}
    )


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
        Metric entries (:class:`~fuzzyflight.core.metrics.MetricOptions`, ``[[metrics]]``-shaped
        dicts, or a :class:`~fuzzyflight.core.metrics.MetricPlan`): return their values as a
        :class:`~fuzzyflight.core.metrics.BatchMetrics` instead of the trajectories.
    keep_logs
        With ``metrics``: also keep the logs (``BatchMetrics.batch``). Default: ``False`` with
        ``metrics`` (the logs never reach the host), ``True`` without (which requires it).
    chunk_size
        Runs simulated per call; at most one chunk of logs exists at a time. Default: the whole
        batch when the logs are kept, else :func:`fuzzyflight.core.metrics.default_chunk_size`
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
        raise ConfigError("batched_setup=True needs a stacked Setup (fuzzyflight.core.sim.stack of Setup objects)")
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
            out = concat(run_in_chunks(_batched(*axes), args, flags, B, chunk))
        tb = TrajectoryBatch.from_run(out, table, name=name or ctrl0.name, meta=meta)
        return tb if plan is None else _batch_metrics(plan, tb.t, tb.signals, tb.status, tb.t_fail, batch=tb)
    n_dev = len(jax.local_devices())
    chunk = int(chunk_size) if chunk_size is not None else default_chunk_size(log_bytes(setup0, table), n_dev, B)
    with gc_paused():
        out = concat(run_in_chunks(_batched_metrics(*axes, plan, tuple(table)), args, flags, B, min(chunk, B)))
    return BatchMetrics(
        plan.names, plan.rows(out["values"]), plan.units, np.asarray(out["status"]), np.asarray(out["t_fail"])
    )


def _batch_metrics(plan: MetricPlan, t, signals, status, t_fail, batch=None) -> BatchMetrics:
    return BatchMetrics(
        plan.names, plan.rows(plan.batch(t, signals)), plan.units, np.asarray(status), np.asarray(t_fail), batch
    )


def _keys(seeds) -> jax.Array:
    if isinstance(seeds, (int, np.integer)):
        seeds = np.arange(int(seeds))
    if isinstance(seeds, jax.Array) and jnp.issubdtype(seeds.dtype, jax.dtypes.prng_key):
        return seeds
    return jax.vmap(jax.random.key)(jnp.asarray(np.asarray(seeds, dtype=np.int64)))


def stack(items: list[Any]) -> Any:
    """Stack a list of pytrees with identical structure along a new leading axis."""
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *items)


def _as_setup(setup: "Setup | Scenario", plant: Plant) -> Setup:
    if isinstance(setup, Setup):
        return setup
    if not callable(getattr(setup, "setup", None)):
        raise ConfigError(f"expected a fuzzyflight Setup or Scenario, got {type(setup).__name__}")
    return setup.setup(plant)
