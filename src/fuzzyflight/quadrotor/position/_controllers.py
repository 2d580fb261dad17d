"""The position controllers of seed 000: ``smc``, ``smc-sign``, ``fl-nominal``, ``flc``, ``aflc``, ``afflc``.

All share the outer x/y sliding-mode loop (:mod:`._outer`), the attitude-command filter and the
rotor-speed allocation (:class:`QuadController`, whose abstract hooks are the altitude channel and
the attitude law); ``flc``/``aflc``/``afflc`` are one feedback-linearization implementation
(:class:`AdaptiveFL`) composed with a mass law: the nominal mass (``fl-nominal``; ``flc`` adds an
incremental fuzzy PI term), or the Lyapunov/KYP law (:class:`LyapunovFL`) with a constant γ
(``aflc``) or the fuzzy γ(Z) (``afflc``). The two sliding-mode controllers (:class:`SlidingMode`)
differ only in the switching function (boundary layer ``smc``, sign ``smc-sign``). Controllers are
built from the *nominal* plant and never read the true mass.
"""

from __future__ import annotations

import abc
import dataclasses
import functools
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.controller import Controller
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.params import param
from fuzzyflight.core.pytree import pytree_dataclass, static
from fuzzyflight.core.signals import Signal

from . import _inner as inner
from ._gamma import afflc_gamma
from ._model import Quadrotor6DOF, measured, residual_speed, rotor_speeds
from ._outer import OuterGains, attitude_references, outer_smc
from ._smc import sat, sign, sliding_mode

# Sorted by name: jit returns dicts with sorted keys, and the contract compares the order.
TELEMETRY = tuple(
    sorted(
        (
            Signal("m_hat", "kg", "mass used by the controller (estimate, or nominal)"),
            Signal("gamma", "-", "adaptation gain γ (0 for smc, fl-nominal and flc)"),
            Signal("Z", "m/s", "output error Z = c1 e_z + c2 ė_z (0 for smc, fl-nominal and flc)"),
            Signal("e_z", "m", "altitude error z_d − z"),
            Signal("phi_d", "rad", "roll reference (outer loop)"),
            Signal("theta_d", "rad", "pitch reference (outer loop)"),
            Signal("U1", "N", "commanded total thrust"),
            Signal("U2", "N", "commanded roll input (torque / l)"),
            Signal("U3", "N", "commanded pitch input (torque / l)"),
            Signal("U4", "N·m", "commanded yaw torque"),
            Signal("s_x", "m/s", "outer sliding variable x"),
            Signal("s_y", "m/s", "outer sliding variable y"),
        ),
        key=lambda s: s.name,
    )
)
REFERENCES = ("x", "dx", "d2x", "y", "dy", "d2y", "z", "dz", "d2z", "psi", "dpsi", "d2psi")


@dataclasses.dataclass(frozen=True)
class QuadBase:
    """Nominal model, control period and the attitude-command filter (fields of every controller)."""

    nominal: Any = None
    dt: float = static(0.001)
    wn_ref: jnp.ndarray = param(
        40.0,
        unit="rad/s",
        doc="bandwidth of the roll/pitch command filter",
        bounds=(1e-3, 1e4),
        tunable=True,
        scale="log",
        tune_bounds=(5.0, 200.0),
    )


def _check_nominal(cls, plant) -> None:
    if not isinstance(plant, Quadrotor6DOF):
        raise ConfigError(f"controller {cls.name!r} needs the quadrotor-6dof plant, got {type(plant).__name__}")


@pytree_dataclass
class QuadState:
    """State of every quadrotor position controller."""

    altitude: Any  # the altitude channel's own state (adaptive FL: the mass estimate m̂ [kg]; smc: none)
    omega: jnp.ndarray  # [rad/s] (4,) last rotor-speed command (for the rotor residual Ω_r)
    filt: jnp.ndarray  # (2, 2) roll/pitch command filter: rows (φ, θ), columns (position [rad], rate [rad/s])


