"""Benchmark baselines on the seed-000 quadrotor: ``pid``, ``lqr``, ``lqt``, ``geometric``, ``mrac``,
``backstepping``, ``adrc``, ``fuzzy-pd`` (equations and sources: ``docs/benchmark.md``).

Every baseline reads the same measurement (the 12 outputs) and reference (x, y, z, ψ and their
derivatives) as the seed's controllers and returns rotor-speed commands through the same
allocation (:func:`._model.rotor_speeds`). Two skeletons:

* :class:`Baseline`: a full-state law ``U = (U1, U2, U3, U4)`` (``lqr``, ``lqt``, ``geometric``);
* :class:`Cascaded`: a position law (desired accelerations ``a`` [m/s²] and the mass it assumes)
  → thrust ``U1 = m (g + a_z)/(cφ cθ)`` and the inverse-sine roll/pitch references of the seed's
  outer loop (:func:`._outer.attitude_references`) → the seed's command filter → an attitude law
  (desired angular accelerations) → the seed's coupling-cancelling torques
  (:func:`._inner.attitude_torques`). ``pid``, ``mrac``, ``backstepping``, ``adrc``, ``fuzzy-pd``.

Default gains follow one design rule (:class:`Bandwidths`): every linear(ised) position loop is
placed at the bandwidth ``w_pos`` and every attitude loop at ``w_att = 5 w_pos``; ``lqr``/``lqt``
use Bryson's rule instead. Controllers are built from the nominal plant only.
"""

from __future__ import annotations

import abc
import dataclasses
import functools
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg

from fuzzyflight.core.params import param
from fuzzyflight.core.pytree import pytree_dataclass
from fuzzyflight.core.signals import Signal

from . import _inner as inner
from ._controllers import REFERENCES, QuadBase, QuadrotorController
from ._model import OUTPUTS, inverse_allocation, measured, residual_speed, rotor_speeds
from ._outer import attitude_references

TELEMETRY = tuple(
    sorted(
        (
            Signal("U1", "N", "commanded total thrust"),
            Signal("U2", "N", "commanded roll input (torque / l)"),
            Signal("U3", "N", "commanded pitch input (torque / l)"),
            Signal("U4", "N·m", "commanded yaw torque"),
            Signal("e_z", "m", "altitude error z_d − z"),
            Signal("m_hat", "kg", "mass the controller assumes (estimate, or nominal)"),
        ),
        key=lambda s: s.name,
    )
)

_POS = dict(bounds=(1e-3, 1e3), tunable=True, scale="log")


@dataclasses.dataclass(frozen=True)
class Bandwidths:
    """The design rule shared by the pole-placement baselines: position loops at ``w_pos``,
    attitude loops at ``w_att`` (a 5:1 time-scale separation of the cascade)."""

    w_pos: jnp.ndarray = param(
        3.0, unit="rad/s", doc="position-loop bandwidth (closed-loop pole magnitude)", tune_bounds=(0.3, 10.0), **_POS
    )
    w_att: jnp.ndarray = param(
        15.0, unit="rad/s", doc="attitude-loop bandwidth (5 × w_pos)", tune_bounds=(2.0, 60.0), **_POS
    )


@dataclasses.dataclass(frozen=True)
class TiltLimit:
    """Roll/pitch reference limit of the cascaded baselines (as the seed's outer loop)."""

    phi_max: jnp.ndarray = param(0.5236, unit="rad", doc="roll/pitch reference limit (30°)", bounds=(0.01, 1.5))


@pytree_dataclass
class BaselineState:
    """State of every baseline: the law's own state and the last rotor command [rad/s] (4,)."""

    law: Any
    omega: jnp.ndarray


def _stack3(r, fmt):
    return jnp.stack([r[fmt.format(a)] for a in ("x", "y", "z")])


class Baseline(QuadrotorController):
    """A full-state law for ``U``; the rotor speeds come from the seed's allocation.

    Subclasses fill :meth:`law_init` and :meth:`wrench` and compose :class:`._controllers.QuadBase`
    (nominal model, control period) with their gain mixins.
    """

    telemetry_signals: ClassVar = TELEMETRY

    def init(self, y0, r0) -> BaselineState:
        return BaselineState(law=self.law_init(y0, r0), omega=self.hover_omega(y0))

    @abc.abstractmethod
    def law_init(self, y0, r0) -> Any:
        """Initial state of the law (a pytree; ``()`` for none)."""

    @abc.abstractmethod
    def wrench(self, state, y, r, om_r):
        """``(next state, U (4,) [N, N, N, N·m], mass assumed [kg])`` from the measurement ``y`` (12,),
        the reference ``r`` and the residual rotor speed Ω_r [rad/s] of the last command."""

    def step(self, state: BaselineState, t, y, r, key):
        p = self.nominal
        law, U, m_used = self.wrench(state.law, y, r, residual_speed(state.omega))
        omega = rotor_speeds(U, p.b, p.d, p.omega_min, p.omega_max)
        tel = dict(U1=U[0], U2=U[1], U3=U[2], U4=U[3], e_z=r["z"] - OUTPUTS(y, "z"), m_hat=m_used + 0.0 * U[0])
        return BaselineState(law=law, omega=omega), omega, tel


