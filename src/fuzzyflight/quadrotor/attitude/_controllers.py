"""The three seed-001 controllers, one implementation composed from parts.

:class:`AttitudeMPC` is the T-S fuzzy MPC core; its parts (:mod:`._parts`) are an estimator,
a disturbance observer, a horizon policy and an output-weight policy. The registered
classes only fix the composition (:meth:`AttitudeMPC.parts`):

============ ========== ============== ================= ===================
controller   estimator  observer       horizon           weight W
============ ========== ============== ================= ===================
``smpc``     UKF        none           fixed N_p         fixed
``afsmpc``   AUKF       none           adaptive (rule)   Q-learning
``do-afsmpc``AUKF       discrete DO    adaptive (rule)   Q-learning
============ ========== ============== ================= ===================

One control step at sample k (t = k t_s), measurement y(k) = [φ, θ, ψ] + noise:

1. x̂(k) from the (A)UKF on the nominal nonlinear model, torque u(k−1) + d̂(k−1) held;
2. d̂(k) from the observer (0 without one), with the filter's one-step prediction
   f(x̂(k−1), u(k−1) + d̂(k−1)) (its central propagated sigma point);
3. the tracking error e(k) = r(k) − y(k) (seed: from the measured outputs); N_p(k) from the
   horizon policy, W(k) from the weight policy (Q-update of the last step);
4. T-S blend (A, B, R)(x̂) = Σ h_i (A_i, B_i, R_i), frozen over the horizon;
5. condensed prediction Ŷ = Φ x̂ + Γ_c R + G U (Liuping Wang 2009), the seed's cost
   J = YᵀQY + UᵀWU with Y the predicted error r(k+j) − ŷ(k+j), j ≤ N_p, Q = q_y I and the
   (learned) W on the inputs, plus an optional ΔUᵀR̄ΔU (r_du, 0 by default); QP with
   |u| ≤ u_max and |Δu| ≤ Δu_max, solved in u_c = u − F_d d̂ (bounds shifted by F_d d̂),
   so that the applied u = u_c + F_d d̂ (F_d = −I) meets every bound;
6. the reference preview r(k+j) is the Taylor expansion of the current reference signals
   and their derivatives to ``preview_order``.
"""

from __future__ import annotations

import abc
import dataclasses
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from ...core.controller import Controller, Outputs
from ...core.errors import ConfigError
from ...core.params import param
from ...core.pytree import pytree_dataclass, static
from ...core.signals import Signal
from ...estimation import adaptive_noise, merwe_scaled_sigma_points
from ...optim import MPCSolution, discretiser, mpc_solve_tv, q_init
from . import _parts as parts
from ._model import QuadrotorAttitude, rk4_flow
from ._ts import TSModel, ts_model

AXES = ("phi", "theta", "psi")
#: The measured angles, read by name (the plant measures exactly these three).
_Y = Outputs.of(QuadrotorAttitude)
REFERENCES = tuple(f"{p}{a}" for a in AXES for p in ("", "d", "d2"))
TELEMETRY = tuple(
    sorted(
        [
            Signal("Np", "-", "prediction horizon N_p"),
            Signal("W", "1/(N·m)^2", "input weight W of J = YᵀQY + UᵀWU"),
            Signal("qp_status", "-", "QP status (0 optimal, 1 iteration limit, 2 infeasible)"),
            Signal("qp_iterations", "-", "QP iterations"),
        ]
        + [Signal(f"d_hat_{a}", "N·m", f"disturbance estimate, {a} axis") for a in AXES]
        + [
            Signal(f"x_hat_{s}", u, f"UKF estimate of {s}")
            for s, u in (
                ("phi", "rad"),
                ("theta", "rad"),
                ("psi", "rad"),
                ("p", "rad/s"),
                ("q", "rad/s"),
                ("r", "rad/s"),
            )
        ]
        + [Signal(f"u_c_{a}", "N·m", f"MPC torque before compensation, {a} axis") for a in AXES],
        key=lambda s: s.name,
    )
)


