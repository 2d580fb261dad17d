"""The parts the seed-001 controllers are composed of.

Each part is a pytree dataclass with a typed state; a "none" part is a no-op object of the
same interface. :class:`~._controllers.AttitudeMPC` calls, every control period t_s:

1. estimator  — UKF or adaptive UKF on the nominal nonlinear model (the "stochastic" part:
   the MPC acts on the filtered mean x̂ of a model with process and measurement noise);
2. observer   — disturbance estimate d̂ (none: 0) and its compensation u = u_c + F_d d̂;
3. horizon    — prediction horizon N_p (fixed, or adapted by a threshold rule);
4. weight     — input weight W of J = YᵀQY + UᵀWU (fixed, or learned by Q-learning);
5. the MPC core (T-S blend, condensed prediction, QP) in the controller itself.
"""

from __future__ import annotations

import abc

import jax
import jax.numpy as jnp
import jax.scipy.linalg

from ...core.pytree import pytree_dataclass, replace
from ...estimation import AdaptiveNoise, SigmaPoints, aukf_init, aukf_step, ukf_init, ukf_predict, ukf_update
from ...optim import Discretiser, QTable, discretise, q_decay, q_select, q_update


@pytree_dataclass
class NoState:
    """State of a part that keeps none."""


# --------------------------------------------------------------------------- estimators
class Estimator(abc.ABC):
    """x̂(k) from y(k) and the torque applied over the last period."""

    @abc.abstractmethod
    def init(self, x0, P0): ...

    @abc.abstractmethod
    def step(self, state, y, fx, hx, tau_prev):
        """Returns (state, x̂(k) (6,), x_pred(k) (6,)): the estimate, and the model's
        one-step prediction f(x̂(k−1), τ(k−1)) from the last estimate with the torque held
        over the last period (the filter's central propagated sigma point)."""


@pytree_dataclass
class UKFEstimator(Estimator):
    """UKF with fixed Q and R (Merwe scaled sigma points)."""

    Q: jax.Array
    R: jax.Array
    pts: SigmaPoints

    def init(self, x0, P0):
        return ukf_init(x0, P0, self.pts, dim_z=self.R.shape[0])

    def step(self, state, y, fx, hx, tau_prev):
        st = ukf_predict(state, fx, self.Q, self.pts, tau_prev)
        st = ukf_update(st, y, hx, self.R, self.pts)
        return st, st.x, st.fx_mean


@pytree_dataclass
class AUKFEstimator(Estimator):
    """Adaptive UKF: Sage–Husa estimate of R with fading memory, kept diagonal within
    [R₀/κ, κ R₀]. Without the band an unmodelled disturbance torque inflates R̂ (its
    innovations look like measurement noise), the filter stops listening to the
    measurements and the loop diverges (observed at 0.1 N·m, docs/attitude.md)."""

    Q: jax.Array
    R: jax.Array
    pts: SigmaPoints
    cfg: AdaptiveNoise
    kappa: jax.Array

    def init(self, x0, P0):
        return aukf_init(ukf_init(x0, P0, self.pts, dim_z=self.R.shape[0]), self.R, self.Q, self.cfg)

    def step(self, state, y, fx, hx, tau_prev):
        st = aukf_step(state, y, fx, hx, self.pts, self.cfg, fx_args=(tau_prev,))
        r0 = jnp.diagonal(self.R)
        st = replace(st, R=jnp.diag(jnp.clip(jnp.diagonal(st.R), r0 / self.kappa, r0 * self.kappa)))
        return st, st.ukf.x, st.ukf.fx_mean


# --------------------------------------------------------------------------- observers
class Observer(abc.ABC):
    """Disturbance estimate d̂ (torque, N·m) and its feed-forward u = u_c + F_d d̂ (F_d = −I:
    the disturbance enters like the input, G = B)."""

    @abc.abstractmethod
    def init(self): ...

    @abc.abstractmethod
    def estimate(self, state, x_hat, x_pred):
        """d̂(k) from x̂(k) and the model's prediction x_pred(k) = f(x̂(k−1), u(k−1) + d̂(k−1))
        (before u(k) is known)."""

    @abc.abstractmethod
    def advance(self, state, B, d_hat):
        """Observer state for k+1: ``B`` is the input matrix of step k, ``d_hat`` = d̂(k)."""


