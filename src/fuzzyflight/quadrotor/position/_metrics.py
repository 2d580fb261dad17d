"""Metric kinds of the quadrotor scenarios, pure JAX like the core's (:mod:`fuzzyflight.core.metrics`);
registered by the quadrotor plugin.

``rotor_ripple``
    The ripple of a signal (a rotor speed Ω_i): the RMS of its high-passed part
    ``u_hp = u − MA_T(u)``, ``MA_T`` the centred moving average over ``cutoff_window`` = T seconds
    of the log grid (:func:`fuzzyflight.core.metrics.moving_average`; its −3 dB cut-off is
    f_c ≈ 0.443/T, 0.89 Hz for the default T = 0.5 s; the sample rate is the log rate, 100 Hz in the
    seed-000 scenarios), over ``[t_start, t_end]`` without the samples from T/2 before each parameter
    event (a change of any logged ``param.*`` signal, e.g. the payload) to ``window`` seconds after
    it. The same kind is the tuning cost's ripple term. Unit: the signal's.
``rotor_ripple_ptp``
    Peak-to-peak of a signal (a rotor speed Ω_i) *after transients*: the run is cut into
    segments at every parameter event (a change of any logged ``param.*`` signal, e.g. the
    payload) strictly inside the window; each segment starts ``window`` seconds after its event
    (the first one at ``t_start``) and ends just before the next event (the last one at
    ``t_end``); the value is the largest peak-to-peak over the non-empty segments (``nan`` if
    all are empty). Unit: the signal's.
``peak_deviation``
    max |y − r| over ``[t_start, t_end]`` (e.g. the altitude dip after a payload is applied).
``signal_std``
    Standard deviation of a signal over ``[t_start, t_end]`` (e.g. the steady-state jitter of
    the mass estimate m̂). Unit: the signal's.
"""

from __future__ import annotations

from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np
from pydantic import Field

from fuzzyflight.core.metrics import MetricOptions, count, cumulative, in_window, metric_kind, moving_average

_KINDS: dict = {}


class RotorRippleOptions(MetricOptions):
    """``rotor_ripple``: ``window`` is the transient [s] skipped after each event, ``cutoff_window``
    the moving-average length T [s] of the high-pass (cut-off ≈ 0.443/T Hz)."""

    kind: Literal["rotor_ripple"] = "rotor_ripple"
    window: float = Field(default=1.0, ge=0, description="transient skipped after each event [s]")
    cutoff_window: float = Field(default=0.5, gt=0, description="high-pass moving-average length T [s]")


class RotorRipplePtpOptions(MetricOptions):
    """``rotor_ripple_ptp``: ``window`` is the transient [s] skipped after each event."""

    kind: Literal["rotor_ripple_ptp"] = "rotor_ripple_ptp"
    window: float = Field(default=1.0, ge=0, description="transient skipped after each event [s]")


def event_times(traj) -> list[float]:
    """Times at which any event-driven parameter (``param.*``) changes value."""
    out: set[float] = set()
    for k, v in traj.signals.items():
        if k.startswith("param."):
            idx = np.nonzero(np.diff(np.asarray(v)) != 0)[0] + 1
            out.update(float(traj.t[i]) for i in idx)
    return sorted(out)


def _event_changes(t, params):
    change = jnp.zeros(t.shape[0], dtype=bool)
    for p in params:
        p = jnp.asarray(p)
        change = change | jnp.concatenate([jnp.zeros(1, dtype=bool), p[1:] != p[:-1]])
    return change