@pytree_dataclass
class AttitudeMPCState:
    """Controller state: part states, last applied torque and the QP warm start."""

    est: object
    obs: object
    horizon: object
    weight: object
    u_prev: jax.Array
    du_prev: jax.Array
    d_prev: jax.Array
    warm: MPCSolution


@dataclasses.dataclass(frozen=True)
class MPCGains:
    """Gains of the MPC core, the UKF and the stochastic model (every controller)."""

    nominal: QuadrotorAttitude = None
    ts: float = static(0.2)
    Nc: int = static(3)
    Np_max: int = static(15)
    preview_order: int = static(2)
    Np: jnp.ndarray = param(
        6.0,
        unit="-",
        doc="prediction horizon N_p (Table 2: 6); fixed, or the adaptive start",
        bounds=(1.0, 15.0),
        kind="integer",
    )
    q_y: jnp.ndarray = param(
        1.0, unit="1/rad^2", doc="output-error weight Q = q_y I of J = YᵀQY + UᵀWU", bounds=(1e-9, 1e6)
    )
    W: jnp.ndarray = param(
        0.01,
        unit="1/(N·m)^2",
        doc="input weight W of J = YᵀQY + UᵀWU (fixed, or the Q-learning start)",
        bounds=(1e-9, 1e6),
        tunable=True,
        scale="log",
        tune_bounds=(1e-4, 1.0),
    )
    r_du: jnp.ndarray = param(
        0.0, unit="1/(N·m)^2", doc="input-rate weight R̄ (not in the seed's cost: 0)", bounds=(0.0, 1e6)
    )
    du_max: jnp.ndarray = param(
        0.709, unit="N·m", doc="|Δu| bound per sample, roll and pitch (0.6 u_max)", bounds=(1e-6, 100.0)
    )
    du_max_psi: jnp.ndarray = param(
        0.709, unit="N·m", doc="|Δu| bound per sample, yaw (as printed)", bounds=(1e-6, 100.0)
    )
    sigma_mf: jnp.ndarray = param(
        float(np.pi / 8), unit="rad", doc="Gaussian membership width σ on φ and θ", bounds=(1e-3, 10.0)
    )
    q_angle: jnp.ndarray = param(
        1e-6, unit="rad^2", doc="UKF process noise variance, angles (per t_s)", bounds=(1e-15, 1.0)
    )
    q_rate: jnp.ndarray = param(
        0.05, unit="(rad/s)^2", doc="UKF process noise variance, rates (per t_s)", bounds=(1e-15, 10.0)
    )
    r_meas: jnp.ndarray = param(
        4e-6, unit="rad^2", doc="UKF measurement noise variance R (initial R̂ for AUKF)", bounds=(1e-15, 1.0)
    )
    ukf_alpha: float = static(0.5)  # Merwe sigma-point spread α (static: the weights are built once)


