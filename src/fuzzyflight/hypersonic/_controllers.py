"""Adaptive fuzzy control of the FAHV with minimal learning parameters and saturation
compensation (seed 002), controllers ``fahv-afc`` and ``fahv-afc-noaux``.

The seed's equations were lost in extraction; this is the reconstruction documented in
``docs/hypersonic.md`` (equation numbers there and below follow the seed's numbering where its
text places them). Design, with ``k(x) = ξ(x)ᵀξ(x)/(2a²)`` the MLP regressor:

Velocity (affine in Φ, eq. 9–20)::

    V̇ = F_V + g_V Φ,  g_V = (β1α³ + β3α² + β5α + β7) cos α / m                       (9)
    e_V = V − V_d                                                                  (10)
    χ̇_V = −k0 χ_V + g_V ΔΦ,  ΔΦ = sat(Φ_c) − Φ_c                                    (12)
    Z_V = e_V − χ_V                                                                (13)
    Φ_c = [−c_V Z_V − Z_V ϑ̂_V k_V − F̂_V + V̇_d − k0 χ_V] / g_V                       (19)
    dϑ̂_V/dt = r_V Z_V² k_V − σ_V ϑ̂_V                                                (20)

Altitude (γ command, output-feedback form without back-stepping, eq. 30–52)::

    γ_d = arcsin((−k_h (h − h_d) − k_Ih ∫(h − h_d) dt + ḣ_d)/V)                    (30')
    z1 = γ − r Q, z2 = ż1, z3 = z̈1,  ż3 = F_h + G_h δe                               (35)
    r = (q̄ S C_L^δe/(m V)) / (q̄ S c̄ c_e/I_yy)   (removes the elevator's direct lift)
    G_h = ∂z⃛1/∂δe of the nominal rigid model (Taylor mode + one forward-mode pass)
    χ̇1 = −k1 χ1 + χ2,  χ̇2 = −k2 χ2 + χ3,  χ̇3 = −k3 χ3 + G_h Δδe                      (41)
    ẽ = z1 − γ_d − χ1,  Z_h = ẽ̈ + 2μ ẽ̇ + μ² ẽ    (R of eq. 36, compensated; eq. 42)
    δe_c = [−c_h Z_h − Z_h ϑ̂_h k_h − F̂_h − Ψ] / G_h                                  (51)
    Ψ = −γ⃛_d + k3χ3 + k2(χ3 − k2χ2) + k1χ̈1 + 2μ ẽ̈ + μ² ẽ̇
    dϑ̂_h/dt = r_h Z_h² k_h − σ_h ϑ̂_h                                                (52)

ż1, z̈1 and γ_d's derivatives up to γ⃛_d come from two 4th-order Wang–Shirinzadeh
differentiators fed with the samples of z1 and γ_d, each taken linear from the previous sample
over the control period (first-order hold): a held sample would bias γ⃛_d by an amount ∝ T²/ε⁴
(T the control period), which the loop inverts. F̂ is the known part ``nominal_fraction`` × (the nominal
rigid model's value); the fuzzy MLP term covers the rest (the lumped uncertainty). Both
commands come through 4th-order reference pre-filters (ω²/(s² + 2ζωs + ω²))².
``fahv-afc-noaux`` is the same controller with the auxiliary systems replaced by a no-op part
(χ ≡ 0), the seed's case 3.
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
from jax.experimental.jet import jet

from .. import fuzzy
from ..core.controller import Controller, Outputs
from ..core.errors import ConfigError
from ..core.integrators import rk4_step
from ..core.params import param
from ..core.pytree import pytree_dataclass, static
from ..core.signals import Signal
from ..estimation import ft_diff_init, ft_diff_step, ft_differentiator
from ._model import FAHV
from ._trim import solve_trim

#: The measurement by name; the rigid-body outputs are the states of the nominal rigid model.
_Y = Outputs.of(FAHV)
_RIGID = ("V", "h", "gamma", "theta", "Q")

TELEMETRY = tuple(
    sorted(
        (
            Signal("V_d", "ft/s", "pre-filtered velocity command"),
            Signal("dV_d", "ft/s^2", "its derivative"),
            Signal("h_d", "ft", "pre-filtered altitude command"),
            Signal("dh_d", "ft/s", "its derivative"),
            Signal("gamma_d", "rad", "flight-path-angle command, eq. (30)"),
            Signal("e_V", "ft/s", "velocity error V − V_d"),
            Signal("e_h", "ft", "altitude error h − h_d"),
            Signal("Z_V", "ft/s", "compensated velocity error, eq. (13)"),
            Signal("Z_h", "rad/s^2", "compensated altitude-subsystem error, eq. (42)"),
            Signal("chi_V", "ft/s", "velocity auxiliary state, eq. (12)"),
            Signal("chi_1", "rad", "altitude auxiliary state 1, eq. (41)"),
            Signal("chi_2", "rad/s", "altitude auxiliary state 2"),
            Signal("chi_3", "rad/s^2", "altitude auxiliary state 3"),
            Signal("vartheta_V", "-", "adapted MLP parameter, velocity, eq. (20)"),
            Signal("vartheta_h", "-", "adapted MLP parameter, altitude, eq. (52)"),
            Signal("Phi_c", "-", "desired fuel equivalence ratio, eq. (19)"),
            Signal("delta_e_c", "rad", "desired elevator deflection, eq. (51)"),
            Signal("dgamma_hat", "rad/s", "differentiator estimate of γ̇"),
            Signal("d2gamma_hat", "rad/s^2", "differentiator estimate of γ̈"),
        ),
        key=lambda s: s.name,
    )
)


# -- typed controller state ------------------------------------------------------------------------
@pytree_dataclass
class PrefilterState:
    """Fourth-order reference pre-filters, two cascaded 2nd-order sections each:
    (h_1, ḣ_1, h_d, ḣ_d) [ft, ft/s] and (V_1, V̇_1, V_d, V̇_d) [ft/s, ft/s²]."""

    h: jax.Array
    V: jax.Array


@pytree_dataclass
class AuxState:
    """Auxiliary (saturation-compensation) states χ_V [ft/s] and χ = (χ1, χ2, χ3)."""

    chi_V: jax.Array
    chi: jax.Array


@pytree_dataclass
class AFCState:
    """State of ``fahv-afc``: pre-filters, auxiliary systems, the two MLP parameters, the
    altitude-error integral ∫(h − h_d) dt [ft·s] of (30'), the two differentiators (of z1 and
    γ_d), their last input samples (z1, γ_d) [rad] and the last applied (saturated) input."""

    ref: PrefilterState
    aux: AuxState
    vartheta_V: jax.Array
    vartheta_h: jax.Array
    int_e_h: jax.Array
    diff_gamma: jax.Array
    diff_gamma_d: jax.Array
    diff_in: jax.Array
    u_prev: jax.Array


# -- the saturation-compensation part --------------------------------------------------------------
class Compensation(abc.ABC):
    """What the controller needs from the auxiliary systems (12) and (41)."""

    @abc.abstractmethod
    def chi1_derivatives(self, chi):
        """(χ̇1, χ̈1) from χ, without the input term (it enters χ⃛1 only)."""

    @abc.abstractmethod
    def psi_terms(self, chi, chi_V):
        """The known χ terms of Ż_V and Ż_h: (k0 χ_V, k3χ3 + k2(χ3 − k2χ2) + k1χ̈1)."""

    @abc.abstractmethod
    def step(self, aux: AuxState, dPhi, g_V, dde, G_h, dt) -> AuxState:
        """Advance χ_V and χ over ``dt`` with the saturation excesses ΔΦ, Δδe held."""


@pytree_dataclass
class AuxiliarySystems(Compensation):
    """χ̇_V = −k0χ_V + g_VΔΦ (12); χ̇1 = −k1χ1 + χ2, χ̇2 = −k2χ2 + χ3, χ̇3 = −k3χ3 + G_hΔδe (41)."""

    k0: jax.Array
    k1: jax.Array
    k2: jax.Array
    k3: jax.Array

    def chi1_derivatives(self, chi):
        d1 = chi[1] - self.k1 * chi[0]
        d2 = chi[2] - self.k2 * chi[1] - self.k1 * d1
        return d1, d2

    def psi_terms(self, chi, chi_V):
        _, d2 = self.chi1_derivatives(chi)
        return self.k0 * chi_V, self.k3 * chi[2] + self.k2 * (chi[2] - self.k2 * chi[1]) + self.k1 * d2

    def step(self, aux, dPhi, g_V, dde, G_h, dt):
        # χ_V exactly for the held input; the chain by one RK4 step (linear, |k dt| ≪ 1)
        eV = jnp.exp(-self.k0 * dt)
        chi_V = eV * aux.chi_V + (1.0 - eV) / self.k0 * g_V * dPhi
        k = jnp.stack([self.k1, self.k2, self.k3])
        b = G_h * dde
        chi = rk4_step(lambda _, c: -k * c + jnp.stack([c[1], c[2], b]), 0.0, aux.chi, dt)
        return AuxState(chi_V=chi_V, chi=chi)


@pytree_dataclass
class NoCompensation(Compensation):
    """No auxiliary systems (seed case 3): χ ≡ 0."""

    def chi1_derivatives(self, chi):
        return 0.0 * chi[0], 0.0 * chi[0]

    def psi_terms(self, chi, chi_V):
        return 0.0 * chi_V, 0.0 * chi[0]

    def step(self, aux, dPhi, g_V, dde, G_h, dt):
        return aux


# -- gains -----------------------------------------------------------------------------------------
def _g(default, unit, doc, bounds=(1e-9, 1e6), **kw):
    return param(default, unit=unit, doc=doc, bounds=bounds, **kw)


@dataclasses.dataclass(frozen=True)
class _AFCBase:
    """Nominal model, fuzzy bases, differentiator and every gain of the design."""

    nominal: Any = None
    fb_V: Any = None
    fb_h: Any = None
    diff: Any = None
    dt: float = static(0.01)
    # pre-filters
    wn_V: jax.Array = _g(
        0.1, "rad/s", "velocity pre-filter natural frequency", tunable=True, scale="log", tune_bounds=(0.02, 1.0)
    )
    zeta_V: jax.Array = _g(1.0, "-", "velocity pre-filter damping")
    wn_h: jax.Array = _g(
        0.2, "rad/s", "altitude pre-filter natural frequency", tunable=True, scale="log", tune_bounds=(0.05, 1.0)
    )
    zeta_h: jax.Array = _g(1.0, "-", "altitude pre-filter damping")
    # velocity subsystem
    c_V: jax.Array = _g(0.5, "1/s", "c_V, eq. (19)", tunable=True, scale="log", tune_bounds=(0.05, 5.0))
    a_V: jax.Array = _g(0.5, "-", "a_V, MLP design constant, eq. (19)-(20)")
    r_V: jax.Array = _g(
        1.0,
        "1/s",
        "r_V, adaptation gain, eq. (20) (0: MLP term off)",
        bounds=(0.0, 1e6),
        tunable=True,
        scale="log",
        tune_bounds=(0.01, 100.0),
    )
    sigma_V: jax.Array = _g(0.01, "1/s", "σ_V, leakage, eq. (20)", bounds=(0.0, 1e6))
    vartheta_V0: jax.Array = _g(0.0, "-", "initial ϑ̂_V", bounds=(0.0, 1e6))
    V_centers: tuple = param((7400.0, 7900.0, 8400.0), unit="ft/s", doc="fuzzy centres on V (velocity FLS)")
    V_sigma: jax.Array = _g(500.0, "ft/s", "fuzzy width on V")
    alphaV_centers: tuple = param((-0.02, 0.02, 0.06), unit="rad", doc="fuzzy centres on α (velocity FLS)")
    alpha_sigma: jax.Array = _g(0.04, "rad", "fuzzy width on α (both FLSs)")
    # altitude subsystem
    k_h: jax.Array = _g(
        0.2, "1/s", "k_h, altitude-error gain of the γ command, eq. (30)", tunable=True, tune_bounds=(0.05, 1.0)
    )
    k_Ih: jax.Array = _g(
        0.004, "1/s^2", "integral gain on the altitude error in the γ command, eq. (30')", bounds=(0.0, 1e3)
    )
    gamma_max: jax.Array = _g(0.1, "rad", "limit on |γ_d|")
    mu: jax.Array = _g(0.7, "1/s", "μ, filtered-error constant, eq. (36)", tunable=True, tune_bounds=(0.2, 3.0))
    c_h: jax.Array = _g(1.5, "1/s", "c_h, eq. (51)", tunable=True, scale="log", tune_bounds=(0.2, 5.0))
    a_h: jax.Array = _g(0.5, "-", "a_h, MLP design constant, eq. (51)-(52)")
    r_h: jax.Array = _g(
        2000.0,
        "1/s",
        "r_h, adaptation gain, eq. (52) (0: MLP term off)",
        bounds=(0.0, 1e6),
        tunable=True,
        scale="log",
        tune_bounds=(10.0, 1e5),
    )
    sigma_h: jax.Array = _g(0.01, "1/s", "σ_h, leakage, eq. (52)", bounds=(0.0, 1e6))
    vartheta_h0: jax.Array = _g(0.0, "-", "initial ϑ̂_h", bounds=(0.0, 1e6))
    alphah_centers: tuple = param((-0.02, 0.02, 0.06), unit="rad", doc="fuzzy centres on α (altitude FLS)")
    Q_centers: tuple = param((-0.05, 0.0, 0.05), unit="rad/s", doc="fuzzy centres on Q (altitude FLS)")
    Q_sigma: jax.Array = _g(0.05, "rad/s", "fuzzy width on Q")
    # known part of the lumped functions and the differentiator
    lead_Q: jax.Array = _g(1.0, "-", "weight of the pitch-rate lead in z1 = γ − r Q (0: z1 = γ)", bounds=(0.0, 2.0))
    nominal_fraction: jax.Array = _g(
        1.0, "-", "fraction of the nominal model used as known part of F_V, F_h", bounds=(0.0, 1.0)
    )
    diff_eps: float = static(0.04)
    diff_alpha: float = static(1.0)
    diff_substeps: int = static(2)


@dataclasses.dataclass(frozen=True)
class _AuxGains:
    k0: jax.Array = _g(1.0, "1/s", "k0, velocity auxiliary system, eq. (12)")
    k1: jax.Array = _g(2.0, "1/s", "k1, altitude auxiliary system, eq. (41)")
    k2: jax.Array = _g(2.0, "1/s", "k2, eq. (41)")
    k3: jax.Array = _g(2.0, "1/s", "k3, eq. (41)")


def _rigid_rates(p, x, Phi, delta_e):
    """Rates of (V, h, γ, θ, Q), eq. (1a)–(1e), of the rigid nominal model (no η terms)."""
    V, h, gam, Q = x[0], x[1], x[2], x[4]
    a = x[3] - gam
    qS = p.qbar(V, h) * p.S
    T = (
        ((p.beta1 * Phi + p.beta2) * a + p.beta3 * Phi + p.beta4) * a * a
        + (p.beta5 * Phi + p.beta6) * a
        + p.beta7 * Phi
        + p.beta8
    )
    L = qS * (p.C_L_a * a + p.C_L_de * delta_e + p.C_L_0)
    D = qS * ((p.C_D_a2 * a + p.C_D_a) * a + (p.C_D_de2 * delta_e + p.C_D_de) * delta_e + p.C_D_0)
    M = p.z_T * T + qS * p.cbar * ((p.C_M_a2 * a + p.C_M_a) * a + p.C_M_0 + p.c_e * delta_e)
    ca, sa = jnp.cos(a), jnp.sin(a)
    return jnp.stack(
        [
            (T * ca - D) / p.m - p.g * jnp.sin(gam),
            V * jnp.sin(gam),
            (L + T * sa) / (p.m * V) - p.g * jnp.cos(gam) / V,
            Q,
            M / p.Iyy,
        ]
    )


def _prefilter(x, r, wn, zeta, dt):
    """One RK4 step over ``dt`` (``r`` held, ω dt ≪ 1) of the 4th-order pre-filter
    (ω²/(s² + 2ζωs + ω²))²: ẍ_1 = ω²(r − x_1) − 2ζω ẋ_1, ẍ_d = ω²(x_1 − x_d) − 2ζω ẋ_d. The
    command x_d is smooth to its 3rd derivative, as the relative-degree-3 altitude loop needs."""

    def f(_, z):
        return jnp.stack(
            [z[1], wn**2 * (r - z[0]) - 2.0 * zeta * wn * z[1], z[3], wn**2 * (z[0] - z[2]) - 2.0 * zeta * wn * z[3]]
        )

    return rk4_step(f, 0.0, x, dt)


class FahvAFC(Controller):
    """Adaptive fuzzy MLP control with saturation compensation (see the module docstring);
    :meth:`compensation` is the auxiliary-system part."""

    plants: ClassVar = ("fahv",)
    telemetry_signals: ClassVar = TELEMETRY
    reference_signals: ClassVar = ("V", "h")

    @abc.abstractmethod
    def compensation(self) -> Compensation:
        """The saturation-compensation part (auxiliary systems (12), (41), or none)."""

    @classmethod
    def create(cls, plant, control_period, **gains):
        if not isinstance(plant, FAHV):
            raise ConfigError(f"controller {cls.name!r} needs the fahv plant, got {type(plant).__name__}")
        fb_V = fuzzy.fuzzy_basis_grid(
            [gains["V_centers"], gains["alphaV_centers"]], sigmas=[float(gains["V_sigma"]), float(gains["alpha_sigma"])]
        )
        fb_h = fuzzy.fuzzy_basis_grid(
            [gains["alphah_centers"], gains["Q_centers"]], sigmas=[float(gains["alpha_sigma"]), float(gains["Q_sigma"])]
        )
        diff = ft_differentiator(
            (1.0, 4.0, 6.0, 4.0), eps=cls.diff_eps, alpha=cls.diff_alpha, substeps=cls.diff_substeps
        )
        return cls(nominal=plant, fb_V=fb_V, fb_h=fb_h, diff=diff, dt=float(control_period), **gains)

    # -- nominal model terms ---------------------------------------------------------------------
    def _lead(self, y):
        """r = b_L/c_M: the elevator's direct lift b_L = q̄ S C_L^δe/(m V) over its pitch effect
        c_M = q̄ S c̄ c_e/I_yy [s], times ``lead_Q``; the output γ − r Q has no δe feed-through."""
        p = self.nominal
        V, h = _Y.values(y, "V", "h")
        qS = p.qbar(V, h) * p.S
        return self.lead_Q * (qS * p.C_L_de / (p.m * V)) / (qS * p.cbar * p.c_e / p.Iyy)

    def _z1_jerk(self, y, Phi, delta_e, r):
        """z⃛1 of z1 = γ − r Q along the nominal rigid model with the inputs held: the third
        Taylor coefficient of the trajectory from two Taylor-mode (``jet``) passes of the rates."""
        f = lambda x: _rigid_rates(self.nominal, x, Phi, delta_e)  # noqa: E731
        x0 = _Y.vector(y, *_RIGID)
        x1 = f(x0)
        _, (x2,) = jet(f, (x0,), ((x1,),))
        _, (_, x3) = jet(f, (x0,), ((x1, x2),))
        return x3[2] - r * x3[4]

    def _altitude_model(self, y, u, r):
        """(z⃛1, G_h = ∂z⃛1/∂δe) of eq. (35) from the nominal model, one forward-mode pass over δe."""
        return jax.jvp(lambda de: self._z1_jerk(y, u[0], de, r), (u[1],), (jnp.ones_like(u[1]),))

    # -- contract ----------------------------------------------------------------------------------
    def init(self, y0, r0):
        V, h, gam, Q = _Y.values(y0, "V", "h", "gamma", "Q")
        z = solve_trim(self.nominal, V, h)
        return AFCState(
            ref=PrefilterState(h=jnp.stack([h, 0.0, h, 0.0]), V=jnp.stack([V, 0.0, V, 0.0])),
            aux=AuxState(chi_V=jnp.asarray(0.0), chi=jnp.zeros(3)),
            vartheta_V=jnp.asarray(self.vartheta_V0, dtype=float),
            vartheta_h=jnp.asarray(self.vartheta_h0, dtype=float),
            int_e_h=jnp.asarray(0.0),
            diff_gamma=ft_diff_init(self.diff, gam),
            diff_gamma_d=ft_diff_init(self.diff, 0.0 * gam),
            diff_in=jnp.stack([gam - self._lead(y0) * Q, 0.0 * gam]),
            u_prev=jnp.stack([z[1], z[2]]),
        )

    def step(self, state: AFCState, t, y, r, key):
        p, dt, comp = self.nominal, self.dt, self.compensation()
        V, h, gam, alpha, Q = _Y.values(y, "V", "h", "gamma", "alpha", "Q")
        h_d, dh_d = state.ref.h[2], state.ref.h[3]
        V_d, dV_d = state.ref.V[2], state.ref.V[3]
        r_lead = self._lead(y)
        g_V = p.thrust_gain(alpha) * jnp.cos(alpha) / p.m
        chi, chi_V = state.aux.chi, state.aux.chi_V
        kV_aux, kh_aux = comp.psi_terms(chi, chi_V)
        nom = _rigid_rates(p, _Y.vector(y, *_RIGID), state.u_prev[0], state.u_prev[1])
        # velocity subsystem, eq. (10)-(20)
        e_V = V - V_d
        Z_V = e_V - chi_V
        k_V = fuzzy.xi_sq_norm(self.fb_V, jnp.stack([V, alpha])) / (2.0 * self.a_V**2)
        F_V = self.nominal_fraction * (nom[0] - g_V * state.u_prev[0])
        Phi_c = (-self.c_V * Z_V - Z_V * state.vartheta_V * k_V - F_V + dV_d - kV_aux) / g_V
        # altitude subsystem, eq. (30)-(52); its model terms use this step's Φ (sequential decoupling)
        u_h = jnp.stack([p.saturate(jnp.stack([Phi_c, state.u_prev[1]]))[0], state.u_prev[1]])
        z3_nom, G_h = self._altitude_model(y, u_h, r_lead)
        e_h = h - h_d
        s_max = jnp.sin(self.gamma_max)
        gamma_d = jnp.arcsin(jnp.clip((-self.k_h * e_h - self.k_Ih * state.int_e_h + dh_d) / V, -s_max, s_max))
        z1 = gam - r_lead * Q
        xg = ft_diff_step(self.diff, state.diff_gamma, z1, dt, state.diff_in[0])
        xd = ft_diff_step(self.diff, state.diff_gamma_d, gamma_d, dt, state.diff_in[1])
        d1, d2 = comp.chi1_derivatives(chi)
        e0 = z1 - gamma_d - chi[0]
        e1 = xg[1] - xd[1] - d1
        e2 = xg[2] - xd[2] - d2
        Z_h = e2 + 2.0 * self.mu * e1 + self.mu**2 * e0
        k_h = fuzzy.xi_sq_norm(self.fb_h, jnp.stack([alpha, Q])) / (2.0 * self.a_h**2)
        F_h = self.nominal_fraction * (z3_nom - G_h * u_h[1])
        Psi = -xd[3] + kh_aux + 2.0 * self.mu * e2 + self.mu**2 * e1
        de_c = (-self.c_h * Z_h - Z_h * state.vartheta_h * k_h - F_h - Psi) / G_h
        # saturation, auxiliary systems, adaptive laws (Euler over one control period)
        u_c = jnp.stack([Phi_c, de_c])
        u_s = p.saturate(u_c)
        aux = comp.step(state.aux, u_s[0] - Phi_c, g_V, u_s[1] - de_c, G_h, dt)
        vV = state.vartheta_V + dt * (self.r_V * Z_V**2 * k_V - self.sigma_V * state.vartheta_V)
        vh = state.vartheta_h + dt * (self.r_h * Z_h**2 * k_h - self.sigma_h * state.vartheta_h)
        ref = PrefilterState(
            h=_prefilter(state.ref.h, r["h"], self.wn_h, self.zeta_h, dt),
            V=_prefilter(state.ref.V, r["V"], self.wn_V, self.zeta_V, dt),
        )
        new = AFCState(
            ref=ref,
            aux=aux,
            vartheta_V=vV,
            vartheta_h=vh,
            int_e_h=state.int_e_h + dt * e_h,
            diff_gamma=xg,
            diff_gamma_d=xd,
            diff_in=jnp.stack([z1, gamma_d]),
            u_prev=u_s,
        )
        tel = dict(
            V_d=V_d,
            dV_d=dV_d,
            h_d=h_d,
            dh_d=dh_d,
            gamma_d=gamma_d,
            e_V=e_V,
            e_h=e_h,
            Z_V=Z_V,
            Z_h=Z_h,
            chi_V=chi_V,
            chi_1=chi[0],
            chi_2=chi[1],
            chi_3=chi[2],
            vartheta_V=state.vartheta_V,
            vartheta_h=state.vartheta_h,
            Phi_c=Phi_c,
            delta_e_c=de_c,
            dgamma_hat=xg[1],
            d2gamma_hat=xg[2],
        )
        return new, u_c, {k: tel[k] for k in sorted(tel)}


@pytree_dataclass
class FahvAFCAux(FahvAFC, _AFCBase, _AuxGains):
    """The seed's controller: both auxiliary systems on."""

    name: ClassVar = "fahv-afc"
    description: ClassVar = (
        "adaptive fuzzy MLP control of the FAHV, γ-command output-feedback altitude loop, "
        "Φ and δe auxiliary systems (seed 002)"
    )

    def compensation(self):
        return AuxiliarySystems(self.k0, self.k1, self.k2, self.k3)


@pytree_dataclass
class FahvAFCNoAux(FahvAFC, _AFCBase):
    """Seed case 3: the same controller without the auxiliary systems."""

    name: ClassVar = "fahv-afc-noaux"
    description: ClassVar = "fahv-afc without the saturation auxiliary systems (seed 002, case 3)"

    def compensation(self):
        return NoCompensation()


CONTROLLERS = (FahvAFCAux, FahvAFCNoAux)