@pytree_dataclass
class CascadeState:
    """Position-law state, attitude-law state, roll/pitch command filter (2, 2)."""

    pos: Any
    att: Any
    filt: jnp.ndarray


class Cascaded(Baseline):
    """Position law → thrust and tilt references → command filter → attitude law (module docstring).

    Hooks: :meth:`position_init`, :meth:`position_law`, :meth:`attitude_init`, :meth:`attitude_law`.
    Errors are ``e = reference − measured`` (arrays over x, y, z or φ, θ, ψ).
    """

    def law_init(self, y0, r0):
        return CascadeState(pos=self.position_init(y0), att=self.attitude_init(y0), filt=jnp.zeros((2, 2)))

    @abc.abstractmethod
    def position_init(self, y0) -> Any:
        """Initial state of the position law."""

    @abc.abstractmethod
    def position_law(self, state, e, de, acc_ref, pos, vel, tilt):
        """``(next state, a (3,) desired acceleration [m/s²], mass assumed [kg])``; ``tilt`` = cφ cθ."""

    @abc.abstractmethod
    def attitude_init(self, y0) -> Any:
        """Initial state of the attitude law."""

    @abc.abstractmethod
    def attitude_law(self, state, e, de, acc_ref, ang, rates):
        """``(next state, v (3,) desired angular accelerations [rad/s²])``."""

    def wrench(self, s: CascadeState, y, r, om_r):
        p = self.nominal
        pos, ang, vel, rates = measured(y)
        tilt = inner.thrust_tilt(ang[0], ang[1])
        e, de = _stack3(r, "{}") - pos, _stack3(r, "d{}") - vel
        pos_s, a, m = self.position_law(s.pos, e, de, _stack3(r, "d2{}"), pos, vel, tilt)
        U1 = jnp.maximum(m * (p.g + a[2]) / tilt, 0.0)
        phi_d, theta_d = attitude_references(a[0], a[1], U1, m, r["psi"], self.phi_max)
        filt, (pf, vf, af) = inner.filter_step(s.filt, jnp.stack([phi_d, theta_d]), self.wn_ref, self.dt)
        target = jnp.stack([pf[0], pf[1], r["psi"]])
        e_a = target - ang
        de_a = jnp.stack([vf[0], vf[1], r["dpsi"]]) - rates
        att_s, v = self.attitude_law(s.att, e_a, de_a, jnp.stack([af[0], af[1], r["d2psi"]]), ang, rates)
        U2, U3, U4 = inner.attitude_torques(v, rates, om_r, p.coefficients())
        return CascadeState(pos=pos_s, att=att_s, filt=filt), jnp.stack([U1, U2, U3, U4]), m


# -- cascaded PID ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class PIDLimits:
    """Anti-windup clamps of the PID integrators."""

    i_pos: jnp.ndarray = param(1.0, unit="m·s", doc="clamp of each position-error integral", bounds=(0.0, 1e3))
    i_att: jnp.ndarray = param(0.1, unit="rad·s", doc="clamp of each attitude-error integral", bounds=(0.0, 1e3))


def pid_triple_pole(w, e, de, ie, acc_ref):
    """PID with reference feedforward placing the three poles of a double integrator at −w:
    ``a = r̈ + 3w ė + 3w² e + w³ ∫e`` (characteristic polynomial (s + w)³)."""
    return acc_ref + 3.0 * w * de + 3.0 * w * w * e + w**3 * ie


