"""Linguistic variables, rules, rule firing and evaluation (shared by every system type).

Rules use the MATLAB ``.fis`` rule model: each rule joins its antecedent clauses with one
connective (AND or OR), a clause may be negated (NOT μ = 1 − μ), a variable may be absent
("don't care"), and the firing strength is multiplied by the rule weight ∈ [0, 1]
(https://www.mathworks.com/help/fuzzy/fisrule.html).
"""

from __future__ import annotations

import abc
import dataclasses
import re
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError, UnknownNameError
from fuzzyflight.core.pytree import pytree_dataclass, static

from ._membership import MembershipFunction, membership

Array = jax.Array

T_NORMS = ("min", "prod")
S_NORMS = ("max", "probor", "bsum")


class FuzzySystem(abc.ABC):
    """What Mamdani and Sugeno systems share: names, evaluation, validated replacement.

    Each system type fills :meth:`_evaluate_one` (its own inference for one crisp input vector);
    :func:`evaluate` batches and compiles it for every type alike.
    """

    inputs: tuple
    outputs: tuple

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.inputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.outputs)

    def __call__(self, x):
        """Evaluate; single-output systems return the output without the trailing axis."""
        out = evaluate(self, x)
        return out[..., 0] if len(self.outputs) == 1 else out

    @abc.abstractmethod
    def _evaluate_one(self, x: Array) -> Array:
        """Crisp outputs (n_out,) for one crisp input vector ``x`` (n_in,)."""

    def replace(self, **changes):
        """Copy with some fields replaced (re-validated)."""
        new = dataclasses.replace(self, **changes)
        new._validate()
        return new

    @abc.abstractmethod
    def _validate(self) -> None:
        """Check static choices (methods, conventions)."""


@pytree_dataclass
class Variable:
    """A linguistic variable: a name, a range [lo, hi] and named terms (membership functions).

    ``range`` and the terms' parameters are pytree leaves; names are static.
    """

    name: str = static()
    term_names: tuple[str, ...] = static()
    range: Array = None  # type: ignore[assignment]
    terms: tuple[MembershipFunction, ...] = ()

    def term_index(self, term: str, *, source: str | None = None, key: str | None = None) -> int:
        """Index of ``term``; raises :class:`UnknownNameError` naming the known terms."""
        if term not in self.term_names:
            raise UnknownNameError(f"term of variable {self.name!r}", term, self.term_names, source=source, key=key)
        return self.term_names.index(term)

    def memberships(self, x) -> Array:
        """Membership degrees of every term at ``x``, shape ``x.shape + (n_terms,)``."""
        return jnp.stack([mf(x) for mf in self.terms], axis=-1)

    def universe(self, n_points: int) -> Array:
        """``n_points`` evenly spaced points on the range (the discretized universe)."""
        return jnp.linspace(self.range[0], self.range[1], n_points)


def variable(
    name: str,
    range: Sequence[float],
    terms,
    *,
    source: str | None = None,
    key: str | None = None,
    sugeno_output: bool = False,
    n_inputs: int = 0,
) -> Variable:
    """Build a validated :class:`Variable`.

    Parameters
    ----------
    name
        Variable name (an identifier).
    range
        ``(lo, hi)`` with lo < hi (the universe of discourse).
    terms
        Mapping or sequence of ``(term_name, kind, params)``; ``params`` in MATLAB order.
        For Sugeno outputs the kinds are ``constant`` ``[c]`` and ``linear``
        ``[a_1 … a_n c]`` (z = Σ a_i x_i + c).
    """
    key = key or name
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.\-]*", name):
        raise ConfigError(f"variable name must be an identifier, got {name!r}", source=source, key=key)
    r = np.asarray(range, dtype=float).reshape(-1)
    if r.shape[0] != 2 or not np.all(np.isfinite(r)) or not r[0] < r[1]:
        raise ConfigError(
            f"range must be [lo, hi] with lo < hi (a non-empty universe), got {list(r)}",
            source=source,
            key=f"{key}.range",
        )
    items = list(terms.items()) if isinstance(terms, dict) else list(terms)
    names, mfs = [], []
    for i, item in enumerate(items):
        if isinstance(terms, dict):
            tname, spec = item
            kind, params = spec
        else:
            if len(item) != 3:
                raise ConfigError(
                    f"term #{i + 1} must be (name, kind, params), got {item!r}", source=source, key=f"{key}.terms"
                )
            tname, kind, params = item
        tkey = f"{key}.{tname}"
        if tname in names:
            raise ConfigError(f"duplicate term name {tname!r}", source=source, key=tkey)
        if sugeno_output:
            mfs.append(sugeno_term(kind, params, n_inputs, source=source, key=tkey))
        else:
            mfs.append(membership(kind, params, source=source, key=tkey))
        names.append(str(tname))
    if not names:
        raise ConfigError("a variable needs at least one term", source=source, key=key)
    return Variable(name=name, term_names=tuple(names), range=jnp.asarray(r), terms=tuple(mfs))


