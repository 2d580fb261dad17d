"""Simulating closed-loop runs: one run (:func:`simulate`) or a batch (:func:`simulate_batch`,
:func:`batch_metrics`).

What one run computes is defined in :mod:`fuzzyflight.core.closed_loop`; the program actually
compiled is the equivalent fast form of :mod:`fuzzyflight.runtime.fast_loop`, batched with
``vmap`` over the runs of a :class:`Batch` (what varies from run to run: seeds, plant
parameters, gains, setup values) and sharded over the local devices (see
:func:`fuzzyflight.configure`). :func:`simulate_batch` keeps every run's logs;
:func:`batch_metrics` computes the metrics of each run inside the same ``jit``
(:class:`fuzzyflight.core.metrics.MetricPlan`), ``chunk_size`` runs at a time: only a
:class:`~fuzzyflight.core.metrics.BatchMetrics` reaches the host, and at most one chunk of logs
exists at once.
"""

from __future__ import annotations

import dataclasses
import functools
import types
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import jax
import jax.numpy as jnp
import numpy as np

from ..runtime.batch import BatchedLeaves, concat, run_in_chunks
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

__all__ = ["Batch", "simulate", "simulate_batch", "batch_metrics", "stack"]


_run = _jit(closed_loop_one)


def _in_axes(axis):
    """A ``vmap`` axis: 0, None, or the per-leaf axes of :class:`~fuzzyflight.runtime.batch.BatchedLeaves`."""
    return axis.in_axes() if isinstance(axis, BatchedLeaves) else axis


@functools.cache
def _batched(plant_axis, controller_axis, setup_axis):
    axes = (plant_axis, controller_axis, _in_axes(setup_axis), 0)
    return _jit(jax.vmap(closed_loop_one, in_axes=axes))


@functools.lru_cache(maxsize=64)
def _batched_metrics(plant_axis, controller_axis, setup_axis, plan: MetricPlan, table):
    """The batched closed loop reduced, inside the same ``jit``, to the plan's metrics: the logs
    of the batch never leave the computation."""

    def one(plant, controller, setup, key):
        out = closed_loop_one(plant, controller, setup, key)
        cols = log_columns(out["logs"], table, only=plan.needed, xp=jnp)
        return dict(values=plan(out["logs"]["t"], cols), status=out["status"], t_fail=out["t_fail"])

    return _jit(jax.vmap(one, in_axes=(plant_axis, controller_axis, _in_axes(setup_axis), 0)))


def log_bytes(setup: Setup, table) -> int:
    """Bytes of the logs of one run (float64, every signal of ``table`` and the time) of a
    metrics-only batch: what bounds its chunk size."""
    return 8 * setup.timing.n_log * (len(table) + 1)


def _key(seed: int | jax.Array) -> jax.Array:
    if isinstance(seed, (int, np.integer)):
        return jax.random.key(int(seed))
    return seed


def _frozen(values: Mapping[str, Any]) -> Mapping[str, Any]:
    return types.MappingProxyType(dict(values))