@pytree_dataclass
class PID(Cascaded, QuadBase, Bandwidths, TiltLimit, PIDLimits):
    """Cascaded PID: position PID → tilt references → attitude PID (:func:`pid_triple_pole`, both loops)."""

    name: ClassVar = "pid"
    description: ClassVar = "cascaded PID (position and attitude), triple poles at −w_pos and −w_att"

    def position_init(self, y0):
        return jnp.zeros(3) + 0.0 * y0[0]

    def position_law(self, ie, e, de, acc, pos, vel, tilt):
        ie = jnp.clip(ie + self.dt * e, -self.i_pos, self.i_pos)
        return ie, pid_triple_pole(self.w_pos, e, de, ie, acc), self.nominal.m

    def attitude_init(self, y0):
        return jnp.zeros(3) + 0.0 * y0[0]

    def attitude_law(self, ie, e, de, acc, ang, rates):
        ie = jnp.clip(ie + self.dt * e, -self.i_att, self.i_att)
        return ie, pid_triple_pole(self.w_att, e, de, ie, acc)


# -- LQR / LQT about hover ------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class BrysonWeights:
    """Bryson's rule: ``Q = diag(1/x_max²)``, ``R = diag(1/u_max²)`` (largest acceptable values)."""

    x_pos: jnp.ndarray = param(0.1, unit="m", doc="largest acceptable position error", **_POS)
    x_ang: jnp.ndarray = param(0.2, unit="rad", doc="largest acceptable roll/pitch/yaw", **_POS)
    x_vel: jnp.ndarray = param(0.5, unit="m/s", doc="largest acceptable velocity error", **_POS)
    x_rate: jnp.ndarray = param(2.0, unit="rad/s", doc="largest acceptable angular rate", **_POS)
    u_thrust: jnp.ndarray = param(10.0, unit="N", doc="largest acceptable thrust deviation from hover", **_POS)
    u_tilt: jnp.ndarray = param(2.0, unit="N", doc="largest acceptable roll/pitch input U2, U3 (torque / l)", **_POS)
    u_yaw: jnp.ndarray = param(0.1, unit="N·m", doc="largest acceptable yaw torque U4", **_POS)


def hover_linearisation(plant):
    """``(A (12, 12), B (12, 4), U_h (4,))`` of the plant's 12 rigid-body states about hover at the
    origin (ψ = 0), inputs ``U = (U1, U2, U3, U4)``, by forward-mode differentiation of its dynamics
    (rotor speeds ``Ω = √(M⁻¹ U)``, no motor lag)."""
    A, B, Uh = _jacobians(plant)
    return np.asarray(A), np.asarray(B), np.asarray(Uh)


@jax.jit
def _jacobians(plant):
    Uh = jnp.stack([plant.m * plant.g, 0.0, 0.0, 0.0])
    om_h = plant.hover_speed()

    def f(x, U):
        x16 = jnp.concatenate([x, jnp.full(4, om_h)])
        om = jnp.sqrt(inverse_allocation(U, plant.b, plant.d))
        return plant.dynamics(0.0, x16, om, jnp.zeros(6))[:12]

    x0 = jnp.zeros(12)
    return jax.jacfwd(f, 0)(x0, Uh), jax.jacfwd(f, 1)(x0, Uh), Uh


def lqr_gain(A, B, Q, R):
    """``K = R⁻¹ Bᵀ P`` with ``P`` the stabilising solution of the continuous algebraic Riccati
    equation ``AᵀP + PA − PBR⁻¹BᵀP + Q = 0`` (:func:`scipy.linalg.solve_continuous_are`)."""
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P)


@dataclasses.dataclass(frozen=True)
class HoverDesign:
    """What :meth:`HoverLQ._design` derives from the nominal plant and the weights (not gains)."""

    K: jnp.ndarray = None  # (4, 12) LQR gain
    U_h: jnp.ndarray = None  # (4,) hover input [N, N, N, N·m]
    lin: jnp.ndarray = None  # (6,) ∂ẍ/∂θ, ∂ÿ/∂φ [m/s²], ∂z̈/∂U1 [1/kg], ∂φ̈/∂U2, ∂θ̈/∂U3 [1/(kg·m)], ∂ψ̈/∂U4 [1/(kg·m²)]


