"""Seed 001 plant: quadrotor attitude with body torques as inputs (PX4 Iris parameters).

State ``x = [φ, θ, ψ, p, q, r]`` (rad, rad/s), input ``u = [τ_φ, τ_θ, τ_ψ]`` (N·m), output
``y = [φ, θ, ψ]``. Euler kinematics and rigid-body rate dynamics (seed 001, eqs. of the
attitude model; standard form, e.g. Beard & McLain 2012, ch. 3)::

    [φ̇, θ̇, ψ̇]ᵀ = E(φ, θ) [p, q, r]ᵀ,
    E = [[1, sφ tθ, cφ tθ], [0, cφ, −sφ], [0, sφ/cθ, cφ/cθ]]
    ṗ = ((Jyy − Jzz) q r + τ_φ + d_φ) / Jxx
    q̇ = ((Jzz − Jxx) p r + τ_θ + d_θ) / Jyy
    ṙ = ((Jxx − Jyy) p q + τ_ψ + d_ψ) / Jzz

The disturbance enters in one of the readings of the seed's ẋ = f(x, u) + d
(docs/attitude.md): ``d_φ, d_θ, d_ψ`` a torque (N·m) added to τ, or ``d_φ̇ … d_r`` added
to the components of ẋ themselves (rad/s on the angles, rad/s² on the rates). Torque limits follow
from the motor range [ω_min, ω_max] of an X airframe with two rotors at ω_max and two at
ω_min: ``τ_φ,max = τ_θ,max = √2 l k_T (ω_max² − ω_min²)``,
``τ_ψ,max = 2 k_D (ω_max² − ω_min²)`` (1.182 and 0.131 N·m with Table 2's values).
"""

from __future__ import annotations

from typing import ClassVar

import jax
import jax.numpy as jnp

from ...core.integrators import rk4_step
from ...core.params import param
from ...core.plant import Plant
from ...core.pytree import pytree_dataclass
from ...core.signals import Signal

_STATES = (
    Signal("phi", "rad", "roll"),
    Signal("theta", "rad", "pitch"),
    Signal("psi", "rad", "yaw"),
    Signal("p", "rad/s", "body roll rate"),
    Signal("q", "rad/s", "body pitch rate"),
    Signal("r", "rad/s", "body yaw rate"),
)


def euler_rate_matrix(phi, theta):
    """E(φ, θ) with [φ̇, θ̇, ψ̇]ᵀ = E [p, q, r]ᵀ (ZYX Euler angles)."""
    s, c, t = jnp.sin(phi), jnp.cos(phi), jnp.tan(theta)
    ct = jnp.cos(theta)
    return jnp.array([[1.0, s * t, c * t], [0.0, c, -s], [0.0, s / ct, c / ct]])


def attitude_rhs(x, tau, J):
    """ẋ of the attitude model for total body torque ``tau`` (N·m) and inertias ``J`` (3,).

    Written per component (E(φ, θ)ω and ω × Jω expanded), not as a matrix product and a
    cross product: the whole right-hand side is then elementwise, so XLA fuses an RK4
    stage into one kernel (a ``dot`` on a 3×3 matrix is a kernel of its own)."""
    phi, theta = x[..., 0], x[..., 1]
    p, q, r = x[..., 3], x[..., 4], x[..., 5]
    s, c, t, ct = jnp.sin(phi), jnp.cos(phi), jnp.tan(theta), jnp.cos(theta)
    Jx, Jy, Jz = J[0], J[1], J[2]
    return jnp.stack(
        [
            p + s * t * q + c * t * r,
            c * q - s * r,
            s / ct * q + c / ct * r,
            (tau[..., 0] - (q * (Jz * r) - r * (Jy * q))) / Jx,
            (tau[..., 1] - (r * (Jx * p) - p * (Jz * r))) / Jy,
            (tau[..., 2] - (p * (Jy * q) - q * (Jx * p))) / Jz,
        ],
        axis=-1,
    )


def rk4_flow(x, tau, J, ts, n_sub: int = 4):
    """State after ``ts`` seconds with ``tau`` held (RK4, ``n_sub`` sub-steps, one
    ``fori_loop`` body: the graph holds one RK4 stage set, not ``n_sub``)."""
    h = ts / n_sub

    def f(_, x):
        return attitude_rhs(x, tau, J)

    return jax.lax.fori_loop(0, n_sub, lambda _, x: rk4_step(f, 0.0, x, h), x)