def sugeno_term(kind: str, params, n_inputs: int, *, source=None, key=None) -> MembershipFunction:
    """Validate a Sugeno consequent: ``constant [c]`` or ``linear [a_1 … a_n, c]``."""
    if kind not in ("constant", "linear"):
        raise UnknownNameError("Sugeno output type", kind, ["constant", "linear"], source=source, key=key)
    p = np.asarray(params, dtype=float).reshape(-1)
    want = 1 if kind == "constant" else n_inputs + 1
    if p.shape[0] != want:
        what = "[c]" if kind == "constant" else f"[a_1 .. a_{n_inputs} c]"
        raise ConfigError(
            f"{kind} output takes {want} parameters {what}, got {p.shape[0]}: {list(p)}", source=source, key=key
        )
    if not np.all(np.isfinite(p)):
        raise ConfigError(f"output parameters must be finite, got {list(p)}", source=source, key=key)
    return MembershipFunction(kind=kind, params=jnp.asarray(p))


@pytree_dataclass
class Rule:
    """One rule in MATLAB form.

    Attributes
    ----------
    antecedent
        One entry per input: 1-based term index, negative for NOT, 0 for "don't care".
    consequent
        One entry per output: 1-based term index (negative: NOT, Mamdani only), 0 for none.
    weight
        Rule weight in [0, 1] (multiplies the firing strength).
    connective
        ``"and"`` or ``"or"``.
    """

    antecedent: tuple[int, ...] = static()
    consequent: tuple[int, ...] = static()
    weight: float = static(1.0)
    connective: str = static("and")


_CLAUSE = re.compile(r"^\s*([A-Za-z_][\w.\-]*)\s+is\s+(not\s+)?([A-Za-z_][\w.\-]*)\s*$", re.I)


def parse_rule(
    text: str,
    inputs: Sequence[Variable],
    outputs: Sequence[Variable],
    *,
    source: str | None = None,
    key: str | None = None,
) -> Rule:
    """Parse ``"if x is A and y is not B then z is C (0.5)"`` into a :class:`Rule`.

    One connective per rule (``and`` or ``or``), as in MATLAB; ``(w)`` at the end is the weight.
    """
    s = text.strip()
    m = re.fullmatch(r"(?is)\s*if\s+(.+?)\s+then\s+(.+?)\s*(?:\(\s*([0-9.eE+\-]+)\s*\))?\s*", s)
    if not m:
        raise ConfigError(
            f"rule must read 'if <x> is <A> [and|or ...] then <z> is <C> [(weight)]', got {text!r}",
            source=source,
            key=key,
        )
    ante_s, cons_s, w_s = m.groups()
    has_and = re.search(r"(?i)\band\b", ante_s) is not None
    has_or = re.search(r"(?i)\bor\b", ante_s) is not None
    if has_and and has_or:
        raise ConfigError(
            f"a rule joins its clauses with one connective (and | or), got {text!r}", source=source, key=key
        )
    conn = "or" if has_or else "and"
    ante = [0] * len(inputs)
    for clause in re.split(r"(?i)\s+(?:and|or)\s+", ante_s):
        _fill(clause, inputs, ante, text, source, key)
    cons = [0] * len(outputs)
    for clause in re.split(r"(?i)\s*,\s*|\s+and\s+", cons_s):
        _fill(clause, outputs, cons, text, source, key)
    weight = float(w_s) if w_s is not None else 1.0
    return make_rule(
        ante, cons, weight, conn, len(inputs), len(outputs), source=source, key=key, inputs=inputs, outputs=outputs
    )


