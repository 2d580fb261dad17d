"""Seed 000: quadrotor position control (Bouabdallah 6-DOF model, rotor speeds as inputs) with an
outer x/y sliding-mode loop and inner SMC / FLC / AFLC / AFFLC loops. See ``docs/quadrotor.md``.

Its plugin hook :func:`register` (entry point ``fuzzyflight.plugins: quadrotor-position``) registers
the plant ``quadrotor-6dof``, the controllers ``smc``, ``flc``, ``aflc`` and ``afflc``, the helix
reference, the scenarios, metric kinds, the γ(Z) fuzzy system, figures (imported only when
drawing) and the Table 2 hook. Importing the package registers nothing.
"""

from __future__ import annotations

from importlib import resources as _resources

from ._controllers import (AFFLC, AFLC, CONTROLLERS, FLC, SMC, AdaptiveFL, LyapunovFL, QuadBase, QuadController,
                           QuadState, build_gamma_fis)
from ._gamma import afflc_gamma
from ._inner import AdaptGains, FLGains, SMCGains, fl_altitude, fl_attitude_accel, kyp_certificate, thrust_tilt
from ._model import Quadrotor6DOF, allocation, inverse_allocation, residual_speed, rotor_speeds
from ._outer import OuterGains
from ._reference import Helix


def register(reg) -> None:
    """Plugin hook: fill the fuzzyflight registry ``reg`` with this vehicle's entries."""
    from . import _metrics

    reg.plant(Quadrotor6DOF)
    for c in CONTROLLERS:
        reg.controller(c)
    reg.reference(Helix)
    reg.scenarios(_resources.files(__name__) / "scenarios")
    reg.fuzzy_systems(_resources.files(__name__) / "systems")
    _metrics.register(reg)
    reg.figures(Quadrotor6DOF.name, f"{__name__}._figures:quadrotor_figures")
    reg.tables(Quadrotor6DOF.name, f"{__name__}._tables:tables")


__all__ = ["register", "AFFLC", "AFLC", "FLC", "SMC", "AdaptGains", "AdaptiveFL", "FLGains", "Helix", "LyapunovFL",
           "OuterGains", "QuadBase", "QuadController", "QuadState", "Quadrotor6DOF", "SMCGains", "afflc_gamma",
           "allocation", "build_gamma_fis", "fl_altitude", "fl_attitude_accel", "inverse_allocation", "kyp_certificate",
           "residual_speed", "rotor_speeds", "thrust_tilt"]
