"""Shortened copies of the on-path payload scenario (``quadrotor-payload-onpath``): the same plant,
reference, initial state, noise and metric definitions, with the payload applied at ``t_on`` and
removed at ``t_off`` (instead of 30 s and 40 s) and the run ending at ``duration``. Used by the
γ trade-off sweep and the tests, where a 60-s run per configuration would be wasted time."""

from __future__ import annotations

import copy
import functools
import tomllib
from importlib import resources

from fuzzyflight.scenarios import from_dict

T_ON, T_OFF = 2.0, 12.0


def onpath_dict() -> dict:
    """The on-path payload scenario file as a dict."""
    f = resources.files(__package__) / "scenarios" / "quadrotor-payload-onpath.toml"
    return tomllib.loads(f.read_text(encoding="utf-8"))


@functools.cache
def short_payload(
    duration: float = 14.0,
    noise: bool = True,
    t_on: float = T_ON,
    t_off: float = T_OFF,
    log_period: float | None = None,
):
    """The on-path payload scenario compressed to ``duration`` seconds (payload on [t_on, t_off);
    metric windows moved with the events, ended at ``duration`` at the latest, and the events and
    windows that would start after it left out);
    ``log_period`` overrides the 10-ms log grid (1 ms: the ripple sees control-rate chattering)."""
    d = copy.deepcopy(onpath_dict())
    d["name"] = "short-payload"
    d["time"]["duration"] = duration
    if log_period is not None:
        d["time"]["log_period"] = log_period
    # an event at or after the end of a shortened run would never act: left out
    d["events"] = [
        e for e in (dict(t=t_on, param="m", add=2.0), dict(t=t_off, param="m", add=-2.0)) if e["t"] < duration
    ]
    if not noise:
        d.pop("noise")
    shift = {
        30.0: t_on,
        40.0: t_off,
        39.99: t_off - 0.01,
        45.0: min(t_off + 5.0, duration),
        10.0: 1.0,
        20.0: t_on - 1.0,
        29.99: t_on - 0.01,
    }
    for m in d["metrics"]:
        for k in ("t_start", "t_end"):
            if k in m:
                m[k] = shift.get(m[k], m[k])
        if "t_end" in m:
            m["t_end"] = min(m["t_end"], duration)
        if m["kind"] in ("rotor_ripple", "rotor_ripple_ptp"):
            m["window"] = 1.0
    # a metric whose window starts after the shortened run has nothing to measure: left out
    d["metrics"] = [m for m in d["metrics"] if m.get("t_start", 0.0) < duration]
    return from_dict(d, source="<short-payload>")
