"""Tracking and saturation measures of seed 002 as plain functions of a trajectory, and the
result table hook. (The generic metric kinds ``rmse`` and ``saturation_time`` in the scenario
files cover part of this; peak/final errors and the per-actuator saturation time against the
plant's limits are computed here.)

Definitions (e = y − y_d with y_d the pre-filtered command ``tel.V_d`` / ``tel.h_d``; final =
mean |e| over the last ``final_window`` seconds)::

    rms   = √(mean e²)       peak = max |e|       final = mean_{t ≥ t_end − window} |e|
    saturation time of u = Σ Δt over samples with u_cmd ∉ [u_min, u_max]
    excess of u = max |u_cmd − clip(u_cmd, u_min, u_max)|
"""

from __future__ import annotations

import numpy as np

_ACTUATORS = (("Phi", "Phi_min", "Phi_max"), ("delta_e", "de_min", "de_max"))


def tracking_errors(traj, *, final_window: float = 20.0, t_start: float = 0.0) -> dict[str, float]:
    """RMS, peak and final |e| of V [ft/s] and h [ft] against the pre-filtered commands."""
    t = np.asarray(traj.t)
    m = t >= t_start - 1e-12
    fin = t >= t[-1] - final_window + 1e-12
    out = {}
    for s in ("V", "h"):
        e = np.asarray(traj[f"state.{s}"]) - np.asarray(traj[f"tel.{s}_d"])
        out[f"rms_e_{s}"] = float(np.sqrt(np.mean(e[m] ** 2)))
        out[f"peak_e_{s}"] = float(np.max(np.abs(e[m])))
        out[f"final_e_{s}"] = float(np.mean(np.abs(e[fin])))
    return out


def command_errors(traj, *, final_window: float = 20.0) -> dict[str, float]:
    """Final |y − y_ref| against the raw (unfiltered) commands ``ref.V`` and ``ref.h``."""
    t = np.asarray(traj.t)
    fin = t >= t[-1] - final_window + 1e-12
    return {
        f"final_ref_e_{s}": float(np.mean(np.abs(np.asarray(traj[f"state.{s}"]) - np.asarray(traj[f"ref.{s}"]))[fin]))
        for s in ("V", "h")
    }


def saturation_times(traj, plant) -> dict[str, float]:
    """Time [s] each actuator's command spends outside its magnitude limits (sample-and-hold)."""
    t = np.asarray(traj.t)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    out = {}
    for u, lo, hi in _ACTUATORS:
        c = np.asarray(traj[f"cmd.{u}"])
        sat = (c < float(getattr(plant, lo)) - 1e-12) | (c > float(getattr(plant, hi)) + 1e-12)
        out[f"sat_time_{u}"] = float(np.sum(sat) * dt)
    return out


def command_excess(traj, plant) -> dict[str, float]:
    """Peak distance [-, rad] of each actuator's command from its limits, max |u_cmd − sat(u_cmd)|
    (how far the desired control law winds up beyond what the actuator can deliver)."""
    out = {}
    for u, lo, hi in _ACTUATORS:
        c = np.asarray(traj[f"cmd.{u}"])
        out[f"excess_{u}"] = float(np.max(np.abs(c - np.clip(c, float(getattr(plant, lo)), float(getattr(plant, hi))))))
    return out


def summary(traj, plant, **kw) -> dict[str, float]:
    """Everything above in one dictionary."""
    return {
        **tracking_errors(traj, **kw),
        **command_errors(traj),
        **saturation_times(traj, plant),
        **command_excess(traj, plant),
    }


def tables(result) -> dict:
    """Result-table hook: one row per controller with the measures of :func:`summary`."""
    import pandas as pd

    plant = result.scenario.true_plant()
    rows = {name: summary(tr, plant) for name, tr in result.trajectories.items()}
    return {"seed 002: tracking errors (ft/s, ft) and saturation time (s)": pd.DataFrame(rows).T}
