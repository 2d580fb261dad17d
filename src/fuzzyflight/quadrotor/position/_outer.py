"""Outer loop shared by every quadrotor controller: sliding mode on x, y and inverse-sine
roll/pitch references (reference sheet ``quadrotor.md`` §2.5; the law: :func:`._smc.sliding_mode`)::

    e = p_d − p,  s = ė + λ e,  u = p̈_d + λ ė + k sat(s/Φ) + η s        (desired ẍ, ÿ)
    ⇒ ṡ = −k sat(s/Φ) − η s,  V = s²/2,  V̇ ≤ 0

    φ_d = asin( clip( m̂ (u_x sψ_d − u_y cψ_d) / U1, ±sin φ_max ) )
    θ_d = asin( clip( m̂ (u_x cψ_d + u_y sψ_d) / (U1 cφ_d), ±sin φ_max ) )

``U1`` is the thrust of the altitude loop and ``m̂`` the controller's mass (estimate or nominal).
The gains are one mixin dataclass composed into every controller (no per-controller copies).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from fuzzyflight.core.params import param

from ._smc import sliding_mode

_POS = dict(bounds=(0.0, 1e4), tunable=True, scale="log")


@dataclasses.dataclass(frozen=True)
class OuterGains:
    """Gains of the x/y sliding-mode loop (defaults: the seed's untuned "gains = 10")."""

    lam_x: jnp.ndarray = param(10.0, unit="1/s", doc="outer SMC surface slope λ_x", tune_bounds=(0.1, 50.0), **_POS)
    lam_y: jnp.ndarray = param(10.0, unit="1/s", doc="outer SMC surface slope λ_y", tune_bounds=(0.1, 50.0), **_POS)
    k_x: jnp.ndarray = param(10.0, unit="m/s^2", doc="outer SMC switching gain k_x", tune_bounds=(0.1, 50.0), **_POS)
    k_y: jnp.ndarray = param(10.0, unit="m/s^2", doc="outer SMC switching gain k_y", tune_bounds=(0.1, 50.0), **_POS)
    eta_xy: jnp.ndarray = param(
        0.0,
        unit="1/s",
        doc="outer SMC linear reaching gain η",
        bounds=(0.0, 1e4),
        tunable=True,
        scale="linear",
        tune_bounds=(0.0, 20.0),
    )
    phi_xy: jnp.ndarray = param(
        1.0,
        unit="m/s",
        doc="outer SMC boundary layer Φ",
        bounds=(1e-6, 1e3),
        tunable=True,
        scale="log",
        tune_bounds=(0.01, 10.0),
    )
    phi_max: jnp.ndarray = param(0.5236, unit="rad", doc="roll/pitch reference limit (30°)", bounds=(0.01, 1.5))


def outer_smc(g: OuterGains, pos, vel, r):
    """Desired horizontal accelerations ``(u_x, u_y)`` and sliding variables ``(s_x, s_y)``."""
    ux, sx = sliding_mode(r["x"] - pos[0], r["dx"] - vel[0], r["d2x"], g.lam_x, g.k_x, g.eta_xy, g.phi_xy)
    uy, sy = sliding_mode(r["y"] - pos[1], r["dy"] - vel[1], r["d2y"], g.lam_y, g.k_y, g.eta_xy, g.phi_xy)
    return ux, uy, sx, sy


def attitude_references(ux, uy, U1, m_hat, psi_d, phi_max):
    """Inverse-sine roll/pitch references with clamping to ±φ_max."""
    lim = jnp.sin(phi_max)
    U1 = jnp.maximum(U1, 1e-6)
    sp, cp = jnp.sin(psi_d), jnp.cos(psi_d)
    a = jnp.clip(m_hat * (ux * sp - uy * cp) / U1, -lim, lim)
    phi_d = jnp.arcsin(a)
    theta_d = jnp.arcsin(jnp.clip(m_hat * (ux * cp + uy * sp) / (U1 * jnp.sqrt(1.0 - a * a)), -lim, lim))  # cos φ_d
    return phi_d, theta_d
