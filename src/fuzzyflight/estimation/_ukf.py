"""Unscented Kalman filter with additive noise, as pure JAX functions.

Conventions follow FilterPy 2.0.0 (R. Labbe, ``filterpy/kalman/UKF.py``,
``sigma_points.py``) so that results agree to round-off:

* Van der Merwe scaled sigma points (Van der Merwe, PhD thesis, OGI 2004; Julier 2002):
  λ = α²(n + κ) − n, χ₀ = x, χ_{i} = x ± [√((n+λ)P)]_i with the Cholesky factor,
  W^m₀ = λ/(n+λ), W^c₀ = W^m₀ + 1 − α² + β, W_i = 1/(2(n+λ)).
* Julier points (Julier & Uhlmann 1997): W₀ = κ/(n+κ), W_i = 1/(2(n+κ)), spread √((n+κ)P).
* predict: propagate the sigma points through f, unscented transform plus Q, then
  **redraw** the sigma points from (x⁻, P⁻) (FilterPy 2.0.0; with it the UKF equals
  the linear Kalman filter on a linear model).
* update: Z_i = h(χ_i), ẑ, S = P_zz + R, P_xz, K = P_xz S⁻¹, x⁺ = x⁻ + K(z − ẑ),
  P⁺ = P⁻ − K S Kᵀ.

Guards (not in FilterPy): every covariance is symmetrised; every factorisation
(P⁻ for the redrawn sigma points, S for the gain, P⁺ after the update) falls back to a
diagonal jitter (Gershgorin shift, see ``_linalg.guarded_cholesky``) when Cholesky fails; the
``flags`` bit mask of the state says
which guard fired in the last call and ``n_guard`` counts all firings.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.pytree import pytree_dataclass, replace, static
from fuzzyflight.estimation._linalg import FACTORS, chol_solve, forward_subst, guarded_cholesky, mm, mmt, mv, symmetrise

__all__ = [
    "SigmaPoints",
    "UKFState",
    "merwe_scaled_sigma_points",
    "julier_sigma_points",
    "sigma_points",
    "unscented_transform",
    "ukf_init",
    "ukf_predict",
    "ukf_update",
    "FLAG_PRIOR_FACTOR",
    "FLAG_INNOVATION_FACTOR",
    "FLAG_POSTERIOR_FACTOR",
    "FLAG_NONFINITE",
]

#: bit set when P⁻ (redraw after predict) needed the jitter fallback
FLAG_PRIOR_FACTOR = 1
#: bit set when the innovation covariance S needed the jitter fallback
FLAG_INNOVATION_FACTOR = 2
#: bit set when the posterior P⁺ needed the jitter fallback
FLAG_POSTERIOR_FACTOR = 4
#: bit set when the state became non-finite (the previous state is kept)
FLAG_NONFINITE = 8


@pytree_dataclass
class SigmaPoints:
    """Sigma-point weights and spread for an ``n``-dimensional state.

    Attributes
    ----------
    Wm, Wc : float64 (2n+1,)
        Mean and covariance weights.
    scale : float64 ()
        √(n + λ) (Merwe) or √(n + κ) (Julier).
    n : int, static
    kind : {"merwe", "julier"}, static
    alpha, beta, kappa : float, static
        Parameters used (alpha = 1, beta = 0 for Julier).
    rel_floor, abs_floor : float, static
        Pivot floor of the factorisation guard: ``max(abs_floor, rel_floor·max|P_ii|)``.
    factor : {"unrolled", "lapack"}, static
        How the covariances are factored (``_linalg.guarded_cholesky``): unrolled elementwise
        formulas (best for large batches of filters) or LAPACK (fewer kernels: faster to
        compile and for one filter).
    """

    Wm: jax.Array
    Wc: jax.Array
    scale: jax.Array
    n: int = static()
    kind: str = static("merwe")
    alpha: float = static(1.0)
    beta: float = static(0.0)
    kappa: float = static(0.0)
    rel_floor: float = static(1e-12)
    abs_floor: float = static(1e-300)
    factor: str = static("unrolled")

    @property
    def n_points(self) -> int:
        return 2 * self.n + 1


def _check_n(n) -> int:
    if int(n) != n or n < 1:
        raise ConfigError(f"state dimension n must be a positive integer, got {n!r}")
    return int(n)


def _check_factor(factor) -> str:
    if factor not in FACTORS:
        raise ConfigError(f"factor must be one of {FACTORS}, got {factor!r}")
    return factor


def merwe_scaled_sigma_points(
    n: int,
    alpha: float,
    beta: float = 2.0,
    kappa: float = 0.0,
    *,
    rel_floor: float = 1e-12,
    abs_floor: float = 1e-300,
    factor: str = "unrolled",
) -> SigmaPoints:
    """Van der Merwe scaled sigma points (FilterPy ``MerweScaledSigmaPoints``).

    Parameters
    ----------
    n : int
        State dimension.
    alpha : float
        Spread, 0 < α ≤ 1 (α ≥ 0.1 is numerically safer for n ≈ 9: α = 1e-3 gives W^m₀ ≈ −1e6).
    beta : float
        Prior-knowledge parameter, 2 for Gaussian priors.
    kappa : float
        Secondary scaling, 0 or 3 − n; requires n + κ > 0.
    rel_floor, abs_floor, factor
        Factorisation guard and backend (:class:`SigmaPoints`).

    Raises
    ------
    ConfigError
        If n + λ ≤ 0 or α ≤ 0.
    """
    n = _check_n(n)
    if not alpha > 0:
        raise ConfigError(f"alpha must be > 0, got {alpha}")
    lam = alpha**2 * (n + kappa) - n
    if not n + lam > 0:
        raise ConfigError(f"n + lambda = alpha^2 (n + kappa) must be > 0; got n={n}, kappa={kappa}")
    c = 0.5 / (n + lam)
    Wm = np.full(2 * n + 1, c)
    Wc = Wm.copy()
    Wm[0] = lam / (n + lam)
    Wc[0] = lam / (n + lam) + (1.0 - alpha**2 + beta)
    return SigmaPoints(
        jnp.asarray(Wm),
        jnp.asarray(Wc),
        jnp.asarray(np.sqrt(n + lam)),
        n,
        "merwe",
        float(alpha),
        float(beta),
        float(kappa),
        rel_floor,
        abs_floor,
        _check_factor(factor),
    )


def julier_sigma_points(
    n: int, kappa: float = 0.0, *, rel_floor: float = 1e-12, abs_floor: float = 1e-300, factor: str = "unrolled"
) -> SigmaPoints:
    """Julier–Uhlmann sigma points (FilterPy ``JulierSigmaPoints``); requires n + κ > 0."""
    n = _check_n(n)
    if not n + kappa > 0:
        raise ConfigError(f"n + kappa must be > 0; got n={n}, kappa={kappa}")
    W = np.full(2 * n + 1, 0.5 / (n + kappa))
    W[0] = kappa / (n + kappa)
    return SigmaPoints(
        jnp.asarray(W),
        jnp.asarray(W.copy()),
        jnp.asarray(np.sqrt(n + kappa)),
        n,
        "julier",
        1.0,
        0.0,
        float(kappa),
        rel_floor,
        abs_floor,
        _check_factor(factor),
    )


def sigma_points(x: jax.Array, L: jax.Array, pts: SigmaPoints) -> jax.Array:
    """Sigma points as rows, float64 (2n+1, n), from the mean and a lower Cholesky factor of P.

    ``χ_{k+1} = x + scale·L[:, k]``, ``χ_{n+k+1} = x − scale·L[:, k]`` — the rows of
    FilterPy's upper factor ``cholesky((n+λ)P)``.
    """
    U = pts.scale * L.T
    return jnp.concatenate([x[None, :], x[None, :] + U, x[None, :] - U], axis=0)


def unscented_transform(Y: jax.Array, pts: SigmaPoints, noise_cov: jax.Array | None = None):
    """Weighted mean (m,) and covariance (m, m) of transformed sigma points ``Y`` (2n+1, m)."""
    mean = jnp.sum(pts.Wm[:, None] * Y, axis=0)
    d = Y - mean
    cov = _wcov(d, d, pts.Wc)
    if noise_cov is not None:
        cov = cov + noise_cov
    return mean, cov


def _wcov(dx: jax.Array, dz: jax.Array, W: jax.Array) -> jax.Array:
    """Σ_i W_i dx_i dz_iᵀ as one ``dot`` over the points. Measured against an elementwise
    product + reduction (batch 1000, 6 states): the ``dot`` is ≈20 % faster batched and
    ≈15 % slower for a single filter; the batched case decided."""
    return (dx * W[:, None]).T @ dz


@pytree_dataclass
class UKFState:
    """State of an unscented Kalman filter.

    Attributes
    ----------
    x : float64 (n,)
        Current mean (posterior after ``ukf_update``, prior after ``ukf_predict``).
    P : float64 (n, n)
        Its covariance (symmetric positive definite; if a guard fired, the jittered matrix).
    L : float64 (n, n)
        Lower Cholesky factor of ``P``.
    sigmas_f : float64 (2n+1, n)
        Sigma points redrawn from (x⁻, P⁻) by the last predict (used by update).
    fx_mean : float64 (n,)
        f(x̂): the process model applied to the mean the last predict started from (its
        central propagated sigma point χ_f,0; ``x0`` before the first predict). A one-step
        model prediction for a disturbance observer, at no extra cost.
    Pxx_f : float64 (n, n)
        Σ W^c (χ_f − x⁻)(χ_f − x⁻)ᵀ of the propagated points *without* Q (for Sage–Husa Q̂).
    y : float64 (m,)
        Last innovation z − ẑ.
    S : float64 (m, m)
        Last innovation covariance P_zz + R.
    Pzz : float64 (m, m)
        Last P_zz *without* R (for Sage–Husa R̂).
    K : float64 (n, m)
        Last Kalman gain.
    log_likelihood : float64 ()
        log N(y; 0, S) of the last update.
    flags : int32 ()
        Bit mask of guards fired in the last call (``FLAG_*``).
    n_guard : int32 ()
        Total number of guard firings.
    """

    x: jax.Array
    P: jax.Array
    L: jax.Array
    sigmas_f: jax.Array
    fx_mean: jax.Array
    Pxx_f: jax.Array
    y: jax.Array
    S: jax.Array
    Pzz: jax.Array
    K: jax.Array
    log_likelihood: jax.Array
    flags: jax.Array
    n_guard: jax.Array


def ukf_init(x0, P0, pts: SigmaPoints, dim_z: int) -> UKFState:
    """Initial filter state.

    Parameters
    ----------
    x0 : array_like (n,)
    P0 : array_like (n, n), symmetric positive definite
    pts : SigmaPoints
    dim_z : int
        Measurement dimension ``m``.

    Raises
    ------
    ConfigError
        On shape mismatch or a P0 that is not positive definite.
    """
    x0 = jnp.asarray(x0, dtype=jnp.float64)
    P0 = jnp.asarray(P0, dtype=jnp.float64)
    n = pts.n
    if x0.shape != (n,) or P0.shape != (n, n):
        raise ConfigError(f"x0 must be ({n},) and P0 ({n}, {n}); got {x0.shape} and {P0.shape}")
    if int(dim_z) != dim_z or dim_z < 1:
        raise ConfigError(f"dim_z must be a positive integer, got {dim_z!r}")
    L = jnp.linalg.cholesky(symmetrise(P0))  # validated when eager; under jit (a controller's init) it cannot be
    if not isinstance(L, jax.core.Tracer) and not bool(jnp.all(jnp.isfinite(L))):
        raise ConfigError("P0 must be symmetric positive definite")
    m = int(dim_z)
    return UKFState(
        x=x0,
        P=symmetrise(P0),
        L=L,
        sigmas_f=sigma_points(x0, L, pts),
        fx_mean=x0,
        Pxx_f=jnp.zeros((n, n)),
        y=jnp.zeros(m),
        S=jnp.eye(m),
        Pzz=jnp.zeros((m, m)),
        K=jnp.zeros((n, m)),
        log_likelihood=jnp.zeros(()),
        flags=jnp.zeros((), jnp.int32),
        n_guard=jnp.zeros((), jnp.int32),
    )


def _popcount(flags: jax.Array) -> jax.Array:
    return sum(((flags >> b) & 1) for b in range(4)).astype(jnp.int32)


def ukf_predict(state: UKFState, fx: Callable, Q: jax.Array, pts: SigmaPoints, *fx_args) -> UKFState:
    """Predict step: χ = σ(x, P); χ_f = f(χ); (x⁻, P⁻) = UT(χ_f) + Q; redraw χ_f = σ(x⁻, P⁻).

    Parameters
    ----------
    state : UKFState
    fx : callable
        ``fx(x, *fx_args) -> x_next`` for one float64 (n,) state (vmapped over the sigma points).
    Q : float64 (n, n)
        Additive process-noise covariance.
    pts : SigmaPoints
    *fx_args
        Extra arguments (e.g. dt, input u), shared by all sigma points.
    """
    chi = sigma_points(state.x, state.L, pts)
    chi_f = jax.vmap(lambda s: fx(s, *fx_args))(chi)
    x_prior, Pxx = unscented_transform(chi_f, pts)
    P_prior, L, fired = guarded_cholesky(Pxx + Q, pts.rel_floor, pts.abs_floor, pts.factor)
    flags = jnp.where(fired, FLAG_PRIOR_FACTOR, 0).astype(jnp.int32)
    new = replace(
        state,
        x=x_prior,
        P=P_prior,
        L=L,
        sigmas_f=sigma_points(x_prior, L, pts),
        fx_mean=chi_f[0],
        Pxx_f=symmetrise(Pxx),
    )
    return _finish(state, new, flags)


def _finish(old: UKFState, new: UKFState, flags: jax.Array) -> UKFState:
    finite = jnp.all(jnp.isfinite(new.x)) & jnp.all(jnp.isfinite(new.P)) & jnp.all(jnp.isfinite(new.L))
    flags = jnp.where(finite, flags, flags | FLAG_NONFINITE).astype(jnp.int32)
    kept = jax.tree_util.tree_map(lambda a, b: jnp.where(finite, a, b), new, old)
    return replace(kept, flags=flags, n_guard=old.n_guard + _popcount(flags))


def ukf_update(state: UKFState, z: jax.Array, hx: Callable, R: jax.Array, pts: SigmaPoints, *hx_args) -> UKFState:
    """Update step with measurement ``z`` (m,) and additive noise covariance ``R`` (m, m).

    ``hx(x, *hx_args) -> z_pred`` is applied to the sigma points redrawn by the last predict.
    P⁺ = P⁻ − K S Kᵀ is symmetrised and factored (with the guard).
    """
    Zs = jax.vmap(lambda s: hx(s, *hx_args))(state.sigmas_f)
    z_hat, Pzz = unscented_transform(Zs, pts)
    S_raw = Pzz + R
    S, LS, fired_s = guarded_cholesky(S_raw, pts.rel_floor, pts.abs_floor, pts.factor)
    dx = state.sigmas_f - state.x
    dz = Zs - z_hat
    Pxz = _wcov(dx, dz, pts.Wc)
    K = chol_solve(LS, Pxz.T).T
    y = jnp.asarray(z, dtype=jnp.float64) - z_hat
    x = state.x + mv(K, y)
    P_post, L, fired_p = guarded_cholesky(state.P - mmt(mm(K, S), K), pts.rel_floor, pts.abs_floor, pts.factor)
    m = y.shape[0]
    w = forward_subst(LS, y)
    ll = -0.5 * jnp.sum(w * w) - jnp.sum(jnp.log(jnp.diagonal(LS))) - 0.5 * m * jnp.log(2 * jnp.pi)
    flags = (jnp.where(fired_s, FLAG_INNOVATION_FACTOR, 0) | jnp.where(fired_p, FLAG_POSTERIOR_FACTOR, 0)).astype(
        jnp.int32
    )
    new = replace(state, x=x, P=P_post, L=L, y=y, S=symmetrise(S_raw), Pzz=symmetrise(Pzz), K=K, log_likelihood=ll)
    return _finish(state, new, flags)
