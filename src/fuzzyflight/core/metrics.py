"""Metrics: every metric kind is defined once, as a pure JAX function of the logged time, the
signals and its own typed options. The same definition serves a :class:`~fuzzyflight.core.trajectory.Trajectory`
(eagerly), a :class:`~fuzzyflight.core.trajectory.TrajectoryBatch` (``vmap``), the jitted simulation
(:func:`fuzzyflight.batch_metrics`) and the tuner's cost terms.

Definitions (log grid ``t`` uniform with step Δt, ``e = y − r``, window ``[t_start, t_end]``,
sums use the rectangle rule on the log grid):

====================== ============================================================== ==============
kind                   definition                                                     unit
====================== ============================================================== ==============
``rmse``               √(mean e²) over the window                                     signal
``estimation_error``   √(mean (estimate − truth)²)                                    signal
``ise``                ∫ e² dt = Δt Σ e²                                              signal²·s
``iae``                ∫ |e| dt                                                       signal·s
``itae``               ∫ (t − t_start) |e| dt                                         signal·s²
``settling_time``      first time after ``t_start`` from which |e| ≤ band for good     s
                       (band = ``band``·|r(t_end) − y(t_start)| if ``band_relative``);
                       ∞ if it is outside the band at the end of the window
``overshoot``          max(0, max s·(y − r)), s = sign(r − y) at ``t_start``            signal
``steady_state_error`` mean |e| over the last ``window`` seconds before ``t_end``      signal
``control_energy``     ∫ u² dt                                                        signal²·s
``total_variation``    Σ |u[k+1] − u[k]| (both samples in the window)                  signal
``ripple``             peak-to-peak of u − ū, ū the centred moving average of u over   signal
                       2h+1 samples, h = round(``window``/(2Δt)) (fewer at the edges)
``peak_to_peak``       max u − min u                                                  signal
``saturation_time``    time with the command outside [``lower``, ``upper``] (or,       s
                       without bounds, with the applied ``input.*`` ≠ the command)
====================== ============================================================== ==============

Rows of a metric entry: ``<name>_<signal>`` for every signal (unless ``per_signal = false``),
then ``<aggregate_name>`` combining the per-signal values (``norm`` √Σv², ``max``, ``sum``,
``mean``). For ``rmse`` the ``norm`` of the per-signal values is the combined 3-D RMSE
√(mean Σ_j e_j²), because every signal shares the window.

Layers
------
:class:`MetricOptions`
    The common keys of a ``[[metrics]]`` entry (pydantic); a kind with options of its own
    subclasses it (e.g. :class:`SettlingOptions`). A scenario's ``metrics`` list is validated
    against the options model of the *registered* kind named by each entry's ``kind`` (a
    discriminated union built from the registry when the file is read), so plugin kinds get
    typed options too.
:class:`MetricKind`
    Name, options model, the JAX function ``fn(t, y, r, extra, options) -> scalar``, the unit
    rule, whether it needs ``references``, and which extra signals it reads. Plugins register
    one with ``reg.metric(kind)`` (or the :func:`metric_kind` decorator with ``into=``).
:class:`MetricPlan`
    A list of entries resolved against a run's signal names and units: row names/units and a
    pure JAX function ``plan(t, signals) -> (n_rows,)`` (:meth:`MetricPlan.batch` vmaps it).
:func:`evaluate` / :func:`evaluate_batch`
    Rows of one trajectory / a :class:`BatchMetrics` of a batch.

Metrics-only batches (stable API)
---------------------------------
``fuzzyflight.batch_metrics(plant, controller, setup, batch, specs, chunk_size=None)`` returns a
:class:`BatchMetrics` without copying any log to the host: runs are simulated ``chunk_size`` at a
time (default: :func:`default_chunk_size`, 256 runs per device within
:data:`DEFAULT_CHUNK_BYTES` of logs) and each chunk's metrics are computed inside the same
``jit``, so at most one chunk of logs exists at any time. ``specs`` is a list of
:class:`MetricOptions` (e.g. ``scenario.spec.metrics``) or of ``[[metrics]]``-shaped dicts. :class:`BatchMetrics` has

- ``names``: row names, in order; ``values``: ``{name: np.ndarray (B,)}``; ``units``: ``{name: unit}``;
- ``status``: ``np.ndarray (B,)`` of :class:`~fuzzyflight.core.run_setup.RunStatus` codes; ``t_fail``:
  ``np.ndarray (B,)`` [s], ``nan`` for completed runs;
- ``to_pandas()``: one row per run, columns ``run, status, t_fail`` then one per metric
  (units in ``df.attrs["units"]``).
"""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, Literal, NoReturn, cast

