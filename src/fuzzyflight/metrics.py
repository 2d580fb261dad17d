"""Performance metrics: pure functions of sampled signals, and their evaluation from
scenario :class:`~fuzzyflight.scenarios.MetricSpec` entries.

All functions take NumPy or JAX arrays sampled on a uniform grid ``t`` (shape ``(N,)``)
and work under ``jit``. Definitions (``e = y − r``, window ``[t_start, t_end]``):

====================== ============================================================== ==============
metric                 definition                                                     unit
====================== ============================================================== ==============
``rmse``               √(mean e²); combined over signals: √(mean Σ_j e_j²)             signal
``settling_time``      first time after ``t_start`` from which |e| ≤ band for good     s
                       (band = ``band``·|r(t_end) − y(t_start)| if relative); ∞ if never
``overshoot``          max(0, max s·(y − r)), s = sign(r − y) at ``t_start``            signal
``steady_state_error`` mean |e| over the last ``window`` seconds                       signal
``control_energy``     ∫ u² dt (rectangle rule on the log grid)                        signal²·s
``total_variation``    Σ |u[k+1] − u[k]|                                               signal
``ripple``             peak-to-peak of u − (moving average of u over ``window`` s)      signal
``peak_to_peak``       max u − min u                                                   signal
``saturation_time``    time with the command outside [lower, upper] (or, without       s
                       bounds, with the applied input ≠ the command)
``estimation_error``   √(mean (estimate − truth)²)                                     signal
====================== ============================================================== ==============
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import jax.numpy as jnp
import numpy as np

from . import registry as _registry
from .errors import ConfigError


def _mask(t, t_start=0.0, t_end=None):
    m = t >= t_start - 1e-12
    if t_end is not None:
        m = m & (t <= t_end + 1e-12)
    return m


def _mean(x, m):
    return jnp.sum(jnp.where(m, x, 0.0)) / jnp.maximum(jnp.sum(m), 1)


def rmse(t, y, r, *, t_start=0.0, t_end=None):
    """Root-mean-square of ``e = y − r`` over the window. ``y`` may be ``(N,)`` or ``(N, k)``
    (then the 3-D/combined RMSE √(mean Σ_j e_j²))."""
    e = jnp.asarray(y) - jnp.asarray(r)
    sq = e**2 if e.ndim == 1 else jnp.sum(e**2, axis=-1)
    return jnp.sqrt(_mean(sq, _mask(t, t_start, t_end)))


def settling_time(t, y, r, *, band=0.02, relative=True, t_start=0.0, t_end=None):
    """Time [s] after ``t_start`` from which ``|y − r|`` stays inside the band; ``inf`` if it never does."""
    t, y, r = jnp.asarray(t), jnp.asarray(y), jnp.asarray(r)
    m = _mask(t, t_start, t_end)
    i0 = jnp.argmax(m)
    i1 = len(t) - 1 - jnp.argmax(m[::-1])
    width = band * jnp.abs(r[i1] - y[i0]) if relative else band
    width = jnp.maximum(width, 1e-15)
    outside = (jnp.abs(y - r) > width) & m
    any_out = jnp.any(outside)
    last_out = len(t) - 1 - jnp.argmax(outside[::-1])
    settled = last_out < i1
    ts = jnp.where(any_out, t[jnp.minimum(last_out + 1, len(t) - 1)] - t[i0], 0.0)
    return jnp.where(settled | ~any_out, ts, jnp.inf)


def overshoot(t, y, r, *, t_start=0.0, t_end=None):
    """Largest exceedance of the reference in the direction of the initial error (≥ 0)."""
    t, y, r = jnp.asarray(t), jnp.asarray(y), jnp.asarray(r)
    m = _mask(t, t_start, t_end)
    i0 = jnp.argmax(m)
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
    dt = t[1] - t[0]
    return jnp.sum(jnp.where(_mask(t, t_start, t_end), jnp.asarray(u) ** 2, 0.0)) * dt


def total_variation(t, u, *, t_start=0.0, t_end=None):
    """``Σ |u[k+1] − u[k]|`` over the window."""
    m = _mask(jnp.asarray(t), t_start, t_end)
    du = jnp.abs(jnp.diff(jnp.asarray(u)))
    return jnp.sum(jnp.where(m[1:] & m[:-1], du, 0.0))


def peak_to_peak(t, u, *, t_start=0.0, t_end=None):
    """``max u − min u`` over the window."""
    m = _mask(jnp.asarray(t), t_start, t_end)
    u = jnp.asarray(u)
    return jnp.max(jnp.where(m, u, -jnp.inf)) - jnp.min(jnp.where(m, u, jnp.inf))


def moving_average(t, u, window):
    """Centred moving average of ``u`` over ``window`` seconds (edges use the available samples)."""
    t, u = np.asarray(t), np.asarray(u)
    n = max(int(round(window / (t[1] - t[0]))), 1)
    k = np.ones(n)
    return np.convolve(u, k, mode="same") / np.convolve(np.ones_like(u), k, mode="same")


def ripple(t, u, *, window=1.0, t_start=0.0, t_end=None):
    """Peak-to-peak of ``u`` minus its moving average over ``window`` seconds: the fast
    oscillation (chattering) of a signal that also follows a slow trend."""
    return peak_to_peak(t, np.asarray(u) - moving_average(t, u, window), t_start=t_start, t_end=t_end)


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
    dt = t[1] - t[0]
    return jnp.sum(sat & _mask(t, t_start, t_end)) * dt


def estimation_error(t, estimate, truth, *, t_start=0.0, t_end=None):
    """RMS of ``estimate − truth`` over the window."""
    return rmse(t, estimate, truth, t_start=t_start, t_end=t_end)


# -- evaluation from scenario specs ----------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class MetricValue:
    """One row of the metrics table."""

    metric: str
    value: float
    unit: str


@dataclasses.dataclass(frozen=True)
class MetricKind:
    """How a metric kind is computed from a trajectory: ``fn(traj, spec, j) -> float`` for the
    ``j``-th signal of ``spec``; ``unit(signal unit) -> unit``; whether it needs ``references``."""

    kind: str
    fn: Callable
    unit: Callable[[str], str]
    tracking: bool


#: The core's metric kinds, registered by :func:`register_core` (the core plugin).
_CORE_KINDS: dict[str, MetricKind] = {}


def metric_kind(kind: str, *, unit: Callable[[str], str], tracking: bool,
                into: dict[str, MetricKind] | None = None) -> Callable[[Callable], Callable]:
    """Define a metric kind (decorator); ``into`` collects it for a plugin's ``register``."""

    def deco(fn: Callable) -> Callable:
        (_CORE_KINDS if into is None else into)[kind] = MetricKind(kind, fn, unit, tracking)
        return fn

    return deco


