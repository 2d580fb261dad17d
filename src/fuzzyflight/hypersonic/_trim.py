"""Level-flight trim and linearisation of the ``fahv`` plant.

Trim (γ = Q = 0, η̇ = 0): unknowns (α, Φ, δe), residuals (V̇, γ̇, Q̇) of eq. (1a, 1c, 1e) with the
modes at their static deflection η_i = N_i(α, δe)/ω_i² (eq. 1f with η̈ = η̇ = 0). Solved by
Newton's method with the exact Jacobian (forward-mode differentiation), a fixed number of
iterations so that it also runs under ``jit``/``vmap`` (the plant's initial state is its trim).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ._model import FAHV, IX, N_MODES, N_RIGID

#: Starting guess (α [rad], Φ, δe [rad]) and Newton iterations (quadratic convergence: ≈ 6 needed).
_GUESS = (0.03, 0.25, 0.2)
_ITERS = 30


def _static_eta(p: FAHV, alpha, de):
    return p.modal_forces(alpha, de) / p.omegas() ** 2


def _point(p: FAHV, V, h, z):
    alpha, Phi, de = z[0], z[1], z[2]
    eta = _static_eta(p, alpha, de)
    flex = jnp.stack([eta, jnp.zeros(N_MODES)], axis=-1).reshape(-1)
    return jnp.concatenate([jnp.stack([V, h, 0.0, alpha, 0.0]), flex]), Phi, de


def _residual(p: FAHV, V, h, z):
    x, Phi, de = _point(p, V, h, z)
    r = p.rigid_flex_rates(x, Phi, de)
    return jnp.stack([r[0], r[2], r[4]])


def solve_trim(p: FAHV, V, h):
    """(α, Φ, δe) of level flight at (V [ft/s], h [ft]) by Newton's method (jit-able)."""
    V, h = jnp.asarray(V, dtype=float), jnp.asarray(h, dtype=float)
    f = lambda z: _residual(p, V, h, z)  # noqa: E731

    def newton(z, _):
        return z - jnp.linalg.solve(jax.jacfwd(f)(z), f(z)), None

    z, _ = jax.lax.scan(newton, jnp.asarray(_GUESS), None, length=_ITERS)
    return z


def trim_state(p: FAHV, V, h):
    """Full plant state (13,) at the level-flight trim, actuator states at the trim inputs."""
    z = solve_trim(p, V, h)
    x, Phi, de = _point(p, V, h, z)
    return jnp.concatenate([x, jnp.stack([Phi, de])])


_trim_state_jit = jax.jit(trim_state)


@dataclasses.dataclass(frozen=True)
class Trim:
    """A level-flight trim point (ft, rad, slug units).

    Attributes
    ----------
    V, h : float
        Airspeed [ft/s] and altitude [ft] (inputs).
    alpha, Phi, delta_e : float
        Angle of attack [rad], fuel equivalence ratio [-], elevator [rad].
    eta : numpy.ndarray (3,)
        Static modal deflections η1..η3 [ft·slug^0.5].
    qbar : float
        Dynamic pressure [lbf/ft²].
    residuals : numpy.ndarray (11,)
        ẋ of the rigid and modal states at the trim (all ≈ 0), eq. (1).
    state : numpy.ndarray (13,)
        The plant state at the trim.
    """

    V: float
    h: float
    alpha: float
    Phi: float
    delta_e: float
    eta: np.ndarray
    qbar: float
    residuals: np.ndarray
    state: np.ndarray

    @property
    def max_residual(self) -> float:
        return float(np.max(np.abs(self.residuals)))


def trim(p: FAHV, V=None, h=None) -> Trim:
    """Level-flight trim at (V, h) (defaults: the plant's ``V_trim``, ``h_trim``)."""
    V = float(p.V_trim if V is None else V)
    h = float(p.h_trim if h is None else h)
    x = np.asarray(_trim_state_jit(p, V, h))
    Phi, de = x[IX["Phi_a"]], x[IX["delta_e_a"]]
    res = np.asarray(p.rigid_flex_rates(jnp.asarray(x), Phi, de))
    return Trim(
        V=V,
        h=h,
        alpha=float(x[3] - x[2]),
        Phi=float(Phi),
        delta_e=float(de),
        eta=x[5:11:2].copy(),
        qbar=float(p.qbar(V, h)),
        residuals=res,
        state=x,
    )


def linearize(p: FAHV, tr: Trim):
    """``(A, B)`` of the rigid + modal states (11) about ``tr``, inputs (Φ, δe) acting directly
    (actuator lag excluded). State order (V, h, γ, θ, Q, η1, η̇1, η2, η̇2, η3, η̇3)."""
    x0 = jnp.asarray(tr.state[: N_RIGID + 2 * N_MODES])
    u0 = jnp.asarray([tr.Phi, tr.delta_e])
    f = lambda x, u: p.rigid_flex_rates(x, u[0], u[1])  # noqa: E731
    A = np.asarray(jax.jacfwd(f, argnums=0)(x0, u0))
    B = np.asarray(jax.jacfwd(f, argnums=1)(x0, u0))
    return A, B
