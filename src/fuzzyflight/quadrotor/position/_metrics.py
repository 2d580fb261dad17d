"""Metric kinds of the quadrotor scenarios (registered in :mod:`fuzzyflight.metrics`).

``rotor_ripple``
    Peak-to-peak of a signal (a rotor speed Ω_i) *after transients*: the run is cut into
    segments at every parameter event (any change of a logged ``param.*`` signal, e.g. the
    payload); each segment starts ``window`` seconds after its event (the first one at
    ``t_start``) and ends at the next event (or ``t_end``); the value is the largest
    peak-to-peak over the segments. Unit: the signal's.
``peak_deviation``
    max |y − r| over ``[t_start, t_end]`` (e.g. the altitude dip after a payload is applied).
"""

from __future__ import annotations

import numpy as np

from fuzzyflight.metrics import metric_kind

_KINDS: dict = {}


def event_times(traj) -> list[float]:
    """Times at which any event-driven parameter (``param.*``) changes value."""
    out: set[float] = set()
    for k, v in traj.signals.items():
        if k.startswith("param."):
            idx = np.nonzero(np.diff(np.asarray(v)) != 0)[0] + 1
            out.update(float(traj.t[i]) for i in idx)
    return sorted(out)


def rotor_ripple(t, u, events, *, transient=1.0, t_start=0.0, t_end=None) -> float:
    """Largest peak-to-peak of ``u`` over the event-free segments, each starting ``transient``
    seconds after its event (see the module docstring)."""
    t, u = np.asarray(t), np.asarray(u)
    t_end = t[-1] if t_end is None else t_end
    cuts = [e for e in events if t_start < e < t_end]
    starts = [t_start] + [e + transient for e in cuts]
    ends = cuts + [t_end]
    best = np.nan
    for a, b in zip(starts, ends):
        m = (t >= a - 1e-12) & (t < b - 1e-12) if b < t_end else (t >= a - 1e-12) & (t <= b + 1e-12)
        if np.any(m):
            v = float(np.ptp(u[m]))
            best = v if not np.isfinite(best) else max(best, v)
    return best


@metric_kind("rotor_ripple", unit=lambda u: u, tracking=False, into=_KINDS)
def _rotor_ripple(tr, s, j):
    return rotor_ripple(tr.t, tr[s.signals[j]], event_times(tr), transient=s.window, t_start=s.t_start,
                        t_end=s.t_end)


def peak_deviation(t, y, r, *, t_start=0.0, t_end=None) -> float:
    t = np.asarray(t)
    m = (t >= t_start - 1e-12) & ((t <= t_end + 1e-12) if t_end is not None else True)
    return float(np.max(np.abs(np.asarray(y)[m] - np.asarray(r)[m])))


@metric_kind("peak_deviation", unit=lambda u: u, tracking=True, into=_KINDS)
def _peak_deviation(tr, s, j):
    return peak_deviation(tr.t, tr[s.signals[j]], tr[s.references[j]], t_start=s.t_start, t_end=s.t_end)


def register(reg) -> None:
    for k in _KINDS.values():
        reg.metric(k)
