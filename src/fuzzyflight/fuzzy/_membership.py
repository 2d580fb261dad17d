"""Membership functions (pure JAX, differentiable in ``x`` and in the parameters).

Parameter vectors follow the MATLAB Fuzzy Logic Toolbox order (the order stored in
``.fis`` files, https://www.mathworks.com/help/fuzzy/fismf.html).  The scikit-fuzzy
order differs for ``gaussmf``, ``gauss2mf``, ``sigmf``, ``dsigmf`` and ``psigmf``;
see the table in ``docs/fuzzy.md`` and ``SKFUZZY_ORDER`` below.

All functions are written with "safe" ``jnp.where`` branches (the unused branch never
divides by zero), so ``jax.grad`` is finite everywhere except on measure-zero kinks,
where it returns a one-sided derivative.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError, UnknownNameError
from fuzzyflight.core.pytree import pytree_dataclass, static

Array = jax.Array


def _safe_div(num: Array, den: Array) -> Array:
    """``num / den`` where ``den != 0``, else 0 (gradient-safe)."""
    ok = den != 0
    return jnp.where(ok, num / jnp.where(ok, den, 1.0), 0.0)


def trimf(x, a, b, c):
    """Triangular MF, MATLAB ``trimf(x,[a b c])`` = skfuzzy ``trimf(x,[a,b,c])``.

    μ = max(min((x−a)/(b−a), (c−x)/(c−b)), 0), exactly 1 at ``x == b``; a degenerate
    side (``a == b`` or ``b == c``) is a vertical edge (shoulder).  Requires a ≤ b ≤ c.
    """
    x = jnp.asarray(x, dtype=float)
    left = jnp.where((x > a) & (x < b), _safe_div(x - a, b - a), 0.0)
    right = jnp.where((x > b) & (x < c), _safe_div(c - x, c - b), 0.0)
    return jnp.where(x == b, 1.0, left + right)


def trapmf(x, a, b, c, d):
    """Trapezoidal MF, MATLAB ``trapmf(x,[a b c d])`` = skfuzzy ``trapmf(x,[a,b,c,d])``.

    0 outside [a, d], linear ramps on [a, b] and [c, d], 1 on [b, c]; a ≤ b ≤ c ≤ d.
    """
    x = jnp.asarray(x, dtype=float)
    up = jnp.where(x >= b, 1.0, jnp.where(x > a, _safe_div(x - a, b - a), 0.0))
    down = jnp.where(x <= c, 1.0, jnp.where(x < d, _safe_div(d - x, d - c), 0.0))
    return jnp.minimum(up, down)


def gaussmf(x, sigma, c):
    """Gaussian MF exp(−(x−c)²/(2σ²)).

    MATLAB ``gaussmf(x,[sigma c])``; scikit-fuzzy ``gaussmf(x, mean=c, sigma)`` (reversed order).
    """
    x = jnp.asarray(x, dtype=float)
    return jnp.exp(-((x - c) ** 2) / (2.0 * sigma**2))


def gauss2mf(x, sigma1, c1, sigma2, c2):
    """Two-sided Gaussian MF, MATLAB ``gauss2mf(x,[sig1 c1 sig2 c2])``.

    Left Gaussian (σ₁, c₁) for x < c₁, right Gaussian (σ₂, c₂) for x > c₂, product of the two
    halves (MATLAB definition, so c₁ > c₂ gives a peak below 1).  scikit-fuzzy
    ``gauss2mf(x, mean1=c1, sigma1, mean2=c2, sigma2)`` agrees for c₁ ≤ c₂.
    """
    x = jnp.asarray(x, dtype=float)
    f1 = jnp.where(x < c1, gaussmf(x, sigma1, c1), 1.0)
    f2 = jnp.where(x > c2, gaussmf(x, sigma2, c2), 1.0)
    return f1 * f2


def gbellmf(x, a, b, c):
    """Generalized bell MF 1/(1+|(x−c)/a|^(2b)); same order in MATLAB and scikit-fuzzy."""
    x = jnp.asarray(x, dtype=float)
    u2 = ((x - c) / a) ** 2
    pos = u2 > 0
    p = jnp.where(pos, jnp.where(pos, u2, 1.0) ** b, 0.0)
    return 1.0 / (1.0 + p)


def sigmf(x, a, c):
    """Sigmoid MF 1/(1+exp(−a(x−c))), MATLAB ``sigmf(x,[a c])`` (a = slope, c = centre).

    scikit-fuzzy ``sigmf(x, b, c)`` names the *centre* b and the *slope* c: skfuzzy
    ``sigmf(x, b=c, c=a)``.
    """
    x = jnp.asarray(x, dtype=float)
    return jax.nn.sigmoid(a * (x - c))


def dsigmf(x, a1, c1, a2, c2):
    """Difference of sigmoids |sigmf(x,a1,c1) − sigmf(x,a2,c2)| (MATLAB ``dsigmf``).

    scikit-fuzzy ``dsigmf(x, b1=c1, c1=a1, b2=c2, c2=a2)`` omits the absolute value.
    """
    return jnp.abs(sigmf(x, a1, c1) - sigmf(x, a2, c2))


def psigmf(x, a1, c1, a2, c2):
    """Product of sigmoids sigmf(x,a1,c1)·sigmf(x,a2,c2) (MATLAB ``psigmf``).

    scikit-fuzzy ``psigmf(x, b1=c1, c1=a1, b2=c2, c2=a2)``.
    """
    return sigmf(x, a1, c1) * sigmf(x, a2, c2)


def smf(x, a, b):
    """S-shaped spline MF (MATLAB ``smf(x,[a b])`` = skfuzzy ``smf(x, a, b)``), a ≤ b.

    0 for x ≤ a, 2((x−a)/(b−a))² up to (a+b)/2, 1 − 2((x−b)/(b−a))² up to b, then 1.
    """
    x = jnp.asarray(x, dtype=float)
    t = _safe_div(x - a, b - a)
    mid = 0.5 * (a + b)
    rise = jnp.where(x <= mid, 2.0 * t**2, 1.0 - 2.0 * (1.0 - t) ** 2)
    return jnp.where(x <= a, 0.0, jnp.where(x >= b, 1.0, rise))


def zmf(x, a, b):
    """Z-shaped spline MF, 1 − smf (MATLAB ``zmf(x,[a b])`` = skfuzzy ``zmf(x, a, b)``)."""
    x = jnp.asarray(x, dtype=float)
    t = _safe_div(x - a, b - a)
    mid = 0.5 * (a + b)
    fall = jnp.where(x < mid, 1.0 - 2.0 * t**2, 2.0 * (1.0 - t) ** 2)
    return jnp.where(x <= a, 1.0, jnp.where(x >= b, 0.0, fall))


def pimf(x, a, b, c, d):
    """Π-shaped MF smf(x,a,b)·zmf(x,c,d) (MATLAB ``pimf(x,[a b c d])`` = skfuzzy ``pimf``)."""
    return smf(x, a, b) * zmf(x, c, d)


def constant(x, c):
    """Constant (Sugeno zero-order consequent) — returns ``c`` broadcast to ``x``."""
    return jnp.zeros_like(jnp.asarray(x, dtype=float)) + c


#: name -> (function, parameter names in MATLAB/.fis order)
MF_KINDS: dict[str, tuple[Callable[..., Array], tuple[str, ...]]] = {
    "trimf": (trimf, ("a", "b", "c")),
    "trapmf": (trapmf, ("a", "b", "c", "d")),
    "gaussmf": (gaussmf, ("sigma", "c")),
    "gauss2mf": (gauss2mf, ("sigma1", "c1", "sigma2", "c2")),
    "gbellmf": (gbellmf, ("a", "b", "c")),
    "sigmf": (sigmf, ("a", "c")),
    "dsigmf": (dsigmf, ("a1", "c1", "a2", "c2")),
    "psigmf": (psigmf, ("a1", "c1", "a2", "c2")),
    "smf": (smf, ("a", "b")),
    "zmf": (zmf, ("a", "b")),
    "pimf": (pimf, ("a", "b", "c", "d")),
}

#: For each kind, the permutation ``p`` such that skfuzzy's positional arguments are
#: ``params[p]`` (scikit-fuzzy 0.5.0, ``skfuzzy/membership/generatemf.py``).
SKFUZZY_ORDER: dict[str, tuple[int, ...]] = {
    "trimf": (0, 1, 2),
    "trapmf": (0, 1, 2, 3),
    "gaussmf": (1, 0),
    "gauss2mf": (1, 0, 3, 2),
    "gbellmf": (0, 1, 2),
    "sigmf": (1, 0),
    "dsigmf": (1, 0, 3, 2),
    "psigmf": (1, 0, 3, 2),
    "smf": (0, 1),
    "zmf": (0, 1),
    "pimf": (0, 1, 2, 3),
}

_ORDERED = {"trimf", "trapmf", "smf", "zmf", "pimf"}


@pytree_dataclass
class MembershipFunction:
    """A named membership function: ``kind`` (static) and ``params`` (leaf, MATLAB order).

    Build with :func:`membership`, which validates; call it on crisp values: ``mf(x)``.
    """

    kind: str = static()
    params: Array = None  # type: ignore[assignment]

    def __call__(self, x) -> Array:
        fn, _ = MF_KINDS[self.kind]
        p = jnp.asarray(self.params)
        return fn(x, *(p[i] for i in range(p.shape[0])))


def check_params(kind: str, params, *, source: str | None = None, key: str | None = None) -> np.ndarray:
    """Validate a parameter vector for ``kind``; returns it as a float array."""
    if kind not in MF_KINDS:
        raise UnknownNameError("membership function type", kind, list(MF_KINDS), source=source, key=key)
    names = MF_KINDS[kind][1]
    try:
        p = np.asarray(params, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{kind} parameters must be numbers, got {params!r}", source=source, key=key) from exc
    if p.shape[0] != len(names):
        raise ConfigError(
            f"{kind} takes {len(names)} parameters [{' '.join(names)}] (MATLAB order), got {p.shape[0]}: {p.tolist()}",
            source=source,
            key=key,
        )
    if not np.all(np.isfinite(p)):
        raise ConfigError(f"{kind} parameters must be finite, got {p.tolist()}", source=source, key=key)
    if kind in _ORDERED and np.any(np.diff(p) < 0):
        raise ConfigError(
            f"{kind} parameters must be non-decreasing ({' <= '.join(names)}), got {p.tolist()}", source=source, key=key
        )
    if kind in ("gaussmf",) and p[0] == 0 or kind == "gauss2mf" and (p[0] == 0 or p[2] == 0):
        raise ConfigError(f"{kind} sigma must be non-zero, got {p.tolist()}", source=source, key=key)
    if kind == "gbellmf" and p[0] == 0:
        raise ConfigError(f"gbellmf width a must be non-zero, got {p.tolist()}", source=source, key=key)
    return p


def membership(kind: str, params, *, source: str | None = None, key: str | None = None) -> MembershipFunction:
    """Construct a validated :class:`MembershipFunction`.

    Parameters
    ----------
    kind
        One of ``trimf, trapmf, gaussmf, gauss2mf, gbellmf, sigmf, dsigmf, psigmf, smf, zmf, pimf``.
    params
        Parameters in MATLAB order (``MF_KINDS[kind][1]``), e.g. ``gaussmf``: ``[sigma, c]``.
    """
    p = check_params(kind, params, source=source, key=key)
    return MembershipFunction(kind=kind, params=jnp.asarray(p))


def from_skfuzzy(kind: str, *args) -> MembershipFunction:
    """Build from scikit-fuzzy positional arguments (e.g. ``from_skfuzzy("gaussmf", mean, sigma)``)."""
    if kind not in SKFUZZY_ORDER:
        raise UnknownNameError("membership function type", kind, list(SKFUZZY_ORDER))
    flat = np.asarray(args, dtype=float).reshape(-1)
    order = SKFUZZY_ORDER[kind]
    if flat.shape[0] != len(order):
        raise ConfigError(f"skfuzzy {kind} takes {len(order)} parameters, got {flat.shape[0]}")
    p = np.empty_like(flat)
    p[list(order)] = flat  # skfuzzy arg j is MATLAB param order[j]
    return membership(kind, p)