@dataclasses.dataclass(frozen=True)
class Batch:
    """What varies across the runs of a batch; everything else is the plant, controller and setup
    the batch is simulated with.

    Every mapping holds one value per run along a leading axis of length :attr:`size`: run ``i``
    simulates ``values[i]`` in place of the base object's field.

    Attributes
    ----------
    seeds
        Noise seeds: a number of runs ``B`` (seeds ``0..B-1``), a sequence of integer seeds, or
        a batch of ``jax.random`` keys (:attr:`keys`). Each run is a deterministic function of
        its seed and of its values.
    plant
        ``{parameter: (B, *shape)}``: the simulated (true) plant's parameters, e.g. a model
        mismatch per run (the controller is still the one given); a dotted path reaches a leaf
        of a nested field (``wind.mean``).
    gains
        ``{gain: (B, *shape)}``: the controller's gains, applied with
        :meth:`~fuzzyflight.core.controller.Controller.with_gains` (validated against their
        declared ranges), e.g. several gain vectors of a tuner.
    setup
        ``{path: (B, *shape)}``: leaves of the :class:`~fuzzyflight.core.run_setup.Setup` by
        dotted path, e.g. ``noise_std``, ``x0``, ``events.value``, ``events.t`` or
        ``d_input.waves.0.a`` (a field of the first waveform of the input disturbance). Varying
        ``noise_std`` turns the measurement noise on.
    """

    seeds: Any
    plant: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    gains: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    setup: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        for name in ("plant", "gains", "setup"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        if self.size < 1:
            raise ConfigError("a batch needs at least one run")
        for name in ("plant", "gains", "setup"):
            for path, v in getattr(self, name).items():
                shape = np.shape(v)
                if not shape or shape[0] != self.size:
                    raise ConfigError(
                        f"Batch.{name}[{path!r}] has shape {shape}; expected one value per run, "
                        f"a leading axis of {self.size} (the seeds)"
                    )

    @functools.cached_property
    def keys(self) -> jax.Array:
        """The ``jax.random`` key of each run ``(B,)``."""
        return _keys(self.seeds)

    @property
    def size(self) -> int:
        """Number of runs ``B``."""
        return int(self.keys.shape[0])

    def apply(
        self, plant: Plant, controller: Controller, setup: Setup
    ) -> tuple[tuple[Plant, Controller, Setup], tuple[bool, bool, "bool | BatchedLeaves"]]:
        """The plant, controller and setup of the batch, each stacked along a leading axis of
        :attr:`size` runs where the batch varies it, and whether it is (the ``vmap`` axes). Of the
        setup only the leaves the batch sets are stacked (:class:`BatchedLeaves`): the reference,
        the time grid and every other shared leaf are computed once per batch, not once per run."""
        B = self.size
        if self.plant:
            _check_paths(plant, self.plant, "plant", "parameter")
            plant = _edited(plant, self.plant, B)
        if self.gains:
            controller = stack([controller.with_gains(**{k: v[i] for k, v in self.gains.items()}) for i in range(B)])
        setup_axes: bool | BatchedLeaves = False
        if self.setup:
            if "noise_std" in self.setup and not setup.has_noise:
                setup = dataclasses.replace(setup, has_noise=True)
            base = setup
            for path, v in self.setup.items():
                setup = _replace_path(setup, path, path.split("."), v, runs=B)
            setup_axes = BatchedLeaves.of(base, setup)
        return (plant, controller, setup), (bool(self.plant), bool(self.gains), setup_axes)


def _as_batch(batch: "Batch | int | Sequence[int] | np.ndarray | jax.Array") -> Batch:
    return batch if isinstance(batch, Batch) else Batch(seeds=batch)


def _check_paths(obj, values: Mapping[str, Any], where: str, what: str) -> None:
    known = [f.name for f in dataclasses.fields(obj) if not f.metadata.get("static", False)]
    for path in values:
        if path.split(".")[0] not in known:
            raise ConfigError(f"Batch.{where}: unknown {what} {path!r}; known: {', '.join(known)}")


def _edited(base, values: Mapping[str, Any], B: int):
    """``base`` with every leaf repeated over ``B`` runs and the leaves at ``values``' dotted
    paths replaced by their per-run values."""
    stacked = jax.tree.map(lambda a: jnp.broadcast_to(jnp.asarray(a), (B, *jnp.shape(a))), base)
    for path, v in values.items():
        stacked = _replace_path(stacked, path, path.split("."), v)
    return stacked


def _replace_path(obj, path: str, parts: list[str], value, runs: int | None = None):
    """``obj`` with the leaf at ``parts`` replaced by ``value``: the leaf's per-run values (its own
    shape with ``runs`` first) where ``runs`` is given, else a value of the (already stacked) leaf's
    shape."""
    head, rest = parts[0], parts[1:]
    if isinstance(obj, tuple) and head.isdigit() and int(head) < len(obj):
        items = list(obj)
        items[int(head)] = (
            _replace_path(items[int(head)], path, rest, value, runs)
            if rest
            else _leaf(obj[int(head)], path, value, runs)
        )
        return tuple(items)
    fields = {f.name: f for f in dataclasses.fields(obj)} if dataclasses.is_dataclass(obj) else {}
    if head not in fields or fields[head].metadata.get("static", False):
        raise ConfigError(f"no batched value at {path!r}: {head!r} is not a leaf or node of {type(obj).__name__}")
    old = getattr(obj, head)
    return dataclasses.replace(
        obj, **{head: _replace_path(old, path, rest, value, runs) if rest else _leaf(old, path, value, runs)}
    )


def _leaf(old, path: str, value, runs: int | None = None):
    if not isinstance(old, (jax.Array, np.ndarray)):
        raise ConfigError(f"no batched value at {path!r}: it is not an array leaf")
    new = jnp.asarray(value, dtype=old.dtype)
    shape = old.shape if runs is None else (runs, *old.shape)
    if new.shape != shape:
        raise ConfigError(f"Batch value at {path!r} has shape {new.shape}; expected {shape} (runs first)")
    return new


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


def _prepared(plant: Plant, controller: Controller, setup: "Setup | Scenario", batch) -> tuple:
    """The batch, its stacked arguments and ``vmap`` axes, the setup shared by its runs and the
    signal table of its runs."""
    runs = _as_batch(batch)
    shared = _as_setup(setup, plant)
    table = signal_table(plant, controller, shared)
    args, flags = runs.apply(plant, controller, shared)
    return runs, args, flags, shared, table


def _check_chunk_size(chunk_size) -> None:
    if chunk_size is not None and (int(chunk_size) != chunk_size or chunk_size < 1):
        raise ConfigError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")


def simulate_batch(
    plant: Plant,
    controller: Controller,
    setup: "Setup | Scenario",
    batch: "Batch | int | Sequence[int] | np.ndarray | jax.Array",
    *,
    name: str | None = None,
    chunk_size: int | None = None,
) -> TrajectoryBatch:
    """Simulate a batch of runs (``vmap`` over its runs) and keep every run's logs.

    Parameters
    ----------
    plant, controller, setup
        As for :func:`simulate`: what every run of the batch shares.
    batch
        A :class:`Batch` (what varies from run to run), or only its seeds (``Batch(seeds=...)``).
    name
        Label of the runs (defaults to the controller's name).
    chunk_size
        Runs simulated per call (the last chunk padded, so that the batch compiles once):
        batches of any size then share one compiled program. Default: the whole batch.

    Returns
    -------
    TrajectoryBatch
        Its :meth:`~fuzzyflight.core.trajectory.TrajectoryBatch.metrics` computes metrics from
        the kept logs; :func:`batch_metrics` computes them without keeping the logs.
    """
    _check_chunk_size(chunk_size)
    runs, args, flags, shared, table = _prepared(plant, controller, setup, batch)
    B = runs.size
    shared.timing.check_size(len(table), B)  # every run's logs at once
    chunk = B if chunk_size is None else int(chunk_size)
    with gc_paused():
        out = concat(run_in_chunks(_batched(*_axes(flags)), (*args, runs.keys), (*flags, True), B, chunk))
    return TrajectoryBatch.from_run(
        out, table, name=name or controller.name, meta={"plant": plant.name, "controller": controller.name}
    )


def batch_metrics(
    plant: Plant,
    controller: Controller,
    setup: "Setup | Scenario",
    batch: "Batch | int | Sequence[int] | np.ndarray | jax.Array",
    metrics: Sequence[MetricOptions | Mapping[str, Any]] | MetricPlan,
    *,
    chunk_size: int | None = None,
) -> BatchMetrics:
    """The metrics of each run of a batch, computed inside the batched simulation: the logs
    never reach the host.

    Parameters
    ----------
    plant, controller, setup, batch
        As for :func:`simulate_batch`.
    metrics
        Metric entries (:class:`~fuzzyflight.core.metrics.MetricOptions`, ``[[metrics]]``-shaped
        dicts, or a :class:`~fuzzyflight.core.metrics.MetricPlan`).
    chunk_size
        Runs simulated per call; at most one chunk of logs exists at a time. Default:
        :func:`fuzzyflight.core.metrics.default_chunk_size` (256 runs per device, fewer where
        their logs would exceed 1 GiB).
    """
    _check_chunk_size(chunk_size)
    runs, args, flags, shared, table = _prepared(plant, controller, setup, batch)
    units = {f"{g}.{n}": u for g, n, u, _ in table}
    plan = metrics if isinstance(metrics, MetricPlan) else MetricPlan(metrics, units)
    missing = [s for s in plan.needed if s not in units]
    if missing:
        raise ConfigError(f"the metric plan reads signals this run does not log: {', '.join(missing)}")
    B = runs.size
    if chunk_size is None:
        chunk = default_chunk_size(log_bytes(shared, table), len(jax.local_devices()), B)
    else:
        chunk = int(chunk_size)
    program = _batched_metrics(*_axes(flags), plan, tuple(table))
    with gc_paused():
        out = concat(run_in_chunks(program, (*args, runs.keys), (*flags, True), B, min(chunk, B)))
    return BatchMetrics(
        plan.names, plan.rows(out["values"]), plan.units, np.asarray(out["status"]), np.asarray(out["t_fail"])
    )


def _axes(flags: tuple["bool | BatchedLeaves", ...]) -> tuple["int | None | BatchedLeaves", ...]:
    return tuple(f if isinstance(f, BatchedLeaves) else 0 if f else None for f in flags)


def _keys(seeds) -> jax.Array:
    if isinstance(seeds, (int, np.integer)):
        seeds = np.arange(int(seeds))
    if isinstance(seeds, jax.Array) and jnp.issubdtype(seeds.dtype, jax.dtypes.prng_key):
        return seeds
    return jax.vmap(jax.random.key)(jnp.asarray(np.asarray(seeds, dtype=np.int64).reshape(-1)))


def stack(items: list[Any]) -> Any:
    """Stack a list of pytrees with identical structure along a new leading axis."""
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *items)


def _as_setup(setup: "Setup | Scenario", plant: Plant) -> Setup:
    if isinstance(setup, Setup):
        return setup
    if not callable(getattr(setup, "setup", None)):
        raise ConfigError(f"expected a fuzzyflight Setup or Scenario, got {type(setup).__name__}")
    return setup.setup(plant)