@dataclasses.dataclass(frozen=True)
class AdaptiveGains:
    """Adaptive horizon, AUKF forgetting factor and Q-learning of W (``afsmpc``, ``do-afsmpc``)."""

    e_th: jnp.ndarray = param(
        0.05,
        unit="rad",
        doc="error threshold ε of the adaptive horizon on e = ‖r − y‖; "
        "also the error scale of the Q-state bins and the reward",
        bounds=(1e-6, 10.0),
    )
    dN: jnp.ndarray = param(1.0, unit="-", doc="adaptive-horizon step", bounds=(0.0, 14.0), kind="integer")
    Np_min: jnp.ndarray = param(
        1.0, unit="-", doc="shortest adaptive horizon (seed: 1)", bounds=(1.0, 15.0), kind="integer", at_most="Np_top"
    )
    Np_top: jnp.ndarray = param(
        10.0,
        unit="-",
        doc="longest adaptive horizon (seed: none; at most the built N_p,max = 15)",
        bounds=(1.0, 15.0),
        kind="integer",
    )
    kappa_R: jnp.ndarray = param(10.0, unit="-", doc="AUKF band: R̂ stays within [R₀/κ, κR₀]", bounds=(1.0, 1e6))
    b_aukf: jnp.ndarray = param(0.97, unit="-", doc="Sage–Husa forgetting factor b", bounds=(0.5, 0.9999))
    alpha: jnp.ndarray = param(0.3, unit="-", doc="Q-learning rate α (Table 3)", bounds=(1e-6, 1.0))
    gamma: jnp.ndarray = param(0.6, unit="-", doc="Q-learning discount γ (Table 3)", bounds=(0.0, 1.0))
    epsilon: jnp.ndarray = param(0.35, unit="-", doc="initial exploration ε (Table 3)", bounds=(0.0, 1.0))
    eps_decay: jnp.ndarray = param(0.997, unit="-", doc="ε decay per step (Table 3)", bounds=(1e-6, 1.0))
    eps_min: jnp.ndarray = param(
        0.02, unit="-", doc="final exploration ε (Table 3)", bounds=(0.0, 1.0), at_most="epsilon"
    )
    beta: jnp.ndarray = param(
        0.01,
        unit="1/(N·m)^2",
        doc="W step per action β",
        bounds=(0.0, 1e6),
        tunable=True,
        scale="log",
        tune_bounds=(1e-4, 0.1),
    )
    W_min: jnp.ndarray = param(0.001, unit="1/(N·m)^2", doc="lowest W", bounds=(1e-9, 1e6), at_most="W_max")
    W_max: jnp.ndarray = param(0.2, unit="1/(N·m)^2", doc="highest W", bounds=(1e-9, 1e6))
    w1: jnp.ndarray = param(1.0, unit="-", doc="reward weight of r_t (tracking)", bounds=(0.0, 1e3))
    w2: jnp.ndarray = param(0.1, unit="-", doc="reward weight of r_s (smoothness)", bounds=(0.0, 1e3))
    w3: jnp.ndarray = param(0.5, unit="-", doc="reward weight of r_i (improvement)", bounds=(0.0, 1e3))
    c_v: jnp.ndarray = param(
        1.0, unit="-", doc="weight of the volatility term r_v = −c_v‖(Δu_k − Δu_{k−1})/Δu_max‖²", bounds=(0.0, 1e3)
    )
    c_p: jnp.ndarray = param(0.5, unit="-", doc="r_p bonus when ‖e‖ < tol·e_th", bounds=(0.0, 1e3))
    tol: jnp.ndarray = param(0.4, unit="-", doc="precision threshold of r_p, as a fraction of e_th", bounds=(0.0, 1.0))


@dataclasses.dataclass(frozen=True)
class ObserverGains:
    """Disturbance observer (``do-afsmpc``)."""

    ell: jnp.ndarray = param(0.5, unit="-", doc="observer gain ℓ (F G = ℓ I), 0 < ℓ ≤ 1", bounds=(1e-6, 1.0))


#: Q-learning state bins: ‖e‖ and its one-step change, in units of the error scale e_th.
E_BINS = (0.2, 0.6, 1.2)
DE_BINS = (-0.04, 0.04)


