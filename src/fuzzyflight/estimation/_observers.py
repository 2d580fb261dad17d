"""Disturbance observers.

1. Discrete observer of seed 001 (DO-AFSMPC)::

       z(k+1) = z(k) + F (A_z x(k) + B_z u(k) + R_z + K_z d̂(k)),    d̂(k) = F x(k) − z(k)

   For a model ``x(k+1) = A x + B u + R + G d`` the matching choice is
   ``A_z = A − I, B_z = B, R_z = R, K_z = G`` (:func:`discrete_do_from_model`), which gives
   ``d̂(k+1) = d̂(k) + F G (d(k) − d̂(k))``; the estimation error ``e(k) = d(k) − d̂(k)``
   obeys ``e(k+1) = (I − F G) e(k) + (d(k+1) − d(k))``. With ``F G = ℓ I``, 0 < ℓ ≤ 1:
   a constant disturbance is recovered geometrically (factor 1 − ℓ per step) and a
   slowly varying one with ``|e|∞ ≤ sup|Δd| / ℓ`` (for d = a sin(ωkT): ``≤ 2a sin(ωT/2)/ℓ``;
   exact steady amplitude ``a |e^{jΩ} − 1| / |e^{jΩ} − (1 − ℓ)|``, Ω = ωT).

2. Continuous nonlinear observer (W.-H. Chen, "Disturbance observer based control for
   nonlinear systems", IEEE/ASME Trans. Mechatronics 9(4):706–710, 2004) for
   ``ẋ = f(x) + g₁(x) u + g₂(x) d``::

       ż = −l(x) g₂(x) z − l(x) (g₂(x) p(x) + f(x) + g₁(x) u),   d̂ = z + p(x),   l = ∂p/∂x

   With ``p(x) = L x`` (so l = L) the error obeys ``ė_d = −L g₂ e_d + ḋ``; for
   ``L g₂ = ℓ I`` (ℓ > 0): constant d converges as e^{−ℓt}, and for d = a sin ωt the steady
   error amplitude is ``a ω / √(ℓ² + ω²) ≤ a ω / ℓ``.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.pytree import pytree_dataclass, static

__all__ = [
    "DiscreteDO",
    "DiscreteDOState",
    "discrete_do",
    "discrete_do_from_model",
    "discrete_do_init",
    "discrete_do_step",
    "NonlinearDO",
    "nonlinear_do",
    "nonlinear_do_init",
    "nonlinear_do_estimate",
    "nonlinear_do_step",
]


@pytree_dataclass
class DiscreteDO:
    """Gains of the seed-001 discrete observer.

    Attributes
    ----------
    F : float64 (q, n)
        Observer gain.
    A_z : (n, n), B_z : (n, m), R_z : (n,), K_z : (n, q)
        Observer model matrices (``A_z = A − I`` etc., see module docstring).
    """

    F: jax.Array
    A_z: jax.Array
    B_z: jax.Array
    R_z: jax.Array
    K_z: jax.Array


def discrete_do(F, A_z, B_z, R_z, K_z, *, check: bool = True) -> DiscreteDO:
    """Validated :class:`DiscreteDO`. With ``check`` the error matrix ``I − F K_z`` must be
    Schur stable (spectral radius < 1); otherwise a :class:`ConfigError` is raised."""
    F, A_z, B_z, K_z = (np.atleast_2d(np.asarray(a, dtype=np.float64)) for a in (F, A_z, B_z, K_z))
    R_z = np.asarray(R_z, dtype=np.float64).reshape(-1)
    q, n = F.shape
    if A_z.shape != (n, n) or B_z.shape[0] != n or R_z.shape != (n,) or K_z.shape != (n, q):
        raise ConfigError(
            f"shapes must be F ({q}, {n}), A_z ({n}, {n}), B_z ({n}, m), R_z ({n},), K_z ({n}, {q}); "
            f"got {F.shape}, {A_z.shape}, {B_z.shape}, {R_z.shape}, {K_z.shape}"
        )
    if check:
        rho = np.max(np.abs(np.linalg.eigvals(np.eye(q) - F @ K_z)))
        if not rho < 1.0:
            raise ConfigError(
                f"observer error dynamics I - F K_z have spectral radius {rho:.3g} >= 1: "
                "choose F with F K_z having eigenvalues in (0, 2), e.g. F K_z = l I with 0 < l <= 1"
            )
    return DiscreteDO(*(jnp.asarray(a) for a in (F, A_z, B_z, R_z, K_z)))


def discrete_do_from_model(A, B, G, F, R=None, *, check: bool = True) -> DiscreteDO:
    """Observer for ``x(k+1) = A x + B u + R + G d``: ``A_z = A − I, B_z = B, R_z = R, K_z = G``."""
    A = np.asarray(A, dtype=np.float64)
    R = np.zeros(A.shape[0]) if R is None else R
    return discrete_do(F, A - np.eye(A.shape[0]), B, R, G, check=check)


@pytree_dataclass
class DiscreteDOState:
    """``z`` (q,) of the discrete observer."""

    z: jax.Array


def discrete_do_init(do: DiscreteDO, x0, d0=None) -> DiscreteDOState:
    """``z(0) = F x(0) − d̂(0)`` so that the first estimate is ``d0`` (default 0)."""
    x0 = jnp.asarray(x0, dtype=jnp.float64)
    d0 = jnp.zeros(do.F.shape[0]) if d0 is None else jnp.asarray(d0, dtype=jnp.float64)
    return DiscreteDOState(z=do.F @ x0 - d0)


def discrete_do_step(state: DiscreteDOState, do: DiscreteDO, x, u) -> tuple[DiscreteDOState, jax.Array]:
    """One observer step at sample k: returns ``(state(k+1), d̂(k))`` with d̂(k) = F x(k) − z(k).

    ``do`` may be rebuilt every step (e.g. from a T-S model's A(k), B(k), R(k)) with
    ``DiscreteDO(...)`` directly inside jit (no validation there)."""
    x = jnp.asarray(x, dtype=jnp.float64)
    d_hat = do.F @ x - state.z
    z = state.z + do.F @ (do.A_z @ x + do.B_z @ jnp.asarray(u, dtype=jnp.float64) + do.R_z + do.K_z @ d_hat)
    return DiscreteDOState(z=z), d_hat


@pytree_dataclass
class NonlinearDO:
    """Chen (2004) observer with linear ``p(x) = L x``.

    Attributes
    ----------
    L : float64 (q, n)
    f, g1, g2 : callables, static
        ``f(x) -> (n,)``, ``g1(x) -> (n, m)``, ``g2(x) -> (n, q)``.
    method : {"euler", "rk4"}, static
        Integration of ż over one sample with x, u held.
    """

    L: jax.Array
    f: Callable = static()
    g1: Callable = static()
    g2: Callable = static()
    method: str = static("rk4")


def nonlinear_do(L, f: Callable, g1: Callable, g2: Callable, *, x_check=None, method: str = "rk4") -> NonlinearDO:
    """Validated :class:`NonlinearDO`. If ``x_check`` (a state) is given, ``−L g₂(x_check)`` must be
    Hurwitz (the error dynamics at that point); otherwise :class:`ConfigError`."""
    L = np.atleast_2d(np.asarray(L, dtype=np.float64))
    if method not in ("euler", "rk4"):
        raise ConfigError(f"method must be 'euler' or 'rk4', got {method!r}")
    if x_check is not None:
        g2v = np.asarray(g2(jnp.asarray(x_check, dtype=jnp.float64)))
        if g2v.ndim != 2 or g2v.shape != (L.shape[1], L.shape[0]):
            raise ConfigError(
                f"g2(x) must have shape ({L.shape[1]}, {L.shape[0]}) to match L {L.shape}, got {g2v.shape}"
            )
        ev = np.linalg.eigvals(-L @ g2v)
        if not np.all(ev.real < 0):
            raise ConfigError(f"-L g2(x) must be Hurwitz, eigenvalues {ev}: choose L with L g2 = l I, l > 0")
    return NonlinearDO(jnp.asarray(L), f, g1, g2, method)


def nonlinear_do_init(do: NonlinearDO, x0, d0=None) -> jax.Array:
    """``z(0) = d̂(0) − L x(0)`` (q,)."""
    d0 = jnp.zeros(do.L.shape[0]) if d0 is None else jnp.asarray(d0, dtype=jnp.float64)
    return d0 - do.L @ jnp.asarray(x0, dtype=jnp.float64)


def nonlinear_do_estimate(do: NonlinearDO, z, x) -> jax.Array:
    """``d̂ = z + L x``."""
    return z + do.L @ jnp.asarray(x, dtype=jnp.float64)


def nonlinear_do_step(do: NonlinearDO, z, x, u, dt) -> jax.Array:
    """Advance ``z`` over ``dt`` with the measured x and u held (Euler or RK4)."""
    x = jnp.asarray(x, dtype=jnp.float64)
    u = jnp.asarray(u, dtype=jnp.float64)
    Lg2 = do.L @ do.g2(x)
    c = do.L @ (do.g2(x) @ (do.L @ x) + do.f(x) + do.g1(x) @ u)

    def rhs(zz):
        return -Lg2 @ zz - c

    if do.method == "euler":
        return z + dt * rhs(z)
    k1 = rhs(z)
    k2 = rhs(z + 0.5 * dt * k1)
    k3 = rhs(z + 0.5 * dt * k2)
    k4 = rhs(z + dt * k3)
    return z + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
