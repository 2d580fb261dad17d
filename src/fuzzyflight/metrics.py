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


_TRACKING = {"rmse", "settling_time", "overshoot", "steady_state_error", "estimation_error"}
_UNIT: dict[str, Callable[[str], str]] = {
    "rmse": lambda u: u,
    "estimation_error": lambda u: u,
    "overshoot": lambda u: u,
    "steady_state_error": lambda u: u,
    "settling_time": lambda u: "s",
    "saturation_time": lambda u: "s",
    "control_energy": lambda u: f"({u})^2·s",
    "total_variation": lambda u: u,
    "ripple": lambda u: u,
    "peak_to_peak": lambda u: u,
}
KINDS = tuple(_UNIT)


def _short(name: str) -> str:
    return name.split(".", 1)[-1]


def evaluate(traj, specs) -> list[MetricValue]:
    """Compute the metrics of ``specs`` (a list of :class:`~fuzzyflight.scenarios.MetricSpec`) on a
    :class:`~fuzzyflight.trajectory.Trajectory`."""
    rows: list[MetricValue] = []
    t = traj.t
    for i, s in enumerate(specs):
        if s.kind not in _UNIT:
            raise ConfigError(f"unknown metric kind {s.kind!r}; known: {', '.join(KINDS)}", key=f"metrics.{i}.kind")
        if s.kind in _TRACKING and s.references is None:
            raise ConfigError(f"metric {s.kind!r} needs 'references'", key=f"metrics.{i}.references")
        name = s.name or s.kind
        win = dict(t_start=s.t_start, t_end=s.t_end)
        per: list[float] = []
        unit = traj.unit(s.signals[0])
        for j, sig in enumerate(s.signals):
            y = traj[sig]
            r = traj[s.references[j]] if s.references else None
            lower = s.lower[j] if isinstance(s.lower, list) else s.lower
            upper = s.upper[j] if isinstance(s.upper, list) else s.upper
            k = s.kind
            if k in ("rmse", "estimation_error"):
                v = rmse(t, y, r, **win)
            elif k == "settling_time":
                v = settling_time(t, y, r, band=s.band, relative=s.band_relative, **win)
            elif k == "overshoot":
                v = overshoot(t, y, r, **win)
            elif k == "steady_state_error":
                v = steady_state_error(t, y, r, window=s.window, t_end=s.t_end)
            elif k == "control_energy":
                v = control_energy(t, y, **win)
            elif k == "total_variation":
                v = total_variation(t, y, **win)
            elif k == "ripple":
                v = ripple(t, y, window=s.window, **win)
            elif k == "peak_to_peak":
                v = peak_to_peak(t, y, **win)
            else:  # saturation_time
                applied = None
                if lower is None and upper is None:
                    applied = traj["input." + _short(sig)]
                v = saturation_time(t, y, lower=lower, upper=upper, u_applied=applied, **win)
            per.append(float(v))
            if s.per_signal:
                rows.append(MetricValue(f"{name}_{_short(sig)}", float(v), _UNIT[k](traj.unit(sig))))
        if s.aggregate is not None:
            if s.aggregate == "norm" and s.kind in ("rmse", "estimation_error"):
                Y = np.stack([traj[x] for x in s.signals], axis=-1)
                R = np.stack([traj[x] for x in s.references], axis=-1)
                agg = float(rmse(t, Y, R, **win))
            elif s.aggregate == "norm":
                agg = float(np.sqrt(np.sum(np.square(per))))
            else:
                agg = float({"max": np.max, "sum": np.sum, "mean": np.mean}[s.aggregate](per))
            rows.append(MetricValue(s.aggregate_name, agg, _UNIT[s.kind](unit)))
    return rows
