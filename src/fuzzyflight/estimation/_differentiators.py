"""High-order differentiators.

**Wang–Shirinzadeh finite-time differentiator** (X. Wang, B. Shirinzadeh, "High-order
nonlinear differentiator and application to aircraft control", Mech. Syst. Signal Process.
46(2):227–252, 2014; used by seed 002 to estimate the derivatives of new variables).
General form as restated in the hypersonic reference §5 (order n = number of states)::

    ẋ_i = x_{i+1},  i = 1 … n−1
    εⁿ ẋ_n = − Σ_{i=1..n} a_i sig^{α_i}(ε^{i−1} e_i) − Σ b_i ε^{i−1} e_i,    e_1 = x_1 − v(t), e_i = x_i (i ≥ 2)

with ``sig^a(z) = |z|^a sign(z)``, exponents from the homogeneity rule
``α_{i−1} = α_i α_{i+1} / (2α_{i+1} − α_i)``, ``α_{n+1} = 1``, ``α_n = α`` (α close to 1),
and ``sⁿ + a_n s^{n−1} + … + a_1`` Hurwitz (checked with the Routh array). The optional
linear terms ``b_i`` are the "linear correction" of the 2012 variant (0 by default). Outputs
``x_{i+1} → v^{(i)}``; the errors are O(ε^{nγ−i+1}) after a finite time, so they shrink
with ε.

**Levant's robust exact differentiator** (A. Levant, "Higher-order sliding modes,
differentiation and output-feedback control", Int. J. Control 76(9–10):924–941, 2003;
parameters λ = (1.1, 1.5, 2, 3, 5, 8, …) from Levant 2003/2018) of order k with
Lipschitz constant L of v^{(k)}, recursive form::

    ż_0 = −λ_k L^{1/(k+1)} |z_0 − v|^{k/(k+1)} sign(z_0 − v) + z_1
    ż_i = −λ_{k−i} L^{1/(k−i+1)} |z_i − ż_{i−1}|^{(k−i)/(k−i+1)} sign(z_i − ż_{i−1}) + z_{i+1}
    ż_k = −λ_0 L sign(z_k − ż_{k−1})

Wang–Shirinzadeh is integrated by RK4 with ``substeps``, the signal held over the step or, given
the previous sample, linear between the two samples (:func:`ft_diff_step`); Levant by explicit
Euler with the signal held, which is the standard discretisation.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.integrators import rk4_step
from fuzzyflight.core.pytree import pytree_dataclass, static

__all__ = [
    "FTDifferentiator",
    "ft_differentiator",
    "homogeneous_exponents",
    "routh_hurwitz_stable",
    "ft_diff_init",
    "ft_diff_step",
    "LevantDifferentiator",
    "levant_differentiator",
    "levant_init",
    "levant_step",
    "LEVANT_LAMBDAS",
]

LEVANT_LAMBDAS = (1.1, 1.5, 2.0, 3.0, 5.0, 8.0)


def routh_hurwitz_stable(coeffs) -> bool:
    """Routh–Hurwitz test: True if the polynomial with coefficients ``coeffs``
    (highest power first, leading coefficient > 0) has all roots in the open left half plane."""
    c = np.asarray(coeffs, dtype=np.float64)
    if c[0] <= 0 or np.any(~np.isfinite(c)):
        return False
    n = len(c) - 1
    if n == 0:
        return True
    width = (n + 2) // 2
    row0 = np.zeros(width)
    row1 = np.zeros(width)
    row0[: len(c[0::2])] = c[0::2]
    row1[: len(c[1::2])] = c[1::2]
    first = [row0[0], row1[0]]
    for _ in range(n - 1):
        if row1[0] == 0:
            return False
        nxt = np.zeros(width)
        for j in range(width - 1):
            nxt[j] = (row1[0] * row0[j + 1] - row0[0] * row1[j + 1]) / row1[0]
        row0, row1 = row1, nxt
        first.append(row1[0])
    return bool(np.all(np.asarray(first) > 0))


def homogeneous_exponents(n: int, alpha: float) -> tuple[float, ...]:
    """α_1 … α_n from α_{i−1} = α_i α_{i+1} / (2α_{i+1} − α_i), α_{n+1} = 1, α_n = α."""
    if not 0 < alpha <= 1:
        raise ConfigError(f"exponent alpha must be in (0, 1], got {alpha}")
    a = [0.0] * (n + 2)
    a[n + 1], a[n] = 1.0, float(alpha)
    for i in range(n, 1, -1):
        den = 2 * a[i + 1] - a[i]
        if den <= 0:
            raise ConfigError(f"homogeneity rule breaks down at i={i} for alpha={alpha}: choose alpha closer to 1")
        a[i - 1] = a[i] * a[i + 1] / den
    if min(a[1 : n + 1]) <= 0:
        raise ConfigError(f"alpha={alpha} gives a non-positive exponent for order {n}: choose alpha closer to 1")
    return tuple(a[1 : n + 1])


@pytree_dataclass
class FTDifferentiator:
    """Wang–Shirinzadeh differentiator parameters.

    Attributes
    ----------
    a : float64 (n,)
        Gains a_1 … a_n (sⁿ + a_n s^{n−1} + … + a_1 Hurwitz).
    b : float64 (n,)
        Linear-correction gains (0 for the pure power form).
    alphas : float64 (n,)
        Exponents α_1 … α_n.
    eps : float64 ()
        Perturbation parameter ε (smaller: faster, more noise-sensitive).
    n : int, static
    substeps : int, static
        RK4 sub-steps per call.
    """

    a: jax.Array
    b: jax.Array
    alphas: jax.Array
    eps: jax.Array
    n: int = static()
    substeps: int = static(1)


def ft_differentiator(
    a, *, eps: float, alpha: float = 0.9, alphas=None, b=None, check_gains: bool = True, substeps: int = 1
) -> FTDifferentiator:
    """Build a validated :class:`FTDifferentiator`.

    Parameters
    ----------
    a : sequence of n floats
        a_1 … a_n.
    eps : float
        ε > 0.
    alpha : float
        α_n for the homogeneity rule (ignored when ``alphas`` is given).
    alphas : sequence of n floats, optional
        Explicit exponents in (0, 1].
    b : sequence of n floats, optional
        Linear-correction gains (default 0).
    check_gains : bool
        Raise :class:`ConfigError` unless sⁿ + a_n s^{n−1} + … + a_1 is Hurwitz (Routh–Hurwitz).
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1)
    n = a.shape[0]
    if n < 2:
        raise ConfigError("the differentiator needs order n >= 2 (x_1 tracks v, x_2 its derivative)")
    if not eps > 0:
        raise ConfigError(f"eps must be > 0, got {eps}")
    if check_gains and not routh_hurwitz_stable(np.concatenate([[1.0], a[::-1]])):
        raise ConfigError(
            f"gains a={a.tolist()} fail Routh-Hurwitz: s^{n} + a_n s^{n - 1} + ... + a_1 must be Hurwitz "
            f"(e.g. binomial coefficients of (s+1)^{n})"
        )
    al = np.asarray(homogeneous_exponents(n, alpha) if alphas is None else alphas, dtype=np.float64)
    if al.shape != (n,) or np.any(al <= 0) or np.any(al > 1):
        raise ConfigError(f"alphas must be {n} values in (0, 1], got {al}")
    bb = np.zeros(n) if b is None else np.asarray(b, dtype=np.float64).reshape(-1)
    if bb.shape != (n,):
        raise ConfigError(f"b must have {n} values, got {bb.shape}")
    if int(substeps) != substeps or substeps < 1:
        raise ConfigError("substeps must be a positive integer")
    return FTDifferentiator(jnp.asarray(a), jnp.asarray(bb), jnp.asarray(al), jnp.asarray(float(eps)), n, int(substeps))


