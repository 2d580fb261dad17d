"""Bouabdallah-style 6-DOF quadrotor with rotor speeds as the actuated quantity.

Equations: Bouabdallah & Siegwart (ICRA 2005, IROS 2007); the seed paper lost its equations,
so the standard form is used (see ``docs/quadrotor.md``, model section).

Frame: inertial ENU, z up. State
``(x, y, z, φ, θ, ψ, ẋ, ẏ, ż, φ̇, θ̇, ψ̇, Ω1, Ω2, Ω3, Ω4)``; body rates are identified with
Euler-angle rates (small-angle model of Bouabdallah 2005)::

    ẍ = (cφ sθ cψ + sφ sψ) U1/m + F_x/m
    ÿ = (cφ sθ sψ − sφ cψ) U1/m + F_y/m
    z̈ = −g + cφ cθ U1/m + F_z/m
    φ̈ = a1 θ̇ψ̇ + a2 θ̇ Ω_r + b1 U2 + τ_φ/Ixx
    θ̈ = a3 φ̇ψ̇ − a4 φ̇ Ω_r + b2 U3 + τ_θ/Iyy
    ψ̈ = a5 φ̇θ̇ + b3 U4 + τ_ψ/Izz

with a1 = (Iyy−Izz)/Ixx, a2 = Jr/Ixx, a3 = (Izz−Ixx)/Iyy, a4 = Jr/Iyy, a5 = (Ixx−Iyy)/Izz,
b1 = l/Ixx, b2 = l/Iyy, b3 = 1/Izz. Allocation (plus configuration; rotor 1 at +x, 2 at −y,
3 at −x, 4 at +y; rotors 1 and 3 spin about +z, 2 and 4 about −z)::

    U1 = b (Ω1² + Ω2² + Ω3² + Ω4²)      U2 = b (Ω4² − Ω2²)      U3 = b (Ω3² − Ω1²)
    U4 = d (Ω2² + Ω4² − Ω1² − Ω3²)      Ω_r = Ω2 + Ω4 − Ω1 − Ω3

The gyroscopic signs follow from −ω × h with rotor angular momentum h = −Jr Ω_r ẑ.
Motor lag: with ``tau_m > 0`` the rotor speeds are states, ``Ω̇_i = (Ω_cmd,i − Ω_i)/tau_m``;
with ``tau_m = 0`` (default) the rotor speed is the saturated command (the rotor states are
then constant and unused). There is no ground contact.
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from fuzzyflight.core.controller import Outputs
from fuzzyflight.core.params import param
from fuzzyflight.core.plant import Plant
from fuzzyflight.core.pytree import pytree_dataclass
from fuzzyflight.core.signals import Signal
from fuzzyflight.runtime.devices import computed_once
from fuzzyflight.runtime.fastmath import sincos

#: Allocation pattern: U = M(b, d) · Ω², rows U1..U4, columns rotors 1..4.
_SIGN_B = ((1.0, 1.0, 1.0, 1.0), (0.0, -1.0, 0.0, 1.0), (-1.0, 0.0, 1.0, 0.0))
_SIGN_D = (-1.0, 1.0, -1.0, 1.0)
#: Residual rotor speed Ω_r = Σ s_i Ω_i (gyroscopic term).
SPIN = (-1.0, 1.0, -1.0, 1.0)


def allocation(omega_sq: jnp.ndarray, b, d) -> jnp.ndarray:
    """``U = (U1, U2, U3, U4)`` from squared rotor speeds ``Ω²`` (shape ``(..., 4)``)."""
    w = jnp.asarray(omega_sq)
    w1, w2, w3, w4 = w[..., 0], w[..., 1], w[..., 2], w[..., 3]
    return jnp.stack([b * (w1 + w2 + w3 + w4), b * (w4 - w2), b * (w3 - w1), d * (w2 + w4 - w1 - w3)], axis=-1)


def inverse_allocation(U: jnp.ndarray, b, d) -> jnp.ndarray:
    """Squared rotor speeds ``Ω²`` (unclipped, may be negative) that produce ``U`` exactly."""
    U = jnp.asarray(U)
    U1, U2, U3, U4 = U[..., 0], U[..., 1], U[..., 2], U[..., 3]
    t, r, p, y = U1 / (4.0 * b), U2 / (2.0 * b), U3 / (2.0 * b), U4 / (4.0 * d)
    return jnp.stack([t - p - y, t - r + y, t + p - y, t + r + y], axis=-1)


def rotor_speeds(U: jnp.ndarray, b, d, omega_min, omega_max) -> jnp.ndarray:
    """Rotor speed commands for ``U``: inverse allocation, Ω² clipped to [Ω_min², Ω_max²], √."""
    w2 = jnp.clip(inverse_allocation(U, b, d), omega_min**2, omega_max**2)
    return jnp.sqrt(w2)


def residual_speed(omega: jnp.ndarray) -> jnp.ndarray:
    """Ω_r = Ω2 + Ω4 − Ω1 − Ω3."""
    return omega[..., 1] + omega[..., 3] - omega[..., 0] - omega[..., 2]


_STATES = [
    ("x", "m", "position east"),
    ("y", "m", "position north"),
    ("z", "m", "altitude (up)"),
    ("phi", "rad", "roll"),
    ("theta", "rad", "pitch"),
    ("psi", "rad", "yaw"),
    ("dx", "m/s", ""),
    ("dy", "m/s", ""),
    ("dz", "m/s", ""),
    ("dphi", "rad/s", "roll rate"),
    ("dtheta", "rad/s", "pitch rate"),
    ("dpsi", "rad/s", "yaw rate"),
]


@pytree_dataclass
class Quadrotor6DOF(Plant):
    """Bouabdallah 6-DOF quadrotor, rotor speeds as inputs (see the module docstring)."""

    name: ClassVar[str] = "quadrotor-6dof"
    description: ClassVar[str] = "Bouabdallah 6-DOF quadrotor, inputs = rotor speeds Ω1..Ω4 (seed 000)"
    state_signals: ClassVar = tuple(Signal(n, u, d) for n, u, d in _STATES) + tuple(
        Signal(f"Omega{i}", "rad/s", f"rotor {i} speed state (used when tau_m > 0)") for i in range(1, 5)
    )
    input_signals: ClassVar = tuple(Signal(f"Omega{i}", "rad/s", f"rotor {i} speed") for i in range(1, 5))
    output_signals: ClassVar = tuple(Signal(n, u, d) for n, u, d in _STATES)
    disturbance_signals: ClassVar = (
        Signal("F_x", "N", "external force x"),
        Signal("F_y", "N", "external force y"),
        Signal("F_z", "N", "external force z"),
        Signal("tau_phi", "N·m", "external roll torque"),
        Signal("tau_theta", "N·m", "external pitch torque"),
        Signal("tau_psi", "N·m", "external yaw torque"),
    )
    presets: ClassVar = {
        # Seed table read literally: b = 3.13e-4 (thrust), d = 7.5e-6 (drag); hover 125 rad/s at 2 kg.
        "literal": {"b": 3.13e-4, "d": 7.5e-6, "omega_max": 250.0},
        # Bouabdallah OS4 factors (the seed's mantissas); hover 396 rad/s at 2 kg, 560 at 4 kg.
        "bouabdallah": {"b": 3.13e-5, "d": 7.5e-7, "omega_max": 800.0},
    }
    default_preset: ClassVar = "bouabdallah"

    m: jnp.ndarray = param(2.0, unit="kg", doc="total mass (payload as a point mass at the CoG)", bounds=(1e-3, 1e3))
    g: jnp.ndarray = param(9.81, unit="m/s^2", doc="gravity", bounds=(0.0, 100.0))
    l: jnp.ndarray = param(0.23, unit="m", doc="arm length (centre to rotor axis)", bounds=(1e-3, 10.0))
    Ixx: jnp.ndarray = param(7.5e-3, unit="kg·m^2", doc="roll inertia", bounds=(1e-7, 1e3))
    Iyy: jnp.ndarray = param(7.5e-3, unit="kg·m^2", doc="pitch inertia", bounds=(1e-7, 1e3))
    Izz: jnp.ndarray = param(1.3e-2, unit="kg·m^2", doc="yaw inertia", bounds=(1e-7, 1e3))
    b: jnp.ndarray = param(3.13e-5, unit="N·s^2", doc="thrust factor (F_i = b Ω_i²)", bounds=(1e-12, 1.0))
    d: jnp.ndarray = param(7.5e-7, unit="N·m·s^2", doc="drag factor (Q_i = d Ω_i²)", bounds=(1e-14, 1.0))
    Jr: jnp.ndarray = param(6e-5, unit="kg·m^2", doc="rotor inertia (gyroscopic term)", bounds=(0.0, 1.0))
    tau_m: jnp.ndarray = param(0.0, unit="s", doc="motor time constant (0: no lag)", bounds=(0.0, 10.0))
    omega_min: jnp.ndarray = param(0.0, unit="rad/s", doc="lowest rotor speed", bounds=(0.0, 1e5), at_most="omega_max")
    omega_max: jnp.ndarray = param(800.0, unit="rad/s", doc="highest rotor speed", bounds=(1e-3, 1e5))

    # -- derived quantities --------------------------------------------------------------
    def hover_speed(self, m=None) -> jnp.ndarray:
        """Trim rotor speed Ω_h = √(m g / (4 b)) (each rotor)."""
        m = self.m if m is None else m
        return jnp.sqrt(m * self.g / (4.0 * self.b))

    def coefficients(self) -> dict[str, jnp.ndarray]:
        """a1..a5, b1..b3 of the Bouabdallah model."""
        return dict(
            a1=(self.Iyy - self.Izz) / self.Ixx,
            a2=self.Jr / self.Ixx,
            a3=(self.Izz - self.Ixx) / self.Iyy,
            a4=self.Jr / self.Iyy,
            a5=(self.Ixx - self.Iyy) / self.Izz,
            b1=self.l / self.Ixx,
            b2=self.l / self.Iyy,
            b3=1.0 / self.Izz,
        )

    def rotor_speeds(self, U) -> jnp.ndarray:
        """Saturated rotor speed commands producing ``U`` (when inside the limits)."""
        return rotor_speeds(U, self.b, self.d, self.omega_min, self.omega_max)

    # -- contract ------------------------------------------------------------------------
    def saturate(self, u):
        return jnp.clip(u, self.omega_min, self.omega_max)

    def output(self, x):
        return x[:12]

    def initial_state(self):
        return jnp.zeros(16).at[12:].set(self.hover_speed())

    def effective_rotor_speeds(self, x, u):
        """Rotor speeds that generate forces: the rotor states with motor lag, else the input."""
        return jnp.where(self.tau_m > 0, x[12:16], u)

    def dynamics(self, t, x, u, d):
        dphi, dtheta, dpsi = x[9], x[10], x[11]
        om = self.effective_rotor_speeds(x, u)
        w = om * om
        U1 = self.b * (w[0] + w[1] + w[2] + w[3])  # allocation(), written out (one pass, no stack)
        U2 = self.b * (w[3] - w[1])
        U3 = self.b * (w[2] - w[0])
        U4 = self.d * (w[1] + w[3] - w[0] - w[2])
        om_r = residual_speed(om)
        c = self.coefficients()
        # once per stage, not once per component of ẋ that uses them (see computed_once); the
        # sines and cosines of (φ, θ, ψ) in one vectorised kernel (see sincos)
        U1, U2, U3, U4, om_r, (sin, cos) = computed_once((U1, U2, U3, U4, om_r, sincos(x[3:6])), t)
        sphi, sth, sps = sin[0], sin[1], sin[2]
        cphi, cth, cps = cos[0], cos[1], cos[2]
        ax = ((cphi * sth * cps + sphi * sps) * U1 + d[0]) / self.m
        ay = ((cphi * sth * sps - sphi * cps) * U1 + d[1]) / self.m
        az = (cphi * cth * U1 + d[2]) / self.m - self.g
        ddphi = c["a1"] * dtheta * dpsi + c["a2"] * dtheta * om_r + c["b1"] * U2 + d[3] / self.Ixx
        ddtheta = c["a3"] * dphi * dpsi - c["a4"] * dphi * om_r + c["b2"] * U3 + d[4] / self.Iyy
        ddpsi = c["a5"] * dphi * dtheta + c["b3"] * U4 + d[5] / self.Izz
        tau = jnp.maximum(self.tau_m, 1e-12)
        dom = jnp.where(self.tau_m > 0, (u - x[12:16]) / tau, 0.0)
        return jnp.concatenate([x[6:12], jnp.stack([ax, ay, az, ddphi, ddtheta, ddpsi]), dom])


#: The measurement ``y`` of the 6-DOF quadrotor by name (every position controller reads it so).
OUTPUTS = Outputs.of(Quadrotor6DOF)


def measured(y) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """Position ``(x, y, z)``, attitude ``(φ, θ, ψ)``, velocity and Euler rates of the measurement
    ``y``, read by name (each (3,); the same slices as by position)."""
    return (
        OUTPUTS.vector(y, "x", "y", "z"),
        OUTPUTS.vector(y, "phi", "theta", "psi"),
        OUTPUTS.vector(y, "dx", "dy", "dz"),
        OUTPUTS.vector(y, "dphi", "dtheta", "dpsi"),
    )
