"""The four position controllers of seed 000: ``smc``, ``flc``, ``aflc``, ``afflc``.

All share the outer x/y sliding-mode loop (:mod:`._outer`), the attitude-command filter and the
rotor-speed allocation; ``flc``/``aflc``/``afflc`` are one adaptive feedback-linearization
implementation (:class:`AdaptiveFL`) that differ only in their adaptation-gain policy
(:mod:`._inner`). Controllers are built from the *nominal* plant and never read the true mass.
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from .. import fuzzy
from .._pytree import pytree_dataclass, static
from ..controller import Controller
from ..errors import ConfigError
from ..params import as_leaf, param
from ..signals import Signal
from . import _inner as inner
from ._model import Quadrotor6DOF, residual_speed, rotor_speeds
from ._outer import OuterGains, attitude_references, outer_smc

# Sorted by name: jit returns dicts with sorted keys, and the contract compares the order.
TELEMETRY = tuple(sorted((
    Signal("m_hat", "kg", "mass used by the controller (estimate, or nominal)"),
    Signal("gamma", "-", "adaptation gain γ"),
    Signal("Z", "m/s", "output error Z = c1 e_z + c2 ė_z (0 for smc)"),
    Signal("e_z", "m", "altitude error z_d − z"),
    Signal("phi_d", "rad", "roll reference (outer loop)"),
    Signal("theta_d", "rad", "pitch reference (outer loop)"),
    Signal("U1", "N", "commanded total thrust"),
    Signal("U2", "N", "commanded roll input (torque / l)"),
    Signal("U3", "N", "commanded pitch input (torque / l)"),
    Signal("U4", "N·m", "commanded yaw torque"),
    Signal("s_x", "m/s", "outer sliding variable x"),
    Signal("s_y", "m/s", "outer sliding variable y"),
), key=lambda s: s.name))
REFERENCES = ("x", "dx", "d2x", "y", "dy", "d2y", "z", "dz", "d2z", "psi", "dpsi", "d2psi")


@dataclasses.dataclass(frozen=True)
class _Base:
    """Nominal model and timing (not gains)."""

    nominal: Any = None
    dt: float = static(0.001)
    wn_ref: jnp.ndarray = param(40.0, unit="rad/s", doc="bandwidth of the roll/pitch command filter",
                                bounds=(1e-3, 1e4), tunable=True, scale="log", tune_bounds=(5.0, 200.0))


def _check_nominal(cls, plant) -> None:
    if not isinstance(plant, Quadrotor6DOF):
        raise ConfigError(f"controller {cls.name!r} needs the quadrotor-6dof plant, got {type(plant).__name__}")


class _QuadController(Controller):
    """Common skeleton: measurement split, outer loop, filter, allocation, telemetry."""

    plants: ClassVar = ("quadrotor-6dof",)
    telemetry_signals: ClassVar = TELEMETRY
    reference_signals: ClassVar = REFERENCES

    @classmethod
    def create(cls, plant, control_period, **gains):
        _check_nominal(cls, plant)
        return cls(nominal=plant, dt=float(control_period), **gains)

    def init(self, y0, r0):
        p = self.nominal
        return dict(m_hat=jnp.asarray(p.m, dtype=float), omega=jnp.full(4, p.hover_speed()) + 0.0 * y0[0],
                    filt=jnp.zeros((2, 2)))

    @abc.abstractmethod
    def _altitude(self, state, e, de, acc_ref, phi, theta):
        """Altitude channel: ``(U1 [N], mass used by the outer loop [kg], extras for _after)``."""

    @abc.abstractmethod
    def _attitude_accel(self, e, de, acc_ref):
        """Desired angular accelerations of φ, θ, ψ [rad/s²] from errors and reference accelerations."""

    def _after(self, state, extras):
        return state["m_hat"], jnp.asarray(0.0), jnp.asarray(0.0)

    def step(self, state, t, y, r, key):
        p = self.nominal
        pos, ang, vel, rates = y[0:3], y[3:6], y[6:9], y[9:12]
        e_z, de_z = r["z"] - pos[2], r["dz"] - vel[2]
        U1, m_used, extras = self._altitude(state, e_z, de_z, r["d2z"], ang[0], ang[1])
        ux, uy, sx, sy = outer_smc(self, pos, vel, r)
        phi_d, theta_d = attitude_references(ux, uy, U1, m_used, r["psi"], self.phi_max)
        filt, (pf, vf, af) = inner.filter_step(state["filt"], jnp.stack([phi_d, theta_d]), self.wn_ref, self.dt)
        e = jnp.stack([pf[0] - ang[0], pf[1] - ang[1], r["psi"] - ang[2]])
        de = jnp.stack([vf[0] - rates[0], vf[1] - rates[1], r["dpsi"] - rates[2]])
        acc = jnp.stack([af[0], af[1], r["d2psi"]])
        v = self._attitude_accel(e, de, acc)
        U2, U3, U4 = inner.attitude_torques(v, rates, residual_speed(state["omega"]), p.coefficients())
        U = jnp.stack([U1, U2, U3, U4])
        omega = rotor_speeds(U, p.b, p.d, p.omega_min, p.omega_max)
        m_new, gamma, Z = self._after(state, extras)
        tel = dict(m_hat=m_used, gamma=gamma, Z=Z, e_z=e_z, phi_d=phi_d, theta_d=theta_d, U1=U1, U2=U2,
                   U3=U3, U4=U4, s_x=sx, s_y=sy)
        return dict(m_hat=m_new, omega=omega, filt=filt), omega, tel


@pytree_dataclass
class SMC(_QuadController, _Base, OuterGains, inner.SMCGains):
    """Sliding mode in all loops with the nominal mass."""

    name: ClassVar = "smc"
    description: ClassVar = "sliding mode in all loops (outer x/y SMC, inner z/φ/θ/ψ SMC), nominal mass"

    def _altitude(self, state, e, de, acc_ref, phi, theta):
        p = self.nominal
        U1, _ = inner.smc_altitude(self.lam_z, self.k_z, self.eta_in, self.phi_z, e, de, acc_ref, phi, theta,
                                   p.m, p.g)
        return U1, p.m + 0.0 * U1, None

    def _attitude_accel(self, e, de, acc):
        lam = jnp.stack([self.lam_att, self.lam_att, self.lam_psi])
        k = jnp.stack([self.k_att, self.k_att, self.k_psi])
        return inner.smc_attitude_accel(lam, k, self.eta_in, self.phi_att, e, de, acc)


_DEFAULT_ADAPT = inner.AdaptGains()


class AdaptiveFL(_QuadController):
    """Adaptive feedback linearization; the adaptation-gain policy is :meth:`gamma_policy`."""

    @abc.abstractmethod
    def gamma_policy(self):
        """The adaptation-gain policy: a callable ``Z -> γ``."""

    def _adapt(self) -> inner.AdaptGains:
        return self if isinstance(self, inner.AdaptGains) else _DEFAULT_ADAPT

    def _altitude(self, state, e, de, acc_ref, phi, theta):
        m_hat = state["m_hat"]
        U1, w = inner.fl_altitude(self.kp_z, self.kd_z, e, de, acc_ref, phi, theta, m_hat, self.nominal.g)
        return U1, m_hat, (e, de, w)

    def _attitude_accel(self, e, de, acc):
        kp = jnp.stack([self.kp_att, self.kp_att, self.kp_psi])
        kd = jnp.stack([self.kd_att, self.kd_att, self.kd_psi])
        return inner.fl_attitude_accel(kp, kd, e, de, acc)

    def _after(self, state, extras):
        e, de, w = extras
        a = self._adapt()
        Z = a.c1 * e + a.c2 * de
        gamma = self.gamma_policy()(Z)
        m_new = inner.adapt_mass(state["m_hat"], gamma, Z, w, self.dt, self.nominal.m, a)
        return m_new, gamma, Z


@pytree_dataclass
class FLC(AdaptiveFL, _Base, OuterGains, inner.FLGains):
    """Feedback linearization with the nominal parameters (γ = 0: no adaptation)."""

    name: ClassVar = "flc"
    description: ClassVar = "feedback linearization with nominal parameters (outer x/y SMC)"

    def gamma_policy(self):
        return inner.ZeroGamma()


@pytree_dataclass
class AFLC(AdaptiveFL, _Base, OuterGains, inner.FLGains, inner.AdaptGains):
    """Adaptive FL, Lyapunov/KYP mass estimate with a constant adaptation gain γ."""

    name: ClassVar = "aflc"
    description: ClassVar = "adaptive feedback linearization, KYP/Lyapunov mass estimate, constant γ"
    gamma: jnp.ndarray = param(1.0, unit="-", doc="constant adaptation gain γ (seed: unity)", bounds=(0.0, 1e4),
                               tunable=True, scale="log", tune_bounds=(0.01, 50.0))

    def gamma_policy(self):
        return inner.ConstantGamma(self.gamma)


_MF_KEYS = ("mf_centers", "mf_sigma", "out_S", "out_M", "out_B", "rule_table")
_TERMS = ("S", "M", "B")


def build_gamma_fis(mf_centers, mf_sigma, out_S, out_M, out_B, rule_table, *, n_points=201):
    """Normalised γ(Z) Mamdani system: input Z_n ∈ [−1, 1] (NB, NS, Z, PS, PB Gaussians), output
    γ_n ∈ [0, 1] (S trapezoid, M triangle, B trapezoid), rule k: input set k → output
    ``rule_table[k]`` (0 = S, 1 = M, 2 = B); min/max, clipping, centroid on ``n_points``."""
    c = np.asarray(mf_centers, dtype=float).reshape(-1)
    table = np.asarray(rule_table, dtype=float).reshape(-1)
    if c.shape != (5,):
        raise ConfigError(f"mf_centers needs 5 values (NB NS Z PS PB), got {c.tolist()}", key="mf_centers")
    if table.shape != (5,) or not np.all(np.isin(table, (0, 1, 2))):
        raise ConfigError(f"rule_table needs 5 entries in {{0, 1, 2}} (S, M, B), got {table.tolist()}",
                          key="rule_table")
    sigma = float(np.asarray(mf_sigma))
    sets = ("NB", "NS", "Z", "PS", "PB")
    zin = ("Z", (-1.0, 1.0), {n: ("gaussmf", [sigma, float(ci)]) for n, ci in zip(sets, c)})
    out = ("gamma", (0.0, 1.0), {"S": ("trapmf", list(np.asarray(out_S, float))),
                                 "M": ("trimf", list(np.asarray(out_M, float))),
                                 "B": ("trapmf", list(np.asarray(out_B, float)))})
    rules = [f"if Z is {s} then gamma is {_TERMS[int(k)]}" for s, k in zip(sets, table)]
    return fuzzy.mamdani([zin], [out], rules, name="afflc_gamma", n_points=n_points)


@pytree_dataclass
class AFFLC(AdaptiveFL, _Base, OuterGains, inner.FLGains, inner.AdaptGains):
    """Adaptive FL with the adaptation gain scheduled by the seed's Mamdani system γ(Z)."""

    name: ClassVar = "afflc"
    description: ClassVar = "adaptive fuzzy FL: KYP/Lyapunov mass estimate, γ(Z) from a 5-in/3-out Mamdani FIS"
    z_max: jnp.ndarray = param(0.5, unit="m/s", doc="normalisation of Z (Z_n = clip(Z/Z_max, ±1))",
                               bounds=(1e-9, 1e4), tunable=True, scale="log", tune_bounds=(0.01, 10.0))
    gamma_min: jnp.ndarray = param(0.0, unit="-", doc="lower end of the γ universe", bounds=(0.0, 1e4))
    gamma_max: jnp.ndarray = param(2.0, unit="-", doc="upper end of the γ universe (2 × the AFLC γ)",
                                   bounds=(1e-9, 1e4), tunable=True, scale="log", tune_bounds=(0.02, 100.0))
    mf_centers: jnp.ndarray = param((-1.0, -0.5, 0.0, 0.5, 1.0), doc="centres of NB NS Z PS PB (normalised Z)",
                                    bounds=(-10.0, 10.0))
    mf_sigma: jnp.ndarray = param(0.2, doc="width of the Gaussian input sets (normalised Z)", bounds=(1e-3, 10.0))
    out_S: jnp.ndarray = param((0.0, 0.0, 0.1, 0.35), doc="S trapezoid (fraction of the γ range)", bounds=(0.0, 1.0))
    out_M: jnp.ndarray = param((0.2, 0.45, 0.75), doc="M triangle (fraction of the γ range)", bounds=(0.0, 1.0))
    out_B: jnp.ndarray = param((0.55, 0.85, 1.0, 1.0), doc="B trapezoid (fraction of the γ range)", bounds=(0.0, 1.0))
    rule_table: jnp.ndarray = param((2, 1, 0, 1, 2), doc="consequent of NB NS Z PS PB (0=S, 1=M, 2=B)",
                                    bounds=(0, 2))
    fis: Any = None
    table: jnp.ndarray = None
    online_fis: bool = static(False)

    @classmethod
    def create(cls, plant, control_period, **gains):
        _check_nominal(cls, plant)
        if not float(gains["gamma_max"]) > float(gains["gamma_min"]):
            raise ConfigError(f"gamma_max must exceed gamma_min, got [{float(gains['gamma_min'])}, "
                              f"{float(gains['gamma_max'])}]", key="controller.afflc.gamma_max")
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


CONTROLLERS = (SMC, FLC, AFLC, AFFLC)
__all__ = ["SMC", "FLC", "AFLC", "AFFLC", "AdaptiveFL", "CONTROLLERS", "TELEMETRY", "build_gamma_fis", "as_leaf"]