def _sig(z, p):
    return jnp.sign(z) * jnp.abs(z) ** p


def ft_diff_init(d: FTDifferentiator, v0, derivs0=None) -> jax.Array:
    """Initial states (n,): x_1 = v0, x_{i+1} = derivs0[i] (default 0)."""
    x = jnp.zeros(d.n).at[0].set(v0)
    if derivs0 is not None:
        x = x.at[1 : 1 + len(derivs0)].set(jnp.asarray(derivs0, dtype=jnp.float64))
    return x


def ft_diff_step(d: FTDifferentiator, x: jax.Array, v, dt, v_prev=None) -> jax.Array:
    """Advance the differentiator state (n,) over ``dt``; ``x[0] ≈ v``, ``x[i] ≈ v^{(i)}``.

    Without ``v_prev`` the signal ``v`` is held over the step (zero-order hold). With
    ``v_prev``, the sample one step ``dt`` earlier, the signal is taken linear from ``v_prev``
    at the start of the step to ``v`` at its end (first-order hold), and the result is the
    estimate at the time of ``v``. For a sampled signal the hold matters: in the linear case
    (α_i = 1) a held ramp of slope v̇ biases the highest estimate x[n−1] at the sample instants
    by −a_1 v̇ dt²/(12 εⁿ), large for the small ε of a high-gain differentiator (the staircase's
    ripple, aliased to a constant), while the linear hold reproduces a ramp exactly and leaves
    the O(dt² v̈) error of the linear interpolation in every estimate.
    """
    epow = d.eps ** jnp.arange(d.n)
    h = dt / d.substeps
    slope = 0.0 if v_prev is None else (v - v_prev) / dt
    start = v if v_prev is None else v_prev

    def rhs(s, x):
        e = x.at[0].add(-(start + slope * s)) * epow
        acc = -(jnp.sum(d.a * _sig(e, d.alphas)) + jnp.sum(d.b * e)) / d.eps**d.n
        return jnp.concatenate([x[1:], acc[None]])

    def substep(x, i):
        return rk4_step(rhs, i * h, x, h), None

    return jax.lax.scan(substep, x, jnp.arange(d.substeps, dtype=jnp.float64))[0]


