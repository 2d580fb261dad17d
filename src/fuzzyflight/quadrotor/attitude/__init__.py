"""Seed 001: quadrotor attitude control by DO-AFSMPC (T-S fuzzy stochastic MPC with a
disturbance observer, adaptive horizon, adaptive UKF and Q-learning of the output weight).
See ``docs/attitude.md``.

Its plugin hook :func:`register` (entry point ``fuzzyflight.plugins: quadrotor-attitude``)
registers the plant ``quadrotor-attitude``, the controllers ``smpc``, ``afsmpc`` and
``do-afsmpc``, the scenarios, the figures and the tables. Importing registers nothing.
"""

from __future__ import annotations

from importlib import resources as _resources

from ._controllers import AFSMPC, CONTROLLERS, DOAFSMPC, SMPC, AttitudeMPC
from ._experiments import (ABLATIONS, PAPER_TABLE4, ablations, horizon_comparison, mismatch_plants,
                           mismatch_summary, rmse_axes, run_batch, sensitivity, table4)
from ._model import QuadrotorAttitude, attitude_rhs, euler_rate_matrix, rk4_flow
from ._ts import TSModel, local_model, ts_model


def register(reg) -> None:
    """Plugin hook: fill the fuzzyflight registry ``reg`` with this vehicle's entries."""
    reg.plant(QuadrotorAttitude)
    for c in CONTROLLERS:
        reg.controller(c)
    reg.scenarios(_resources.files(__name__) / "scenarios")
    reg.figures(QuadrotorAttitude.name, "fuzzyflight.quadrotor.attitude._figures:figures")
    reg.tables(QuadrotorAttitude.name, "fuzzyflight.quadrotor.attitude._experiments:tables")


__all__ = ["register", "ABLATIONS", "PAPER_TABLE4", "ablations", "horizon_comparison", "mismatch_plants",
           "mismatch_summary", "rmse_axes", "run_batch", "sensitivity", "table4", "AFSMPC", "DOAFSMPC", "SMPC", "AttitudeMPC", "QuadrotorAttitude", "TSModel", "attitude_rhs",
           "euler_rate_matrix", "local_model", "rk4_flow", "ts_model"]
