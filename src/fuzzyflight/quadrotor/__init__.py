"""Seed 000: quadrotor position control (Bouabdallah 6-DOF model, rotor speeds as inputs) with an
outer x/y sliding-mode loop and inner SMC / FLC / AFLC / AFFLC loops. See ``docs/quadrotor.md``.

Importing this package registers the plant ``quadrotor-6dof`` and the controllers ``smc``,
``flc``, ``aflc`` and ``afflc`` (plus metric kinds, figures and the Table 2 hook).
"""

from __future__ import annotations

from .. import registry as _registry
from . import _figures, _metrics, _tables  # noqa: F401  (register metric kinds, figures, Table 2 hook)
from ._controllers import AFFLC, AFLC, CONTROLLERS, FLC, SMC, AdaptiveFL, build_gamma_fis
from ._model import Quadrotor6DOF, allocation, inverse_allocation, residual_speed, rotor_speeds

_registry.register_plant(Quadrotor6DOF)
for _c in CONTROLLERS:
    _registry.register_controller(_c)

__all__ = ["AFFLC", "AFLC", "FLC", "SMC", "AdaptiveFL", "Quadrotor6DOF", "allocation", "build_gamma_fis",
           "inverse_allocation", "residual_speed", "rotor_speeds"]
