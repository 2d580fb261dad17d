"""Condensed linear MPC with input and input-rate constraints.

Model (discrete, affine): ``x_{k+1} = A x_k + B u_k + c``, output ``y_k = C_y x_k``.
Decision ``U = [u_0; …; u_{Nc−1}]`` (nu·Nc variables); the input is held after the control
horizon (move blocking, ``u_j = u_{Nc−1}`` for ``j ≥ Nc``). Over the prediction horizon
``Np`` (Liuping Wang, *Model Predictive Control System Design and Implementation Using
MATLAB*, Springer 2009, ch. 1–3; building-blocks reference §3.4)::

    Y = Φ x₀ + Γ_c c + Γ T_b U                              (Y = [y_1; …; y_Np])
    J = (Y − R)ᵀ Q̄ (Y − R) + Uᵀ W̄ U + ΔUᵀ S̄ ΔU,   ΔU = D U − E u₋₁

with ``Φ_k = C_y A^k``, ``Γ_{kj} = C_y A^{k−1−j} B``, D the block first-difference
(lower-bidiagonal) matrix, E = [I; 0; …]. As ½UᵀHU + qᵀU:
``H = 2(GᵀQ̄G + W̄ + DᵀS̄D)``, ``q = 2(GᵀQ̄(Φx₀ + Γ_c c − R) − DᵀS̄E u₋₁)``, G = Γ T_b.
Constraints (2·nu·Nc two-sided rows): ``u_min ≤ U ≤ u_max`` and
``Δu_min + E u₋₁ ≤ D U ≤ Δu_max + E u₋₁``.

Run-time horizon: everything is built for ``Np_max``; a horizon ``Np ∈ [Nc, Np_max]``
zeroes the output weights of steps k > Np. Because H depends on Np, H's factorisation
and the dual matrices are precomputed for every admissible Np and selected by index
(no factorisation inside the control loop). Only q and the first rate row change per step.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.pytree import pytree_dataclass, replace, static
from fuzzyflight.optim._qp import QP_INFEASIBLE, QPStructure, qp_prepare, qp_solve, qp_solve_free

__all__ = [
    "CondensedMPC",
    "MPCSolution",
    "mpc_build",
    "mpc_prediction_matrices",
    "mpc_qp",
    "mpc_solve",
    "mpc_solve_tv",
    "mpc_unconstrained",
    "mpc_set_weights",
]


def mpc_prediction_matrices(A, B, Cy, Np: int, Nc: int):
    """Prediction matrices of the condensed model (numpy or jax arrays; jittable).

    Returns
    -------
    Phi : (Np·ny, nx)
    Gamma_c : (Np·ny, nx)
        Response to the constant affine term c.
    G : (Np·ny, Nc·nu)
        Γ T_b (input held after Nc).
    D : (Nc·nu, Nc·nu)
        First-difference matrix.
    E : (Nc·nu, nu)
    """
    xp = np if all(isinstance(a, np.ndarray) for a in (A, B, Cy)) else jnp
    A, B, Cy = xp.asarray(A), xp.asarray(B), xp.asarray(Cy)
    nx, nu = B.shape
    ny = Cy.shape[0]
    # C_y A^k, k = 0..Np, by doubling: [C_y] → [C_y; C_y A] → [… ; (…) A²] → …, i.e.
    # ⌈log₂(Np+1)⌉ block products and squarings and no loop: a small graph whatever Np
    # (compile time, and no per-iteration kernels of a scan inside the control step)
    CP = Cy[None]
    Ak = A  # A^{len(CP)}
    while CP.shape[0] < Np + 1:
        CP = xp.concatenate([CP, xp.einsum("kij,jl->kil", CP, Ak)], axis=0)
        if CP.shape[0] < Np + 1:
            Ak = Ak @ Ak
    CP = CP[: Np + 1]  # C_y A^k, k = 0..Np
    Phi = CP[1:].reshape(Np * ny, nx)
    Gamma_c = xp.cumsum(CP[:-1], axis=0).reshape(Np * ny, nx)  # C_y Σ_{i<k} A^i
    CAB = xp.einsum("kil,lj->kij", CP[:-1], B)  # C_y A^m B, m = 0..Np−1
    # u_i acts on y_k (k = 1..Np) through C_y A^{k−1−i} B and is the block min(i, Nc−1) of U
    T = np.zeros((Np, Nc, Np))
    for k in range(1, Np + 1):
        for i in range(k):
            T[k - 1, min(i, Nc - 1), k - 1 - i] += 1.0
    G = xp.einsum("kjm,mab->kajb", xp.asarray(T), CAB).reshape(Np * ny, Nc * nu)
    D = xp.eye(Nc * nu) - xp.eye(Nc * nu, k=-nu)
    E = xp.concatenate([xp.eye(nu), xp.zeros(((Nc - 1) * nu, nu))], axis=0)
    return Phi, Gamma_c, G, D, E


@pytree_dataclass
class CondensedMPC:
    """Precomputed condensed MPC for horizons ``Nc ≤ Np ≤ Np_max``.

    Leaves with a leading axis ``h`` are stacked over ``Np = Nc + h``.

    Attributes
    ----------
    A, B, Cy : model matrices; Q, W, S : per-step weights (ny×ny, nu×nu, nu×nu)
    Phi, Gamma_c, G, D, E : prediction matrices for Np_max (see :func:`mpc_prediction_matrices`)
    Kx, Kc, Kr, Ku : (h, n, ·) maps giving the unconstrained minimiser
        ``U_f = Kx x₀ + Kc c + Kr vec(R) + Ku u₋₁``
    H : (h, n, n) QP Hessians
    qp : QPStructure with (h, ·) leaves
    u_min, u_max, du_min, du_max : (nu,)
    nx, nu, ny, Np_max, Nc : static sizes
    """

    A: jax.Array
    B: jax.Array
    Cy: jax.Array
    Q: jax.Array
    W: jax.Array
    S: jax.Array
    Phi: jax.Array
    Gamma_c: jax.Array
    G: jax.Array
    D: jax.Array
    E: jax.Array
    Kx: jax.Array
    Kc: jax.Array
    Kr: jax.Array
    Ku: jax.Array
    H: jax.Array
    qp: QPStructure
    u_min: jax.Array
    u_max: jax.Array
    du_min: jax.Array
    du_max: jax.Array
    nx: int = static()
    nu: int = static()
    ny: int = static()
    Np_max: int = static()
    Nc: int = static()

    @property
    def n_var(self) -> int:
        return self.nu * self.Nc


def _as2(x, shape, name):
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1 and len(shape) == 2 and shape[0] == shape[1] == a.shape[0]:
        a = np.diag(a)
    if a.shape != shape:
        raise ConfigError(f"{name} must have shape {shape}, got {a.shape}")
    return a


def _weights_stack(Phi, Gamma_c, G, D, E, Q, W, S, Np_max, Nc, ny, nu):
    """Stacked (over Np) Hessians, QP structures and unconstrained maps.

    NumPy inputs are processed in NumPy (fast at build time); JAX inputs in JAX
    (jittable, for :func:`mpc_set_weights`)."""
    xp = np if isinstance(G, np.ndarray) and isinstance(Q, np.ndarray) else jnp
    n = Nc * nu
    Wbar = xp.kron(xp.eye(Nc), W)
    Sbar = xp.kron(xp.eye(Nc), S)
    Cc = xp.concatenate([xp.eye(n), D], axis=0)
    out = []
    for Np in range(Nc, Np_max + 1):
        mask = xp.repeat((xp.arange(Np_max) < Np).astype(np.float64), ny)
        Qbar = xp.kron(xp.eye(Np_max), Q) * mask[:, None] * mask[None, :]
        GtQ = G.T @ Qbar
        H = 2.0 * (GtQ @ G + Wbar + D.T @ Sbar @ D)
        H = 0.5 * (H + H.T)
        if xp is np:
            LH = np.linalg.cholesky(H)
            Gm = np.linalg.solve(H, Cc.T)
            Mm = Cc @ Gm
            st = QPStructure(C=Cc, LH=LH, G=Gm, M=0.5 * (Mm + Mm.T))
            solve = lambda Bm: -np.linalg.solve(H, Bm)  # noqa: E731
        else:
            st = qp_prepare(H, Cc)
            solve = lambda Bm, st=st: -jax.scipy.linalg.cho_solve((st.LH, True), Bm)  # noqa: E731
        # q = 2 GᵀQ̄ Φ x₀ + 2 GᵀQ̄ Γ_c c − 2 GᵀQ̄ R − 2 DᵀS̄E u₋₁, and U_f = −H⁻¹ q
        out.append(
            (solve(2.0 * GtQ @ Phi), solve(2.0 * GtQ @ Gamma_c), solve(-2.0 * GtQ), solve(-2.0 * D.T @ Sbar @ E), H, st)
        )
    stack = lambda i: jax.tree_util.tree_map(lambda *a: jnp.asarray(xp.stack(a)), *[o[i] for o in out])  # noqa: E731
    return stack(0), stack(1), stack(2), stack(3), stack(4), stack(5)


def mpc_build(
    A, B, *, Np: int, Nc: int, Q, W, S=None, Cy=None, u_min=None, u_max=None, du_min=None, du_max=None
) -> CondensedMPC:
    """Build a :class:`CondensedMPC` (validation in Python, matrices in float64).

    Parameters
    ----------
    A : (nx, nx), B : (nx, nu)
        Discrete model ``x_{k+1} = A x_k + B u_k + c``.
    Np : int
        Maximum prediction horizon (``Np ≥ Nc``); shorter horizons can be chosen per solve.
    Nc : int
        Control horizon (≥ 1).
    Q : (ny, ny) or (ny,)
        Output weight per prediction step (PSD).
    W : (nu, nu) or (nu,)
        Input weight per control step (PSD).
    S : (nu, nu) or (nu,), optional
        Input-rate weight (default 0). ``H`` must be PD: W + S must not both vanish unless
        the outputs observe every input.
    Cy : (ny, nx), optional
        Output matrix (default I).
    u_min, u_max, du_min, du_max : (nu,), optional
        Bounds (default ±inf). Need ``u_min ≤ u_max`` and ``du_min ≤ 0 ≤ du_max``.

    Raises
    ------
    ConfigError
        On bad shapes, ``Np < Nc``, indefinite weights or a singular Hessian.
    """
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ConfigError(f"A must be square, got shape {A.shape}")
    nx = A.shape[0]
    if B.ndim != 2 or B.shape[0] != nx:
        raise ConfigError(f"B must have shape ({nx}, nu), got {B.shape}")
    nu = B.shape[1]
    Cy = np.eye(nx) if Cy is None else np.asarray(Cy, dtype=np.float64)
    if Cy.ndim != 2 or Cy.shape[1] != nx:
        raise ConfigError(f"Cy must have shape (ny, {nx}), got {Cy.shape}")
    ny = Cy.shape[0]
    for name, v in (("Np", Np), ("Nc", Nc)):
        if int(v) != v or v < 1:
            raise ConfigError(f"{name} must be a positive integer, got {v!r}")
    if Np < Nc:
        raise ConfigError(f"prediction horizon Np={Np} must be >= control horizon Nc={Nc}")
    Q = _as2(Q, (ny, ny), "Q")
    W = _as2(W, (nu, nu), "W")
    S = np.zeros((nu, nu)) if S is None else _as2(S, (nu, nu), "S")
    for name, M in (("Q", Q), ("W", W), ("S", S)):
        if not np.allclose(M, M.T) or np.min(np.linalg.eigvalsh(0.5 * (M + M.T))) < -1e-12:
            raise ConfigError(f"weight {name} must be symmetric positive semidefinite")

    def bnd(v, default, name):
        a = np.full(nu, default) if v is None else np.broadcast_to(np.asarray(v, dtype=np.float64), (nu,)).copy()
        if np.any(np.isnan(a)):
            raise ConfigError(f"{name} contains NaN")
        return a

    u_min, u_max = bnd(u_min, -np.inf, "u_min"), bnd(u_max, np.inf, "u_max")
    du_min, du_max = bnd(du_min, -np.inf, "du_min"), bnd(du_max, np.inf, "du_max")
    if np.any(u_min > u_max):
        raise ConfigError("u_min must be <= u_max")
    if np.any(du_min > 0) or np.any(du_max < 0):
        raise ConfigError("rate bounds must satisfy du_min <= 0 <= du_max (holding the input must be feasible)")
    Phi, Gamma_c, G, D, E = mpc_prediction_matrices(A, B, Cy, int(Np), int(Nc))
    # PD check for the shortest horizon (weights only grow with Np)
    Qb = np.kron(np.eye(int(Np)), Q)
    mask = np.repeat((np.arange(int(Np)) < Nc).astype(float), ny)
    Hs = 2.0 * (
        np.asarray(G).T @ (Qb * mask[:, None] * mask[None, :]) @ np.asarray(G)
        + np.kron(np.eye(Nc), W)
        + np.asarray(D).T @ np.kron(np.eye(Nc), S) @ np.asarray(D)
    )
    if np.min(np.linalg.eigvalsh(0.5 * (Hs + Hs.T))) <= 1e-12 * max(1.0, np.max(np.abs(Hs))):
        raise ConfigError("the QP Hessian is singular for Np = Nc: make W or S positive definite")
    stacks = _weights_stack(Phi, Gamma_c, G, D, E, Q, W, S, int(Np), int(Nc), ny, nu)
    Kx, Kc, Kr, Ku, H, st = stacks
    return CondensedMPC(
        A=jnp.asarray(A),
        B=jnp.asarray(B),
        Cy=jnp.asarray(Cy),
        Q=jnp.asarray(Q),
        W=jnp.asarray(W),
        S=jnp.asarray(S),
        Phi=jnp.asarray(Phi),
        Gamma_c=jnp.asarray(Gamma_c),
        G=jnp.asarray(G),
        D=jnp.asarray(D),
        E=jnp.asarray(E),
        Kx=Kx,
        Kc=Kc,
        Kr=Kr,
        Ku=Ku,
        H=H,
        qp=st,
        u_min=jnp.asarray(u_min),
        u_max=jnp.asarray(u_max),
        du_min=jnp.asarray(du_min),
        du_max=jnp.asarray(du_max),
        nx=nx,
        nu=nu,
        ny=ny,
        Np_max=int(Np),
        Nc=int(Nc),
    )


def mpc_set_weights(mpc: CondensedMPC, Q=None, W=None, S=None) -> CondensedMPC:
    """Recompute the Hessians/factorisations for new weights (jittable; e.g. when a
    Q-learning agent changes W). Shapes as in :func:`mpc_build`; no validation."""
    Q = mpc.Q if Q is None else jnp.asarray(Q)
    W = mpc.W if W is None else jnp.asarray(W)
    S = mpc.S if S is None else jnp.asarray(S)
    Kx, Kc, Kr, Ku, H, st = _weights_stack(
        mpc.Phi, mpc.Gamma_c, mpc.G, mpc.D, mpc.E, Q, W, S, mpc.Np_max, mpc.Nc, mpc.ny, mpc.nu
    )
    return replace(mpc, Q=Q, W=W, S=S, Kx=Kx, Kc=Kc, Kr=Kr, Ku=Ku, H=H, qp=st)


def _ref_vec(mpc: CondensedMPC, ref):
    ref = jnp.asarray(ref, dtype=jnp.float64)
    if ref.ndim == 1:
        ref = jnp.broadcast_to(ref, (mpc.Np_max, mpc.ny))
    return ref.reshape(-1)


def _bounds(mpc: CondensedMPC, u_prev):
    Nc = mpc.Nc
    lo_u = jnp.tile(mpc.u_min, Nc)
    hi_u = jnp.tile(mpc.u_max, Nc)
    lo_d = jnp.tile(mpc.du_min, Nc) + mpc.E @ u_prev
    hi_d = jnp.tile(mpc.du_max, Nc) + mpc.E @ u_prev
    return jnp.concatenate([lo_u, lo_d]), jnp.concatenate([hi_u, hi_d])


def _feasible_point(mpc: CondensedMPC, u_prev):
    """Forward interval propagation of the chain ``u_min ≤ u_k ≤ u_max``,
    ``Δu_min ≤ u_k − u_{k−1} ≤ Δu_max`` (exact for this chain), then a backward pick.
    Returns (U feasible (n,), feasible flag)."""
    lo, hi = [], []
    a, b = u_prev, u_prev
    for _ in range(mpc.Nc):
        a = jnp.maximum(mpc.u_min, a + mpc.du_min)
        b = jnp.minimum(mpc.u_max, b + mpc.du_max)
        lo.append(a)
        hi.append(b)
    ok = jnp.all(jnp.stack([jnp.all(l_ <= h_) for l_, h_ in zip(lo, hi)]))
    us = [None] * mpc.Nc
    nxt = jnp.clip(u_prev, lo[-1], hi[-1])
    us[-1] = nxt
    for k in range(mpc.Nc - 2, -1, -1):
        lo_k = jnp.maximum(lo[k], us[k + 1] - mpc.du_max)
        hi_k = jnp.minimum(hi[k], us[k + 1] - mpc.du_min)
        us[k] = jnp.clip(u_prev, lo_k, hi_k)
    return jnp.concatenate(us), ok


@pytree_dataclass
class MPCSolution:
    """Result of :func:`mpc_solve`.

    Attributes
    ----------
    u : float64 (nu,)
        First move u₀ (to apply).
    U : float64 (Nc, nu)
        The optimal input sequence.
    status : int32 ()
        0 optimal, 1 iteration limit, 2 infeasible (then ``U`` is a best-effort point:
        the interval-propagation guess, clipped).
    active_upper, active_lower : bool (2·Nc·nu,)
        Active rows: first ``Nc·nu`` are input bounds, then rate bounds.
    iterations : int32 ()
    max_violation : float64 ()
    cost : float64 ()
        QP objective ½UᵀHU + qᵀU (the constant term omitted).
    """

    u: jax.Array
    U: jax.Array
    status: jax.Array
    active_upper: jax.Array
    active_lower: jax.Array
    iterations: jax.Array
    max_violation: jax.Array
    cost: jax.Array


def mpc_qp(mpc: CondensedMPC, x0, u_prev, ref, c=None, Np=None):
    """The QP of one MPC step: returns ``(H, q, C, l, u)`` (for checking against another solver)."""
    h = _horizon_index(mpc, Np)
    Uf = _u_free(mpc, h, x0, u_prev, ref, c)
    H = mpc.H[h]
    q = -H @ Uf
    l, u = _bounds(mpc, jnp.asarray(u_prev, dtype=jnp.float64))
    return H, q, mpc.qp.C[h], l, u


def _horizon_index(mpc, Np):
    if Np is None:
        return mpc.Np_max - mpc.Nc
    return jnp.clip(jnp.asarray(Np) - mpc.Nc, 0, mpc.Np_max - mpc.Nc)


def _u_free(mpc, h, x0, u_prev, ref, c):
    x0 = jnp.asarray(x0, dtype=jnp.float64)
    u_prev = jnp.asarray(u_prev, dtype=jnp.float64)
    Uf = mpc.Kx[h] @ x0 + mpc.Kr[h] @ _ref_vec(mpc, ref) + mpc.Ku[h] @ u_prev
    if c is not None:
        Uf = Uf + mpc.Kc[h] @ jnp.asarray(c, dtype=jnp.float64)
    return Uf


def mpc_unconstrained(mpc: CondensedMPC, x0, u_prev, ref, c=None, Np=None) -> jax.Array:
    """Closed-form unconstrained optimum ``U = −H⁻¹q`` (Nc, nu)."""
    return _u_free(mpc, _horizon_index(mpc, Np), x0, u_prev, ref, c).reshape(mpc.Nc, mpc.nu)


def mpc_solve(
    mpc: CondensedMPC,
    x0,
    u_prev,
    ref,
    c=None,
    Np=None,
    warm: MPCSolution | None = None,
    max_iter: int = 10,
    max_iter_dual: int | None = None,
) -> MPCSolution:
    """Solve one MPC step (jittable, vmappable).

    Parameters
    ----------
    mpc : CondensedMPC
    x0 : float64 (nx,)
        Current (estimated) state.
    u_prev : float64 (nu,)
        Last applied input u₋₁.
    ref : float64 (ny,) or (Np_max, ny)
        Output reference (constant or per prediction step).
    c : float64 (nx,), optional
        Affine term / disturbance estimate held over the horizon.
    Np : int or int array, optional
        Prediction horizon for this solve, clipped to [Nc, Np_max] (default Np_max).
    warm : MPCSolution, optional
        Previous solution; its active set warm-starts the solver.
    """
    h = _horizon_index(mpc, Np)
    u_prev = jnp.asarray(u_prev, dtype=jnp.float64)
    Uf = _u_free(mpc, h, x0, u_prev, ref, c)
    l, u = _bounds(mpc, u_prev)
    st = jax.tree_util.tree_map(lambda a: a[h], mpc.qp)
    U_feas, feasible = _feasible_point(mpc, u_prev)
    wu = None if warm is None else warm.active_upper
    wl = None if warm is None else warm.active_lower
    sol = qp_solve_free(st, Uf, l, u, wu, wl, max_iter=max_iter, max_iter_dual=max_iter_dual)
    status = jnp.where(feasible, sol.status, QP_INFEASIBLE).astype(jnp.int32)
    U = jnp.where(feasible, sol.x, U_feas)
    H = mpc.H[h]
    cost = 0.5 * U @ H @ U - (H @ Uf) @ U
    return MPCSolution(
        u=U[: mpc.nu],
        U=U.reshape(mpc.Nc, mpc.nu),
        status=status,
        active_upper=sol.active_upper,
        active_lower=sol.active_lower,
        iterations=sol.iterations,
        max_violation=sol.max_violation,
        cost=cost,
    )


def mpc_solve_tv(
    A,
    B,
    c,
    x0,
    u_prev,
    ref,
    *,
    Q,
    W,
    S,
    Nc: int,
    Np_max: int,
    Np,
    u_min,
    u_max,
    du_min,
    du_max,
    Cy=None,
    warm: MPCSolution | None = None,
    max_iter: int = 10,
) -> tuple[MPCSolution, tuple]:
    """One step of a time-varying MPC: condense the model of *this* step and solve (jittable).

    For models that change every step (a T-S blend A(k), B(k), c(k), frozen over the
    horizon) and weights that change at run time (Q-learning of Q). Same cost and
    constraints as :func:`mpc_solve`; the prediction matrices are built for ``Np_max`` and the
    output weights of steps k > Np are zeroed. No validation (build-time checks are the
    caller's). Returns the solution and the QP ``(H, q, C, l, u)`` it solved.

    Parameters
    ----------
    A (nx, nx), B (nx, nu), c (nx,) : model of this step
    x0 (nx,), u_prev (nu,), ref (ny,) or (Np_max, ny)
    Q (ny, ny), W (nu, nu), S (nu, nu) : weights per step
    Nc, Np_max : static ints; Np : int array, clipped to [1, Np_max]. With Np < Nc the moves
        u_j, j ≥ Np, reach no weighted output and are set by W and S alone (H stays positive
        definite while W is).
    u_min, u_max, du_min, du_max : (nu,) bounds (may change per step)
    """
    A, B = jnp.asarray(A), jnp.asarray(B)
    nx, nu = B.shape
    Cy = jnp.eye(nx) if Cy is None else jnp.asarray(Cy)
    ny = Cy.shape[0]
    Phi, Gamma_c, G, D, E = mpc_prediction_matrices(A, B, Cy, Np_max, Nc)
    mask = (jnp.arange(Np_max) < jnp.clip(Np, 1, Np_max)).astype(jnp.float64)
    # Gᵀ Q̄ with Q̄ = blockdiag(mask_k Q): one product with the (ny, ny) block, no kron
    GtQ = jnp.einsum("kbn,ba->nka", G.reshape(Np_max, ny, Nc * nu), Q).reshape(Nc * nu, Np_max * ny)
    GtQ = GtQ * jnp.repeat(mask, ny)[None, :]
    Sbar = jnp.kron(jnp.eye(Nc), S)
    H = 2.0 * (GtQ @ G + jnp.kron(jnp.eye(Nc), W) + D.T @ Sbar @ D)
    H = 0.5 * (H + H.T)
    ref = jnp.asarray(ref, dtype=jnp.float64)
    if ref.ndim == 1:
        ref = jnp.broadcast_to(ref, (Np_max, ny))
    u_prev = jnp.asarray(u_prev, dtype=jnp.float64)
    q = 2.0 * (GtQ @ (Phi @ x0 + Gamma_c @ c - ref.reshape(-1)) - D.T @ Sbar @ E @ u_prev)
    Cc = jnp.concatenate([jnp.eye(Nc * nu), D], axis=0)
    l = jnp.concatenate([jnp.tile(u_min, Nc), jnp.tile(du_min, Nc) + E @ u_prev])
    u = jnp.concatenate([jnp.tile(u_max, Nc), jnp.tile(du_max, Nc) + E @ u_prev])
    st = qp_prepare(H, Cc)
    wu = None if warm is None else warm.active_upper
    wl = None if warm is None else warm.active_lower
    sol = qp_solve(st, q, l, u, wu, wl, max_iter=max_iter)
    U = sol.x
    cost = 0.5 * U @ H @ U + q @ U
    out = MPCSolution(
        u=U[:nu],
        U=U.reshape(Nc, nu),
        status=sol.status,
        active_upper=sol.active_upper,
        active_lower=sol.active_lower,
        iterations=sol.iterations,
        max_violation=sol.max_violation,
        cost=cost,
    )
    return out, (H, q, Cc, l, u)