class QuadrotorController(Controller):
    """What every controller of the ``quadrotor-6dof`` plant shares: the plant it runs on, the
    reference it reads (x, y, z, ψ and two derivatives), its construction from the nominal model
    (``nominal``, ``dt``: :class:`QuadBase`), and its first rotor command, hover (Ω_r starts at 0)."""

    plants: ClassVar = ("quadrotor-6dof",)
    reference_signals: ClassVar = REFERENCES

    @classmethod
    def create(cls, plant, control_period, **gains):
        _check_nominal(cls, plant)
        return cls(nominal=plant, dt=float(control_period), **gains, **cls._design(plant, gains))

    @classmethod
    def _design(cls, plant, gains) -> dict:
        """Fields derived once from the nominal plant and the gains (an LQ gain, a FIS table);
        none by default."""
        return {}

    def hover_omega(self, y0) -> jnp.ndarray:
        """[rad/s] (4,) every rotor at the nominal hover speed (``y0`` only gives the dtype/trace)."""
        return jnp.full(4, self.nominal.hover_speed()) + 0.0 * y0[0]


class QuadController(QuadrotorController):
    """Common skeleton: measurement split, outer loop, command filter, allocation, telemetry.

    Subclasses fill three hooks: the altitude channel (:meth:`altitude_init`, :meth:`altitude_law`)
    and the attitude law (:meth:`attitude_law`). Compose the gains as dataclass mixins
    (:class:`QuadBase`, :class:`OuterGains`, ...) and decorate the final class with ``pytree_dataclass``.
    """

    telemetry_signals: ClassVar = TELEMETRY

    def init(self, y0, r0) -> QuadState:
        return QuadState(altitude=self.altitude_init(), omega=self.hover_omega(y0), filt=jnp.zeros((2, 2)))

    @abc.abstractmethod
    def altitude_init(self) -> Any:
        """Initial state of the altitude channel (a pytree; ``()`` for none)."""

    @abc.abstractmethod
    def altitude_law(self, state, e, de, acc_ref, phi, theta):
        """Altitude channel from its state, the error e = z_d − z [m], ė [m/s], z̈_d [m/s²] and the
        measured roll/pitch [rad]: ``(U1 [N], mass used by the outer loop [kg], next state, γ, Z [m/s])``
        (γ and Z are telemetry; 0 where they do not apply)."""

    @abc.abstractmethod
    def attitude_law(self, e, de, acc_ref):
        """Desired angular accelerations of φ, θ, ψ [rad/s²] from errors and reference accelerations."""

    def step(self, state: QuadState, t, y, r, key):
        p = self.nominal
        pos, ang, vel, rates = measured(y)
        e_z, de_z = r["z"] - pos[2], r["dz"] - vel[2]
        U1, m_used, alt, gamma, Z = self.altitude_law(state.altitude, e_z, de_z, r["d2z"], ang[0], ang[1])
        ux, uy, sx, sy = outer_smc(self, pos, vel, r)
        phi_d, theta_d = attitude_references(ux, uy, U1, m_used, r["psi"], self.phi_max)
        filt, (pf, vf, af) = inner.filter_step(state.filt, jnp.stack([phi_d, theta_d]), self.wn_ref, self.dt)
        e = jnp.stack([pf[0] - ang[0], pf[1] - ang[1], r["psi"] - ang[2]])
        de = jnp.stack([vf[0] - rates[0], vf[1] - rates[1], r["dpsi"] - rates[2]])
        acc = jnp.stack([af[0], af[1], r["d2psi"]])
        v = self.attitude_law(e, de, acc)
        U2, U3, U4 = inner.attitude_torques(v, rates, residual_speed(state.omega), p.coefficients())
        U = jnp.stack([U1, U2, U3, U4])
        omega = rotor_speeds(U, p.b, p.d, p.omega_min, p.omega_max)
        tel = dict(
            m_hat=m_used,
            gamma=gamma,
            Z=Z,
            e_z=e_z,
            phi_d=phi_d,
            theta_d=theta_d,
            U1=U1,
            U2=U2,
            U3=U3,
            U4=U4,
            s_x=sx,
            s_y=sy,
        )
        return QuadState(altitude=alt, omega=omega, filt=filt), omega, tel


