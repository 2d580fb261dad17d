"""Takagi–Sugeno(–Kang) systems and operating-point blending.

Rule i: IF x₁ is A_i1 … THEN z_i = c_i (zero order) or z_i = a_iᵀx + c_i (first order)
(Takagi & Sugeno 1985).  Output: weighted average Σ wᵢ zᵢ / Σ wᵢ (``wtaver``) or weighted sum
Σ wᵢ zᵢ (``wtsum``), with wᵢ = weightᵢ · firingᵢ (MATLAB ``sugfis`` semantics: the rule weight
scales the firing strength in numerator *and* denominator; simpful multiplies only the numerator).
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.pytree import pytree_dataclass, static

from ._defuzz import EMPTY_POLICIES, empty_value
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
    variable,
)

Array = jax.Array


@pytree_dataclass
class SugenoSystem(FuzzySystem):
    """An immutable Takagi–Sugeno FIS (pytree). Output terms have kind ``constant`` or ``linear``.

    Attributes
    ----------
    defuzz_method
        ``wtaver`` (weighted average, default) or ``wtsum`` (weighted sum).
    empty
        Output when Σw = 0 (``wtaver`` only): ``midpoint`` of the output range (default), ``nan``,
        ``zero``, ``lower``, ``upper``.
    """

    name: str = static()
    inputs: tuple[Variable, ...] = ()
    outputs: tuple[Variable, ...] = ()
    rules: tuple[Rule, ...] = static(())
    weights: Array = None  # type: ignore[assignment]
    and_method: str = static("prod")
    or_method: str = static("probor")
    defuzz_method: str = static("wtaver")
    empty: str = static("midpoint")
    clip_inputs: bool = static(True)

    def _validate(self) -> None:
        _validate(self)

    def _evaluate_one(self, x: Array) -> Array:
        return _evaluate_one_sugeno(self, x)


def _validate(s, source=None):
    check_choice(s.and_method, T_NORMS, "AND method (t-norm)", source)
    check_choice(s.or_method, S_NORMS, "OR method (s-norm)", source)
    check_choice(s.defuzz_method, ("wtaver", "wtsum"), "Sugeno defuzzification method", source)
    check_choice(s.empty, EMPTY_POLICIES, "empty-aggregate policy", source)
    for r in s.rules:
        if any(c < 0 for c in r.consequent):
            raise ConfigError("Sugeno rules cannot negate a consequent", source=source)


def sugeno(
    inputs,
    outputs,
    rules,
    *,
    name: str = "fis",
    and_method: str = "prod",
    or_method: str = "probor",
    defuzz_method: str = "wtaver",
    empty: str = "midpoint",
    clip_inputs: bool = True,
    source: str | None = None,
) -> SugenoSystem:
    """Build and validate a :class:`SugenoSystem`.

    ``outputs`` are :class:`Variable` objects or ``(name, (lo, hi), terms)`` with terms
    ``{"T": ("constant", [c])}`` or ``{"T": ("linear", [a_1, …, a_n, c])}`` (MATLAB order:
    coefficients of the inputs, then the constant).  Defaults follow MATLAB ``sugfis``
    (AND prod, OR probor, wtaver).
    """
    ins = tuple(as_variable(v, source, "input") for v in inputs)
    outs = []
    for v in outputs:
        if isinstance(v, Variable):
            outs.append(v)
        else:
            try:
                n, rng, terms = v
            except (TypeError, ValueError) as exc:
                raise ConfigError(
                    f"output must be a Variable or (name, (lo, hi), terms), got {v!r}", source=source
                ) from exc
            outs.append(variable(n, rng, terms, source=source, sugeno_output=True, n_inputs=len(ins)))
    outs = tuple(outs)
    for v in outs:
        for t, mf in zip(v.term_names, v.terms):
            if mf.kind not in ("constant", "linear"):
                raise ConfigError(
                    f"Sugeno output term must be constant or linear, got {mf.kind}", source=source, key=f"{v.name}.{t}"
                )
            if mf.kind == "linear" and mf.params.shape[0] != len(ins) + 1:
                raise ConfigError(f"linear output needs {len(ins) + 1} parameters", source=source, key=f"{v.name}.{t}")
    if not ins or not outs:
        raise ConfigError("a fuzzy system needs at least one input and one output", source=source)
    unique_names([v.name for v in ins + outs], source)
    rs = tuple(as_rule(r, ins, outs, source=source, key=f"rules[{i}]") for i, r in enumerate(rules))
    if not rs:
        raise ConfigError("a fuzzy system needs at least one rule", source=source, key="rules")
    s = SugenoSystem(
        name=name,
        inputs=ins,
        outputs=outs,
        rules=rs,
        weights=jnp.asarray([r.weight for r in rs], dtype=float),
        and_method=and_method,
        or_method=or_method,
        defuzz_method=defuzz_method,
        empty=empty,
        clip_inputs=bool(clip_inputs),
    )
    _validate(s, source)
    return s


def _term_value(mf, x):
    p = mf.params
    return p[0] if mf.kind == "constant" else jnp.dot(p[:-1], x) + p[-1]


def _evaluate_one_sugeno(s: SugenoSystem, x: Array) -> Array:
    x = jnp.atleast_1d(jnp.asarray(x, dtype=float))
    w = rule_firing(s, x)
    xc = jnp.stack([jnp.clip(x[j], v.range[0], v.range[1]) if s.clip_inputs else x[j] for j, v in enumerate(s.inputs)])
    outs = []
    for o, var in enumerate(s.outputs):
        zs = [_term_value(var.terms[r.consequent[o] - 1], xc) for r in s.rules if r.consequent[o] != 0]
        ws = jnp.stack([w[i] for i, r in enumerate(s.rules) if r.consequent[o] != 0])
        num = jnp.dot(ws, jnp.stack(zs))
        if s.defuzz_method == "wtsum":
            outs.append(num)
        else:
            den = jnp.sum(ws)
            ok = den > 0
            outs.append(jnp.where(ok, num / jnp.where(ok, den, 1.0), empty_value(s.empty, var.range[0], var.range[1])))
    return jnp.stack(outs)


# --------------------------------------------------------------------------- operating-point grids


@pytree_dataclass
class OperatingPointGrid:
    """Gaussian fuzzy partition of a scheduling space by a grid of operating points.

    Operating point i has centre ``centers[i]`` (n_z,) and per-axis widths ``sigmas`` (n_z,);
    μ̃_i(z) = Π_k exp(−(z_k − c_ik)²/(2σ_k²)) and the normalized strengths μ_i = μ̃_i / Σ_j μ̃_j
    sum to 1 (T-S blending, Tanaka & Wang 2001, ch. 2).
    """

    centers: Array = None  # type: ignore[assignment]
    sigmas: Array = None  # type: ignore[assignment]

    def __call__(self, z) -> Array:
        return normalized_firing(self, z)


def operating_point_grid(axes: Sequence[Sequence[float]], sigmas: Sequence[float] | None = None) -> OperatingPointGrid:
    """All combinations of per-axis operating values (first axis slowest, like the seed-001 table).

    Parameters
    ----------
    axes
        One sequence of operating values per scheduling variable, e.g. ``[[-pi/4, 0, pi/4]] * 2``.
    sigmas
        Gaussian width per axis; default half the spacing of that axis' values.
    """
    ax = [np.asarray(a, dtype=float).reshape(-1) for a in axes]
    if not ax or any(a.size == 0 for a in ax):
        raise ConfigError("operating-point grid needs at least one value on every axis")
    if sigmas is None:
        sig = [0.5 * float(np.min(np.diff(np.sort(a)))) if a.size > 1 else 1.0 for a in ax]
    else:
        sig = list(np.asarray(sigmas, dtype=float).reshape(-1))
    if len(sig) != len(ax) or not all(s > 0 for s in sig):
        raise ConfigError(f"sigmas must be {len(ax)} positive widths, got {sig}")
    mesh = np.meshgrid(*ax, indexing="ij")
    centers = np.stack([m.reshape(-1) for m in mesh], axis=-1)
    return OperatingPointGrid(centers=jnp.asarray(centers), sigmas=jnp.asarray(sig))


def normalized_firing(grid: OperatingPointGrid, z) -> Array:
    """Normalized firing strengths μ(z), shape z.shape[:-1] + (n_points,), Σμ = 1.

    Computed as a softmax of the log-memberships, so it stays normalized even far from every
    operating point (where all raw Gaussians underflow).
    """
    z = jnp.asarray(z, dtype=float)
    if z.ndim == 0:
        z = z[None]
    d = (z[..., None, :] - grid.centers) / grid.sigmas
    return jax.nn.softmax(-0.5 * jnp.sum(d**2, axis=-1), axis=-1)


def blend(mu: Array, *local: Array) -> tuple[Array, ...] | Array:
    """Blend stacked local quantities: Σ_i μ_i Q_i for each ``Q`` of shape (n_points, ...)."""
    out = tuple(jnp.tensordot(mu, q, axes=(0, 0)) for q in local)
    return out[0] if len(out) == 1 else out


def blend_local_models(mu: Array, A: Array, B: Array, R: Array, x: Array, u: Array) -> Array:
    """x⁺ = Σ_i μ_i (A_i x + B_i u + R_i) (seed 001, T-S fuzzy model).

    Shapes: mu (n,), A (n, nx, nx), B (n, nx, nu), R (n, nx), x (nx,), u (nu,).
    """
    local = jnp.einsum("ijk,k->ij", A, x) + jnp.einsum("ijk,k->ij", B, u) + R
    return jnp.tensordot(mu, local, axes=(0, 0))