def _fill(clause, variables, slots, text, source, key):
    cm = _CLAUSE.match(clause)
    if not cm:
        raise ConfigError(
            f"cannot read clause {clause.strip()!r} in rule {text!r} (expected '<var> is [not] <term>')",
            source=source,
            key=key,
        )
    vname, neg, tname = cm.groups()
    names = [v.name for v in variables]
    if vname not in names:
        raise UnknownNameError("variable", vname, names, source=source, key=key)
    j = names.index(vname)
    if slots[j] != 0:
        raise ConfigError(f"variable {vname!r} appears twice in rule {text!r}", source=source, key=key)
    idx = variables[j].term_index(tname, source=source, key=key) + 1
    slots[j] = -idx if neg else idx


def make_rule(
    antecedent, consequent, weight, connective, n_in, n_out, *, source=None, key=None, inputs=None, outputs=None
) -> Rule:
    """Validate a rule given as MATLAB index lists (see :class:`Rule`)."""
    ante = [int(a) for a in antecedent]
    cons = [int(c) for c in consequent]
    if len(ante) != n_in:
        raise ConfigError(
            f"rule antecedent needs {n_in} entries (one per input), got {len(ante)}", source=source, key=key
        )
    if len(cons) != n_out:
        raise ConfigError(
            f"rule consequent needs {n_out} entries (one per output), got {len(cons)}", source=source, key=key
        )
    if connective not in ("and", "or"):
        raise UnknownNameError("rule connective", str(connective), ["and", "or"], source=source, key=key)
    if not (0.0 <= float(weight) <= 1.0):
        raise ConfigError(f"rule weight must be in [0, 1], got {weight}", source=source, key=key)
    if all(a == 0 for a in ante):
        raise ConfigError("rule has no antecedent clause", source=source, key=key)
    if all(c == 0 for c in cons):
        raise ConfigError("rule has no consequent", source=source, key=key)
    for group, vals in (("input", inputs), ("output", outputs)):
        if vals is None:
            continue
        idxs = ante if group == "input" else cons
        for v, i in zip(vals, idxs):
            if abs(i) > len(v.terms):
                raise ConfigError(
                    f"rule refers to term {abs(i)} of {group} {v.name!r}, which has {len(v.terms)} terms",
                    source=source,
                    key=key,
                )
    return Rule(antecedent=tuple(ante), consequent=tuple(cons), weight=float(weight), connective=connective)


def t_norm(name: str, a: Array, b: Array) -> Array:
    """T-norm: ``min`` or algebraic product ``prod``."""
    return jnp.minimum(a, b) if name == "min" else a * b


def s_norm(name: str, a: Array, b: Array) -> Array:
    """S-norm: ``max``, probabilistic OR ``probor`` (a + b − ab) or bounded sum ``bsum`` (min(1, a + b))."""
    if name == "max":
        return jnp.maximum(a, b)
    if name == "probor":
        return a + b - a * b
    return jnp.minimum(1.0, a + b)


def clause_matrices(rules: Sequence[Rule], inputs: Sequence[Variable]):
    """Static one-hot selection matrices: clause value of rule r on input j = off[j,r] + sgn[j,r]·(μ_j @ S_j)[r]."""
    R = len(rules)
    sel, off, sgn = [], [], []
    for j, v in enumerate(inputs):
        S = np.zeros((len(v.terms), R))
        o = np.zeros(R)
        g = np.zeros(R)
        for r, rule in enumerate(rules):
            a = rule.antecedent[j]
            if a == 0:
                o[r] = 1.0 if rule.connective == "and" else 0.0  # identity element
            else:
                S[abs(a) - 1, r] = 1.0
                o[r], g[r] = (1.0, -1.0) if a < 0 else (0.0, 1.0)
        sel.append(S)
        off.append(o)
        sgn.append(g)
    return sel, off, sgn