class SlidingMode(QuadController):
    """Sliding mode in the inner loops with the nominal mass; the switching function of s/Φ is the
    hook :meth:`switch` (boundary layer or sign)."""

    @abc.abstractmethod
    def switch(self, x):
        """The switching function applied to s/Φ (dimensionless)."""

    def altitude_init(self):
        return ()

    def altitude_law(self, state, e, de, acc_ref, phi, theta):
        p = self.nominal
        w, _ = sliding_mode(e, de, p.g + acc_ref, self.lam_z, self.k_z, self.eta_in, self.phi_z, self.switch)
        U1 = inner.thrust(p.m, w, phi, theta)
        zero = 0.0 * U1
        return U1, p.m + zero, state, zero, zero

    def attitude_law(self, e, de, acc):
        lam = jnp.stack([self.lam_att, self.lam_att, self.lam_psi])
        k = jnp.stack([self.k_att, self.k_att, self.k_psi])
        return sliding_mode(e, de, acc, lam, k, self.eta_in, self.phi_att, self.switch)[0]


@pytree_dataclass
class SMC(SlidingMode, QuadBase, OuterGains, inner.SMCGains):
    """Sliding mode in all loops, boundary layer sat(s/Φ) (a high-gain linear law inside |s| < Φ)."""

    name: ClassVar = "smc"
    description: ClassVar = "sliding mode in all loops, boundary layer sat(s/Φ) (outer x/y SMC), nominal mass"

    def switch(self, x):
        return sat(x)


@pytree_dataclass
class SMCSign(SlidingMode, QuadBase, OuterGains, inner.SMCGains):
    """Sliding mode with the discontinuous sign(s) in the inner loops (Φ unused there): chatters at
    the control rate; the outer x/y loop keeps its boundary layer (shared by every controller)."""

    name: ClassVar = "smc-sign"
    description: ClassVar = "sliding mode, true sign(s) in the inner loops (chattering), nominal mass"
    # k_z = 10 m/s² ≈ g would switch the thrust between ≈ 0 and 2 m̄ g, and at zero thrust the rotors
    # (Ω² ≥ 0) lose all attitude authority; so k_z = 5 m/s² with the proportional reaching term
    # η s (constant-plus-proportional reaching law, Gao & Hung 1993) carrying the payload.
    k_z: jnp.ndarray = inner.gain(5.0, "m/s^2", "altitude switching gain k_z (sign law: < g)")
    eta_in: jnp.ndarray = param(
        20.0,
        unit="1/s",
        doc="inner linear reaching gain η",
        bounds=(0.0, 1e4),
        tunable=True,
        scale="linear",
        tune_bounds=(0.0, 50.0),
    )

    def switch(self, x):
        return sign(x)


class AdaptiveFL(QuadController):
    """Feedback linearization in every inner channel with a mass law (hook :meth:`mass_law`); the
    altitude channel's state is the mass estimate m̂ [kg], starting at the nominal mass."""

    @abc.abstractmethod
    def mass_law(self):
        """The mass law: a callable ``(m̂, e_z, ė_z, w, dt, m0) -> (m̂_next, γ, Z)`` (see :mod:`._inner`)."""

    def altitude_init(self):
        return jnp.asarray(self.nominal.m, dtype=float)

    def altitude_law(self, m_hat, e, de, acc_ref, phi, theta):
        U1, w = inner.fl_altitude(self.kp_z, self.kd_z, e, de, acc_ref, phi, theta, m_hat, self.nominal.g)
        m_new, gamma, Z = self.mass_law()(m_hat, e, de, w, self.dt, self.nominal.m)
        return U1, m_hat, m_new, gamma, Z

    def attitude_law(self, e, de, acc):
        kp = jnp.stack([self.kp_att, self.kp_att, self.kp_psi])
        kd = jnp.stack([self.kd_att, self.kd_att, self.kd_psi])
        return inner.fl_attitude_accel(kp, kd, e, de, acc)


class LyapunovFL(AdaptiveFL):
    """Adaptive FL with the Lyapunov/KYP mass law; the adaptation gain is :meth:`gamma_policy`."""

    @abc.abstractmethod
    def gamma_policy(self):
        """The adaptation-gain policy: a callable ``Z -> γ``."""

    def mass_law(self):
        return inner.LyapunovMass.of(self, self.gamma_policy())

    def kyp_certificate(self):
        """``(A, B, C, P, Q)`` of the altitude error dynamics for these gains (:func:`._inner.kyp_certificate`);
        a :class:`ConfigError` if ``c1 < k_dz c2`` (SPR) fails."""
        return inner.kyp_certificate(self.kp_z, self.kd_z, self.c1, self.c2)


