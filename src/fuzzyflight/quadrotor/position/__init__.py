"""Seed 000: quadrotor position control (Bouabdallah 6-DOF model, rotor speeds as inputs) with an
outer x/y sliding-mode loop and inner SMC / FLC / AFLC / AFFLC loops. See ``docs/quadrotor.md``.

Its plugin hook :func:`register` (entry point ``fuzzyflight.plugins: quadrotor-position``) registers
the plant ``quadrotor-6dof``, the controllers ``smc``, ``smc-sign``, ``fl-nominal``, ``flc``,
``aflc`` and ``afflc``, the helix
reference, the scenarios, metric kinds, the γ(Z) fuzzy system, figures (imported only when
drawing), the Table 2 hook, the shipped tuned gains (``tuned_gains.toml``, for ``run --tuned``)
and the experiments ``gamma-tradeoff``, ``table3`` and ``benchmark-quadrotor`` (``fuzzyflight
experiment run NAME``). Importing the package registers nothing.
"""

from __future__ import annotations

from importlib import resources as _resources

from ._controllers import (
    AFFLC,
    AFLC,
    CONTROLLERS,
    FLC,
    SMC,
    AdaptiveFL,
    FLNominal,
    LyapunovFL,
    QuadBase,
    QuadController,
    QuadState,
    SlidingMode,
    SMCSign,
    build_gamma_fis,
)
from ._gamma import afflc_gamma
from ._inner import (
    AdaptGains,
    FLGains,
    FuzzyPIGains,
    SMCGains,
    fl_altitude,
    fl_attitude_accel,
    kyp_certificate,
    thrust_tilt,
)
from ._model import Quadrotor6DOF, allocation, inverse_allocation, residual_speed, rotor_speeds
from ._outer import OuterGains
from ._reference import Helix

#: The benchmark baselines (``_baselines.py``, ``docs/benchmark.md``): registry name -> class.
BASELINES = {
    "pid": "PID",
    "lqr": "LQR",
    "lqt": "LQT",
    "geometric": "Geometric",
    "mrac": "MRAC",
    "backstepping": "Backstepping",
    "adrc": "ADRC",
    "fuzzy-pd": "FuzzyPD",
}


def register(reg) -> None:
    """Plugin hook: fill the fuzzyflight registry ``reg`` with this vehicle's entries."""
    from . import _metrics

    reg.plant(Quadrotor6DOF)
    for c in CONTROLLERS:
        reg.controller(c)
    for name, cls in BASELINES.items():  # imported on first lookup (SciPy's Riccati solver, the fuzzy PD)
        reg.controller(f"{__name__}._baselines:{cls}", name)
    reg.reference(Helix)
    reg.scenarios(_resources.files(__name__) / "scenarios")
    reg.fuzzy_systems(_resources.files(__name__) / "systems")
    _metrics.register(reg)
    reg.figures(Quadrotor6DOF.name, f"{__name__}._figures:quadrotor_figures")
    reg.tables(Quadrotor6DOF.name, f"{__name__}._tables:tables")
    reg.tuned_gains(Quadrotor6DOF.name, f"{__name__}:tuned_gains.toml")
    reg.experiment(
        "gamma-tradeoff",
        f"{__name__}.tradeoff:experiment",
        "seed 000: AFLC's constant γ swept against AFFLC's fuzzy γ(Z): payload-window RMS vs the "
        "std of m̂, medians and ranges over noise seeds (shortened on-path payload scenario)",
    )
    reg.experiment(
        "table3",
        f"{__name__}.table3:experiment",
        "seed 000's Table 3: LAHC tuning of smc, flc, aflc and afflc on the on-path payload scenario, "
        "ours vs the paper, and the tuned gains file (fuzzyflight tune --table3)",
    )
    reg.experiment(
        "benchmark-quadrotor",
        f"{__name__}.benchmark:experiment",
        "every position controller × every robustness scenario (wind, gusts, Dryden turbulence, "
        "noise, input delay, mismatch, rotor limit, payload): the leaderboard (fuzzyflight benchmark "
        "quadrotor)",
    )


__all__ = [
    "register",
    "AFFLC",
    "AFLC",
    "FLC",
    "FLNominal",
    "SMC",
    "SMCSign",
    "SlidingMode",
    "AdaptGains",
    "AdaptiveFL",
    "FLGains",
    "FuzzyPIGains",
    "Helix",
    "LyapunovFL",
    "OuterGains",
    "QuadBase",
    "QuadController",
    "QuadState",
    "Quadrotor6DOF",
    "SMCGains",
    "afflc_gamma",
    "allocation",
    "build_gamma_fis",
    "fl_altitude",
    "fl_attitude_accel",
    "inverse_allocation",
    "kyp_certificate",
    "residual_speed",
    "rotor_speeds",
    "thrust_tilt",
]
