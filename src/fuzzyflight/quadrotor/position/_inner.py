"""Inner loops (altitude + attitude): sliding mode, and ONE adaptive feedback linearization
composed with a mass law (nominal mass → FLC; Lyapunov/KYP law with a constant γ → AFLC, with a
fuzzy γ(Z) → AFFLC).

Feedback linearization (reference sheet ``quadrotor.md`` §2.2–2.3), e = ref − measured::

    v_z = z̈_d + k_dz ė_z + k_pz e_z,   w = g + v_z,   U1 = m̂ w / (cφ cθ)
    v_φ = φ̈_d + k_dφ ė_φ + k_pφ e_φ,   U2 = (v_φ − a1 θ̇ψ̇ − a2 θ̇Ω_r) / b1      (θ, ψ alike)

Adaptive law (Lyapunov/KYP): with E = (e_z, ė_z) the error obeys Ė = A E − B (m̃/m) w,
A = [[0, 1], [−k_pz, −k_dz]]; G(s) = (c2 s + c1)/(s² + k_dz s + k_pz) is SPR iff
0 < c1 < k_dz c2, so P = Pᵀ > 0 with AᵀP + PA = −Q, PB = Cᵀ exists, and
V = EᵀPE + m̃²/(γ m) gives V̇ = −EᵀQE for::

    Z = c1 e_z + c2 ė_z,     dm̂/dt = γ(Z) · Z · w − σ γ (m̂ − m_0),   m̂ ∈ [m_min, m_max] (projection)

Sliding mode (Bouabdallah 2005 style, §2.6; the law: :func:`._smc.sliding_mode`): s = ė + λ e and
U1 = m_0 (g + z̈_d + λ ė_z + k sat(s/Φ) + η s)/(cφcθ), U2 = (φ̈_d + λ ė_φ − a1θ̇ψ̇ − a2θ̇Ω_r +
k sat(s/Φ) + η s)/b1, and likewise for θ, ψ.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.params import param
from fuzzyflight.core.pytree import pytree_dataclass, static

_G = dict(bounds=(0.0, 1e5), tunable=True, scale="log")


def gain(default, unit, doc, lo=0.1, hi=100.0):
    return param(default, unit=unit, doc=doc, tune_bounds=(lo, hi), **_G)


@dataclasses.dataclass(frozen=True)
class FLGains:
    """PD gains of the linearized channels (the seed's K1 = K2 = diag(10))."""

    kp_z: jnp.ndarray = gain(10.0, "1/s^2", "altitude proportional gain k_pz")
    kd_z: jnp.ndarray = gain(10.0, "1/s", "altitude derivative gain k_dz")
    kp_att: jnp.ndarray = gain(10.0, "1/s^2", "roll/pitch proportional gain k_pφ = k_pθ")
    kd_att: jnp.ndarray = gain(10.0, "1/s", "roll/pitch derivative gain k_dφ = k_dθ")
    kp_psi: jnp.ndarray = gain(10.0, "1/s^2", "yaw proportional gain k_pψ")
    kd_psi: jnp.ndarray = gain(10.0, "1/s", "yaw derivative gain k_dψ")


@dataclasses.dataclass(frozen=True)
class SMCGains:
    """Sliding-mode gains of the inner channels (the seed's "gains = 10")."""

    lam_z: jnp.ndarray = gain(10.0, "1/s", "altitude surface slope λ_z")
    k_z: jnp.ndarray = gain(10.0, "m/s^2", "altitude switching gain k_z")
    lam_att: jnp.ndarray = gain(10.0, "1/s", "roll/pitch surface slope λ_φ = λ_θ")
    k_att: jnp.ndarray = gain(10.0, "rad/s^2", "roll/pitch switching gain k_φ = k_θ")
    lam_psi: jnp.ndarray = gain(10.0, "1/s", "yaw surface slope λ_ψ")
    k_psi: jnp.ndarray = gain(10.0, "rad/s^2", "yaw switching gain k_ψ")
    eta_in: jnp.ndarray = param(
        0.0,
        unit="1/s",
        doc="inner linear reaching gain η",
        bounds=(0.0, 1e4),
        tunable=True,
        scale="linear",
        tune_bounds=(0.0, 20.0),
    )
    phi_z: jnp.ndarray = param(
        0.05,
        unit="m/s",
        doc="altitude boundary layer Φ_z",
        bounds=(1e-6, 1e3),
        tunable=True,
        scale="log",
        tune_bounds=(0.005, 5.0),
    )
    phi_att: jnp.ndarray = param(
        0.05,
        unit="rad/s",
        doc="attitude boundary layer Φ_att",
        bounds=(1e-6, 1e3),
        tunable=True,
        scale="log",
        tune_bounds=(0.005, 5.0),
    )


@dataclasses.dataclass(frozen=True)
class AdaptGains:
    """Adaptive-law parameters shared by AFLC and AFFLC."""

    c1: jnp.ndarray = param(
        1.0,
        unit="1/s",
        doc="output-error weight on e_z (SPR: 0 < c1 < k_dz c2)",
        bounds=(1e-9, 1e4),
        tunable=True,
        scale="log",
        tune_bounds=(0.05, 20.0),
    )
    c2: jnp.ndarray = param(
        1.0,
        unit="-",
        doc="output-error weight on ė_z",
        bounds=(1e-9, 1e4),
        tunable=True,
        scale="log",
        tune_bounds=(0.05, 20.0),
    )
    m_min: jnp.ndarray = param(0.5, unit="kg", doc="projection lower bound of m̂", bounds=(1e-3, 1e3), at_most="m_max")
    m_max: jnp.ndarray = param(8.0, unit="kg", doc="projection upper bound of m̂", bounds=(1e-3, 1e3))
    sigma_mod: jnp.ndarray = param(
        0.0, unit="1/s·1/γ", doc="σ-modification towards the nominal mass", bounds=(0.0, 1e3)
    )


# -- channel laws ---------------------------------------------------------------------------
def thrust_tilt(phi, theta):
    """cφ cθ, floored at 0.1 so a large tilt cannot demand unbounded thrust."""
    return jnp.maximum(jnp.cos(phi) * jnp.cos(theta), 0.1)


def thrust(m, w, phi, theta):
    """Total thrust ``U1 = m w/(cφcθ)`` (≥ 0) for the desired vertical acceleration plus gravity ``w``."""
    return jnp.maximum(m * w / thrust_tilt(phi, theta), 0.0)


def fl_altitude(kp, kd, e, de, acc_ref, phi, theta, m_hat, grav):
    """FL thrust ``U1 = m̂ (g + v_z)/(cφcθ)`` (≥ 0) and the regressor ``w = g + v_z``."""
    w = grav + acc_ref + kd * de + kp * e
    return thrust(m_hat, w, phi, theta), w


def attitude_torques(v, rates, om_r, c):
    """``(U2, U3, U4)`` that cancel the nominal couplings for desired angular accelerations ``v``."""
    dphi, dtheta, dpsi = rates
    U2 = (v[0] - c["a1"] * dtheta * dpsi - c["a2"] * dtheta * om_r) / c["b1"]
    U3 = (v[1] - c["a3"] * dphi * dpsi + c["a4"] * dphi * om_r) / c["b2"]
    U4 = (v[2] - c["a5"] * dphi * dtheta) / c["b3"]
    return U2, U3, U4


def fl_attitude_accel(kp, kd, e, de, acc_ref):
    return acc_ref + kd * de + kp * e


@pytree_dataclass
class NominalMass:
    """No adaptation (fl-nominal, flc): m̂ stays at its initial (nominal) value; γ = Z = 0."""

    def __call__(self, m_hat, e, de, w, dt, m0):
        zero = 0.0 * e
        return m_hat + zero, zero, zero


@pytree_dataclass
class LyapunovMass:
    """The Lyapunov/KYP mass law (AFLC, AFFLC) with an adaptation-gain policy ``gamma`` (``Z -> γ``).

    One explicit-Euler step of dm̂/dt = γ(Z) (Z w − σ (m̂ − m0)), Z = c1 e_z + c2 ė_z, projected onto
    [m_min, m_max]; returns ``(m̂_next, γ, Z)``.
    """

    c1: jnp.ndarray = None
    c2: jnp.ndarray = None
    sigma_mod: jnp.ndarray = None
    m_min: jnp.ndarray = None
    m_max: jnp.ndarray = None
    gamma: object = None

    @classmethod
    def of(cls, a: AdaptGains, gamma) -> "LyapunovMass":
        return cls(c1=a.c1, c2=a.c2, sigma_mod=a.sigma_mod, m_min=a.m_min, m_max=a.m_max, gamma=gamma)

    def __call__(self, m_hat, e, de, w, dt, m0):
        Z = self.c1 * e + self.c2 * de
        gamma = self.gamma(Z)
        dm = gamma * (Z * w - self.sigma_mod * (m_hat - m0))
        return jnp.clip(m_hat + dt * dm, self.m_min, self.m_max), gamma, Z


def kyp_certificate(kp, kd, c1, c2):
    """Lyapunov certificate of the adaptive altitude loop (KYP lemma), in closed form.

    Error dynamics Ė = A E − B (m̃/m) w, E = (e_z, ė_z), A = [[0, 1], [−k_p, −k_d]], B = (0, 1)ᵀ, with
    the output Z = C E, C = (c1, c2). G(s) = C (sI − A)⁻¹ B = (c2 s + c1)/(s² + k_d s + k_p) is strictly
    positive real iff k_p, k_d, c1, c2 > 0 and c1 < k_d c2; then::

        P = [[c1 k_d + c2 k_p, c1], [c1, c2]],   Q = diag(2 c1 k_p, 2 (c2 k_d − c1))

    satisfy P = Pᵀ > 0, AᵀP + PA = −Q < 0 and PB = Cᵀ, so V = EᵀPE + m̃²/(γ m) has V̇ = −EᵀQE under the
    law dm̂/dt = γ Z w (constant γ).

    Returns
    -------
    (A, B, C, P, Q) as NumPy arrays.

    Raises
    ------
    ConfigError
        When G(s) is not SPR (no such certificate exists).
    """
    kp, kd, c1, c2 = (float(np.asarray(v)) for v in (kp, kd, c1, c2))
    if not (kp > 0 and kd > 0 and c1 > 0 and c2 > 0 and c1 < kd * c2):
        raise ConfigError(
            f"G(s) = (c2 s + c1)/(s² + k_d s + k_p) is not SPR: needs k_p, k_d, c1, c2 > 0 and "
            f"c1 < k_d c2, got k_p={kp:g}, k_d={kd:g}, c1={c1:g}, c2={c2:g}"
        )
    A = np.array([[0.0, 1.0], [-kp, -kd]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[c1, c2]])
    P = np.array([[c1 * kd + c2 * kp, c1], [c1, c2]])
    Q = np.diag([2.0 * c1 * kp, 2.0 * (c2 * kd - c1)])
    return A, B, C, P, Q


# -- reference filter for the attitude commands ----------------------------------------------------
def filter_step(state, target, wn, dt):
    """Critically damped second-order filter of a command: returns (new (p, v), (p, v, a)).

    ``p̈ = wn² (target − p) − 2 wn ṗ`` (semi-implicit Euler); gives smooth φ_d, φ̇_d, φ̈_d.
    """
    p, v = state[0], state[1]
    a = wn * wn * (target - p) - 2.0 * wn * v
    v_new = v + dt * a
    p_new = p + dt * v_new
    return jnp.stack([p_new, v_new]), (p, v, a)


# -- adaptation-gain policies -------------------------------------------------------------------
@pytree_dataclass
class ConstantGamma:
    """γ constant (AFLC)."""

    gamma: jnp.ndarray = None

    def __call__(self, Z):
        return self.gamma + 0.0 * Z


#: Nodes of the γ(Z) lookup table on the normalised input Z_n ∈ [−1, 1].
TABLE_NODES = 2001


@pytree_dataclass
class FuzzyGamma:
    """γ(Z) = γ_min + (γ_max − γ_min) · γ_n(clip(Z / Z_max, −1, 1)) (AFFLC).

    ``γ_n`` is a normalised Mamdani system [−1, 1] → [0, 1] built with :mod:`fuzzyflight.fuzzy`.
    With ``online = False`` (default) it is evaluated from a table of the FIS sampled at
    :data:`TABLE_NODES` points (linear interpolation; the table is rebuilt whenever the membership
    configuration changes), the usual embedded implementation of a one-input FIS; with
    ``online = True`` the FIS itself (201-point centroid) runs every control step.
    """

    fis: object = None
    table: jnp.ndarray = None
    z_max: jnp.ndarray = None
    gamma_min: jnp.ndarray = None
    gamma_max: jnp.ndarray = None
    online: bool = static(False)

    def normalised(self, zn):
        if self.online:
            return self.fis(zn)
        n = self.table.shape[-1]
        u = (zn + 1.0) * (0.5 * (n - 1))  # uniform grid: direct index, no search
        i = jnp.clip(jnp.floor(u), 0, n - 2).astype(jnp.int32)
        f = u - i
        return self.table[i] * (1.0 - f) + self.table[i + 1] * f

    def __call__(self, Z):
        zn = jnp.clip(Z / self.z_max, -1.0, 1.0)
        return self.gamma_min + (self.gamma_max - self.gamma_min) * self.normalised(zn)


def gamma_table(fis, n: int = TABLE_NODES) -> jnp.ndarray:
    """The normalised FIS sampled on ``n`` evenly spaced points of [−1, 1]."""
    return jnp.asarray(fis(jnp.linspace(-1.0, 1.0, n)))


# -- the classical fuzzy linearization controller (flc): FL plus a fuzzy PI term ----------------
@dataclasses.dataclass(frozen=True)
class FuzzyPIGains:
    """Scalings of the incremental fuzzy PI term of ``flc`` (the paper gives none; docs/assumptions.md)."""

    k_fi: jnp.ndarray = param(
        10.0,
        unit="m/s^3",
        doc="fuzzy PI output scaling K_u (dξ/dt = K_u F(e_n, ė_n))",
        bounds=(0.0, 1e4),
        tunable=True,
        scale="log",
        tune_bounds=(0.1, 100.0),
    )
    e_n: jnp.ndarray = param(
        0.5,
        unit="m",
        doc="fuzzy PI error normalisation E (e_n = clip(e_z/E, ±1))",
        bounds=(1e-6, 1e3),
        tunable=True,
        scale="log",
        tune_bounds=(0.01, 5.0),
    )
    de_n: jnp.ndarray = param(
        0.5,
        unit="m/s",
        doc="fuzzy PI error-rate normalisation DE (ė_n = clip(ė_z/DE, ±1))",
        bounds=(1e-6, 1e3),
        tunable=True,
        scale="log",
        tune_bounds=(0.01, 5.0),
    )


_PI_LEVELS = {-1.0: "NB", -0.5: "NS", 0.0: "ZE", 0.5: "PS", 1.0: "PB"}


def fuzzy_pi_fis():
    """The 3 × 3 MacVicar-Whelan rule base of the incremental fuzzy PI controller, as a zero-order
    Sugeno system on the normalised (e_n, ė_n) ∈ [−1, 1]²: triangular sets N, Z, P on each input,
    rule (i, j) → (i + j)/2 ∈ {−1, −½, 0, ½, 1}, product AND, weighted average. On [−1, 1]² this is
    F = (e_n + ė_n)/2 exactly (bilinear interpolation of an additive table), saturating outside."""
    from fuzzyflight.fuzzy import sugeno

    sets = {"N": ("trimf", [-2.0, -1.0, 0.0]), "Z": ("trimf", [-1.0, 0.0, 1.0]), "P": ("trimf", [0.0, 1.0, 2.0])}
    lv = {"N": -1.0, "Z": 0.0, "P": 1.0}
    out = ("du", (-1.0, 1.0), {n: ("constant", [v]) for v, n in _PI_LEVELS.items()})
    rules = [f"if e is {a} and de is {b} then du is {_PI_LEVELS[(lv[a] + lv[b]) / 2]}" for a in lv for b in lv]
    return sugeno([("e", (-1.0, 1.0), sets), ("de", (-1.0, 1.0), sets)], [out], rules, name="flc_fuzzy_pi")


def fuzzy_pi_step(fis, xi, e, de, g: FuzzyPIGains, dt):
    """One step of the fuzzy PI state ``ξ ← ξ + T K_u F(clip(e/E), clip(ė/DE))`` [m/s²]."""
    x = jnp.stack([jnp.clip(e / g.e_n, -1.0, 1.0), jnp.clip(de / g.de_n, -1.0, 1.0)])
    return xi + dt * g.k_fi * jnp.reshape(fis(x), ())