def register_core(reg) -> None:
    """Register the core metric kinds in the registry ``reg``."""
    for k in _CORE_KINDS.values():
        reg.metric(k)


def _win(s) -> dict:
    return dict(t_start=s.t_start, t_end=s.t_end)


def _bound(b, j):
    return b[j] if isinstance(b, list) else b


def _same(u: str) -> str:
    return u


def _yr(traj, s, j):
    return traj[s.signals[j]], traj[s.references[j]]


metric_kind("rmse", unit=_same, tracking=True)(lambda tr, s, j: rmse(tr.t, *_yr(tr, s, j), **_win(s)))
metric_kind("estimation_error", unit=_same, tracking=True)(
    lambda tr, s, j: estimation_error(tr.t, *_yr(tr, s, j), **_win(s)))
metric_kind("settling_time", unit=lambda u: "s", tracking=True)(
    lambda tr, s, j: settling_time(tr.t, *_yr(tr, s, j), band=s.band, relative=s.band_relative, **_win(s)))
metric_kind("overshoot", unit=_same, tracking=True)(lambda tr, s, j: overshoot(tr.t, *_yr(tr, s, j), **_win(s)))
metric_kind("steady_state_error", unit=_same, tracking=True)(
    lambda tr, s, j: steady_state_error(tr.t, *_yr(tr, s, j), window=s.window, t_end=s.t_end))
metric_kind("control_energy", unit=lambda u: f"({u})^2·s", tracking=False)(
    lambda tr, s, j: control_energy(tr.t, tr[s.signals[j]], **_win(s)))
metric_kind("total_variation", unit=_same, tracking=False)(
    lambda tr, s, j: total_variation(tr.t, tr[s.signals[j]], **_win(s)))
metric_kind("ripple", unit=_same, tracking=False)(
    lambda tr, s, j: ripple(tr.t, tr[s.signals[j]], window=s.window, **_win(s)))
metric_kind("peak_to_peak", unit=_same, tracking=False)(
    lambda tr, s, j: peak_to_peak(tr.t, tr[s.signals[j]], **_win(s)))


@metric_kind("saturation_time", unit=lambda u: "s", tracking=False)
def _saturation(tr, s, j):
    lo, hi = _bound(s.lower, j), _bound(s.upper, j)
    applied = tr["input." + _short(s.signals[j])] if lo is None and hi is None else None
    return saturation_time(tr.t, tr[s.signals[j]], lower=lo, upper=hi, u_applied=applied, **_win(s))


def _short(name: str) -> str:
    return name.split(".", 1)[-1]


def check_specs(specs, *, source: str | None = None) -> None:
    """Reject unknown metric kinds and tracking metrics without references."""
    for i, s in enumerate(specs):
        kinds = _registry.metric_kinds()
        if s.kind not in kinds:
            raise ConfigError(f"unknown metric kind {s.kind!r}; known: {', '.join(kinds)}",
                              source=source, key=f"metrics.{i}.kind")
        if kinds[s.kind].tracking and s.references is None:
            raise ConfigError(f"metric {s.kind!r} needs 'references'", source=source, key=f"metrics.{i}.references")


def evaluate(traj, specs) -> list[MetricValue]:
    """Compute the metrics of ``specs`` (a list of :class:`~fuzzyflight.scenarios.MetricSpec`) on a
    :class:`~fuzzyflight.trajectory.Trajectory`."""
    check_specs(specs)
    rows: list[MetricValue] = []
    for s in specs:
        kind = _registry.metric_kind(s.kind)
        name = s.name or s.kind
        per = [float(kind.fn(traj, s, j)) for j in range(len(s.signals))]
        if s.per_signal:
            rows += [MetricValue(f"{name}_{_short(sig)}", v, kind.unit(traj.unit(sig))) for sig, v in zip(s.signals, per)]
        if s.aggregate is not None:
            if s.aggregate == "norm" and s.kind in ("rmse", "estimation_error"):
                Y = np.stack([traj[x] for x in s.signals], axis=-1)
                R = np.stack([traj[x] for x in s.references], axis=-1)
                agg = float(rmse(traj.t, Y, R, **_win(s)))
            elif s.aggregate == "norm":
                agg = float(np.sqrt(np.sum(np.square(per))))
            else:
                agg = float({"max": np.max, "sum": np.sum, "mean": np.mean}[s.aggregate](per))
            rows.append(MetricValue(s.aggregate_name, agg, kind.unit(traj.unit(s.signals[0]))))
    return rows