class HoverLQ(Baseline):
    """LQ state feedback about hover, ``U = U_h + u_r − K (x − x_r)``; subclasses give the
    reference state and input ``(x_r (12,), u_r (4,))`` (:meth:`reference_state`)."""

    @classmethod
    def _design(cls, plant, g) -> dict:
        A, B, Uh = hover_linearisation(plant)
        xm = [g["x_pos"]] * 3 + [g["x_ang"]] * 3 + [g["x_vel"]] * 3 + [g["x_rate"]] * 3
        um = [g["u_thrust"], g["u_tilt"], g["u_tilt"], g["u_yaw"]]
        Q = np.diag(1.0 / np.asarray([float(v) for v in xm]) ** 2)
        R = np.diag(1.0 / np.asarray([float(v) for v in um]) ** 2)
        return dict(
            K=jnp.asarray(lqr_gain(A, B, Q, R)),
            U_h=jnp.asarray(Uh),
            lin=jnp.asarray([A[6, 4], A[7, 3], B[8, 0], B[9, 1], B[10, 2], B[11, 3]]),
        )

    def with_gains(self, **gains):
        new = super().with_gains(**gains)
        names = [f.name for f in dataclasses.fields(BrysonWeights)]
        return dataclasses.replace(new, **self._design(self.nominal, {n: getattr(new, n) for n in names}))

    def law_init(self, y0, r0):
        return ()

    @abc.abstractmethod
    def reference_state(self, r):
        """``(x_r (12,), u_r (4,))``: the reference state and the input added to ``U_h``."""

    def wrench(self, state, y, r, om_r):
        x_r, u_r = self.reference_state(r)
        U = self.U_h + u_r - self.K @ (y - x_r)
        return state, U, self.nominal.m


def _zero(r):
    return 0.0 * r["x"]


@pytree_dataclass
class LQR(HoverLQ, QuadBase, BrysonWeights, HoverDesign):
    """LQR about hover regulating the error to the reference position, velocity and yaw (ψ, ψ̇);
    the reference attitude and the feedforward input are zero."""

    name: ClassVar = "lqr"
    description: ClassVar = "LQR about hover (CARE of the linearised model, Bryson weights), no feedforward"

    def reference_state(self, r):
        z = _zero(r)
        x_r = jnp.stack([r["x"], r["y"], r["z"], z, z, r["psi"], r["dx"], r["dy"], r["dz"], z, z, r["dpsi"]])
        return x_r, jnp.zeros(4) + z


@pytree_dataclass
class LQT(HoverLQ, QuadBase, BrysonWeights, HoverDesign):
    """LQ tracking: the LQR gain with the reference state and input of the linearised model
    (command-generator tracker): θ_r = ẍ_d/g, φ_r = −ÿ_d/g, their rates from the third derivatives,
    and ``u_r`` from ż̈_d, the fourth derivatives and ψ̈_d, so that ẋ_r = A x_r + B u_r exactly."""

    name: ClassVar = "lqt"
    description: ClassVar = "LQ tracking about hover: LQR gain + exact linear-model reference state and input"
    reference_signals: ClassVar = REFERENCES + ("d3x", "d4x", "d3y", "d4y")

    def reference_state(self, r):
        gx, gy, bz, bphi, btheta, bpsi = (self.lin[i] for i in range(6))
        th, ph = r["d2x"] / gx, r["d2y"] / gy
        x_r = jnp.stack(
            [
                r["x"],
                r["y"],
                r["z"],
                ph,
                th,
                r["psi"],
                r["dx"],
                r["dy"],
                r["dz"],
                r["d3y"] / gy,
                r["d3x"] / gx,
                r["dpsi"],
            ]
        )
        u_r = jnp.stack([r["d2z"] / bz, r["d4y"] / gy / bphi, r["d4x"] / gx / btheta, r["d2psi"] / bpsi])
        return x_r, u_r


# -- geometric tracking on SE(3) ------------------------------------------------------------------
def rotation_zyx(ang):
    """``R = R_z(ψ) R_y(θ) R_x(φ)``: body to inertial (the plant's thrust direction is ``R e3``)."""
    (sp, st, ss), (cp, ct, cs) = jnp.sin(ang), jnp.cos(ang)
    return jnp.array(
        [
            [ct * cs, sp * st * cs - cp * ss, cp * st * cs + sp * ss],
            [ct * ss, sp * st * ss + cp * cs, cp * st * ss - sp * cs],
            [-st, sp * ct, cp * ct],
        ]
    )


def _unit(v):
    return v / jnp.sqrt(jnp.sum(v * v) + 1e-300)


def _vee(S):
    return jnp.stack([S[2, 1], S[0, 2], S[1, 0]])


