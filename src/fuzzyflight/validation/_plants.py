"""Plants whose solutions are known in closed form (or, for the rigid body, simple)."""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from ..core.params import param
from ..core.plant import Plant
from ..core.pytree import pytree_dataclass
from ..core.signals import Signal


@pytree_dataclass
class DampedOscillator(Plant):
    """``m q̈ + c q̇ + k q = F + d``; state ``(q, v)``, input force ``F``.

    Free response (underdamped, ζ < 1): ``q(t) = e^{−ζω t}(q0 cos ω_d t + (v0 + ζω q0)/ω_d sin ω_d t)``
    with ``ω = √(k/m)``, ``ζ = c/(2√(km))``, ``ω_d = ω√(1−ζ²)``.
    """

    name: ClassVar[str] = "damped-oscillator"
    description: ClassVar[str] = "mass-spring-damper, analytic free response"
    state_signals: ClassVar = (Signal("q", "m", "position"), Signal("v", "m/s", "velocity"))
    input_signals: ClassVar = (Signal("F", "N", "applied force"),)
    output_signals: ClassVar = state_signals
    disturbance_signals: ClassVar = (Signal("F_d", "N", "disturbance force"),)
    m: jnp.ndarray = param(1.0, unit="kg", doc="mass", bounds=(1e-9, 1e9))
    c: jnp.ndarray = param(0.4, unit="N·s/m", doc="damping", bounds=(0.0, 1e9))
    k: jnp.ndarray = param(4.0, unit="N/m", doc="stiffness", bounds=(0.0, 1e9))
    u_max: jnp.ndarray = param(jnp.inf, unit="N", doc="force limit |F| ≤ u_max", bounds=(0.0, jnp.inf))

    def dynamics(self, t, x, u, d):
        q, v = x
        return jnp.stack([v, (u[0] + d[0] - self.c * v - self.k * q) / self.m])

    def saturate(self, u):
        return jnp.clip(u, -self.u_max, self.u_max)

    def free_response(self, t, q0, v0):
        """Analytic ``(q, v)`` of the unforced underdamped oscillator."""
        w = jnp.sqrt(self.k / self.m)
        zeta = self.c / (2.0 * jnp.sqrt(self.k * self.m))
        wd = w * jnp.sqrt(1.0 - zeta**2)
        a, b = q0, (v0 + zeta * w * q0) / wd
        e = jnp.exp(-zeta * w * t)
        q = e * (a * jnp.cos(wd * t) + b * jnp.sin(wd * t))
        v = -zeta * w * q + e * (-a * wd * jnp.sin(wd * t) + b * wd * jnp.cos(wd * t))
        return q, v


@pytree_dataclass
class DoubleIntegrator(Plant):
    """``q̈ = u / m``; with a held input the exact discretisation is
    ``A_d = [[1, T], [0, 1]]``, ``B_d = [T²/2, T]/m``."""

    name: ClassVar[str] = "double-integrator"
    description: ClassVar[str] = "q'' = u/m, exact zero-order-hold discretisation"
    state_signals: ClassVar = (Signal("q", "m", "position"), Signal("v", "m/s", "velocity"))
    input_signals: ClassVar = (Signal("u", "N", "force"),)
    output_signals: ClassVar = state_signals
    disturbance_signals: ClassVar = (Signal("F_d", "N", "disturbance force"),)
    m: jnp.ndarray = param(1.0, unit="kg", doc="mass", bounds=(1e-9, 1e9))

    def dynamics(self, t, x, u, d):
        return jnp.stack([x[1], (u[0] + d[0]) / self.m])


@pytree_dataclass
class UnstableFirstOrder(Plant):
    """``ẋ = a x + u`` with ``a > 0``: diverges exponentially without control."""

    name: ClassVar[str] = "unstable-first-order"
    description: ClassVar[str] = "x' = a x + u, unstable for a > 0 (run-status tests)"
    state_signals: ClassVar = (Signal("s", "-", "state"),)
    input_signals: ClassVar = (Signal("u", "-", "input"),)
    output_signals: ClassVar = state_signals
    a: jnp.ndarray = param(1.0, unit="1/s", doc="growth rate", bounds=(-1e6, 1e6))

    def dynamics(self, t, x, u, d):
        return self.a * x + u

    def initial_state(self):
        return jnp.ones(1)


@pytree_dataclass
class RigidBody12(Plant):
    """12-state rigid body with thrust and body torques (Bouabdallah-style Euler-angle model,
    rates identified with Euler-angle rates), used by the core benchmark.

    State ``(x, y, z, φ, θ, ψ, ẋ, ẏ, ż, φ̇, θ̇, ψ̇)``, inputs ``(U1 [N], τφ, τθ, τψ [N·m])``.
    """

    name: ClassVar[str] = "rigid-body-12"
    description: ClassVar[str] = "12-state rigid body, thrust + torques (benchmark plant)"
    state_signals: ClassVar = tuple(
        Signal(n, u)
        for n, u in [
            ("x", "m"),
            ("y", "m"),
            ("z", "m"),
            ("phi", "rad"),
            ("theta", "rad"),
            ("psi", "rad"),
            ("dx", "m/s"),
            ("dy", "m/s"),
            ("dz", "m/s"),
            ("dphi", "rad/s"),
            ("dtheta", "rad/s"),
            ("dpsi", "rad/s"),
        ]
    )
    input_signals: ClassVar = (
        Signal("U1", "N"),
        Signal("tau_phi", "N·m"),
        Signal("tau_theta", "N·m"),
        Signal("tau_psi", "N·m"),
    )
    output_signals: ClassVar = state_signals
    m: jnp.ndarray = param(2.0, unit="kg", doc="mass", bounds=(1e-6, 1e6))
    g: jnp.ndarray = param(9.81, unit="m/s^2", doc="gravity", bounds=(0.0, 100.0))
    Ixx: jnp.ndarray = param(7.5e-3, unit="kg·m^2", doc="roll inertia", bounds=(1e-9, 1e6))
    Iyy: jnp.ndarray = param(7.5e-3, unit="kg·m^2", doc="pitch inertia", bounds=(1e-9, 1e6))
    Izz: jnp.ndarray = param(1.3e-2, unit="kg·m^2", doc="yaw inertia", bounds=(1e-9, 1e6))

    def dynamics(self, t, x, u, d):
        phi, theta, psi = x[3], x[4], x[5]
        dphi, dtheta, dpsi = x[9], x[10], x[11]
        U1, tp, tt, ts = u[0], u[1], u[2], u[3]
        cphi, sphi, cth, sth, cps, sps = (
            jnp.cos(phi),
            jnp.sin(phi),
            jnp.cos(theta),
            jnp.sin(theta),
            jnp.cos(psi),
            jnp.sin(psi),
        )
        ax = (cphi * sth * cps + sphi * sps) * U1 / self.m
        ay = (cphi * sth * sps - sphi * cps) * U1 / self.m
        az = cphi * cth * U1 / self.m - self.g
        ddphi = (self.Iyy - self.Izz) / self.Ixx * dtheta * dpsi + tp / self.Ixx
        ddtheta = (self.Izz - self.Ixx) / self.Iyy * dphi * dpsi + tt / self.Iyy
        ddpsi = (self.Ixx - self.Iyy) / self.Izz * dphi * dtheta + ts / self.Izz
        return jnp.concatenate([x[6:12], jnp.stack([ax, ay, az, ddphi, ddtheta, ddpsi])])
