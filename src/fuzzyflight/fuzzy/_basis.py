"""Fuzzy basis functions (Wang & Mendel 1992; Wang 1994, *Adaptive Fuzzy Systems and Control*).

A fuzzy logic system with singleton fuzzifier, product inference and centre-average
defuzzification is f(x) = Σ_j θ_j Π_i μ_ij(x_i) / Σ_j Π_i μ_ij(x_i) = θᵀ ξ(x) with the fuzzy basis
functions ξ_j(x) = Π_i μ_ij(x_i) / Σ_l Π_i μ_il(x_i), Gaussian μ_ij(x_i) = exp(−(x_i − c_ij)²/(2σ_ij²)).

Minimal learning parameter (MLP; Yang, Feng & Ren 2004; seed 002 "MLP technology"): instead of
adapting every weight of W*, adapt the single scalar ϑ = ‖W*‖².  Young's inequality gives
s·W*ᵀξ ≤ s² ϑ ξᵀξ / (2a²) + a²/2, so a controller uses the term −s ϑ̂ ξᵀξ/(2a²) with the law
dϑ̂/dt = r s² ξᵀξ/(2a²) − σ ϑ̂ (r, a, σ > 0): only ξᵀξ is needed (:func:`xi_sq_norm`).
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.pytree import pytree_dataclass

Array = jax.Array


@pytree_dataclass
class FuzzyBasis:
    """Gaussian fuzzy basis: rule centres ``centers`` (M, n) and widths ``sigmas`` (M, n) (leaves)."""

    centers: Array = None  # type: ignore[assignment]
    sigmas: Array = None  # type: ignore[assignment]

    @property
    def n_rules(self) -> int:
        return int(self.centers.shape[0])

    def __call__(self, x) -> Array:
        return basis(self, x)


def fuzzy_basis(centers, sigmas) -> FuzzyBasis:
    """Validated :class:`FuzzyBasis` from rule centres (M, n) and widths (M, n) or (n,) or scalar."""
    c = np.asarray(centers, dtype=float)
    if c.ndim == 1:
        c = c[:, None]
    if c.ndim != 2 or c.shape[0] == 0:
        raise ConfigError(f"centers must have shape (n_rules, n_inputs), got {c.shape}")
    s = np.broadcast_to(np.asarray(sigmas, dtype=float), c.shape) if np.ndim(sigmas) < 2 else np.asarray(sigmas, float)
    if s.shape != c.shape or not np.all(s > 0):
        raise ConfigError(f"sigmas must be positive with shape {c.shape} (or broadcastable), got {np.shape(sigmas)}")
    return FuzzyBasis(centers=jnp.asarray(c), sigmas=jnp.asarray(np.array(s)))


def fuzzy_basis_grid(axes: Sequence[Sequence[float]], sigmas: Sequence[float] | float | None = None) -> FuzzyBasis:
    """Basis with one rule per combination of per-input centres (first input slowest).

    ``sigmas`` per input; default: the spacing of that input's centres (neighbouring Gaussians
    cross at μ = e^{-1/8} ≈ 0.88).
    """
    ax = [np.asarray(a, dtype=float).reshape(-1) for a in axes]
    if not ax or any(a.size == 0 for a in ax):
        raise ConfigError("fuzzy basis grid needs at least one centre on every input")
    if sigmas is None:
        sig = [float(np.min(np.diff(np.sort(a)))) if a.size > 1 else 1.0 for a in ax]
    else:
        sig = list(np.broadcast_to(np.asarray(sigmas, dtype=float), (len(ax),)))
    mesh = np.meshgrid(*ax, indexing="ij")
    c = np.stack([m.reshape(-1) for m in mesh], axis=-1)
    return fuzzy_basis(c, np.broadcast_to(np.asarray(sig), c.shape))


def basis(fb: FuzzyBasis, x) -> Array:
    """ξ(x), shape x.shape[:-1] + (M,), Σ_j ξ_j = 1 (computed as a stable softmax of log-memberships)."""
    x = jnp.asarray(x, dtype=float)
    if x.ndim == 0:
        x = x[None]
    d = (x[..., None, :] - fb.centers) / fb.sigmas
    return jax.nn.softmax(-0.5 * jnp.sum(d**2, axis=-1), axis=-1)


def approximate(W: Array, fb: FuzzyBasis, x) -> Array:
    """f̂(x) = Wᵀ ξ(x); W of shape (M,) or (M, n_out)."""
    return jnp.tensordot(basis(fb, x), W, axes=(-1, 0))


def xi_sq_norm(fb: FuzzyBasis, x) -> Array:
    """ξ(x)ᵀξ(x), the only regressor the MLP scheme needs (see module docstring)."""
    xi = basis(fb, x)
    return jnp.sum(xi**2, axis=-1)
