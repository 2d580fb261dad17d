"""Generic optimisation blocks: condensed linear MPC and its QP solver, tabular
Q-learning, Late Acceptance Hill Climbing. Vehicle-free, pure JAX functions of
explicit state (jittable, vmappable). See ``docs/optim.md``."""

from fuzzyflight.optim._lahc import (
    LAHCResult,
    LAHCState,
    lahc_accept,
    lahc_init,
    lahc_minimize,
    lahc_propose,
)

__all__ = [
    "LAHCResult",
    "LAHCState",
    "lahc_accept",
    "lahc_init",
    "lahc_minimize",
    "lahc_propose",
]