def rotor_ripple(t, u, params=(), *, transient=1.0, cutoff_window=0.5, t_start=0.0, t_end=None):
    """RMS of the high-passed ``u − MA_T(u)`` (T = ``cutoff_window``) over the window, without the
    samples from T/2 before to ``transient`` seconds after each event of ``params`` (module
    docstring). ``nan`` if no sample is left. Pure JAX."""
    t, u = jnp.asarray(t), jnp.asarray(u)
    hp = u - moving_average(t, u, cutoff_window)
    change = _event_changes(t, params)
    # the log grid increases, so the latest event time at or before t_k is a running max (−∞: none)
    t_last = cumulative(jnp.maximum, jnp.where(change, t, -jnp.inf))
    t_next = cumulative(jnp.minimum, jnp.where(change, t, jnp.inf), reverse=True)  # next event at or after t_k
    keep = in_window(t, t_start, t_end) & (t >= t_last + transient - 1e-12) & (t < t_next - 0.5 * cutoff_window - 1e-12)
    cnt = count(keep)
    ms = jnp.sum(jnp.where(keep, hp * hp, 0.0)) / jnp.maximum(cnt, 1.0)
    return jnp.where(cnt > 0, jnp.sqrt(ms), jnp.nan)


def rotor_ripple_ptp(t, u, params=(), *, transient=1.0, t_start=0.0, t_end=None):
    """Largest peak-to-peak of ``u`` over the event-free segments, each starting ``transient``
    seconds after its event (see the module docstring). ``params``: the ``param.*`` signals
    whose changes are the events. Pure JAX."""
    t, u = jnp.asarray(t), jnp.asarray(u)
    te = t[-1] if t_end is None else t_end
    change = _event_changes(t, params) & (t > t_start) & (t < te)  # events that cut the window
    t_last = cumulative(jnp.maximum, jnp.where(change, t, -jnp.inf))  # the latest event at or before t_k
    start = jnp.where(t_last > -jnp.inf, t_last + transient, t_start)
    m = in_window(t, t_start, t_end) & (t >= start - 1e-12)

    def segment(c, x):  # running max and min of the kept samples, restarted at each event
        hi, lo = c
        event, keep, v = x
        hi, lo = jnp.where(event, -jnp.inf, hi), jnp.where(event, jnp.inf, lo)
        hi, lo = jnp.where(keep, jnp.maximum(hi, v), hi), jnp.where(keep, jnp.minimum(lo, v), lo)
        return (hi, lo), jnp.where(hi >= lo, hi - lo, -jnp.inf)

    inf = jnp.asarray(jnp.inf)
    best = jnp.max(jax.lax.scan(segment, (-inf, inf), (change, m, u))[1])  # a segment's ptp only grows
    return jnp.where(jnp.isfinite(best), best, jnp.nan)


def _params(o, signal: str, known: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(k for k in known if k.startswith("param."))


@metric_kind("rotor_ripple", options=RotorRippleOptions, extra=_params, into=_KINDS)
def _rotor_ripple(t, y, r, extra, o):
    return rotor_ripple(t, y, extra, transient=o.window, cutoff_window=o.cutoff_window, **o.window_kw)


@metric_kind("rotor_ripple_ptp", options=RotorRipplePtpOptions, extra=_params, into=_KINDS)
def _rotor_ripple_ptp(t, y, r, extra, o):
    return rotor_ripple_ptp(t, y, extra, transient=o.window, **o.window_kw)


def peak_deviation(t, y, r, *, t_start=0.0, t_end=None):
    """``max |y − r|`` over the window. Pure JAX."""
    m = in_window(jnp.asarray(t), t_start, t_end)
    return jnp.max(jnp.where(m, jnp.abs(jnp.asarray(y) - jnp.asarray(r)), -jnp.inf))


@metric_kind("peak_deviation", tracking=True, into=_KINDS)
def _peak_deviation(t, y, r, extra, o):
    return peak_deviation(t, y, r, **o.window_kw)


def signal_std(t, u, *, t_start=0.0, t_end=None):
    """Standard deviation of ``u`` over the window (population form, 1/N). Pure JAX."""
    m = in_window(jnp.asarray(t), t_start, t_end)
    u = jnp.asarray(u)
    cnt = jnp.maximum(count(m), 1.0)
    mu = jnp.sum(jnp.where(m, u, 0.0)) / cnt
    return jnp.sqrt(jnp.sum(jnp.where(m, (u - mu) ** 2, 0.0)) / cnt)


@metric_kind("signal_std", into=_KINDS)
def _signal_std(t, y, r, extra, o):
    return signal_std(t, y, **o.window_kw)


def register(reg) -> None:
    for k in _KINDS.values():
        reg.metric(k)