@pytree_dataclass
class Geometric(Baseline, QuadBase, Bandwidths):
    """Geometric tracking controller on SE(3) (Lee, Leok & McClamroch 2010), in ENU (z up)::

        f_vec = m (ẍ_d + g e3) + k_x (x_d − x) + k_v (ẋ_d − ẋ),   f = f_vec · R e3
        b3d = f_vec/|f_vec|,  b2d = b3d × b1c/|b3d × b1c|,  b1c = (cos ψ_d, sin ψ_d, 0),  R_d = [b2d × b3d, b2d, b3d]
        e_R = ½ (R_dᵀR − RᵀR_d)^∨,  e_Ω = Ω,  M = −k_R e_R − k_Ω e_Ω + Ω × JΩ

    with Ω_d = Ω̇_d = 0 and the plant's Euler rates as body rates. Gains by the design rule:
    k_x = m w_pos², k_v = 2 m w_pos, k_R = J w_att², k_Ω = 2 J w_att (per axis).
    """

    name: ClassVar = "geometric"
    description: ClassVar = "geometric SE(3) tracking (Lee, Leok, McClamroch 2010; RotorPy's SE3Control)"

    def law_init(self, y0, r0):
        return ()

    def wrench(self, state, y, r, om_r):
        p = self.nominal
        pos, ang, vel, rates = measured(y)
        m = p.m
        e3 = jnp.array([0.0, 0.0, 1.0])
        f_vec = (
            m * (_stack3(r, "d2{}") + p.g * e3)
            + m * self.w_pos**2 * (_stack3(r, "{}") - pos)
            + 2.0 * m * self.w_pos * (_stack3(r, "d{}") - vel)
        )
        R = rotation_zyx(ang)
        f = jnp.maximum(f_vec @ R[:, 2], 0.0)
        b3 = _unit(f_vec)
        b1c = jnp.stack([jnp.cos(r["psi"]), jnp.sin(r["psi"]), 0.0 * r["psi"]])
        b2 = _unit(jnp.cross(b3, b1c))
        Rd = jnp.stack([jnp.cross(b2, b3), b2, b3], axis=1)
        e_R = 0.5 * _vee(Rd.T @ R - R.T @ Rd)
        J = jnp.stack([p.Ixx, p.Iyy, p.Izz])
        M = -J * self.w_att**2 * e_R - 2.0 * J * self.w_att * rates + jnp.cross(rates, J * rates)
        return state, jnp.stack([f, M[0] / p.l, M[1] / p.l, M[2]]), m


# -- MRAC of the translational channels ----------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class MRACGains:
    """Adaptation rates and projection bounds of :class:`MRAC`."""

    gamma_k: jnp.ndarray = param(0.5, unit="s/m", doc="adaptation rate of the input-gain estimates k̂", **_POS)
    gamma_th: jnp.ndarray = param(5.0, unit="1/s", doc="adaptation rate of the disturbance estimates θ̂", **_POS)
    k_min: jnp.ndarray = param(0.2, unit="-", doc="projection lower bound of k̂", bounds=(1e-3, 1.0), at_most="k_max")
    k_max: jnp.ndarray = param(5.0, unit="-", doc="projection upper bound of k̂", bounds=(1.0, 1e3))
    th_max: jnp.ndarray = param(5.0, unit="m/s^2", doc="projection bound of |θ̂|", bounds=(0.0, 1e3))


def lyapunov_pd_row(kp, kd):
    """Last row ``(p12, p22)`` of ``P`` solving ``AᵀP + PA = −I`` for ``A = [[0, 1], [−kp, −kd]]``
    (closed form: p12 = 1/(2kp), p22 = (1 + kp)/(2 kp kd))."""
    return 1.0 / (2.0 * kp), (1.0 + kp) / (2.0 * kp * kd)


@pytree_dataclass
class MRACState:
    """Input-gain estimates k̂ (3,) [-] and disturbance estimates θ̂ (3,) [m/s²] of x, y, z."""

    k: jnp.ndarray
    th: jnp.ndarray


@pytree_dataclass
class MRAC(Cascaded, QuadBase, Bandwidths, TiltLimit, MRACGains):
    """Direct MRAC per translational axis (Lyapunov design, Lavretsky & Wise 2013, ch. 9), for
    ``ẍ = λ u + d`` with unknown λ > 0 (mass ratio) and d (disturbance)::

        v = ẍ_d + k_d ė + k_p e,   u = k̂ v + θ̂,   E = (e, ė),   s = bᵀ P E = p12 e + p22 ė
        dk̂/dt = γ_k s v,   dθ̂/dt = γ_θ s            (projected onto [k_min, k_max], |θ̂| ≤ θ_max)

    The reference model is the PD loop, k_p = w_pos², k_d = 2 w_pos (double pole at −w_pos);
    V = EᵀPE + λ(k̃²/γ_k + θ̃²/γ_θ) has V̇ = −EᵀE. The attitude loop is the PD of the same rule at w_att.
    """

    name: ClassVar = "mrac"
    description: ClassVar = "direct MRAC of x, y, z (input gain and disturbance estimates), PD attitude"

    def position_init(self, y0):
        z = 0.0 * y0[0]
        return MRACState(k=jnp.ones(3) + z, th=jnp.zeros(3) + z)

    def position_law(self, s, e, de, acc, pos, vel, tilt):
        kp, kd = self.w_pos**2, 2.0 * self.w_pos
        v = acc + kd * de + kp * e
        u = s.k * v + s.th
        p12, p22 = lyapunov_pd_row(kp, kd)
        sig = p12 * e + p22 * de
        k = jnp.clip(s.k + self.dt * self.gamma_k * sig * v, self.k_min, self.k_max)
        th = jnp.clip(s.th + self.dt * self.gamma_th * sig, -self.th_max, self.th_max)
        return MRACState(k=k, th=th), u, self.nominal.m

    def attitude_init(self, y0):
        return ()

    def attitude_law(self, state, e, de, acc, ang, rates):
        return state, acc + 2.0 * self.w_att * de + self.w_att**2 * e