@pytree_dataclass
class NoObserver(Observer):
    def init(self):
        return NoState()

    def estimate(self, state, x_hat, x_pred):
        return jnp.zeros(3)

    def advance(self, state, B, d_hat):
        return state


@pytree_dataclass
class DOState:
    """Observer state: last estimate d̂(k−1) and the gain F(k−1)."""

    d_hat: jax.Array
    F: jax.Array


@pytree_dataclass
class DiscreteObserver(Observer):
    """Seed-001 discrete observer on the T-S model in residual form (a low-pass filter of the
    one-step model residual)::

        d̂(k) = d̂(k−1) + F(k−1) [x̂(k) − x_pred(k)],   x_pred(k) = f(x̂(k−1), u(k−1) + d̂(k−1))

    The one-step prediction x_pred is the nominal *nonlinear* model over t_s (the UKF's
    process model, taken from the filter: its central sigma point is x̂(k−1) propagated with
    the same torque, so the prediction costs no second integration), not the frozen T-S
    model A x + B u + R: the T-S local models are
    linearised at ω = 0, and at the rates of this task (2 rad/s after one saturated step)
    their one-step error, lumped into d̂, destabilised the loop (docs/attitude.md). G = B(k) (the
    disturbance torque enters like the input) and F = ℓ (GᵀG)⁻¹Gᵀ, so
    F G = ℓ I and the error obeys e(k) = (I − ℓ I) e(k−1) + Δd: a constant disturbance is
    recovered as (1 − ℓ)^k. For a constant F this is exactly the z-form of
    :func:`fuzzyflight.estimation.discrete_do_step` (d̂ = F x − z); the residual form keeps that
    property when F follows the T-S model from step to step."""

    ell: jax.Array

    def init(self):
        return DOState(d_hat=jnp.zeros(3), F=jnp.zeros((3, 6)))  # F = 0: d̂(0) = 0 whatever x_pred(0)

    def estimate(self, state, x_hat, x_pred):
        return state.d_hat + state.F @ (x_hat - x_pred)

    def advance(self, state, B, d_hat):
        # (BᵀB)⁻¹Bᵀ by Cholesky (BᵀB is SPD for the full-rank B): an LU solve's pivoting is a
        # while loop over the batch under vmap
        F = self.ell * jax.scipy.linalg.cho_solve((jnp.linalg.cholesky(B.T @ B), True), B.T)
        return DOState(d_hat=d_hat, F=F)


# --------------------------------------------------------------------------- horizon
class Horizon(abc.ABC):
    @abc.abstractmethod
    def init(self): ...

    @abc.abstractmethod
    def step(self, state, e_norm):
        """Returns (state, N_p for this step (int32))."""


@pytree_dataclass
class FixedHorizon(Horizon):
    Np: jax.Array

    def init(self):
        return NoState()

    def step(self, state, e_norm):
        return state, jnp.round(self.Np).astype(jnp.int32)


@pytree_dataclass
class HorizonState:
    Np: jax.Array


@pytree_dataclass
class AdaptiveHorizon(Horizon):
    """Seed-001 threshold rule: N_p(k+1) = max(N_p(k) − dN, N_p,min) while e(k) > e_th (faster,
    more aggressive correction), otherwise min(N_p(k) + dN, N_p,max) (smoother tracking).
    The seed's floor is 1 and it has no ceiling; N_p,max is the longest horizon the
    prediction matrices are built for."""

    Np0: jax.Array
    e_th: jax.Array
    dN: jax.Array
    Np_min: jax.Array
    Np_max: jax.Array

    def init(self):
        return HorizonState(Np=jnp.round(self.Np0).astype(jnp.int32))

    def step(self, state, e_norm):
        dN = jnp.round(self.dN).astype(jnp.int32)
        Np = jnp.where(e_norm > self.e_th, state.Np - dN, state.Np + dN)
        Np = jnp.clip(Np, jnp.round(self.Np_min).astype(jnp.int32), jnp.round(self.Np_max).astype(jnp.int32))
        return HorizonState(Np=Np), Np


# --------------------------------------------------------------------------- output weight
class Weight(abc.ABC):
    @abc.abstractmethod
    def init(self): ...

    @abc.abstractmethod
    def step(self, state, e, du, key):
        """``e`` (3,) the tracking error r − y, ``du`` (3,) the last input change; returns
        (state, W for this step)."""


