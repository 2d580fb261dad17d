"""Seed 000: quadrotor position control (Bouabdallah 6-DOF model, rotor speeds as inputs) with an
outer x/y sliding-mode loop and inner SMC / FLC / AFLC / AFFLC loops. See ``docs/quadrotor.md``.

Its plugin hook :func:`register` (entry point ``fuzzyflight.plugins: quadrotor``) registers the
plant ``quadrotor-6dof``, the controllers ``smc``, ``flc``, ``aflc`` and ``afflc``, the helix
reference, the scenarios, metric kinds, figures (imported only when drawing) and the Table 2 hook.
Importing the package registers nothing.
"""

from __future__ import annotations

from importlib import resources as _resources

from ._controllers import AFFLC, AFLC, CONTROLLERS, FLC, SMC, AdaptiveFL, build_gamma_fis
from ._model import Quadrotor6DOF, allocation, inverse_allocation, residual_speed, rotor_speeds



def register(reg) -> None:
    """Plugin hook: fill the fuzzyflight registry ``reg`` with this vehicle's entries."""
    from ..reference import Helix
    from . import _metrics

    reg.plant(Quadrotor6DOF)
    for c in CONTROLLERS:
        reg.controller(c)
    reg.reference(Helix)
    reg.scenarios(_resources.files(__name__) / "scenarios")
    _metrics.register(reg)
    reg.figures(Quadrotor6DOF.name, "fuzzyflight.quadrotor._figures:quadrotor_figures")
    reg.tables(Quadrotor6DOF.name, "fuzzyflight.quadrotor._tables:tables")

__all__ = ["register", "AFFLC", "AFLC", "FLC", "SMC", "AdaptiveFL", "Quadrotor6DOF", "allocation", "build_gamma_fis",
           "inverse_allocation", "residual_speed", "rotor_speeds"]
