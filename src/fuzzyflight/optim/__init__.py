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
from fuzzyflight.optim._mpc import (
    CondensedMPC,
    MPCSolution,
    mpc_build,
    mpc_prediction_matrices,
    mpc_qp,
    mpc_set_weights,
    mpc_solve,
    mpc_solve_tv,
    mpc_unconstrained,
)
from fuzzyflight.optim._qlearning import (
    Discretiser,
    QTable,
    discretise,
    discretiser,
    q_decay,
    q_init,
    q_select,
    q_update,
)
from fuzzyflight.optim._qp import (
    QP_INFEASIBLE,
    QP_MAX_ITER,
    QP_OPTIMAL,
    QPSolution,
    QPStructure,
    qp_prepare,
    qp_solve,
)

__all__ = [
    "Discretiser",
    "QTable",
    "discretise",
    "discretiser",
    "q_decay",
    "q_init",
    "q_select",
    "q_update",
    "CondensedMPC",
    "MPCSolution",
    "QPSolution",
    "QPStructure",
    "QP_INFEASIBLE",
    "QP_MAX_ITER",
    "QP_OPTIMAL",
    "mpc_build",
    "mpc_prediction_matrices",
    "mpc_qp",
    "mpc_set_weights",
    "mpc_solve",
    "mpc_solve_tv",
    "mpc_unconstrained",
    "qp_prepare",
    "qp_solve",
    "LAHCResult",
    "LAHCState",
    "lahc_accept",
    "lahc_init",
    "lahc_minimize",
    "lahc_propose",
]