def firing_strengths(
    inputs: Sequence[Variable],
    rules: Sequence[Rule],
    weights: Array,
    x: Array,
    and_method: str,
    or_method: str,
    clip: bool = True,
) -> Array:
    """Weighted rule firing strengths w_r for one input vector ``x`` (shape (n_in,)) -> (R,)."""
    x = jnp.asarray(x, dtype=float)
    vals = []
    for j, v in enumerate(inputs):
        xj = jnp.clip(x[j], v.range[0], v.range[1]) if clip else x[j]
        mu = v.memberships(xj)  # (T_j,)
        col = []
        for rule in rules:
            a = rule.antecedent[j]
            if a == 0:
                col.append(None)
            else:
                m = mu[abs(a) - 1]
                col.append(1.0 - m if a < 0 else m)
        vals.append(col)
    out = []
    for r, rule in enumerate(rules):
        acc = None
        for j in range(len(inputs)):
            c = vals[j][r]
            if c is None:
                continue
            if acc is None:
                acc = c
            else:
                acc = t_norm(and_method, acc, c) if rule.connective == "and" else s_norm(or_method, acc, c)
        out.append(acc)
    return jnp.stack(out) * weights


# -- construction helpers shared by every system type -------------------------------------------
def check_choice(value, allowed, what, source=None) -> None:
    """Raise :class:`UnknownNameError` unless ``value`` is one of ``allowed``."""
    if value not in allowed:
        raise UnknownNameError(what, str(value), list(allowed), source=source)


def unique_names(names, source) -> None:
    """Raise :class:`ConfigError` if a variable name repeats."""
    seen = set()
    for n in names:
        if n in seen:
            raise ConfigError(f"variable name {n!r} is used twice", source=source)
        seen.add(n)


def as_variable(v, source, role) -> Variable:
    """A :class:`Variable`, or one built from ``(name, (lo, hi), terms)``."""
    if isinstance(v, Variable):
        return v
    try:
        name, rng, terms = v
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{role} must be a Variable or (name, (lo, hi), terms), got {v!r}", source=source) from exc
    return variable(name, rng, terms, source=source)


def as_rule(r, ins, outs, *, source=None, key=None) -> Rule:
    """Accept a rule string, a :class:`Rule` or a MATLAB row; validate against the variables."""
    if isinstance(r, str):
        return parse_rule(r, ins, outs, source=source, key=key)
    if isinstance(r, Rule):
        return make_rule(
            r.antecedent,
            r.consequent,
            r.weight,
            r.connective,
            len(ins),
            len(outs),
            source=source,
            key=key,
            inputs=ins,
            outputs=outs,
        )
    try:
        ante, cons, *rest = r
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"cannot read rule {r!r}", source=source, key=key) from exc
    weight = rest[0] if rest else 1.0
    conn = rest[1] if len(rest) > 1 else "and"
    return make_rule(ante, cons, weight, conn, len(ins), len(outs), source=source, key=key, inputs=ins, outputs=outs)


def rule_firing(s: FuzzySystem, x) -> Array:
    """Weighted firing strength of every rule for one crisp input vector ``x`` (n_in,) → (R,)."""
    x = jnp.atleast_1d(jnp.asarray(x, dtype=float))
    return firing_strengths(s.inputs, s.rules, s.weights, x, s.and_method, s.or_method, s.clip_inputs)


# -- evaluation (dispatches to each system type's own inference) --------------------------------
@jax.jit
def _evaluate_jit(s: FuzzySystem, x: Array) -> Array:
    n_in = len(s.inputs)
    if n_in == 1 and (x.ndim == 0 or x.shape[-1] != 1):
        x = x[..., None]
    lead = x.shape[:-1]
    out = jax.vmap(s._evaluate_one)(x.reshape((-1, n_in)))
    return out.reshape(lead + out.shape[-1:])


def evaluate(s: FuzzySystem, x) -> Array:
    """Evaluate a fuzzy system (Mamdani, Sugeno, or any :class:`FuzzySystem`).

    Parameters
    ----------
    s
        The system.
    x
        Crisp inputs, shape (..., n_in); for single-input systems also any shape (...).

    Returns
    -------
    Array of shape (..., n_out).

    Notes
    -----
    Compiled with ``jax.jit`` (cached per system structure and input shape); it can itself be
    called inside ``jit``/``vmap``/``grad``.
    """
    x = jnp.asarray(x, dtype=float)
    n_in = len(s.inputs)
    if not (x.shape[-1:] == (n_in,) or (n_in == 1 and (x.ndim == 0 or x.shape[-1] != 1))):
        raise ConfigError(
            f"{s.name}: expected inputs with last dimension {n_in} "
            f"({', '.join(v.name for v in s.inputs)}), got shape {tuple(x.shape)}"
        )
    return _evaluate_jit(s, x)