@pytree_dataclass
class FLNominal(AdaptiveFL, QuadBase, OuterGains, inner.FLGains):
    """Feedback linearization with the nominal parameters (γ = 0: no adaptation, no integral action)."""

    name: ClassVar = "fl-nominal"
    description: ClassVar = "feedback linearization with nominal parameters (outer x/y SMC); keeps a payload offset"

    def mass_law(self):
        return inner.NominalMass()


@pytree_dataclass
class FuzzyPIState:
    """Altitude state of ``flc``: the (nominal) mass [kg] and the fuzzy PI term ξ [m/s²]."""

    m_hat: jnp.ndarray
    xi: jnp.ndarray


@pytree_dataclass
class FLC(AdaptiveFL, QuadBase, OuterGains, inner.FLGains, inner.FuzzyPIGains):
    """Classical fuzzy linearization control: FL with the nominal mass plus an incremental fuzzy PI
    term in the altitude channel, v_z = z̈_d + k_dz ė_z + k_pz e_z + ξ, dξ/dt = K_u F(e_z/E, ė_z/DE)
    (:func:`._inner.fuzzy_pi_fis`); the integral action removes the payload's steady offset."""

    name: ClassVar = "flc"
    description: ClassVar = "fuzzy linearization: FL + incremental fuzzy PI (3×3 Sugeno) on the altitude error"

    def mass_law(self):
        return inner.NominalMass()

    def altitude_init(self):
        return FuzzyPIState(m_hat=super().altitude_init(), xi=jnp.zeros(()))

    def altitude_law(self, state, e, de, acc_ref, phi, theta):
        xi = inner.fuzzy_pi_step(_fuzzy_pi(), state.xi, e, de, self, self.dt)
        U1, m_used, m_new, gamma, Z = super().altitude_law(state.m_hat, e, de, acc_ref + xi, phi, theta)
        return U1, m_used, FuzzyPIState(m_hat=m_new, xi=xi), gamma, Z


@functools.lru_cache(maxsize=1)
def _fuzzy_pi():
    # built once, eagerly even when first called inside a trace (its arrays are constants, not tracers)
    with jax.ensure_compile_time_eval():
        return inner.fuzzy_pi_fis()


@pytree_dataclass
class AFLC(LyapunovFL, QuadBase, OuterGains, inner.FLGains, inner.AdaptGains):
    """Adaptive FL, Lyapunov/KYP mass estimate with a constant adaptation gain γ."""

    name: ClassVar = "aflc"
    description: ClassVar = "adaptive feedback linearization, KYP/Lyapunov mass estimate, constant γ"
    gamma: jnp.ndarray = param(
        1.0,
        unit="-",
        doc="constant adaptation gain γ (seed: unity)",
        bounds=(0.0, 1e4),
        tunable=True,
        scale="log",
        tune_bounds=(0.01, 50.0),
    )

    def gamma_policy(self):
        return inner.ConstantGamma(self.gamma)


_MF_KEYS = ("mf_centers", "mf_sigma", "out_S", "out_M", "out_B", "rule_table", "out_gauss", "gaussian_out")


def build_gamma_fis(mf_centers, mf_sigma, out_S, out_M, out_B, rule_table, out_gauss, gaussian_out=1):
    """The normalised γ(Z) system of the controller's membership gains (input Z_n ∈ [−1, 1], output
    γ_n ∈ [0, 1]; see :func:`._gamma.afflc_gamma`)."""
    return afflc_gamma(
        centers=mf_centers,
        sigma=mf_sigma,
        small=out_S,
        medium=out_M,
        big=out_B,
        rule_table=rule_table,
        gauss=out_gauss,
        output_sets="gaussian" if int(np.asarray(gaussian_out)) == 1 else "piecewise",
    )