# -- adaptive backstepping -------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class BacksteppingGains:
    """Adaptation of the inverse mass θ = 1/m in the altitude channel of :class:`Backstepping`."""

    gamma_m: jnp.ndarray = param(0.05, unit="1/(kg^2·m)", doc="adaptation rate of θ̂ = 1/m̂", **_POS)
    m_min: jnp.ndarray = param(0.5, unit="kg", doc="projection lower bound of m̂", bounds=(1e-3, 1e3), at_most="m_max")
    m_max: jnp.ndarray = param(8.0, unit="kg", doc="projection upper bound of m̂", bounds=(1e-3, 1e3))


def backstep(c, e1, e2, acc_ref):
    """Backstepping law of ``ξ̈ = u`` (Bouabdallah & Siegwart 2005), e1 = ξ − ξ_d,
    e2 = ξ̇ − ξ̇_d + c e1: ``u = ξ̈_d − c (e2 − c e1) − e1 − c e2``, giving ė1 = e2 − c e1,
    ė2 = −e1 − c e2 (V = (e1² + e2²)/2, V̇ = −c (e1² + e2²))."""
    return acc_ref - c * (e2 - c * e1) - e1 - c * e2


@pytree_dataclass
class Backstepping(Cascaded, QuadBase, Bandwidths, TiltLimit, BacksteppingGains):
    """Adaptive backstepping (Krstić, Kanellakopoulos & Kokotović 1995; quadrotor channels as
    Bouabdallah & Siegwart 2005): :func:`backstep` in x, y (c = w_pos) and in φ, θ, ψ (c = w_att);
    in z, with z̈ = −g + θ U1 cφcθ and θ = 1/m unknown::

        w = g + z̈_d − c (e2 − c e1) − e1 − c e2,   U1 = w / (θ̂ cφcθ),   dθ̂/dt = γ e2 U1 cφcθ

    (V = (e1² + e2²)/2 + θ̃²/(2γ), V̇ = −c (e1² + e2²)); θ̂ projected onto [1/m_max, 1/m_min].
    """

    name: ClassVar = "backstepping"
    description: ClassVar = "adaptive backstepping: inverse-mass estimate in z, backstepping in x, y, φ, θ, ψ"

    def position_init(self, y0):
        return 1.0 / self.nominal.m + 0.0 * y0[0]

    def position_law(self, theta, e, de, acc, pos, vel, tilt):
        c = self.w_pos
        e1, e2 = -e, -de - c * e  # e1 = ξ − ξ_d, e2 = ξ̇ − ξ̇_d + c e1
        a = backstep(c, e1, e2, acc)
        m_hat = 1.0 / theta
        U1 = jnp.maximum(m_hat * (self.nominal.g + a[2]) / tilt, 0.0)
        theta = jnp.clip(theta + self.dt * self.gamma_m * e2[2] * U1 * tilt, 1.0 / self.m_max, 1.0 / self.m_min)
        return theta, a, m_hat

    def attitude_init(self, y0):
        return ()

    def attitude_law(self, state, e, de, acc, ang, rates):
        c = self.w_att
        return state, backstep(c, -e, -de - c * e, acc)


# -- ADRC with a linear extended state observer --------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ADRCGains:
    """Observer-to-controller bandwidth ratio of :class:`ADRC` (Gao 2003: 3 to 5); the state of each
    law is its ESO estimate (3 channels, 3)."""

    obs_ratio: jnp.ndarray = param(
        4.0,
        unit="-",
        doc="ESO bandwidth / controller bandwidth",
        bounds=(1.0, 100.0),
        tunable=True,
        scale="log",
        tune_bounds=(2.0, 10.0),
    )


