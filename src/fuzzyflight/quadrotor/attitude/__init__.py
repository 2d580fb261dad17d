"""Seed 001: quadrotor attitude control by DO-AFSMPC (T-S fuzzy stochastic MPC with a
disturbance observer, adaptive horizon, adaptive UKF and Q-learning of the output weight).
See ``docs/attitude.md``.

Its plugin hook :func:`register` (entry point ``fuzzyflight.plugins: quadrotor-attitude``)
registers the plant ``quadrotor-attitude``, the controllers ``smpc``, ``afsmpc`` and
``do-afsmpc``, the scenarios, the figures, the tables and the experiments ``attitude-readings``,
``attitude-horizon``, ``attitude-mismatch``, ``attitude-ablations`` and ``attitude-sensitivity``
(``fuzzyflight experiment run NAME``, :mod:`.experiments`). Importing registers nothing.
"""

from __future__ import annotations

from importlib import resources as _resources

from fuzzyflight.core.lazy import lazy_namespace as _lazy_namespace

#: Public name → the private module that defines it (imported on first access, PEP 562: the
#: registry names this vehicle's plant and controllers without importing them).
_EXPORTS = {
    **dict.fromkeys(("AFSMPC", "DOAFSMPC", "SMPC", "AttitudeMPC"), "_controllers"),
    **dict.fromkeys(
        (
            "ABLATIONS",
            "PAPER_TABLE4",
            "READINGS",
            "ablations",
            "adaptation",
            "failed_runs",
            "horizon_comparison",
            "mismatch_plants",
            "mismatch_summary",
            "readings",
            "rmse_axes",
            "run_batch",
            "sensitivity",
            "table4",
        ),
        "_experiments",
    ),
    **dict.fromkeys(("QuadrotorAttitude", "attitude_rhs", "euler_rate_matrix", "rk4_flow"), "_model"),
    **dict.fromkeys(("TSModel", "local_model", "ts_model"), "_ts"),
}


__getattr__, __dir__ = _lazy_namespace(__name__, {n: (f".{m}", n) for n, m in _EXPORTS.items()}, globals())


def register(reg) -> None:
    """Plugin hook: fill the fuzzyflight registry ``reg`` with this vehicle's entries (the plant
    and controllers by name: their modules are imported when a scenario uses them)."""
    reg.plant(f"{__name__}._model:QuadrotorAttitude", name="quadrotor-attitude")
    for name, cls in (("smpc", "SMPC"), ("afsmpc", "AFSMPC"), ("do-afsmpc", "DOAFSMPC")):
        reg.controller(f"{__name__}._controllers:{cls}", name=name)
    reg.scenarios(_resources.files(__name__) / "scenarios")
    reg.figures("quadrotor-attitude", "fuzzyflight.quadrotor.attitude._figures:figures")
    reg.tables("quadrotor-attitude", "fuzzyflight.quadrotor.attitude._experiments:tables")
    for name, hook, doc in _EXPERIMENTS:
        reg.experiment(name, f"{__name__}.experiments:{hook}", doc)


#: The registered experiments: name, hook of :mod:`.experiments`, description.
_EXPERIMENTS = (
    (
        "attitude-readings",
        "readings",
        "seed 001's Table 4 (smpc, afsmpc, do-afsmpc) for every reading of the disturbance: median "
        "per-axis RMSE and range over noise seeds, next to the paper",
    ),
    (
        "attitude-horizon",
        "horizon",
        "seed 001: smpc with fixed horizons against afsmpc's adaptive horizon (attitude-tracking), "
        "median RMSE per axis over noise seeds",
    ),
    (
        "attitude-mismatch",
        "mismatch",
        "seed 001: the three controllers on ±20 % inertia draws, median and quartiles of the RMSE over "
        "the draws, the failed draws counted",
    ),
    (
        "attitude-ablations",
        "ablations",
        "seed 001: do-afsmpc with each ingredient of its adaptive part off (horizon, Q-learning, each "
        "reward term), median RMSE over noise seeds",
    ),
    (
        "attitude-sensitivity",
        "sensitivity",
        "seed 001: do-afsmpc over an α × γ grid of its Q-learning, median total RMSE per cell (one batch)",
    ),
)


__all__ = [
    "register",
    "ABLATIONS",
    "PAPER_TABLE4",
    "READINGS",
    "ablations",
    "adaptation",
    "failed_runs",
    "horizon_comparison",
    "mismatch_plants",
    "mismatch_summary",
    "readings",
    "rmse_axes",
    "run_batch",
    "sensitivity",
    "table4",
    "AFSMPC",
    "DOAFSMPC",
    "SMPC",
    "AttitudeMPC",
    "QuadrotorAttitude",
    "TSModel",
    "attitude_rhs",
    "euler_rate_matrix",
    "local_model",
    "rk4_flow",
    "ts_model",
]