@pytree_dataclass
class AFFLC(LyapunovFL, QuadBase, OuterGains, inner.FLGains, inner.AdaptGains):
    """Adaptive FL with the adaptation gain scheduled by the seed's Mamdani system γ(Z)."""

    name: ClassVar = "afflc"
    description: ClassVar = (
        "adaptive fuzzy FL: KYP/Lyapunov mass estimate, γ(Z) from a one-input Mamdani FIS (5 sets on Z, 3 on γ)"
    )
    z_max: jnp.ndarray = param(
        0.5,
        unit="m/s",
        doc="normalisation of Z (Z_n = clip(Z/Z_max, ±1))",
        bounds=(1e-9, 1e4),
        tunable=True,
        scale="log",
        tune_bounds=(0.01, 10.0),
    )
    gamma_min: jnp.ndarray = param(
        0.0, unit="-", doc="lower end of the γ universe", bounds=(0.0, 1e4), at_most="gamma_max"
    )
    gamma_max: jnp.ndarray = param(
        2.0,
        unit="-",
        doc="upper end of the γ universe (2 × the AFLC γ)",
        bounds=(1e-9, 1e4),
        tunable=True,
        scale="log",
        tune_bounds=(0.02, 100.0),
    )
    mf_centers: jnp.ndarray = param(
        (-1.0, -0.5, 0.0, 0.5, 1.0), doc="centres of NB NS Z PS PB (normalised Z)", bounds=(-10.0, 10.0)
    )
    mf_sigma: jnp.ndarray = param(0.2, doc="width of the Gaussian input sets (normalised Z)", bounds=(1e-3, 10.0))
    out_S: jnp.ndarray = param(
        (0.0, 0.0, 0.1, 0.35), doc="S trapezoid (fraction of the γ range; output_sets = 'piecewise')", bounds=(0.0, 1.0)
    )
    out_M: jnp.ndarray = param((0.2, 0.45, 0.75), doc="M triangle (fraction of the γ range)", bounds=(0.0, 1.0))
    out_B: jnp.ndarray = param((0.55, 0.85, 1.0, 1.0), doc="B trapezoid (fraction of the γ range)", bounds=(0.0, 1.0))
    rule_table: jnp.ndarray = param(
        (2, 1, 0, 1, 2), doc="consequent of NB NS Z PS PB (0=S, 1=M, 2=B)", bounds=(0, 2), kind="integer"
    )
    out_gauss: jnp.ndarray = param(
        ((0.12, 0.0), (0.15, 0.4), (0.25, 1.0)),
        doc="Gaussian S, M, B: rows (σ, centre), fractions of the γ range",
        bounds=(0.0, 10.0),
    )
    gaussian_out: jnp.ndarray = param(
        1,
        doc="output sets: 1 = Gaussian S, M, B (out_gauss, the paper's text); "
        "0 = the piecewise sets out_S, out_M, out_B",
        kind="flag",
    )
    fis: Any = None
    table: jnp.ndarray = None
    online_fis: bool = static(False)

    @classmethod
    def create(cls, plant, control_period, **gains):
        _check_nominal(cls, plant)
        if not float(gains["gamma_max"]) > float(gains["gamma_min"]):
            raise ConfigError(
                f"gamma_max must exceed gamma_min, got [{float(gains['gamma_min'])}, {float(gains['gamma_max'])}]",
                key="controller.afflc.gamma_max",
            )
        fis = build_gamma_fis(*(gains[k] for k in _MF_KEYS))
        return cls(nominal=plant, dt=float(control_period), fis=fis, table=inner.gamma_table(fis), **gains)

    def with_gains(self, **gains):
        new = super().with_gains(**gains)
        if any(k in gains for k in _MF_KEYS):
            fis = build_gamma_fis(*(getattr(new, k) for k in _MF_KEYS))
            new = dataclasses.replace(new, fis=fis, table=inner.gamma_table(fis))
        return new

    def gamma_policy(self):
        return inner.FuzzyGamma(self.fis, self.table, self.z_max, self.gamma_min, self.gamma_max, self.online_fis)

    def gamma_of(self, Z):
        """γ for an array of output errors Z (for plots and tests)."""
        return jax.vmap(self.gamma_policy())(jnp.atleast_1d(jnp.asarray(Z, dtype=float)))


CONTROLLERS = (SMC, SMCSign, FLNominal, FLC, AFLC, AFFLC)
__all__ = [
    "SMC",
    "SMCSign",
    "SlidingMode",
    "FLNominal",
    "FLC",
    "FuzzyPIState",
    "AFLC",
    "AFFLC",
    "AdaptiveFL",
    "LyapunovFL",
    "QuadBase",
    "QuadController",
    "QuadState",
    "CONTROLLERS",
    "REFERENCES",
    "TELEMETRY",
    "build_gamma_fis",
]