@pytree_dataclass
class QuadrotorAttitude(Plant):
    """Quadrotor attitude, body torques in (seed 001; see the module docstring)."""

    name: ClassVar[str] = "quadrotor-attitude"
    description: ClassVar[str] = "quadrotor attitude (Euler kinematics + rigid-body rates), torques in N·m (seed 001)"
    state_signals: ClassVar = _STATES
    input_signals: ClassVar = (
        Signal("tau_phi", "N·m", "roll torque"),
        Signal("tau_theta", "N·m", "pitch torque"),
        Signal("tau_psi", "N·m", "yaw torque"),
    )
    output_signals: ClassVar = _STATES[:3]
    disturbance_signals: ClassVar = (
        Signal("d_phi", "N·m", "roll disturbance torque"),
        Signal("d_theta", "N·m", "pitch disturbance torque"),
        Signal("d_psi", "N·m", "yaw disturbance torque"),
        Signal("d_phi_dot", "rad/s", "additive term on φ̇ (angle component of ẋ)"),
        Signal("d_theta_dot", "rad/s", "additive term on θ̇ (angle component of ẋ)"),
        Signal("d_psi_dot", "rad/s", "additive term on ψ̇ (angle component of ẋ)"),
        Signal("d_p", "rad/s^2", "additive term on ṗ (rate component of ẋ)"),
        Signal("d_q", "rad/s^2", "additive term on q̇ (rate component of ẋ)"),
        Signal("d_r", "rad/s^2", "additive term on ṙ (rate component of ẋ)"),
    )
    presets: ClassVar = {"iris": {}}
    default_preset: ClassVar = "iris"

    Jxx: jnp.ndarray = param(0.029, unit="kg·m^2", doc="roll inertia (Table 2; PX4 Iris 0.029125)", bounds=(1e-6, 10.0))
    Jyy: jnp.ndarray = param(0.029, unit="kg·m^2", doc="pitch inertia (Table 2)", bounds=(1e-6, 10.0))
    Jzz: jnp.ndarray = param(0.055, unit="kg·m^2", doc="yaw inertia (Table 2; PX4 Iris 0.055225)", bounds=(1e-6, 10.0))
    m: jnp.ndarray = param(1.545, unit="kg", doc="mass (Table 2; sets the hover speed only)", bounds=(1e-3, 100.0))
    l: jnp.ndarray = param(0.255, unit="m", doc="arm length, centre to rotor (Table 2)", bounds=(1e-3, 10.0))
    kT: jnp.ndarray = param(5.84e-6, unit="N·s^2", doc="thrust coefficient (Table 2)", bounds=(1e-12, 1.0))
    kD: jnp.ndarray = param(1.168e-7, unit="N·m·s^2", doc="drag-torque coefficient (Table 2)", bounds=(1e-14, 1.0))
    omega_min: jnp.ndarray = param(
        805.0,
        unit="rad/s",
        doc="lowest rotor speed (Table 2, read as [805, 1100])",
        bounds=(0.0, 1e5),
        at_most="omega_max",
    )
    omega_max: jnp.ndarray = param(
        1100.0, unit="rad/s", doc="highest rotor speed (Table 2; Iris maxRotVelocity)", bounds=(1.0, 1e5)
    )

    @property
    def J(self) -> jnp.ndarray:
        return jnp.stack([self.Jxx, self.Jyy, self.Jzz])

    def torque_limits(self) -> jnp.ndarray:
        """(τ_φ,max, τ_θ,max, τ_ψ,max) [N·m] from the motor range (module docstring)."""
        dw2 = self.omega_max**2 - self.omega_min**2
        t_rp = jnp.sqrt(2.0) * self.l * self.kT * dw2
        return jnp.stack([t_rp, t_rp, 2.0 * self.kD * dw2])

    def saturate(self, u):
        lim = self.torque_limits()
        return jnp.clip(u, -lim, lim)

    def output(self, x):
        return x[:3]

    def dynamics(self, t, x, u, d):
        """ẋ = f(x, u + d_τ) + d_x: ``d[:3]`` a torque (N·m), ``d[3:]`` added to ẋ itself."""
        return attitude_rhs(x, u + d[..., :3], self.J) + d[..., 3:]
