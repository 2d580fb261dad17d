"""Gain tuning for any registered controller: search space from the declared tunable gains,
costs as configuration, LAHC (seed 000) and other optimisers behind one interface, batched
evaluation of all candidates of a round in one simulation. See ``docs/tuning.md``.

>>> from fuzzyflight.tuning import tune
>>> res = tune("pd", "my-scenario.toml", budget=100, chains=2, out="tuned/")   # doctest: +SKIP
>>> res.best_gains, res.best_cost                                             # doctest: +SKIP
"""

from ._cost import CostSpec, CostTerm, cost_from_dict, default_cost, evaluate_cost, load_cost
from ._optimizers import METHODS, Optimizer, make_optimizer
from ._space import Dim, SearchSpace, read_bounds_file
from ._tune import Evaluator, TuneResult, compare_methods, plot_convergence, tune

__all__ = [
    "CostSpec",
    "CostTerm",
    "Dim",
    "Evaluator",
    "METHODS",
    "Optimizer",
    "SearchSpace",
    "TuneResult",
    "compare_methods",
    "cost_from_dict",
    "default_cost",
    "evaluate_cost",
    "load_cost",
    "make_optimizer",
    "plot_convergence",
    "read_bounds_file",
    "tune",
]