import jax
import jax.numpy as jnp
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..runtime.devices import jit as _jit
from . import registry as _registry
from .errors import ConfigError
from .run_setup import RunStatus, resolve_signal

__all__ = [
    "MetricOptions",
    "SettlingOptions",
    "WindowOptions",
    "SaturationOptions",
    "MetricKind",
    "metric_kind",
    "MetricPlan",
    "MetricValue",
    "BatchMetrics",
    "DEFAULT_CHUNK_BYTES",
    "DEFAULT_RUNS_PER_DEVICE",
    "default_chunk_size",
    "as_options",
    "parse_metric",
    "evaluate",
    "evaluate_batch",
    "register_core",
    "rmse",
    "estimation_error",
    "ise",
    "iae",
    "itae",
    "settling_time",
    "overshoot",
    "steady_state_error",
    "control_energy",
    "total_variation",
    "moving_average",
    "in_window",
    "count",
    "cumulative",
    "ripple",
    "peak_to_peak",
    "saturation_time",
]

#: Default bound on the logs of one chunk of a metrics-only batch [bytes].
DEFAULT_CHUNK_BYTES = 2**30

#: Default runs per host device in one chunk of a metrics-only batch. Every control step runs
#: the same XLA kernels whatever the batch, so their fixed cost per kernel is shared by the
#: runs on a device (measured in docs/performance.md).
DEFAULT_RUNS_PER_DEVICE = 256


