"""Longitudinal model of a flexible air-breathing hypersonic vehicle (FAHV), plant ``fahv``.

Rigid body: the curve-fit control-oriented model of Parker, Serrani, Yurkovich, Bolender &
Doman (2007, *J. Guid. Control Dyn.* 30(3)), itself fitted to the first-principles model of
Bolender & Doman (2007); flexible part: the Parker / Fiorentini (2009) modal form. Units are the
model's own: ft, slug, lbf, rad, s; forces and moments are per unit span (lbf/ft, lbf·ft/ft).
See ``docs/hypersonic.md`` for the equations with numbers and ``docs/assumptions.md`` for the
values that no source gave (all flexible-mode data).

States ``(V, h, γ, θ, Q, η1, η̇1, η2, η̇2, η3, η̇3, Φ_a, δe_a)``::

    V̇ = (T cos α − D)/m − g sin γ                          (1a)
    ḣ = V sin γ                                             (1b)
    γ̇ = (L + T sin α)/(m V) − (g/V) cos γ                   (1c)
    θ̇ = Q,   α = θ − γ                                      (1d)
    Q̇ = M / I_yy                                            (1e)
    η̈_i = −2 ζ_i ω_i η̇_i − ω_i² η_i + N_i                   (1f)

    q̄ = ½ ρ(h) V²,  ρ(h) = ρ0 exp(−(h − h0)/h_s)           (2)
    L = q̄ S C_L,  D = q̄ S C_D,  M = z_T T + q̄ S c̄ C_M
    C_L = C_L^α α + C_L^δe δe + C_L^0 + κ Σ C_L^ηi η_i                       (3a)
    C_D = C_D^α² α² + C_D^α α + C_D^δe² δe² + C_D^δe δe + C_D^0 + κ Σ C_D^ηi η_i  (3b)
    C_M = C_M^α² α² + C_M^α α + C_M^0 + c_e δe + κ Σ C_M^ηi η_i             (3c)
    T = (β1Φ+β2) α³ + (β3Φ+β4) α² + (β5Φ+β6) α + β7Φ + β8 + κ Σ C_T^ηi η_i   (3d)
    N_i = N_i^α² α² + N_i^α α + N_i^δe δe + N_i^0                             (3e)

κ = ``flex_coupling`` ∈ [0, 1] switches the feedback of η into forces and moment (κ = 0: the
rigid-only model; the modes are then still driven by N_i but act on nothing).

Actuators (plant states ``Φ_a``, ``δe_a``): the command is clipped to its magnitude limits in
:meth:`FAHV.saturate`; with a time constant τ > 0 the actuator follows
``ȧ = clip((u − a)/τ, −ṙ_max, ṙ_max)`` (first-order lag with an optional rate limit); with τ = 0
the clipped command acts directly (the actuator state is then unused).
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp
import numpy as np

from ..core.params import param
from ..core.plant import Plant
from ..core.pytree import pytree_dataclass
from ..core.signals import Signal

DEG = np.pi / 180.0
INF = float("inf")

_STATES = (
    ("V", "ft/s", "airspeed"),
    ("h", "ft", "altitude"),
    ("gamma", "rad", "flight-path angle"),
    ("theta", "rad", "pitch angle"),
    ("Q", "rad/s", "pitch rate"),
    ("eta1", "ft·slug^0.5", "1st bending mode"),
    ("deta1", "ft·slug^0.5/s", "1st mode rate"),
    ("eta2", "ft·slug^0.5", "2nd bending mode"),
    ("deta2", "ft·slug^0.5/s", "2nd mode rate"),
    ("eta3", "ft·slug^0.5", "3rd bending mode"),
    ("deta3", "ft·slug^0.5/s", "3rd mode rate"),
    ("Phi_a", "-", "fuel equivalence ratio delivered by the engine (actuator state)"),
    ("delta_e_a", "rad", "elevator deflection (actuator state)"),
)
_OUTPUTS = (
    ("V", "ft/s", "airspeed"),
    ("h", "ft", "altitude"),
    ("gamma", "rad", "flight-path angle"),
    ("theta", "rad", "pitch angle"),
    ("Q", "rad/s", "pitch rate"),
    ("alpha", "rad", "angle of attack θ − γ"),
)

#: Index of each state.
IX = {n: i for i, (n, _, _) in enumerate(_STATES)}
N_RIGID = 5
N_MODES = 3


def _c(default, unit, doc, bounds=(-1e7, 1e7), at_most=None):
    return param(default, unit=unit, doc=doc, bounds=bounds, at_most=at_most)


@pytree_dataclass
class FAHV(Plant):
    """Flexible air-breathing hypersonic vehicle, longitudinal (see the module docstring)."""

    name: ClassVar[str] = "fahv"
    description: ClassVar[str] = (
        "flexible air-breathing hypersonic vehicle, Parker 2007 curve fits + 3 bending "
        "modes, inputs Φ and δe with limits/lag (seed 002); units ft, slug, lbf, rad"
    )
    state_signals: ClassVar = tuple(Signal(n, u, d) for n, u, d in _STATES)
    input_signals: ClassVar = (
        Signal("Phi", "-", "fuel equivalence ratio command"),
        Signal("delta_e", "rad", "elevator deflection command"),
    )
    output_signals: ClassVar = tuple(Signal(n, u, d) for n, u, d in _OUTPUTS)
    presets: ClassVar = {"flexible": {"flex_coupling": 1.0}, "rigid": {"flex_coupling": 0.0}}
    default_preset: ClassVar = "flexible"

    # -- vehicle and atmosphere (Parker 2007 as reimplemented in two public code bases) ------------
    m: jnp.ndarray = _c(300.0, "slug/ft", "mass per unit span", (1.0, 1e5))
    Iyy: jnp.ndarray = _c(5.0e5, "slug·ft^2/ft", "pitch inertia per unit span", (1.0, 1e9))
    S: jnp.ndarray = _c(17.0, "ft^2/ft", "reference area per unit span", (1e-3, 1e4))
    cbar: jnp.ndarray = _c(17.0, "ft", "mean aerodynamic chord", (1e-3, 1e4))
    z_T: jnp.ndarray = _c(8.36, "ft", "thrust moment arm", (-1e3, 1e3))
    g: jnp.ndarray = _c(32.17405, "ft/s^2", "gravity", (0.0, 100.0))
    rho0: jnp.ndarray = _c(6.7429e-5, "slug/ft^3", "air density at h0", (0.0, 1.0))
    h0: jnp.ndarray = _c(85000.0, "ft", "reference altitude of the exponential atmosphere", (0.0, 1e6))
    hs: jnp.ndarray = _c(21358.0, "ft", "scale height of the exponential atmosphere", (1.0, 1e6))
    # -- aerodynamic coefficients -------------------------------------------------------------------
    C_L_a: jnp.ndarray = _c(4.6773, "1/rad", "C_L^α")
    C_L_de: jnp.ndarray = _c(0.76224, "1/rad", "C_L^δe")
    C_L_0: jnp.ndarray = _c(-1.8714e-2, "-", "C_L^0")
    C_D_a2: jnp.ndarray = _c(5.8224, "1/rad^2", "C_D^α²")
    C_D_a: jnp.ndarray = _c(-4.5315e-2, "1/rad", "C_D^α")
    C_D_de2: jnp.ndarray = _c(0.81993, "1/rad^2", "C_D^δe²")
    C_D_de: jnp.ndarray = _c(2.7699e-4, "1/rad", "C_D^δe")
    C_D_0: jnp.ndarray = _c(1.0131e-2, "-", "C_D^0")
    C_M_a2: jnp.ndarray = _c(6.2926, "1/rad^2", "C_M^α²")
    C_M_a: jnp.ndarray = _c(2.1335, "1/rad", "C_M^α (> 0: statically unstable)")
    C_M_0: jnp.ndarray = _c(0.18979, "-", "C_M^0")
    c_e: jnp.ndarray = _c(-1.2897, "1/rad", "C_M^δe (elevator effectiveness)")
    beta1: jnp.ndarray = _c(-3.7693e5, "lbf/(ft·rad^3)", "β1 (thrust fit, Φ α³)")
    beta2: jnp.ndarray = _c(-3.7225e4, "lbf/(ft·rad^3)", "β2 (α³)")
    beta3: jnp.ndarray = _c(2.6814e4, "lbf/(ft·rad^2)", "β3 (Φ α²)")
    beta4: jnp.ndarray = _c(-1.7277e4, "lbf/(ft·rad^2)", "β4 (α²)")
    beta5: jnp.ndarray = _c(3.5542e4, "lbf/(ft·rad)", "β5 (Φ α)")
    beta6: jnp.ndarray = _c(-2.4216e3, "lbf/(ft·rad)", "β6 (α)")
    beta7: jnp.ndarray = _c(6.3785e3, "lbf/ft", "β7 (Φ)")
    beta8: jnp.ndarray = _c(-1.0090e2, "lbf/ft", "β8 (constant)")
    # -- flexible modes (ASSUMED values, see docs/assumptions.md) ------------------------------------
    zeta1: jnp.ndarray = _c(0.02, "-", "damping ratio, mode 1", (0.0, 10.0))
    zeta2: jnp.ndarray = _c(0.02, "-", "damping ratio, mode 2", (0.0, 10.0))
    zeta3: jnp.ndarray = _c(0.02, "-", "damping ratio, mode 3", (0.0, 10.0))
    omega1: jnp.ndarray = _c(21.17, "rad/s", "natural frequency, mode 1", (1e-3, 1e4))
    omega2: jnp.ndarray = _c(53.92, "rad/s", "natural frequency, mode 2", (1e-3, 1e4))
    omega3: jnp.ndarray = _c(109.1, "rad/s", "natural frequency, mode 3", (1e-3, 1e4))
    N1_a2: jnp.ndarray = _c(6.0e3, "lbf·ft/(slug^0.5·rad^2)", "N_1^α²  (generalized force per mass-normalized mode)")
    N1_a: jnp.ndarray = _c(1.5e4, "lbf·ft/(slug^0.5·rad)", "N_1^α")
    N1_de: jnp.ndarray = _c(0.0, "lbf·ft/(slug^0.5·rad)", "N_1^δe")
    N1_0: jnp.ndarray = _c(0.0, "lbf·ft/slug^0.5", "N_1^0")
    N2_a2: jnp.ndarray = _c(-4.0e3, "lbf·ft/(slug^0.5·rad^2)", "N_2^α²")
    N2_a: jnp.ndarray = _c(-1.0e4, "lbf·ft/(slug^0.5·rad)", "N_2^α")
    N2_de: jnp.ndarray = _c(-2.0e3, "lbf·ft/(slug^0.5·rad)", "N_2^δe")
    N2_0: jnp.ndarray = _c(0.0, "lbf·ft/slug^0.5", "N_2^0")
    N3_a2: jnp.ndarray = _c(1.0e3, "lbf·ft/(slug^0.5·rad^2)", "N_3^α²")
    N3_a: jnp.ndarray = _c(1.2e4, "lbf·ft/(slug^0.5·rad)", "N_3^α")
    N3_de: jnp.ndarray = _c(1.0e3, "lbf·ft/(slug^0.5·rad)", "N_3^δe")
    N3_0: jnp.ndarray = _c(0.0, "lbf·ft/slug^0.5", "N_3^0")
    C_L_eta1: jnp.ndarray = _c(6.0e-3, "1/(ft·slug^0.5)", "C_L^η1")
    C_L_eta2: jnp.ndarray = _c(-5.0e-3, "1/(ft·slug^0.5)", "C_L^η2")
    C_L_eta3: jnp.ndarray = _c(4.0e-3, "1/(ft·slug^0.5)", "C_L^η3")
    C_D_eta1: jnp.ndarray = _c(4.0e-4, "1/(ft·slug^0.5)", "C_D^η1")
    C_D_eta2: jnp.ndarray = _c(-3.0e-4, "1/(ft·slug^0.5)", "C_D^η2")
    C_D_eta3: jnp.ndarray = _c(2.0e-4, "1/(ft·slug^0.5)", "C_D^η3")
    C_M_eta1: jnp.ndarray = _c(-3.0e-3, "1/(ft·slug^0.5)", "C_M^η1")
    C_M_eta2: jnp.ndarray = _c(2.0e-3, "1/(ft·slug^0.5)", "C_M^η2")
    C_M_eta3: jnp.ndarray = _c(-1.0e-3, "1/(ft·slug^0.5)", "C_M^η3")
    C_T_eta1: jnp.ndarray = _c(-20.0, "lbf/(ft^2·slug^0.5)", "C_T^η1 (thrust per unit η1, per span)")
    C_T_eta2: jnp.ndarray = _c(15.0, "lbf/(ft^2·slug^0.5)", "C_T^η2")
    C_T_eta3: jnp.ndarray = _c(-10.0, "lbf/(ft^2·slug^0.5)", "C_T^η3")
    flex_coupling: jnp.ndarray = _c(1.0, "-", "κ: 1 = η acts on L, D, M, T; 0 = rigid-only model", (0.0, 1.0))
    # -- actuators -----------------------------------------------------------------------------------
    Phi_min: jnp.ndarray = _c(0.0, "-", "lowest fuel equivalence ratio", (0.0, 5.0), "Phi_max")
    Phi_max: jnp.ndarray = _c(1.2, "-", "highest fuel equivalence ratio (thermal choking)", (0.0, 5.0))
    de_min: jnp.ndarray = _c(-30.0 * DEG, "rad", "lowest elevator deflection", (-np.pi / 2, np.pi / 2), "de_max")
    de_max: jnp.ndarray = _c(30.0 * DEG, "rad", "highest elevator deflection", (-np.pi / 2, np.pi / 2))
    tau_Phi: jnp.ndarray = _c(0.0, "s", "engine (Φ) time constant, 0: no lag", (0.0, 10.0))
    tau_de: jnp.ndarray = _c(0.0, "s", "elevator time constant, 0: no lag", (0.0, 10.0))
    rate_Phi: jnp.ndarray = _c(INF, "1/s", "Φ rate limit (acts with the lag only)", (0.0, INF))
    rate_de: jnp.ndarray = _c(INF, "rad/s", "elevator rate limit (acts with the lag only)", (0.0, INF))
    # -- nominal initial condition (the trim at this point) -------------------------------------------
    V_trim: jnp.ndarray = _c(7702.0808, "ft/s", "airspeed of the initial trim", (1e3, 2e4))
    h_trim: jnp.ndarray = _c(85000.0, "ft", "altitude of the initial trim", (0.0, 2e5))

    # -- model pieces ---------------------------------------------------------------------------------
    def rho(self, h):
        """Density [slug/ft³], eq. (2)."""
        return self.rho0 * jnp.exp(-(h - self.h0) / self.hs)

    def qbar(self, V, h):
        """Dynamic pressure [lbf/ft²]."""
        return 0.5 * self.rho(h) * V * V

    def modal_forces(self, alpha, delta_e):
        """Generalized forces N_1..N_3, eq. (3e)."""
        a2 = alpha * alpha
        return jnp.stack(
            [
                self.N1_a2 * a2 + self.N1_a * alpha + self.N1_de * delta_e + self.N1_0,
                self.N2_a2 * a2 + self.N2_a * alpha + self.N2_de * delta_e + self.N2_0,
                self.N3_a2 * a2 + self.N3_a * alpha + self.N3_de * delta_e + self.N3_0,
            ]
        )

    def omegas(self):
        return jnp.stack([self.omega1, self.omega2, self.omega3])

    def zetas(self):
        return jnp.stack([self.zeta1, self.zeta2, self.zeta3])

    def forces(self, V, h, alpha, Phi, delta_e, eta):
        """``(L, D, M, T)`` per unit span [lbf/ft, lbf/ft, lbf·ft/ft, lbf/ft], eq. (3a)–(3d);
        ``eta`` = (η1, η2, η3)."""
        k = self.flex_coupling
        qS = self.qbar(V, h) * self.S
        a2 = alpha * alpha
        CL = (
            self.C_L_a * alpha
            + self.C_L_de * delta_e
            + self.C_L_0
            + k * (self.C_L_eta1 * eta[0] + self.C_L_eta2 * eta[1] + self.C_L_eta3 * eta[2])
        )
        CD = (
            self.C_D_a2 * a2
            + self.C_D_a * alpha
            + self.C_D_de2 * delta_e * delta_e
            + self.C_D_de * delta_e
            + self.C_D_0
            + k * (self.C_D_eta1 * eta[0] + self.C_D_eta2 * eta[1] + self.C_D_eta3 * eta[2])
        )
        CM = (
            self.C_M_a2 * a2
            + self.C_M_a * alpha
            + self.C_M_0
            + self.c_e * delta_e
            + k * (self.C_M_eta1 * eta[0] + self.C_M_eta2 * eta[1] + self.C_M_eta3 * eta[2])
        )
        T = (
            (self.beta1 * Phi + self.beta2) * a2 * alpha
            + (self.beta3 * Phi + self.beta4) * a2
            + (self.beta5 * Phi + self.beta6) * alpha
            + self.beta7 * Phi
            + self.beta8
            + k * (self.C_T_eta1 * eta[0] + self.C_T_eta2 * eta[1] + self.C_T_eta3 * eta[2])
        )
        return qS * CL, qS * CD, self.z_T * T + qS * self.cbar * CM, T

    def thrust_gain(self, alpha):
        """∂T/∂Φ = β1α³ + β3α² + β5α + β7 [lbf/ft] (the thrust is affine in Φ)."""
        return ((self.beta1 * alpha + self.beta3) * alpha + self.beta5) * alpha + self.beta7

    def effective_inputs(self, x, u):
        """The (Φ, δe) that act on the vehicle: actuator states with lag, else the clipped input."""
        Phi = jnp.where(self.tau_Phi > 0, x[IX["Phi_a"]], u[0])
        de = jnp.where(self.tau_de > 0, x[IX["delta_e_a"]], u[1])
        return Phi, de

    def rigid_flex_rates(self, x, Phi, delta_e):
        """Derivatives of (V, h, γ, θ, Q, η1, η̇1, …, η̇3) for acting inputs, eq. (1)."""
        V, h, gam, theta, Q = x[0], x[1], x[2], x[3], x[4]
        eta, deta = x[5:11:2], x[6:11:2]
        alpha = theta - gam
        L, D, M, T = self.forces(V, h, alpha, Phi, delta_e, eta)
        dV = (T * jnp.cos(alpha) - D) / self.m - self.g * jnp.sin(gam)
        dh = V * jnp.sin(gam)
        dgam = (L + T * jnp.sin(alpha)) / (self.m * V) - self.g * jnp.cos(gam) / V
        dQ = M / self.Iyy
        w, z = self.omegas(), self.zetas()
        ddeta = -2.0 * z * w * deta - w * w * eta + self.modal_forces(alpha, delta_e)
        flex = jnp.stack([deta, ddeta], axis=-1).reshape(-1)
        return jnp.concatenate([jnp.stack([dV, dh, dgam, Q, dQ]), flex])

    # -- contract ---------------------------------------------------------------------------------------
    def saturate(self, u):
        return jnp.stack([jnp.clip(u[0], self.Phi_min, self.Phi_max), jnp.clip(u[1], self.de_min, self.de_max)])

    def output(self, x):
        return jnp.concatenate([x[:5], (x[3] - x[2])[None]])

    def dynamics(self, t, x, u, d):
        Phi, de = self.effective_inputs(x, u)
        a = x[IX["Phi_a"] :]
        tau = jnp.stack([self.tau_Phi, self.tau_de])
        rate = jnp.stack([self.rate_Phi, self.rate_de])
        da = jnp.where(tau > 0, jnp.clip((u - a) / jnp.maximum(tau, 1e-9), -rate, rate), 0.0)
        return jnp.concatenate([self.rigid_flex_rates(x, Phi, de), da])

    def initial_state(self):
        from ._trim import trim_state

        return trim_state(self, self.V_trim, self.h_trim)
