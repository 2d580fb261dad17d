"""fuzzyflight.fuzzy — fuzzy inference as pure JAX functions.

Membership functions, Mamdani and Takagi–Sugeno systems, operating-point blending, fuzzy basis
functions, MATLAB ``.fis``/TOML I/O, plots, and systems fitted to data (ANFIS hybrid learning,
gradient fitting of Mamdani systems).  Systems are immutable pytrees: numeric parameters
are leaves (``jit``, ``vmap``, ``grad`` work), structure is static.  See ``docs/fuzzy.md``.
"""

from __future__ import annotations

from ._basis import FuzzyBasis, approximate, basis, fuzzy_basis, fuzzy_basis_grid, xi_sq_norm
from ._batch import evaluate_batch
from ._data import mackey_glass, mackey_glass_dataset
from ._fit import FIT_METHODS, FitResult, fit, grid_sugeno, ndei
from ._io import (
    builtin_names,
    format_rule,
    from_dict,
    from_fis,
    from_toml,
    load,
    load_builtin,
    save,
    to_dict,
    to_fis,
    to_toml,
)
from ._mamdani import MamdaniSystem, aggregate, mamdani
from ._membership import (
    MF_KINDS,
    SKFUZZY_ORDER,
    MembershipFunction,
    dsigmf,
    from_skfuzzy,
    gauss2mf,
    gaussmf,
    gbellmf,
    membership,
    pimf,
    psigmf,
    sigmf,
    smf,
    trapmf,
    trimf,
    zmf,
)
from ._plot import plot_control, plot_memberships, plot_rule_firing, plot_variable
from ._sugeno import (
    OperatingPointGrid,
    SugenoSystem,
    blend,
    blend_local_models,
    normalized_firing,
    operating_point_grid,
    sugeno,
)
from ._system import FuzzySystem, Rule, Variable, evaluate, parse_rule, rule_firing, variable

__all__ = [
    "FIT_METHODS",
    "FitResult",
    "MF_KINDS",
    "SKFUZZY_ORDER",
    "FuzzyBasis",
    "FuzzySystem",
    "MamdaniSystem",
    "MembershipFunction",
    "OperatingPointGrid",
    "Rule",
    "SugenoSystem",
    "Variable",
    "aggregate",
    "approximate",
    "basis",
    "blend",
    "blend_local_models",
    "builtin_names",
    "dsigmf",
    "evaluate",
    "evaluate_batch",
    "fit",
    "format_rule",
    "from_dict",
    "from_fis",
    "from_skfuzzy",
    "from_toml",
    "fuzzy_basis",
    "fuzzy_basis_grid",
    "gauss2mf",
    "grid_sugeno",
    "gaussmf",
    "gbellmf",
    "load",
    "load_builtin",
    "mackey_glass",
    "mackey_glass_dataset",
    "mamdani",
    "membership",
    "ndei",
    "normalized_firing",
    "operating_point_grid",
    "parse_rule",
    "pimf",
    "plot_control",
    "plot_memberships",
    "plot_rule_firing",
    "plot_variable",
    "psigmf",
    "rule_firing",
    "save",
    "sigmf",
    "smf",
    "sugeno",
    "to_dict",
    "to_fis",
    "to_toml",
    "trapmf",
    "trimf",
    "variable",
    "xi_sq_norm",
    "zmf",
]