@pytree_dataclass
class LevantDifferentiator:
    """Levant's arbitrary-order robust exact differentiator.

    Attributes
    ----------
    lambdas : float64 (k+1,)
        λ_0 … λ_k.
    L : float64 ()
        Lipschitz constant of v^{(k)}.
    order : int, static
        k (number of derivatives estimated).
    """

    lambdas: jax.Array
    L: jax.Array
    order: int = static()


def levant_differentiator(order: int, L: float, lambdas=None) -> LevantDifferentiator:
    """Validated :class:`LevantDifferentiator` (order ≤ 5 with the default λ)."""
    if int(order) != order or order < 1:
        raise ConfigError(f"order must be a positive integer, got {order!r}")
    if not L > 0:
        raise ConfigError(f"Lipschitz constant L must be > 0, got {L}")
    if lambdas is None:
        if order > len(LEVANT_LAMBDAS) - 1:
            raise ConfigError(f"default lambdas cover order <= {len(LEVANT_LAMBDAS) - 1}; pass lambdas")
        lambdas = LEVANT_LAMBDAS[: order + 1]
    lam = np.asarray(lambdas, dtype=np.float64)
    if lam.shape != (order + 1,) or np.any(lam <= 0):
        raise ConfigError(f"lambdas must be {order + 1} positive values")
    return LevantDifferentiator(jnp.asarray(lam), jnp.asarray(float(L)), int(order))


def levant_init(d: LevantDifferentiator, v0) -> jax.Array:
    """Initial state (k+1,): z_0 = v0, others 0."""
    return jnp.zeros(d.order + 1).at[0].set(v0)


def levant_step(d: LevantDifferentiator, z: jax.Array, v, dt) -> jax.Array:
    """One explicit Euler step; ``z[i] ≈ v^{(i)}``."""
    k = d.order
    zdot = []
    prev = v
    for i in range(k):
        p = (k - i) / (k - i + 1)
        vi = -d.lambdas[k - i] * d.L ** (1.0 / (k - i + 1)) * _sig(z[i] - prev, p) + z[i + 1]
        zdot.append(vi)
        prev = vi
    zdot.append(-d.lambdas[0] * d.L * jnp.sign(z[k] - prev))
    return z + dt * jnp.stack(zdot)