def eso_matrices(w_o, dt):
    """Exact zero-order-hold discretisation of the linear ESO of ``ξ̈ = f + u`` (Gao 2003)::

        ż = (A − L C) z + B u + L y,   A = [[0, 1, 0], [0, 0, 1], [0, 0, 0]],   B = (0, 1, 0)ᵀ,   C = (1, 0, 0)
        L = (3 w_o, 3 w_o², w_o³)       (observer poles at −w_o)

    Returns ``(Φ (3, 3), Γ_u (3,), Γ_y (3,))`` with ``z⁺ = Φ z + Γ_u u + Γ_y y`` (u, y held over ``dt``),
    from the matrix exponential of the augmented system (traceable: ``w_o`` may be a tracer)."""
    w_o = jnp.asarray(w_o, dtype=float)
    z = 0.0 * w_o
    F = jnp.array([[-3.0 * w_o, 1.0 + z, z], [-3.0 * w_o**2, z, 1.0 + z], [-(w_o**3), z, z]])
    G = jnp.array([[z, 3.0 * w_o], [1.0 + z, 3.0 * w_o**2], [z, w_o**3]])
    M = jnp.zeros((5, 5)).at[:3, :3].set(F).at[:3, 3:].set(G)
    E = jax.scipy.linalg.expm(M * dt)
    return E[:3, :3], E[:3, 3], E[:3, 4]


def adrc_channel(w_c, z, obs, y, ref, dref, acc_ref):
    """One linear ADRC step for three channels ``ξ̈ = f + u`` (Gao 2003, bandwidth parameterisation)
    from the ESO estimates ``z`` (3 channels, 3) = (ξ̂, ξ̂̇, f̂) predicted for this instant::

        u = r̈ + k_p (r − ξ̂) + k_d (ṙ − ξ̂̇) − f̂,   k_p = w_c², k_d = 2 w_c,   z⁺ = Φ z + Γ_u u + Γ_y y

    Returns ``(z⁺, u)``."""
    Phi, Gu, Gy = obs
    u = acc_ref + w_c**2 * (ref - z[:, 0]) + 2.0 * w_c * (dref - z[:, 1]) - z[:, 2]
    return z @ Phi.T + u[:, None] * Gu + y[:, None] * Gy, u


@pytree_dataclass
class ADRC(Cascaded, QuadBase, Bandwidths, TiltLimit, ADRCGains):
    """Linear ADRC in every channel (:func:`adrc_channel`): the nominal inversion of the cascade makes
    each channel ξ̈ = u + f (b0 = 1), the ESO (:func:`eso_matrices`, w_o = obs_ratio · w_c) estimates
    the total disturbance f and the law cancels it; w_c = w_pos (x, y, z) and w_att (φ, θ, ψ)."""

    name: ClassVar = "adrc"
    description: ClassVar = "linear ADRC with extended state observers in x, y, z, φ, θ, ψ (Gao 2003)"

    def _init(self, xi0):
        return jnp.zeros((3, 3)).at[:, 0].set(xi0)

    def position_init(self, y0):
        return self._init(measured(y0)[0])

    def position_law(self, s, e, de, acc, pos, vel, tilt):
        s, u = adrc_channel(
            self.w_pos, s, eso_matrices(self.obs_ratio * self.w_pos, self.dt), pos, e + pos, de + vel, acc
        )
        return s, u, self.nominal.m

    def attitude_init(self, y0):
        return self._init(measured(y0)[1])

    def attitude_law(self, s, e, de, acc, ang, rates):
        return adrc_channel(
            self.w_att, s, eso_matrices(self.obs_ratio * self.w_att, self.dt), ang, e + ang, de + rates, acc
        )


# -- classical Mamdani fuzzy PD --------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class FuzzyPDGains:
    """Input ranges of :class:`FuzzyPD`; the other scalings follow from the PD it reproduces."""

    E_pos: jnp.ndarray = param(1.0, unit="m", doc="position-error range E (e_n = clip(e/E, ±1))", **_POS)
    E_att: jnp.ndarray = param(0.5, unit="rad", doc="attitude-error range E (e_n = clip(e/E, ±1))", **_POS)


_LEVELS = ("NB", "NS", "ZE", "PS", "PB")
#: Nodes per axis of the fuzzy PD's lookup table on [−1, 1]².
PD_NODES = 81