class AttitudeMPC(Controller):
    """T-S fuzzy MPC core; subclasses fix the composition in :meth:`parts`."""

    plants: ClassVar = ("quadrotor-attitude",)
    telemetry_signals: ClassVar = TELEMETRY
    reference_signals: ClassVar = REFERENCES

    @classmethod
    def create(cls, plant, control_period, **gains):
        if not isinstance(plant, QuadrotorAttitude):
            raise ConfigError(f"controller {cls.name!r} needs the quadrotor-attitude plant")
        return cls(nominal=plant, ts=float(control_period), **gains)

    @abc.abstractmethod
    def parts(self) -> tuple[parts.Estimator, parts.Observer, parts.Horizon, parts.Weight]:
        """The composition: (estimator, observer, horizon, weight)."""

    # -- shared pieces -------------------------------------------------------------------
    def ts_model(self) -> TSModel:
        return ts_model(self.nominal.J, self.ts, self.sigma_mf)

    def _noise(self):
        Q = jnp.diag(jnp.concatenate([jnp.full(3, self.q_angle), jnp.full(3, self.q_rate)]))
        R = jnp.eye(3) * self.r_meas
        return Q, R

    def _pts(self):
        return merwe_scaled_sigma_points(6, float(self.ukf_alpha), 2.0, 0.0, factor="lapack")

    def _fx(self, x, tau):
        return rk4_flow(x, tau, self.nominal.J, self.ts)

    @staticmethod
    def _hx(x):
        return x[:3]

    def _limits(self):
        u_max = self.nominal.torque_limits()
        du_max = jnp.stack([self.du_max, self.du_max, self.du_max_psi])
        return u_max, du_max

    def _preview(self, r):
        """(Np_max, 3) reference preview: Taylor expansion of r to ``preview_order``."""
        tau = self.ts * jnp.arange(1, self.Np_max + 1)[:, None]
        out = jnp.stack([r[a] for a in AXES])[None, :] + 0.0 * tau
        if self.preview_order >= 1:
            out = out + tau * jnp.stack([r["d" + a] for a in AXES])[None, :]
        if self.preview_order >= 2:
            out = out + 0.5 * tau**2 * jnp.stack([r["d2" + a] for a in AXES])[None, :]
        return out

    # -- contract ------------------------------------------------------------------------
    def init(self, y0, r0):
        est, obs, hor, wgt = self.parts()
        x0 = jnp.concatenate([_Y.vector(y0, *AXES), jnp.zeros(3)])
        P0 = jnp.diag(jnp.concatenate([jnp.full(3, 10.0 * self.r_meas), jnp.full(3, 0.01)]))
        n = 2 * self.Nc * 3
        warm = MPCSolution(
            u=jnp.zeros(3),
            U=jnp.zeros((self.Nc, 3)),
            status=jnp.zeros((), jnp.int32),
            active_upper=jnp.zeros(n, bool),
            active_lower=jnp.zeros(n, bool),
            iterations=jnp.zeros((), jnp.int32),
            max_violation=jnp.zeros(()),
            cost=jnp.zeros(()),
        )
        return AttitudeMPCState(
            est=est.init(x0, P0),
            obs=obs.init(),
            horizon=hor.init(),
            weight=wgt.init(),
            u_prev=jnp.zeros(3),
            du_prev=jnp.zeros(3),
            d_prev=jnp.zeros(3),
            warm=warm,
        )

    def step(self, state, t, y, r, key):
        est, obs, hor, wgt = self.parts()
        angles = _Y.vector(y, *AXES)
        est_s, x_hat, x_pred = est.step(state.est, angles, self._fx, self._hx, state.u_prev + state.d_prev)
        d_hat = obs.estimate(state.obs, x_hat, x_pred)
        e = jnp.stack([r[a] for a in AXES]) - angles
        hor_s, Np = hor.step(state.horizon, jnp.linalg.norm(e))
        u_max, du_max = self._limits()
        wgt_s, W = wgt.step(state.weight, e, state.du_prev, key)
        A, B, R = self.ts_model().blended(x_hat)
        # u = u_c + F_d d̂ with F_d = −I: solve in u_c with the bounds shifted by d̂
        sol, _ = mpc_solve_tv(
            A,
            B,
            R,
            x_hat,
            state.u_prev + d_hat,
            self._preview(r),
            Q=jnp.eye(3) * self.q_y,
            W=jnp.eye(3) * W,
            Cy=jnp.eye(3, 6),
            S=jnp.eye(3) * self.r_du,
            Nc=self.Nc,
            Np_max=self.Np_max,
            Np=Np,
            u_min=-u_max + d_hat,
            u_max=u_max + d_hat,
            du_min=-du_max,
            du_max=du_max,
            warm=state.warm,
        )
        u = sol.u - d_hat
        obs_s = obs.advance(state.obs, B, d_hat)
        tel = dict(
            Np=Np.astype(jnp.float64),
            W=W,
            qp_status=sol.status.astype(jnp.float64),
            qp_iterations=sol.iterations.astype(jnp.float64),
        )
        tel.update({f"d_hat_{a}": d_hat[i] for i, a in enumerate(AXES)})
        tel.update({f"x_hat_{s}": x_hat[i] for i, s in enumerate(("phi", "theta", "psi", "p", "q", "r"))})
        tel.update({f"u_c_{a}": sol.u[i] for i, a in enumerate(AXES)})
        new = AttitudeMPCState(
            est=est_s,
            obs=obs_s,
            horizon=hor_s,
            weight=wgt_s,
            u_prev=u,
            du_prev=u - state.u_prev,
            d_prev=d_hat,
            warm=sol,
        )
        return new, u, tel