def default_chunk_size(log_bytes_per_run: int, n_devices: int, runs: int | None = None) -> int:
    """Runs per chunk of a metrics-only batch: at most :data:`DEFAULT_RUNS_PER_DEVICE` per device,
    and fewer when their logs would exceed :data:`DEFAULT_CHUNK_BYTES`. The size is a multiple of
    ``n_devices`` with at least one run per device. With ``runs``, the runs are split into as few
    chunks of nearly equal size as that allows, since the last chunk is padded to the full
    size."""
    fit = DEFAULT_CHUNK_BYTES // max(1, int(log_bytes_per_run)) // n_devices
    cap = n_devices * max(1, min(DEFAULT_RUNS_PER_DEVICE, fit))
    if runs is None:
        return cap
    n_chunks = -(-int(runs) // cap)
    return min(cap, n_devices * -(-int(runs) // (n_chunks * n_devices)))


# -- the metric functions (pure JAX) -----------------------------------------------------------
def in_window(t, t_start=0.0, t_end=None):
    """Mask of the log times ``t`` inside the metric window [``t_start``, ``t_end``] (``t_end`` None:
    to the end of the run), each end with a tolerance of 1e-12 s."""
    m = t >= t_start - 1e-12
    if t_end is not None:
        m = m & (t <= t_end + 1e-12)
    return m


def count(mask):
    """Number of ``True`` in ``mask``, as a float. Masks are counted, and indices found
    (:func:`first_index`), with floating-point reductions: XLA:CPU compiles a ``float64`` sum or
    min/max faster than the same reduction over booleans or integers, and every index below 2⁵³
    is exact."""
    return jnp.sum(jnp.where(mask, 1.0, 0.0))


def _mean(x, m):
    return jnp.sum(jnp.where(m, x, 0.0)) / jnp.maximum(count(m), 1.0)


def _dt(t):
    return t[1] - t[0] if t.shape[0] > 1 else jnp.asarray(1.0)


def rmse(t, y, r, *, t_start=0.0, t_end=None):
    """Root-mean-square of ``e = y − r`` over the window. ``y`` may be ``(N,)`` or ``(N, k)``
    (then the combined RMSE √(mean Σ_j e_j²))."""
    t = jnp.asarray(t)
    e = jnp.asarray(y) - jnp.asarray(r)
    sq = e**2 if e.ndim == 1 else jnp.sum(e**2, axis=-1)
    return jnp.sqrt(_mean(sq, in_window(t, t_start, t_end)))


def estimation_error(t, estimate, truth, *, t_start=0.0, t_end=None):
    """RMS of ``estimate − truth`` over the window."""
    return rmse(t, estimate, truth, t_start=t_start, t_end=t_end)


def ise(t, y, r, *, t_start=0.0, t_end=None):
    """Integral of the squared error ``∫ e² dt``."""
    t = jnp.asarray(t)
    return jnp.sum(jnp.where(in_window(t, t_start, t_end), (jnp.asarray(y) - jnp.asarray(r)) ** 2, 0.0)) * _dt(t)


def iae(t, y, r, *, t_start=0.0, t_end=None):
    """Integral of the absolute error ``∫ |e| dt``."""
    t = jnp.asarray(t)
    return jnp.sum(jnp.where(in_window(t, t_start, t_end), jnp.abs(jnp.asarray(y) - jnp.asarray(r)), 0.0)) * _dt(t)


def itae(t, y, r, *, t_start=0.0, t_end=None):
    """Integral of the time-weighted absolute error ``∫ (t − t_start) |e| dt``."""
    t = jnp.asarray(t)
    w = (t - t_start) * jnp.abs(jnp.asarray(y) - jnp.asarray(r))
    return jnp.sum(jnp.where(in_window(t, t_start, t_end), w, 0.0)) * _dt(t)


def _first(mask):
    """Index of the first ``True`` of a 1-D ``mask`` as a float; ``n`` if none (see :func:`count`)."""
    n = mask.shape[0]
    return jnp.min(jnp.where(mask, jnp.arange(n, dtype=float), float(n)))


def _last(mask):
    """Index of the last ``True`` of a 1-D ``mask`` as a float; −1 if none (see :func:`count`)."""
    return jnp.max(jnp.where(mask, jnp.arange(mask.shape[0], dtype=float), -1.0))


def first_index(mask):
    """Index of the first ``True`` of a 1-D ``mask`` (0 if none, as ``argmax``)."""
    i = _first(mask)
    return jnp.where(i < mask.shape[0], i, 0.0).astype(int)


def last_index(mask):
    """Index of the last ``True`` of a 1-D ``mask`` (``n − 1`` if none)."""
    j = _last(mask)
    return jnp.where(j >= 0, j, mask.shape[0] - 1.0).astype(int)


def cumulative(op, x, *, reverse: bool = False):
    """Inclusive running ``op`` (``jnp.add``, ``jnp.maximum``, ``jnp.minimum``) of a 1-D ``x``,
    from the end if ``reverse``, as a sequential ``lax.scan``. On CPU ``jnp.cumsum``/``cummax``
    lower to a log-depth associative scan whose unrolled levels dominate the metrics' XLA
    compile time; the sequential scan is a few kernels, and its cost (one pass) is negligible
    next to the simulation that produced ``x``."""
    x = jnp.asarray(x)

    def step(c, v):
        c = op(c, v)
        return c, c

    return jax.lax.scan(step, x[-1] if reverse else x[0], x, reverse=reverse)[1]


def settling_time(t, y, r, *, band=0.02, relative=True, t_start=0.0, t_end=None):
    """Time [s] after ``t_start`` from which ``|y − r|`` stays inside the band; ``inf`` if it never does."""
    t, y, r = jnp.asarray(t), jnp.asarray(y), jnp.asarray(r)
    n = t.shape[0]
    m = in_window(t, t_start, t_end)
    i0, i1 = first_index(m), last_index(m)
    width = band * jnp.abs(r[i1] - y[i0]) if relative else band
    width = jnp.maximum(width, 1e-15)
    outside = (jnp.abs(y - r) > width) & m
    j = _last(outside)
    any_out = j >= 0
    last_out = jnp.where(any_out, j, n - 1.0).astype(int)
    settled = last_out < i1
    ts = jnp.where(any_out, t[jnp.minimum(last_out + 1, n - 1)] - t[i0], 0.0)
    return jnp.where(settled | ~any_out, ts, jnp.inf)


def overshoot(t, y, r, *, t_start=0.0, t_end=None):
    """Largest exceedance of the reference in the direction of the initial error (≥ 0)."""
    t, y, r = jnp.asarray(t), jnp.asarray(y), jnp.asarray(r)
    m = in_window(t, t_start, t_end)
    i0 = first_index(m)
    s = jnp.sign(r[i0] - y[i0])
    s = jnp.where(s == 0, 1.0, s)
    return jnp.maximum(jnp.max(jnp.where(m, s * (y - r), -jnp.inf)), 0.0)


def steady_state_error(t, y, r, *, window=1.0, t_end=None):
    """Mean ``|y − r|`` over the last ``window`` seconds before ``t_end`` (default: the end)."""
    t = jnp.asarray(t)
    te = t[-1] if t_end is None else t_end
    return _mean(jnp.abs(jnp.asarray(y) - jnp.asarray(r)), (t >= te - window - 1e-12) & (t <= te + 1e-12))


def control_energy(t, u, *, t_start=0.0, t_end=None):
    """``∫ u² dt`` with the rectangle rule on the (uniform) log grid."""
    t = jnp.asarray(t)
    return jnp.sum(jnp.where(in_window(t, t_start, t_end), jnp.asarray(u) ** 2, 0.0)) * _dt(t)


def total_variation(t, u, *, t_start=0.0, t_end=None):
    """``Σ |u[k+1] − u[k]|`` over the window."""
    m = in_window(jnp.asarray(t), t_start, t_end)
    du = jnp.abs(jnp.diff(jnp.asarray(u)))
    return jnp.sum(jnp.where(m[1:] & m[:-1], du, 0.0))


def peak_to_peak(t, u, *, t_start=0.0, t_end=None):
    """``max u − min u`` over the window."""
    m = in_window(jnp.asarray(t), t_start, t_end)
    u = jnp.asarray(u)
    return jnp.max(jnp.where(m, u, -jnp.inf)) - jnp.min(jnp.where(m, u, jnp.inf))


def moving_average(t, u, window):
    """Centred moving average of ``u`` over the ``2h + 1`` samples ``k−h … k+h``,
    ``h = round(window / (2Δt))`` (fewer samples at the edges). Prefix sums, so ``h`` may be traced."""
    t, u = jnp.asarray(t), jnp.asarray(u)
    n = u.shape[0]
    h = jnp.round(window / (2.0 * _dt(t))).astype(jnp.int32)
    c = jnp.concatenate([jnp.zeros(1), cumulative(jnp.add, u)])
    k = jnp.arange(n)
    lo, hi = jnp.maximum(k - h, 0), jnp.minimum(k + h + 1, n)
    return (c[hi] - c[lo]) / (hi - lo)


def ripple(t, u, *, window=1.0, t_start=0.0, t_end=None):
    """Peak-to-peak of ``u`` minus its moving average over ``window`` seconds: the fast
    oscillation (chattering) of a signal that also follows a slow trend."""
    return peak_to_peak(t, jnp.asarray(u) - moving_average(t, u, window), t_start=t_start, t_end=t_end)


def saturation_time(t, u_cmd, *, lower=None, upper=None, u_applied=None, t_start=0.0, t_end=None):
    """Time [s] with the command outside ``[lower, upper]``, or (no bounds) different from the applied input."""
    t, u_cmd = jnp.asarray(t), jnp.asarray(u_cmd)
    if lower is None and upper is None:
        if u_applied is None:
            raise ConfigError("saturation_time needs lower/upper bounds or the applied input")
        sat = jnp.abs(u_cmd - jnp.asarray(u_applied)) > 1e-9 * (1.0 + jnp.abs(u_cmd))
    else:
        lo = -jnp.inf if lower is None else lower
        hi = jnp.inf if upper is None else upper
        sat = (u_cmd < lo) | (u_cmd > hi)
    return jnp.sum(sat & in_window(t, t_start, t_end)) * _dt(t)


# -- typed options -------------------------------------------------------------------------------
class MetricOptions(BaseModel):
    """Keys every ``[[metrics]]`` entry has; see the module docstring for the rows produced.

    A kind with options of its own subclasses this model and declares ``kind`` as a literal.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: str
    name: str | None = None
    signals: list[str] = Field(min_length=1)
    references: list[str] | None = None
    per_signal: bool = True
    aggregate: Literal["norm", "max", "sum", "mean"] | None = None
    aggregate_name: str | None = None
    t_start: float = Field(default=0.0, ge=0)
    t_end: float | None = None

    @model_validator(mode="after")
    def _common(self) -> "MetricOptions":
        if self.references is not None and len(self.references) != len(self.signals):
            raise ValueError(f"'references' must have one entry per signal ({len(self.signals)})")
        if self.aggregate is not None and self.aggregate_name is None:
            raise ValueError("'aggregate' needs an 'aggregate_name'")
        if not self.per_signal and self.aggregate is None:
            raise ValueError("'per_signal = false' needs an 'aggregate' (the entry would produce no row)")
        if self.t_end is not None and self.t_end <= self.t_start:
            raise ValueError("'t_end' must be greater than 't_start'")
        return self

    @property
    def window_kw(self) -> dict[str, Any]:
        """``t_start``/``t_end`` as keyword arguments of the metric functions."""
        return dict(t_start=self.t_start, t_end=self.t_end)

    def for_signal(self, j: int) -> "MetricOptions":
        """The options that apply to the ``j``-th signal (per-signal lists resolved)."""
        return self


class SettlingOptions(MetricOptions):
    """``settling_time``: band around the reference."""

    kind: Literal["settling_time"] = "settling_time"
    band: float = Field(default=0.02, gt=0, description="settling band (relative if band_relative)")
    band_relative: bool = True


class WindowOptions(MetricOptions):
    """Kinds with a time window [s] (``steady_state_error``: averaging window before ``t_end``;
    ``ripple``: moving-average window)."""

    kind: Literal["steady_state_error", "ripple"]
    window: float = Field(default=1.0, gt=0, description="window [s]")


class SaturationOptions(MetricOptions):
    """``saturation_time``: bounds of the command (one for all signals or one per signal)."""

    kind: Literal["saturation_time"] = "saturation_time"
    lower: list[float] | float | None = None
    upper: list[float] | float | None = None

    @model_validator(mode="after")
    def _per_signal_bounds(self) -> "SaturationOptions":
        for b in ("lower", "upper"):
            v = getattr(self, b)
            if isinstance(v, list) and len(v) != len(self.signals):
                raise ValueError(f"'{b}' must be a number or one entry per signal ({len(self.signals)})")
        return self

    def for_signal(self, j: int) -> "SaturationOptions":
        pick = {b: getattr(self, b)[j] for b in ("lower", "upper") if isinstance(getattr(self, b), list)}
        return self.model_copy(update=pick) if pick else self


# -- metric kinds ------------------------------------------------------------------------------------
def _same(u: str) -> str:
    return u


@dataclasses.dataclass(frozen=True)
class MetricKind:
    """A metric kind.

    Attributes
    ----------
    kind
        Its name (the ``kind`` key of a ``[[metrics]]`` entry or a cost term).
    fn
        ``fn(t, y, r, extra, options) -> scalar``: pure JAX (works eagerly, under ``jit`` and
        ``vmap``); ``t`` the log times ``(N,)``, ``y`` one signal ``(N,)``, ``r`` its reference
        (``None`` unless ``tracking``), ``extra`` the arrays of :attr:`extra` and ``options``
        the entry's options for this signal (:meth:`MetricOptions.for_signal`).
    options
        The pydantic options model (a :class:`MetricOptions` subclass).
    unit
        Unit of the value from the unit of the signal.
    tracking
        Whether the entry needs ``references``.
    extra
        ``extra(options, signal, known) -> names``: further signals ``fn`` reads for ``signal``
        (full names among ``known``), e.g. the applied input of a command.
    """

    kind: str
    fn: Callable[..., Any]
    options: type[MetricOptions] = MetricOptions
    unit: Callable[[str], str] = _same
    tracking: bool = False
    extra: Callable[[MetricOptions, str, tuple[str, ...]], tuple[str, ...]] | None = None


#: The core's metric kinds, registered by :func:`register_core` (the core plugin).
_CORE_KINDS: dict[str, MetricKind] = {}


def metric_kind(
    kind: str,
    *,
    unit: Callable[[str], str] = _same,
    tracking: bool = False,
    options: type[MetricOptions] = MetricOptions,
    extra: Callable | None = None,
    into: dict[str, MetricKind] | None = None,
) -> Callable[[Callable], Callable]:
    """Define a metric kind from its function ``fn(t, y, r, extra, options)`` (decorator);
    ``into`` collects it for a plugin's ``register`` (the core's go to :func:`register_core`)."""

    def deco(fn: Callable) -> Callable:
        (_CORE_KINDS if into is None else into)[kind] = MetricKind(kind, fn, options, unit, tracking, extra)
        return fn

    return deco


def register_core(reg) -> None:
    """Register the core metric kinds in the registry ``reg``."""
    for k in _CORE_KINDS.values():
        reg.metric(k)


def _squared(u: str) -> str:
    return f"({u})^2·s"


metric_kind("rmse", tracking=True)(lambda t, y, r, x, o: rmse(t, y, r, **o.window_kw))
metric_kind("estimation_error", tracking=True)(lambda t, y, r, x, o: estimation_error(t, y, r, **o.window_kw))
metric_kind("ise", tracking=True, unit=_squared)(lambda t, y, r, x, o: ise(t, y, r, **o.window_kw))
metric_kind("iae", tracking=True, unit=lambda u: f"{u}·s")(lambda t, y, r, x, o: iae(t, y, r, **o.window_kw))
metric_kind("itae", tracking=True, unit=lambda u: f"{u}·s^2")(lambda t, y, r, x, o: itae(t, y, r, **o.window_kw))
metric_kind("settling_time", tracking=True, unit=lambda u: "s", options=SettlingOptions)(
    lambda t, y, r, x, o: settling_time(t, y, r, band=o.band, relative=o.band_relative, **o.window_kw)
)
metric_kind("overshoot", tracking=True)(lambda t, y, r, x, o: overshoot(t, y, r, **o.window_kw))
metric_kind("steady_state_error", tracking=True, options=WindowOptions)(
    lambda t, y, r, x, o: steady_state_error(t, y, r, window=o.window, t_end=o.t_end)
)
metric_kind("control_energy", unit=_squared)(lambda t, y, r, x, o: control_energy(t, y, **o.window_kw))
metric_kind("total_variation")(lambda t, y, r, x, o: total_variation(t, y, **o.window_kw))
metric_kind("ripple", options=WindowOptions)(lambda t, y, r, x, o: ripple(t, y, window=o.window, **o.window_kw))
metric_kind("peak_to_peak")(lambda t, y, r, x, o: peak_to_peak(t, y, **o.window_kw))


def _applied_input(o: SaturationOptions, signal: str, known: tuple[str, ...]) -> tuple[str, ...]:
    return () if (o.lower is not None or o.upper is not None) else ("input." + _short(signal),)


@metric_kind("saturation_time", unit=lambda u: "s", options=SaturationOptions, extra=_applied_input)
def _saturation(t, y, r, extra, o):
    return saturation_time(t, y, lower=o.lower, upper=o.upper, u_applied=extra[0] if extra else None, **o.window_kw)


def _short(name: str) -> str:
    return name.split(".", 1)[-1]


# -- validation of entries against the registered kinds --------------------------------------------
def validate_entry(value: Any) -> MetricOptions:
    """Validate one ``[[metrics]]`` entry against the options model of its registered kind.

    Raises pydantic's ``ValidationError`` with locations relative to the entry (this is the
    discriminated union of the scenario schema)."""
    from pydantic_core import PydanticCustomError

    if isinstance(value, MetricOptions):
        return value
    kind = value.get("kind") if isinstance(value, Mapping) else None

    def fail(loc, msg) -> NoReturn:
        raise ValidationError.from_exception_data(
            "metric", [dict(type=PydanticCustomError("value_error", msg), loc=loc, input=value)]
        )

    if not isinstance(value, Mapping):
        fail((), "expected a table")
    kinds = _registry.metric_kinds()
    if kind not in kinds:
        fail(("kind",), f"unknown metric kind {kind!r}; known: {', '.join(kinds)}")
    mk = kinds[str(kind)]
    opts = mk.options.model_validate(dict(value))
    if mk.tracking and opts.references is None:
        fail(("references",), f"metric {kind!r} needs 'references'")
    return opts


def parse_metric(value: Any, *, source: str | None = None, key: str = "metrics.0") -> MetricOptions:
    """:func:`validate_entry` with a :class:`~fuzzyflight.core.errors.ConfigError` naming ``key``."""
    from .config import format_validation_error

    try:
        return validate_entry(value)
    except ValidationError as e:
        k, msg = format_validation_error(e)
        raise ConfigError(msg, source=source, key=f"{key}.{k}" if k else key) from None


def as_options(
    specs: Iterable[MetricOptions | Mapping[str, Any]], *, key: str = "metrics"
) -> tuple[MetricOptions, ...]:
    """Metric entries as typed options (dicts are validated, see :func:`parse_metric`)."""
    return tuple(parse_metric(s, key=f"{key}.{i}") for i, s in enumerate(specs))


# -- plans: entries resolved against a run's signals --------------------------------------------------
_AGG: dict[str, Callable] = {
    "norm": lambda v: jnp.sqrt(jnp.sum(v**2)),
    "max": jnp.max,
    "sum": jnp.sum,
    "mean": jnp.mean,
}


@dataclasses.dataclass(frozen=True)
class _Entry:
    kind: MetricKind
    options: MetricOptions
    signals: tuple[str, ...]
    references: tuple[str | None, ...]
    extra: tuple[tuple[str, ...], ...]


class MetricPlan:
    """Metric entries resolved against the signal names and units of a run.

    Parameters
    ----------
    specs
        :class:`MetricOptions` (or ``[[metrics]]``-shaped dicts).
    units
        ``{full signal name: unit}`` of the run (e.g. ``traj.units``).
    key
        Dotted key of the entries in error messages.
    source
        The file the entries come from (a scenario), named by error messages.

    Attributes
    ----------
    names, units
        The rows: names in order, and ``{name: unit}``.
    needed
        The signals the plan reads.
    """

    def __init__(
        self,
        specs: Iterable[MetricOptions | Mapping[str, Any]],
        units: Mapping[str, str],
        *,
        key: str = "metrics",
        source: str | None = None,
    ):
        self.specs = as_options(specs, key=key)
        known = tuple(units)
        entries, names, row_units = [], [], {}

        def res(name, k):
            try:
                return resolve_signal(name, known)
            except ConfigError as e:
                raise ConfigError(e.detail, source=source, key=k) from None

        for i, o in enumerate(self.specs):
            kind = _registry.metric_kind(o.kind, key=f"{key}.{i}.kind")
            sigs = tuple(res(s, f"{key}.{i}.signals") for s in o.signals)
            refs = (
                tuple(res(r, f"{key}.{i}.references") for r in o.references)
                if o.references is not None
                else (None,) * len(sigs)
            )
            if kind.tracking and o.references is None:
                raise ConfigError(f"metric {o.kind!r} needs 'references'", key=f"{key}.{i}.references")
            extra = tuple(
                tuple(res(x, f"{key}.{i}.signals") for x in kind.extra(o.for_signal(j), s, known)) if kind.extra else ()
                for j, s in enumerate(sigs)
            )
            label = o.name or o.kind
            if o.per_signal:
                for s in sigs:
                    names.append(f"{label}_{_short(s)}")
                    row_units[names[-1]] = kind.unit(units[s])
            if o.aggregate is not None:
                names.append(cast(str, o.aggregate_name))  # set with aggregate (options model)
                row_units[names[-1]] = kind.unit(units[sigs[0]])
            entries.append(_Entry(kind, o, sigs, refs, extra))
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ConfigError(f"metric rows named twice: {', '.join(sorted(dup))} (give the entries a 'name')", key=key)
        self._entries = tuple(entries)
        self.names: tuple[str, ...] = tuple(names)
        self.units: dict[str, str] = row_units
        needed: list[str] = []
        for e in entries:
            for s in (*e.signals, *(r for r in e.references if r), *(x for xs in e.extra for x in xs)):
                if s not in needed:
                    needed.append(s)
        self.needed: tuple[str, ...] = tuple(needed)
        self._key = (json.dumps([o.model_dump(mode="json") for o in self.specs]), tuple(sorted(units.items())))

    def __hash__(self) -> int:
        return hash(self._key)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, MetricPlan) and self._key == other._key

    def __len__(self) -> int:
        return len(self.names)

    def __call__(self, t, signals: Mapping[str, Any]) -> jax.Array:
        """Values of every row for one run: pure JAX, ``(n_rows,)``. ``signals``: ``{name: (N,)}``."""
        t = jnp.asarray(t)
        out = []
        for e in self._entries:
            n = len(e.signals)
            if n > 1 and all(e.options.for_signal(j) is e.options for j in range(n)):
                # one options object for every signal: the metric vmapped over the stacked signals,
                # so the program holds one copy of it per entry instead of one per signal
                def fn(s, r, xs, e=e):
                    return jnp.asarray(e.kind.fn(t, s, r, xs, e.options), dtype=float)

                stacked = lambda names: jnp.stack([jnp.asarray(signals[x]) for x in names])  # noqa: E731
                refs = None if e.references[0] is None else stacked(e.references)
                xs = tuple(stacked([x[i] for x in e.extra]) for i in range(len(e.extra[0])))
                vals = jax.vmap(fn, in_axes=(0, None if refs is None else 0, 0))(stacked(e.signals), refs, xs)
                per = list(vals)
            else:
                per = [
                    jnp.asarray(
                        e.kind.fn(
                            t,
                            jnp.asarray(signals[s]),
                            None if r is None else jnp.asarray(signals[r]),
                            tuple(jnp.asarray(signals[x]) for x in xs),
                            e.options.for_signal(j),
                        ),
                        dtype=float,
                    )
                    for j, (s, r, xs) in enumerate(zip(e.signals, e.references, e.extra))
                ]
            if e.options.per_signal:
                out += per
            if e.options.aggregate is not None:
                out.append(_AGG[e.options.aggregate](jnp.stack(per)))
        return jnp.stack(out)

    def batch(self, t, signals: Mapping[str, Any]) -> np.ndarray:
        """Values for a batch (signals ``(B, N)``): the plan vmapped and jitted, ``(B, n_rows)``.

        The program is kept in the executable store (:mod:`fuzzyflight.runtime.executables`) when JAX's
        persistent cache is on: a warm run loads it without tracing."""
        from ..runtime import executables as _executables

        return np.asarray(
            _executables.call(
                f"{__name__}.MetricPlan.batch:{self._key!r}",
                _vmapped(self),
                np.asarray(t, dtype=float),
                {k: np.asarray(signals[k]) for k in self.needed},
            )
        )

    def rows(self, values) -> dict[str, np.ndarray]:
        """``{name: values[..., i]}`` of an array of row values."""
        v = np.asarray(values)
        return {n: v[..., i] for i, n in enumerate(self.names)}


@functools.lru_cache(maxsize=64)
def _vmapped(plan: MetricPlan):
    return _jit(jax.vmap(plan, in_axes=(None, 0)))


# -- results ------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class MetricValue:
    """One row of the metrics table."""

    metric: str
    value: float
    unit: str


@dataclasses.dataclass(frozen=True)
class BatchMetrics:
    """Metrics of a batch of runs (see the module docstring: the metrics-only batch API).

    Attributes
    ----------
    names
        Row names, in order.
    values
        ``{name: np.ndarray (B,)}``.
    units
        ``{name: unit}``.
    status
        :class:`~fuzzyflight.core.run_setup.RunStatus` codes ``(B,)``.
    t_fail
        Failure times [s] ``(B,)``, ``nan`` for completed runs.
    """

    names: tuple[str, ...]
    values: dict[str, np.ndarray]
    units: dict[str, str]
    status: np.ndarray
    t_fail: np.ndarray

    def __len__(self) -> int:
        return int(self.status.shape[0])

    @property
    def completed(self) -> np.ndarray:
        """Boolean mask of the runs that completed."""
        return self.status == RunStatus.completed

    def to_pandas(self):
        """One row per run: ``run``, ``status`` (name), ``t_fail`` [s], then one column per metric;
        the units are in ``df.attrs["units"]``."""
        import pandas as pd

        df = pd.DataFrame(
            {
                "run": np.arange(len(self)),
                "status": [RunStatus(int(s)).name for s in self.status],
                "t_fail": self.t_fail,
                **{n: self.values[n] for n in self.names},
            }
        )
        df.attrs["units"] = {"t_fail": "s", **self.units}
        return df


def evaluate(traj, specs: Sequence[MetricOptions | Mapping[str, Any]]) -> list[MetricValue]:
    """Rows of ``specs`` (e.g. ``scenario.spec.metrics``) on a :class:`~fuzzyflight.core.trajectory.Trajectory`."""
    plan = MetricPlan(specs, traj.units)
    vals = np.asarray(plan(traj.t, {k: traj.signals[k] for k in plan.needed}))
    return [MetricValue(n, float(v), plan.units[n]) for n, v in zip(plan.names, vals)]


def evaluate_batch(batch, specs: Sequence[MetricOptions | Mapping[str, Any]]) -> BatchMetrics:
    """:class:`BatchMetrics` of ``specs`` on a :class:`~fuzzyflight.core.trajectory.TrajectoryBatch` (vmapped)."""
    plan = MetricPlan(specs, batch.units)
    vals = plan.batch(batch.t, batch.signals)
    return BatchMetrics(plan.names, plan.rows(vals), plan.units, np.asarray(batch.status), np.asarray(batch.t_fail))