@pytree_dataclass
class FixedWeight(Weight):
    W: jax.Array

    def init(self):
        return NoState()

    def step(self, state, e, du, key):
        return state, self.W


@pytree_dataclass
class QState:
    """Q-learning state: the table, the current W, the last (state, action, ‖e‖) and the last
    input change Δu (for the volatility term)."""

    table: QTable
    W: jax.Array
    s_prev: jax.Array
    a_prev: jax.Array
    e_prev: jax.Array
    du_prev: jax.Array
    started: jax.Array


@pytree_dataclass
class RewardWeights:
    """Seed-001 reward r = w1 r_t + w2 r_s + w3 r_i + r_v + r_p with

    * r_t = −‖e_k‖²/e_n² (tracking), r_s = −‖Δu_k/Δu_n‖² (smoothness),
    * r_i = (‖e_{k−1}‖ − ‖e_k‖)/e_n (improvement),
    * r_v = −c_v ‖(Δu_k − Δu_{k−1})/Δu_n‖² (volatility: the change of the input's change,
      i.e. oscillation of the torque, which r_s alone does not separate from a steady slew),
    * r_p = c_p if ‖e_k‖ < tol·e_n (precision bonus).

    ``e_n`` is the error scale (the horizon threshold e_th), ``Δu_n`` the rate bound."""

    w1: jax.Array
    w2: jax.Array
    w3: jax.Array
    c_v: jax.Array
    c_p: jax.Array
    tol: jax.Array
    e_n: jax.Array
    du_n: jax.Array

    def reward(self, e_norm, e_prev, du, du_prev):
        r_t = -((e_norm / self.e_n) ** 2)
        r_s = -jnp.sum((du / self.du_n) ** 2)
        r_i = (e_prev - e_norm) / self.e_n
        r_v = -self.c_v * jnp.sum(((du - du_prev) / self.du_n) ** 2)
        r_p = self.c_p * (e_norm < self.tol * self.e_n).astype(jnp.float64)
        return self.w1 * r_t + self.w2 * r_s + self.w3 * r_i + r_v + r_p


@pytree_dataclass
class QLearnedWeight(Weight):
    """Tabular Q-learning of the input weight W (seed 001). State [‖e‖, δ = ‖e_k‖ − ‖e_{k−1}‖]
    in units of the error scale e_n, binned by ``disc``; actions 0, 1, 2 = decrease, keep,
    increase W by β, clipped to [W_min, W_max]."""

    W0: jax.Array
    beta: jax.Array
    W_min: jax.Array
    W_max: jax.Array
    reward: RewardWeights
    disc: Discretiser
    table0: QTable

    def init(self):
        z = jnp.zeros((), jnp.int32)
        return QState(
            table=self.table0,
            W=jnp.asarray(self.W0, jnp.float64),
            s_prev=z,
            a_prev=z + 1,
            e_prev=jnp.zeros(()),
            du_prev=jnp.zeros(3),
            started=jnp.asarray(False),
        )

    def learn(self, state, e_norm, du):
        """Update Q(s_{k−1}, a_{k−1}) with the reward of the transition to s_k; returns (table, s_k, r)."""
        e_prev = jnp.where(state.started, state.e_prev, e_norm)
        s = discretise(self.disc, jnp.stack([e_norm, e_norm - e_prev]) / self.reward.e_n)
        r = self.reward.reward(e_norm, e_prev, du, jnp.where(state.started, state.du_prev, du))
        upd = q_decay(q_update(state.table, state.s_prev, state.a_prev, r, s))
        table = jax.tree.map(lambda a, b: jnp.where(state.started, a, b), upd, state.table)
        return table, s, r

    def step(self, state, e, du, key):
        e_norm = jnp.linalg.norm(e)
        table, s, _ = self.learn(state, e_norm, du)
        a = q_select(table, s, key)
        W = jnp.clip(state.W + (a - 1).astype(jnp.float64) * self.beta, self.W_min, self.W_max)
        return QState(table=table, W=W, s_prev=s, a_prev=a, e_prev=e_norm, du_prev=du, started=jnp.asarray(True)), W
