"""Gain tuning for any registered controller: search space from the declared tunable gains,
costs as configuration, LAHC (seed 000) and other optimisers behind one interface, batched
evaluation of all candidates of a round in one simulation, and gradient descent (Adam, L-BFGS)
through the differentiable closed loop. See ``docs/tuning.md``.

>>> from fuzzyflight.tuning import tune
>>> res = tune("pd", "my-scenario.toml", budget=100, chains=2, out="tuned/")   # doctest: +SKIP
>>> res.best_gains, res.best_cost                                             # doctest: +SKIP
"""

from ._cost import CostSpec, CostTerm, cost_from_dict, default_cost, evaluate_cost, load_cost
from ._grad import GRADIENT_METHODS, NON_SMOOTH, ClosedLoopCost, finite_difference_check
from ._optimizers import METHODS, Optimizer, make_optimizer
from ._space import Dim, SearchSpace, read_bounds_file
from ._tune import TUNE_METHODS, Evaluator, TuneResult, compare_methods, plot_convergence, tune

__all__ = [
    "ClosedLoopCost",
    "CostSpec",
    "CostTerm",
    "Dim",
    "Evaluator",
    "GRADIENT_METHODS",
    "METHODS",
    "NON_SMOOTH",
    "Optimizer",
    "SearchSpace",
    "TUNE_METHODS",
    "TuneResult",
    "compare_methods",
    "cost_from_dict",
    "default_cost",
    "evaluate_cost",
    "finite_difference_check",
    "load_cost",
    "make_optimizer",
    "plot_convergence",
    "read_bounds_file",
    "tune",
]