def fuzzy_pd_fis():
    """The 5 × 5 Mamdani PD rule base (MacVicar-Whelan): triangular sets NB … PB at −1, −½, 0, ½, 1 on
    e_n, ė_n and u_n; rule (i, j) → level clip(i + j, ±2); min AND, min implication, max
    aggregation, centroid. F = e_n + ė_n at the rule nodes with |e_n + ė_n| ≤ ½; between them the
    centroid is nonlinear (slope ≈ 1.4 at the origin) and it saturates at 5/6."""
    from fuzzyflight.fuzzy import mamdani

    sets = {n: ("trimf", [c - 0.5, c, c + 0.5]) for n, c in zip(_LEVELS, (-1.0, -0.5, 0.0, 0.5, 1.0))}
    rules = [
        f"if e is {a} and de is {b} then u is {_LEVELS[min(max(i + j - 2, 0), 4)]}"
        for i, a in enumerate(_LEVELS)
        for j, b in enumerate(_LEVELS)
    ]
    return mamdani(
        [("e", (-1.0, 1.0), sets), ("de", (-1.0, 1.0), sets)],
        [("u", (-1.0, 1.0), sets)],
        rules,
        name="fuzzy_pd",
        n_points=201,
    )


@functools.lru_cache(maxsize=1)
def fuzzy_pd_table():
    """The fuzzy PD sampled on a ``PD_NODES × PD_NODES`` grid of [−1, 1]² (rows e_n, columns ė_n)."""
    from fuzzyflight.fuzzy import evaluate_batch

    with jax.ensure_compile_time_eval():  # built eagerly even when first called inside a trace
        fis = fuzzy_pd_fis()
        g = np.linspace(-1.0, 1.0, PD_NODES)
        pts = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
        return jnp.asarray(np.asarray(evaluate_batch(fis, pts)).reshape(PD_NODES, PD_NODES))


def bilinear(table, a, b):
    """Bilinear interpolation of ``table`` (uniform grid on [−1, 1]²) at ``(a, b)`` ∈ [−1, 1]² (arrays)."""
    n = table.shape[0]
    u, v = (a + 1.0) * (0.5 * (n - 1)), (b + 1.0) * (0.5 * (n - 1))
    i = jnp.clip(jnp.floor(u), 0, n - 2).astype(jnp.int32)
    j = jnp.clip(jnp.floor(v), 0, n - 2).astype(jnp.int32)
    fu, fv = u - i, v - j
    return (table[i, j] * (1 - fv) + table[i, j + 1] * fv) * (1 - fu) + (
        table[i + 1, j] * (1 - fv) + table[i + 1, j + 1] * fv
    ) * fu


def fuzzy_pd(table, w, E, e, de, acc_ref):
    """``a = r̈ + K_u F(e/E, ė/DE)``, scaled to the linear PD k_p = w², k_d = 2w of the design rule
    at the rule nodes (Jantzen 2007: with F = e_n + ė_n, k_p = K_u/E, k_d = K_u/DE): K_u = w² E,
    DE = K_u/(2w)."""
    Ku = w * w * E
    DE = Ku / (2.0 * w)
    return acc_ref + Ku * bilinear(table, jnp.clip(e / E, -1.0, 1.0), jnp.clip(de / DE, -1.0, 1.0))


@pytree_dataclass
class FuzzyPD(Cascaded, QuadBase, Bandwidths, TiltLimit, FuzzyPDGains):
    """Classical Mamdani fuzzy PD (:func:`fuzzy_pd_fis`) in every position and attitude channel,
    evaluated from a table of the FIS (bilinear, :data:`PD_NODES`² nodes)."""

    name: ClassVar = "fuzzy-pd"
    description: ClassVar = "classical Mamdani fuzzy PD (5×5 MacVicar-Whelan rules) in every channel"
    table: jnp.ndarray = None

    @classmethod
    def _design(cls, plant, gains) -> dict:
        return {"table": fuzzy_pd_table()}

    def position_init(self, y0):
        return ()

    def position_law(self, state, e, de, acc, pos, vel, tilt):
        return state, fuzzy_pd(self.table, self.w_pos, self.E_pos, e, de, acc), self.nominal.m

    def attitude_init(self, y0):
        return ()

    def attitude_law(self, state, e, de, acc, ang, rates):
        return state, fuzzy_pd(self.table, self.w_att, self.E_att, e, de, acc)


BASELINES = (PID, LQR, LQT, Geometric, MRAC, Backstepping, ADRC, FuzzyPD)
__all__ = [
    "ADRC",
    "BASELINES",
    "Backstepping",
    "Baseline",
    "Cascaded",
    "FuzzyPD",
    "Geometric",
    "LQR",
    "LQT",
    "MRAC",
    "PID",
    "eso_matrices",
    "fuzzy_pd_fis",
    "hover_linearisation",
    "lqr_gain",
    "lyapunov_pd_row",
    "rotation_zyx",
]
