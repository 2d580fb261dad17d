"""Mamdani fuzzy inference systems (any number of inputs and outputs).

Pipeline (Mamdani & Assilian 1975; MATLAB ``evalfis``; scikit-fuzzy ``ControlSystem``):
clip each crisp input to its range → fuzzify → rule firing w_r = weight_r · AND/OR of clauses →
implication (``min``: clip, ``prod``: scale) of each consequent MF sampled on the output universe
→ aggregation over rules (``max``, ``sum``, ``probor``) → defuzzification (centroid, bisector, mom,
som, lom) under one of the integration conventions of :mod:`._defuzz`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.pytree import pytree_dataclass, static

from ._defuzz import (
    CONVENTIONS,
    DEFUZZ_METHODS,
    EMPTY_POLICIES,
    defuzz_discrete,
    defuzz_piecewise,
    empty_value,
    piecewise_points,
)
from ._system import (
    S_NORMS,
    T_NORMS,
    FuzzySystem,
    Rule,
    Variable,
    as_rule,
    as_variable,
    check_choice,
    rule_firing,
    unique_names,
)

Array = jax.Array

IMPLICATIONS = ("min", "prod")
AGGREGATIONS = ("max", "sum", "probor")


@pytree_dataclass
class MamdaniSystem(FuzzySystem):
    """An immutable Mamdani FIS (a JAX pytree).

    Leaves: input/output ranges and MF parameters, rule weights.  Static: names, rule
    structure and method names.  Evaluate with ``fis(x)`` or :func:`evaluate`.

    Attributes
    ----------
    and_method, or_method
        T-norm (``min``, ``prod``) and S-norm (``max``, ``probor``, ``bsum``) for the rule connectives.
    imp_method
        Implication: ``min`` (clipping) or ``prod`` (scaling).
    agg_method
        Aggregation over rules: ``max``, ``sum``, ``probor``.
    defuzz_method
        ``centroid``, ``bisector``, ``mom``, ``som``, ``lom``.
    convention
        ``discrete`` (default; MATLAB Σyμ/Σμ), ``skfuzzy`` or ``exact`` (see :mod:`._defuzz`).
    n_points
        Number of points of each output universe (101 = MATLAB ``NumSamplePoints`` default).
    empty
        Output when no rule fires: ``midpoint`` of the output range (MATLAB, default), ``nan``,
        ``zero``, ``lower``, ``upper``.
    clip_inputs
        Clip crisp inputs to their ranges before fuzzification (scikit-fuzzy ``clip_to_bounds``).
    """

    name: str = static()
    inputs: tuple[Variable, ...] = ()
    outputs: tuple[Variable, ...] = ()
    rules: tuple[Rule, ...] = static(())
    weights: Array = None  # type: ignore[assignment]
    and_method: str = static("min")
    or_method: str = static("max")
    imp_method: str = static("min")
    agg_method: str = static("max")
    defuzz_method: str = static("centroid")
    convention: str = static("discrete")
    n_points: int = static(101)
    empty: str = static("midpoint")
    clip_inputs: bool = static(True)

    def _validate(self) -> None:
        _validate_methods(self)

    def _evaluate_one(self, x: Array) -> Array:
        return _evaluate_one(self, x)


def _validate_methods(s, source=None) -> None:
    check_choice(s.and_method, T_NORMS, "AND method (t-norm)", source)
    check_choice(s.or_method, S_NORMS, "OR method (s-norm)", source)
    check_choice(s.imp_method, IMPLICATIONS, "implication method", source)
    check_choice(s.agg_method, AGGREGATIONS, "aggregation method", source)
    check_choice(s.defuzz_method, DEFUZZ_METHODS, "defuzzification method", source)
    check_choice(s.convention, CONVENTIONS, "centroid convention", source)
    check_choice(s.empty, EMPTY_POLICIES, "empty-aggregate policy", source)
    if not isinstance(s.n_points, (int, np.integer)) or s.n_points < 2:
        raise ConfigError(f"n_points must be an integer >= 2 (output universe size), got {s.n_points!r}", source=source)
    if s.convention == "skfuzzy" and (s.imp_method, s.agg_method) != ("min", "max"):
        raise ConfigError(
            "the skfuzzy convention reproduces scikit-fuzzy, which only has min implication and max "
            f"aggregation; got imp={s.imp_method}, agg={s.agg_method}",
            source=source,
        )
    if s.convention in ("skfuzzy", "exact") and s.agg_method == "probor":
        raise ConfigError("probor aggregation is not piecewise linear; use convention='discrete'", source=source)
    for r in s.rules:
        if any(c < 0 for c in r.consequent) and s.convention != "discrete":
            raise ConfigError("negated consequents (NOT in THEN) need convention='discrete'", source=source)


def mamdani(
    inputs,
    outputs,
    rules,
    *,
    name: str = "fis",
    and_method: str = "min",
    or_method: str = "max",
    imp_method: str = "min",
    agg_method: str = "max",
    defuzz_method: str = "centroid",
    convention: str = "discrete",
    n_points: int = 101,
    empty: str = "midpoint",
    clip_inputs: bool = True,
    source: str | None = None,
) -> MamdaniSystem:
    """Build and validate a :class:`MamdaniSystem`.

    Parameters
    ----------
    inputs, outputs
        :class:`Variable` objects or tuples ``(name, (lo, hi), terms)`` passed to :func:`variable`.
    rules
        Rule strings (``"if x is A and y is not B then z is C (0.5)"``), :class:`Rule` objects, or
        MATLAB rows ``(antecedent, consequent, weight, "and"|"or")``.
    **kwargs
        Method names, see :class:`MamdaniSystem`.

    Examples
    --------
    >>> fis = mamdani([("e", (-1, 1), {"N": ("trimf", [-1, -1, 0]), "P": ("trimf", [0, 1, 1])})],
    ...               [("u", (-1, 1), {"N": ("trimf", [-1, -1, 0]), "P": ("trimf", [0, 1, 1])})],
    ...               ["if e is N then u is P", "if e is P then u is N"])
    >>> float(fis(0.5)) < 0
    True
    """
    ins = tuple(as_variable(v, source, "input") for v in inputs)
    outs = tuple(as_variable(v, source, "output") for v in outputs)
    if not ins or not outs:
        raise ConfigError("a fuzzy system needs at least one input and one output", source=source)
    unique_names([v.name for v in ins + outs], source)
    rs = tuple(as_rule(r, ins, outs, source=source, key=f"rules[{i}]") for i, r in enumerate(rules))
    if not rs:
        raise ConfigError("a fuzzy system needs at least one rule", source=source, key="rules")
    s = MamdaniSystem(
        name=name,
        inputs=ins,
        outputs=outs,
        rules=rs,
        weights=jnp.asarray([r.weight for r in rs], dtype=float),
        and_method=and_method,
        or_method=or_method,
        imp_method=imp_method,
        agg_method=agg_method,
        defuzz_method=defuzz_method,
        convention=convention,
        n_points=int(n_points),
        empty=empty,
        clip_inputs=bool(clip_inputs),
    )
    _validate_methods(s, source)
    return s


def _pieces(s: MamdaniSystem, o: int, w: Array, samples: Array):
    """Implied pieces of output ``o``: (levels (P,), samples (P, N)).

    With max aggregation the rules sharing a consequent term merge into one piece per term
    (max_r min(w_r, μ) = min(max_r w_r, μ); same for prod), as scikit-fuzzy does.
    """
    groups: dict[int, list[int]] = {}
    for r, rule in enumerate(s.rules):
        c = rule.consequent[o]
        if c != 0:
            groups.setdefault(c, []).append(r)
    if s.agg_method == "max":
        keys = sorted(groups)
        levels = jnp.stack(
            [jnp.max(w[jnp.asarray(groups[k])]) if len(groups[k]) > 1 else w[groups[k][0]] for k in keys]
        )
        rows = [samples[abs(k) - 1] if k > 0 else 1.0 - samples[abs(k) - 1] for k in keys]
    else:
        idx = [r for r, rule in enumerate(s.rules) if rule.consequent[o] != 0]
        levels = w[jnp.asarray(idx)]
        rows = [
            samples[abs(c) - 1] if c > 0 else 1.0 - samples[abs(c) - 1] for c in (s.rules[r].consequent[o] for r in idx)
        ]
    return levels, jnp.stack(rows)


def aggregate(s: MamdaniSystem, x) -> list[tuple[Array, Array]]:
    """The aggregated output set of every output on its universe: list of (y (N,), μ (N,))."""
    w = rule_firing(s, x)
    res = []
    for o, var in enumerate(s.outputs):
        y = var.universe(s.n_points)
        if all(r.consequent[o] == 0 for r in s.rules):
            res.append((y, jnp.zeros_like(y)))
            continue
        levels, rows = _pieces(s, o, w, var.memberships(y).T)
        res.append((y, _agg_discrete(s, levels, rows)))
    return res


def _agg_discrete(s, levels, rows):
    imp = jnp.minimum(levels[:, None], rows) if s.imp_method == "min" else levels[:, None] * rows
    if s.agg_method == "max":
        return jnp.max(imp, axis=0)
    if s.agg_method == "sum":
        return jnp.sum(imp, axis=0)
    return 1.0 - jnp.prod(1.0 - imp, axis=0)


def _evaluate_one(s: MamdaniSystem, x: Array) -> Array:
    w = rule_firing(s, x)
    outs = []
    for o, var in enumerate(s.outputs):
        lo, hi = var.range[0], var.range[1]
        if all(r.consequent[o] == 0 for r in s.rules):  # no rule concludes on this output
            outs.append(jnp.asarray(empty_value(s.empty, lo, hi), dtype=float) + 0.0 * w[0])
            continue
        y = var.universe(s.n_points)
        levels, rows = _pieces(s, o, w, var.memberships(y).T)
        if s.convention == "discrete":
            val, total = defuzz_discrete(y, _agg_discrete(s, levels, rows), s.defuzz_method)
        else:
            px, pmu = piecewise_points(y, rows, levels, s.imp_method, s.agg_method, s.convention)
            val, total = defuzz_piecewise(px, pmu, s.defuzz_method, s.convention == "exact")
        outs.append(jnp.where(total > 0, val, empty_value(s.empty, lo, hi)))
    return jnp.stack(outs)
