"""Adaptive noise estimation for the UKF.

Notation (building-blocks reference §2.3, quadrotor reference §3.8): innovation
ε_k = z_k − ẑ_k⁻, P_zz⁻ the sigma-point covariance of the predicted measurement *without* R,
Σ_f = Σ W^c (χ_f − x̄⁻)(χ_f − x̄⁻)ᵀ the propagated covariance *without* Q.

* ``"sage_husa"`` (Sage & Husa 1969, fading-memory form), forgetting factor b ∈ (0, 1)::

      d_k = (1 − b)/(1 − b^{k+1})
      R̂_k = (1 − d_k) R̂_{k−1} + d_k (ε_k ε_kᵀ − P_zz⁻)
      Q̂_k = (1 − d_k) Q̂_{k−1} + d_k (K_k ε_k ε_kᵀ K_kᵀ + P_k⁺ − Σ_f)        (estimate="RQ")

* ``"covariance_matching"`` (innovation-based adaptive estimation, Mohamed & Schwarz,
  J. Geodesy 73:193–203, 1999) over a window of N innovations::

      Ĉ_k = (1/N) Σ_{j=k−N+1..k} ε_j ε_jᵀ,   R̂_k = Ĉ_k − P_zz⁻,   Q̂_k = K_k Ĉ_k K_kᵀ

  (until N innovations are stored the estimates stay at their initial values).

PD guard: when a new estimate is not positive definite (eigenvalue below
``max(floor_abs, floor_rel·max|eig|)``), Sage–Husa switches to the biased form
``(1 − d_k) R̂_{k−1} + d_k ε_k ε_kᵀ`` (and ``(1 − d_k) Q̂_{k−1} + d_k K ε εᵀ Kᵀ``), which is PD by
construction; covariance matching falls back to ``R̂ = Ĉ_k`` (the innovation covariance,
an upper bound of R). A final eigenvalue clamp
at the floor catches round-off. ``clamped`` counts the estimates the guard replaced. The innovation at step
k is computed with R̂_{k−1} (and the prediction with Q̂_{k−1}).
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.pytree import pytree_dataclass, replace, static
from fuzzyflight.estimation._linalg import eig_clamp, symmetrise
from fuzzyflight.estimation._ukf import SigmaPoints, UKFState, ukf_predict, ukf_update

__all__ = ["AdaptiveNoise", "AUKFState", "adaptive_noise", "aukf_init", "aukf_step"]


@pytree_dataclass
class AdaptiveNoise:
    """Configuration of the noise adaptation.

    Attributes
    ----------
    b : float64 ()
        Sage–Husa forgetting factor (0 < b < 1; 0.95–0.995 typical).
    method : {"sage_husa", "covariance_matching"}, static
    estimate : {"R", "RQ"}, static
    window : int, static
        N for covariance matching.
    floor_rel, floor_abs : float, static
        Eigenvalue floor of the PD guard.
    """

    b: jax.Array
    method: str = static("sage_husa")
    estimate: str = static("R")
    window: int = static(20)
    floor_rel: float = static(1e-9)
    floor_abs: float = static(1e-12)


def adaptive_noise(
    method: str = "sage_husa",
    *,
    estimate: str = "R",
    b: float = 0.97,
    window: int = 20,
    floor_rel: float = 1e-9,
    floor_abs: float = 1e-12,
) -> AdaptiveNoise:
    """Validated :class:`AdaptiveNoise`."""
    if method not in ("sage_husa", "covariance_matching"):
        raise ConfigError(f"method must be 'sage_husa' or 'covariance_matching', got {method!r}")
    if estimate not in ("R", "RQ"):
        raise ConfigError(f"estimate must be 'R' or 'RQ', got {estimate!r}")
    if not 0 < b < 1:
        raise ConfigError(f"forgetting factor b must be in (0, 1), got {b}")
    if int(window) != window or window < 1:
        raise ConfigError(f"window must be a positive integer, got {window!r}")
    return AdaptiveNoise(jnp.asarray(float(b)), method, estimate, int(window), float(floor_rel), float(floor_abs))


@pytree_dataclass
class AUKFState:
    """Adaptive UKF state.

    Attributes
    ----------
    ukf : UKFState
    R : float64 (m, m)
        Current R̂.
    Q : float64 (n, n)
        Current Q̂.
    k : int32 ()
        Number of adaptation steps done.
    innovations : float64 (N, m)
        Ring buffer of innovations (covariance matching).
    clamped : int32 ()
        How many estimates the PD clamp changed.
    """

    ukf: UKFState
    R: jax.Array
    Q: jax.Array
    k: jax.Array
    innovations: jax.Array
    clamped: jax.Array


def aukf_init(ukf: UKFState, R0, Q0, cfg: AdaptiveNoise) -> AUKFState:
    """Wrap a :class:`UKFState` with initial noise covariances."""
    R0 = jnp.asarray(R0, dtype=jnp.float64)
    Q0 = jnp.asarray(Q0, dtype=jnp.float64)
    m, n = ukf.y.shape[0], ukf.x.shape[0]
    if R0.shape != (m, m) or Q0.shape != (n, n):
        raise ConfigError(f"R0 must be ({m}, {m}) and Q0 ({n}, {n}); got {R0.shape} and {Q0.shape}")
    return AUKFState(
        ukf=ukf,
        R=R0,
        Q=Q0,
        k=jnp.zeros((), jnp.int32),
        innovations=jnp.zeros((cfg.window, m)),
        clamped=jnp.zeros((), jnp.int32),
    )


def _guard(M, fallback, cfg):
    """Use ``M`` if it is PD above the floor, else the PSD-by-construction ``fallback``;
    then clamp eigenvalues (a no-op for a PD matrix above the floor)."""
    M = symmetrise(M)
    w = jnp.linalg.eigvalsh(M)
    floor = jnp.maximum(cfg.floor_abs, cfg.floor_rel * jnp.max(jnp.abs(w)))
    bad = ~(jnp.min(w) > floor) | ~jnp.all(jnp.isfinite(w))
    M = jnp.where(bad, symmetrise(fallback), M)
    return eig_clamp(M, cfg.floor_rel, cfg.floor_abs), bad


def aukf_step(
    state: AUKFState, z, fx: Callable, hx: Callable, pts: SigmaPoints, cfg: AdaptiveNoise, fx_args=(), hx_args=()
) -> AUKFState:
    """Predict with Q̂, update with R̂, then adapt R̂ (and Q̂). Jittable and vmappable."""
    st = ukf_predict(state.ukf, fx, state.Q, pts, *fx_args)
    Sigma_f = st.Pxx_f
    st = ukf_update(st, z, hx, state.R, pts, *hx_args)
    eps = st.y
    k = state.k
    # a select, not .at[].set: under vmap the per-run index makes a scatter, which XLA:CPU
    # expands into a while loop over the batch
    buf = jnp.where((jnp.arange(cfg.window) == k % cfg.window)[:, None], eps, state.innovations)
    if cfg.method == "sage_husa":
        d = (1.0 - cfg.b) / (1.0 - cfg.b ** (k.astype(jnp.float64) + 1.0))
        R_new = (1.0 - d) * state.R + d * (jnp.outer(eps, eps) - st.Pzz)
        R_fb = (1.0 - d) * state.R + d * jnp.outer(eps, eps)
        Ke = st.K @ eps
        Q_new = (1.0 - d) * state.Q + d * (jnp.outer(Ke, Ke) + st.P - Sigma_f)
        Q_fb = (1.0 - d) * state.Q + d * jnp.outer(Ke, Ke)
        use = jnp.asarray(True)
    else:
        C = buf.T @ buf / cfg.window
        R_new = C - st.Pzz
        R_fb = C
        Q_new = st.K @ C @ st.K.T
        Q_fb = state.Q
        use = k + 1 >= cfg.window
    R_new, cr = _guard(R_new, R_fb, cfg)
    R_new = jnp.where(use, R_new, state.R)
    n_cl = (cr & use).astype(jnp.int32)
    if cfg.estimate == "RQ":
        Q_new, cq = _guard(Q_new, Q_fb, cfg)
        Q_new = jnp.where(use, Q_new, state.Q)
        n_cl = n_cl + (cq & use).astype(jnp.int32)
    else:
        Q_new = state.Q
    return replace(state, ukf=st, R=R_new, Q=Q_new, k=k + 1, innovations=buf, clamped=state.clamped + n_cl)
