"""Metric kinds of the quadrotor scenarios, pure JAX like the core's (:mod:`fuzzyflight.metrics`);
registered by the quadrotor plugin.

``rotor_ripple``
    Peak-to-peak of a signal (a rotor speed Ω_i) *after transients*: the run is cut into
    segments at every parameter event (a change of any logged ``param.*`` signal, e.g. the
    payload) strictly inside the window; each segment starts ``window`` seconds after its event
    (the first one at ``t_start``) and ends just before the next event (the last one at
    ``t_end``); the value is the largest peak-to-peak over the non-empty segments (``nan`` if
    all are empty). Unit: the signal's.
``peak_deviation``
    max |y − r| over ``[t_start, t_end]`` (e.g. the altitude dip after a payload is applied).
"""

from __future__ import annotations

from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np
from pydantic import Field

from fuzzyflight.metrics import MetricOptions, _mask, metric_kind

_KINDS: dict = {}


class RotorRippleOptions(MetricOptions):
    """``rotor_ripple``: ``window`` is the transient [s] skipped after each event."""

    kind: Literal["rotor_ripple"] = "rotor_ripple"
    window: float = Field(default=1.0, ge=0, description="transient skipped after each event [s]")


def event_times(traj) -> list[float]:
    """Times at which any event-driven parameter (``param.*``) changes value."""
    out: set[float] = set()
    for k, v in traj.signals.items():
        if k.startswith("param."):
            idx = np.nonzero(np.diff(np.asarray(v)) != 0)[0] + 1
            out.update(float(traj.t[i]) for i in idx)
    return sorted(out)


def rotor_ripple(t, u, params=(), *, transient=1.0, t_start=0.0, t_end=None):
    """Largest peak-to-peak of ``u`` over the event-free segments, each starting ``transient``
    seconds after its event (see the module docstring). ``params``: the ``param.*`` signals
    whose changes are the events. Pure JAX."""
    t, u = jnp.asarray(t), jnp.asarray(u)
    n = t.shape[0]
    te = t[-1] if t_end is None else t_end
    change = jnp.zeros(n, dtype=bool)
    for p in params:
        p = jnp.asarray(p)
        change = change | jnp.concatenate([jnp.zeros(1, dtype=bool), p[1:] != p[:-1]])
    change = change & (t > t_start) & (t < te)  # events that cut the window
    k = jnp.arange(n)
    last = jax.lax.cummax(jnp.where(change, k, -1))  # index of the latest event at or before k
    start = jnp.where(last >= 0, t[jnp.maximum(last, 0)] + transient, t_start)
    m = _mask(t, t_start, t_end) & (t >= start - 1e-12)
    seg = jnp.cumsum(change)
    hi = jax.ops.segment_max(jnp.where(m, u, -jnp.inf), seg, num_segments=n)
    lo = jax.ops.segment_min(jnp.where(m, u, jnp.inf), seg, num_segments=n)
    ptp = jnp.where(hi >= lo, hi - lo, -jnp.inf)
    best = jnp.max(ptp)
    return jnp.where(jnp.isfinite(best), best, jnp.nan)


def _params(o, signal: str, known: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(k for k in known if k.startswith("param."))


@metric_kind("rotor_ripple", options=RotorRippleOptions, extra=_params, into=_KINDS)
def _rotor_ripple(t, y, r, extra, o):
    return rotor_ripple(t, y, extra, transient=o.window, **o.window_kw)


def peak_deviation(t, y, r, *, t_start=0.0, t_end=None):
    """``max |y − r|`` over the window. Pure JAX."""
    m = _mask(jnp.asarray(t), t_start, t_end)
    return jnp.max(jnp.where(m, jnp.abs(jnp.asarray(y) - jnp.asarray(r)), -jnp.inf))


@metric_kind("peak_deviation", tracking=True, into=_KINDS)
def _peak_deviation(t, y, r, extra, o):
    return peak_deviation(t, y, r, **o.window_kw)


def register(reg) -> None:
    for k in _KINDS.values():
        reg.metric(k)
