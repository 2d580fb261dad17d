"""Validation plants with analytic solutions, and a generic linear state-feedback controller.

Used by the tests (RK4 order, zero-order hold, run status) and the core benchmark.
"""

from ._pd import PD
from ._plants import DampedOscillator, DoubleIntegrator, RigidBody12, UnstableFirstOrder
from ._state_feedback import StateFeedback

__all__ = ["DampedOscillator", "DoubleIntegrator", "RigidBody12", "UnstableFirstOrder", "StateFeedback", "PD"]
