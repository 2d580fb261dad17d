"""Run-time description of a simulation: the time grid, parameter events, additive disturbance
channels, the whole :class:`Setup`, the :class:`RunStatus` of a run, and the names of the signals
a run logs.

These are the typed objects :func:`fuzzyflight.core.sim.simulate` takes; a scenario file builds them
(:meth:`fuzzyflight.scenarios.Scenario.setup`). This module imports neither the simulator nor the
trajectory classes, so both can depend on it.
"""

from __future__ import annotations

import dataclasses
import enum
import os
from collections.abc import Iterable, Mapping
from typing import Any, Protocol

import jax.numpy as jnp
import numpy as np

from .errors import ConfigError
from .pytree import pytree_dataclass, static
from .reference import Reference
from .signals import Signal

__all__ = [
    "RunStatus",
    "Timing",
    "Events",
    "Channels",
    "TimeFunction",
    "Setup",
    "SignalTable",
    "signal_table",
    "log_columns",
    "resolve_signal",
]


class RunStatus(enum.IntEnum):
    """Outcome of one simulation run."""

    completed = 0
    non_finite = 1
    out_of_bounds = 2

    def __str__(self) -> str:
        return self.name


@pytree_dataclass
class Timing:
    """Static time grid: ``control_period = n_sub·dt``, ``log_period = n_cpl·control_period``."""

    dt: float = static()
    n_sub: int = static()
    n_cpl: int = static()
    n_log: int = static()
    integrator: str = static(default="rk4")
    unroll: int = static(default=1)

    @property
    def control_period(self) -> float:
        return self.dt * self.n_sub

    @property
    def log_period(self) -> float:
        return self.control_period * self.n_cpl

    @property
    def duration(self) -> float:
        return self.log_period * self.n_log

    @property
    def key_block(self) -> int:
        """Log samples whose controller keys are drawn together
        (:func:`fuzzyflight.core.closed_loop.controller_keys`): the largest divisor of ``n_log``
        with at most 1024 control steps (at least one sample)."""
        most = min(self.n_log, max(1, 1024 // self.n_cpl))
        return max(c for c in range(1, most + 1) if self.n_log % c == 0)

    def check_size(self, n_signals: int, runs: int, *, source: str | None = None) -> None:
        """Raise :class:`~fuzzyflight.core.errors.ConfigError` with the estimate when ``runs`` runs
        logging ``n_signals`` signals would need more than half the memory available: the logs
        (float64, ``n_log`` samples), counted twice (on the device and on the host). Called before
        anything is compiled: a run too large for the machine is refused, not aborted by XLA."""
        need = 2.0 * 8.0 * self.n_log * max(n_signals, 1) * max(runs, 1)
        have = _available_memory()
        if need > 0.5 * have:
            steps = self.n_log * self.n_cpl * self.n_sub
            raise ConfigError(
                f"this run is too large for the machine: {self.duration:.6g} s at dt = {self.dt:g} s is {steps:.3g} "
                f"integration steps per run, and {runs} run(s) logging {n_signals} signals at {self.log_period:g} s "
                f"need ≈ {need / 2**30:.3g} GiB, more than half the {have / 2**30:.3g} GiB available; shorten "
                f"time.duration, lengthen time.log_period, or run fewer seeds",
                source=source,
                key="time.duration",
            )


def _available_memory() -> float:
    """Bytes of memory available now (``MemAvailable``; the physical memory where it is not known)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


@pytree_dataclass
class Events:
    """Parameter events: at time ``t[e]`` parameter ``params[e]`` is set/added/scaled by ``value[e]``.

    Events are applied in order of time; the plant seen by the dynamics during an
    integration step is the plant at the start of that step.
    """

    params: tuple[str, ...] = static(default=())
    ops: tuple[str, ...] = static(default=())
    t: jnp.ndarray = None  # type: ignore[assignment]  # set by the builder
    value: jnp.ndarray = None  # type: ignore[assignment]  # set by the builder

    def apply(self, plant: Any, t: jnp.ndarray | float) -> Any:
        """``plant`` with every event up to time ``t`` applied."""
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


class TimeFunction(Protocol):
    """A function of time: a :class:`~fuzzyflight.core.signals.Waveform` (scalar), or any pytree
    with this call (a vehicle's wind model, say). ``t_hold`` is the start of the integration step, where
    a discontinuous term is evaluated (see :meth:`fuzzyflight.core.signals.Waveform.__call__`)."""

    def __call__(self, t: jnp.ndarray | float, t_hold: jnp.ndarray | float | None = None) -> jnp.ndarray: ...


@pytree_dataclass
class Channels:
    """Additive functions of time on some components of a vector of length ``size``: ``waves[k]``
    adds to component ``index[k]`` (a scalar function, such as a
    :class:`~fuzzyflight.core.signals.Waveform`), or to the components ``index[k]`` (a tuple) when
    it returns one value per component (a vehicle's wind force on its three force channels)."""

    size: int = static(default=0)
    index: tuple[int | tuple[int, ...], ...] = static(default=())
    waves: tuple[TimeFunction, ...] = ()

    def __call__(self, t: jnp.ndarray | float, t_hold: jnp.ndarray | float | None = None) -> jnp.ndarray:
        out = jnp.zeros(self.size)
        for i, w in zip(self.index, self.waves):
            v = w(t, t_hold)
            if isinstance(i, int):
                out = out.at[i].add(v)
            else:  # a vector source: one static update per component (an index array would scatter)
                for j, k in enumerate(i):
                    out = out.at[k].add(v[j])
        return out


@pytree_dataclass
class Setup:
    """Everything a run needs besides the plant and the controller (see :mod:`fuzzyflight.scenarios`).

    Attributes
    ----------
    timing
        The time grid.
    reference
        The reference generator ``r(t)``.
    x0
        Initial state ``(n_x,)``.
    events
        Parameter events of the true plant.
    d_dynamics, d_input, d_output
        Additive disturbances on the dynamics, on the applied input and on the measurement.
    noise_std
        Standard deviation of the white measurement noise per output ``(n_y,)``.
    lower, upper
        State bounds ``(n_x,)``; leaving them sets :attr:`RunStatus.out_of_bounds`.
    has_noise
        Whether any noise std is positive (static: no noise is drawn otherwise).
    """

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
    has_noise: bool = static(default=False)


# -- logged signal names -------------------------------------------------------------------
#: ``((group, name, unit, description), ...)`` for every logged signal, in log order.
SignalTable = tuple[tuple[str, str, str, str], ...]

_LOG_KEY = {"state": "x", "meas": "y", "cmd": "u_cmd", "input": "u"}


def signal_table(plant: Any, controller: Any, setup: Setup) -> SignalTable:
    """(group, name, unit, description) of every signal a run of ``plant`` under ``controller``
    in ``setup`` logs (groups: see :mod:`fuzzyflight.core.trajectory`)."""
    rows = []
    infos = plant.parameters()
    for group, sigs in (
        ("state", plant.state_signals),
        ("meas", plant.output_signals),
        ("cmd", plant.input_signals),
        ("input", plant.input_signals),
        ("ref", setup.reference.signals()),
        ("tel", controller.telemetry_signals),
        ("param", tuple(Signal(n, infos[n].unit, infos[n].doc) for n in sorted(set(setup.events.params)))),
    ):
        rows += [(group, s.name, s.unit, s.description) for s in sigs]
    return tuple(rows)


def log_columns(
    logs: Mapping[str, Any], table: SignalTable, only: tuple[str, ...] | None = None, xp: Any = np
) -> dict[str, Any]:
    """Split the raw simulator logs into one array per full signal name (time on the last axis,
    any batch axes first). ``only`` keeps a subset; ``xp`` is ``numpy`` or ``jax.numpy`` (inside
    ``jit``)."""
    counters: dict[str, int] = {}
    out = {}
    for group, name, _, _ in table:
        full = f"{group}.{name}"
        i = counters.get(group, 0)
        counters[group] = i + 1
        if only is not None and full not in only:
            continue
        if group in _LOG_KEY:
            out[full] = xp.asarray(logs[_LOG_KEY[group]])[..., i]
        else:
            out[full] = xp.asarray(logs["r" if group == "ref" else group][name])
    return out


def resolve_signal(name: str, known: Iterable[str]) -> str:
    """The full name (``group.signal``) that ``name`` stands for among the ``known`` full names.

    The one rule used everywhere (trajectories, metrics, tuning costs):

    1. a full name (or ``"t"``) stands for itself;
    2. a short name (``"q"``) stands for the unique known signal of that name;
    3. when several groups have it, the measurement (``meas.``) and the reference (``ref.``)
       give way: ``"q"`` is ``state.q`` rather than ``meas.q`` or ``ref.q``;
    4. anything still ambiguous (``"F"``: ``cmd.F`` and ``input.F``) is a
       :class:`~fuzzyflight.core.errors.ConfigError` listing the candidates, as is an unknown name.
    """
    known = list(known)
    if name == "t" or name in known:
        return name
    hits = [k for k in known if k.split(".", 1)[-1] == name]
    if len(hits) == 1:
        return hits[0]
    if not hits:
        import difflib

        close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ConfigError(f"no signal named {name!r}; {hint}known: {', '.join(known)}")
    primary = [k for k in hits if not k.startswith(("meas.", "ref."))]
    if len(primary) == 1:
        return primary[0]
    raise ConfigError(f"signal name {name!r} is ambiguous: use one of {', '.join(hits)}")