def _reward(g) -> parts.RewardWeights:
    return parts.RewardWeights(w1=g.w1, w2=g.w2, w3=g.w3, c_v=g.c_v, c_p=g.c_p, tol=g.tol, e_n=g.e_th, du_n=g.du_max)


def _adaptive_parts(g: AttitudeMPC):
    Q, R = g._noise()
    est = parts.AUKFEstimator(
        Q=Q, R=R, pts=g._pts(), cfg=adaptive_noise("sage_husa", estimate="R", b=0.97), kappa=g.kappa_R
    )
    est = dataclasses.replace(est, cfg=dataclasses.replace(est.cfg, b=jnp.asarray(g.b_aukf)))
    hor = parts.AdaptiveHorizon(Np0=g.Np, e_th=g.e_th, dN=g.dN, Np_min=g.Np_min, Np_max=g.Np_top)
    disc = discretiser([list(E_BINS), list(DE_BINS)])
    table = q_init(disc.n_states, 3)
    table = dataclasses.replace(
        table,
        alpha=jnp.asarray(g.alpha),
        gamma=jnp.asarray(g.gamma),
        epsilon=jnp.asarray(g.epsilon),
        eps_decay=jnp.asarray(g.eps_decay),
        eps_min=jnp.asarray(g.eps_min),
    )
    wgt = parts.QLearnedWeight(
        W0=g.W, beta=g.beta, W_min=g.W_min, W_max=g.W_max, reward=_reward(g), disc=disc, table0=table
    )
    return est, hor, wgt


@pytree_dataclass
class SMPC(AttitudeMPC, MPCGains):
    """Stochastic T-S fuzzy MPC on the UKF estimate, fixed N_p and W."""

    name: ClassVar = "smpc"
    description: ClassVar = "T-S fuzzy stochastic MPC, UKF state, fixed horizon and weight (seed 001)"

    def parts(self):
        Q, R = self._noise()
        return (
            parts.UKFEstimator(Q=Q, R=R, pts=self._pts()),
            parts.NoObserver(),
            parts.FixedHorizon(Np=self.Np),
            parts.FixedWeight(W=self.W),
        )


@pytree_dataclass
class AFSMPC(AttitudeMPC, MPCGains, AdaptiveGains):
    """SMPC + adaptive horizon + Q-learning of W + adaptive UKF."""

    name: ClassVar = "afsmpc"
    description: ClassVar = "adaptive fuzzy SMPC: adaptive horizon, Q-learned W, Sage–Husa AUKF (seed 001)"
    stochastic: ClassVar = True

    def parts(self):
        est, hor, wgt = _adaptive_parts(self)
        return est, parts.NoObserver(), hor, wgt


@pytree_dataclass
class DOAFSMPC(AttitudeMPC, MPCGains, AdaptiveGains, ObserverGains):
    """AFSMPC + discrete disturbance observer with compensation u = u_c + F_d d̂."""

    name: ClassVar = "do-afsmpc"
    description: ClassVar = "AFSMPC + T-S disturbance observer and compensation (seed 001)"
    stochastic: ClassVar = True

    def parts(self):
        est, hor, wgt = _adaptive_parts(self)
        return est, parts.DiscreteObserver(ell=self.ell), hor, wgt


CONTROLLERS = (SMPC, AFSMPC, DOAFSMPC)
