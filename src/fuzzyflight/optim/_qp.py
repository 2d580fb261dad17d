"""Small dense convex QPs with two-sided linear constraints, in JAX.

Problem::

    minimise ½ xᵀ H x + qᵀ x   subject to   l ≤ C x ≤ u,        H ≻ 0 (n × n), C (m × n)

Method: primal–dual active set (Hintermüller, Ito & Kunisch, SIAM J. Optim.
13(3):865–888, 2003; Bergounioux, Ito & Kunisch 1999), written on the dual Schur
complement so that everything that depends on (H, C) only is computed once
(:func:`qp_prepare`): ``G = H⁻¹Cᵀ`` and ``M = C H⁻¹ Cᵀ``. With the signed multiplier
λ (λᵢ > 0 at an upper bound, λᵢ < 0 at a lower bound) the KKT conditions are
``x = x_f − G λ`` with the unconstrained minimiser ``x_f = −H⁻¹ q``, ``s = C x``, and
complementarity. One iteration, for the active set A with bound values b_A, solves
``M_AA λ_A = s_f,A − b_A`` (λ = 0 off A) and takes as next active set
``{i: λᵢ + c(sᵢ − uᵢ) > 0}`` (upper) and ``{i: λᵢ + c(sᵢ − lᵢ) < 0}`` (lower); on A the
residual is zero and off A λ is zero, so c > 0 does not matter. An unchanged active set is
a KKT point, i.e. the exact optimum (up to the linear solve). The iteration is
warm-started from a previous active set (MPC: the last step's) and runs at most
``max_iter`` times inside ``lax.while_loop``.

PDAS can cycle on degenerate problems (many rows active at a vertex). When it has not
settled after ``max_iter`` iterations and a feasible point is known (MPC always has one),
a primal active-set method (Nocedal & Wright, *Numerical Optimization*, 2nd ed., 2006,
Alg. 16.3) takes over from that point: it changes one working-set row per iteration and
keeps the working set linearly independent, so it terminates.

Status: ``QP_OPTIMAL`` (0), ``QP_MAX_ITER`` (1, neither method settled within its
iteration limit; the returned point is the last iterate — check ``max_violation``),
``QP_INFEASIBLE`` (2, some ``l_i > u_i``; the structural check for MPC is in ``_mpc``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from fuzzyflight._pytree import pytree_dataclass

__all__ = ["QPStructure", "QPSolution", "qp_prepare", "qp_solve", "QP_OPTIMAL", "QP_MAX_ITER", "QP_INFEASIBLE"]

QP_OPTIMAL = 0
QP_MAX_ITER = 1
QP_INFEASIBLE = 2


@pytree_dataclass
class QPStructure:
    """Factorisation data that depends only on (H, C).

    Attributes
    ----------
    C : float64 (m, n)
    LH : float64 (n, n)
        Lower Cholesky factor of H.
    G : float64 (n, m)
        H⁻¹ Cᵀ.
    M : float64 (m, m)
        C H⁻¹ Cᵀ (dual Hessian).
    """

    C: jax.Array
    LH: jax.Array
    G: jax.Array
    M: jax.Array


def qp_prepare(H: jax.Array, C: jax.Array) -> QPStructure:
    """Precompute :class:`QPStructure` (jittable; H must be symmetric positive definite)."""
    H = 0.5 * (H + H.T)
    LH = jnp.linalg.cholesky(H)
    G = jax.scipy.linalg.cho_solve((LH, True), C.T)
    M = C @ G
    return QPStructure(C=C, LH=LH, G=G, M=0.5 * (M + M.T))


@pytree_dataclass
class QPSolution:
    """Solution of a QP.

    Attributes
    ----------
    x : float64 (n,)
    lam : float64 (m,)
        Signed multipliers (> 0 upper bound active, < 0 lower bound active).
    status : int32 ()
        ``QP_OPTIMAL``, ``QP_MAX_ITER`` or ``QP_INFEASIBLE``.
    active_upper, active_lower : bool (m,)
        Active constraints at the returned point.
    iterations : int32 ()
        Active-set iterations (linear solves) used.
    max_violation : float64 ()
        max(0, max(Cx − u), max(l − Cx)).
    """

    x: jax.Array
    lam: jax.Array
    status: jax.Array
    active_upper: jax.Array
    active_lower: jax.Array
    iterations: jax.Array
    max_violation: jax.Array


def _solve_active(M, rhs, a, reg):
    """Solve (M_AA + reg I) λ_A = rhs_A with λ = 0 off A, as one fixed-size SPD system."""
    af = a.astype(M.dtype)
    Ma = M * (af[:, None] * af[None, :]) + jnp.diag(1.0 - af + reg * af)
    Lc = jnp.linalg.cholesky(Ma)
    return jax.scipy.linalg.cho_solve((Lc, True), rhs * af)


def qp_solve_free(struct: QPStructure, x_free: jax.Array, l: jax.Array, u: jax.Array,
                  warm_upper: jax.Array | None = None, warm_lower: jax.Array | None = None,
                  max_iter: int = 10, tol: float = 1e-9, x_feasible: jax.Array | None = None,
                  max_iter_fallback: int | None = None) -> QPSolution:
    """PDAS from the unconstrained minimiser ``x_free = −H⁻¹q`` (see module docstring),
    with the primal active-set fallback from ``x_feasible`` when PDAS does not settle."""
    m = struct.M.shape[0]
    s_f = struct.C @ x_free
    if warm_upper is None:
        warm_upper = s_f > u
        warm_lower = s_f < l
    reg = 1e-13 * jnp.max(jnp.abs(jnp.diagonal(struct.M)))
    scale = 1.0 + jnp.max(jnp.abs(jnp.where(jnp.isfinite(u), u, 0.0))) + jnp.max(jnp.abs(jnp.where(jnp.isfinite(l), l, 0.0)))
    feas_tol = tol * scale

    def iterate(au, al):
        b = jnp.where(au, u, jnp.where(al, l, 0.0))
        lam = _solve_active(struct.M, s_f - b, au | al, reg)
        s = s_f - struct.M @ lam
        # an active row whose multiplier has the wrong sign leaves the active set;
        # an inactive row that violates a bound enters at that bound
        nu = jnp.where(au, lam > 0, ~al & (s > u + feas_tol))
        nl = jnp.where(al, lam < 0, ~au & (s < l - feas_tol))
        return lam, s, nu, nl

    def cond(c):
        k, au, al, nu, nl, lam, s, best, p = c
        changed = jnp.any(au != nu) | jnp.any(al != nl)
        return (k < max_iter) & ((k == 0) | changed)

    def body(c):
        k, au0, al0, nu, nl, _, _, best, p = c
        # block principal pivoting safeguard (Júdice & Pires 1994): exchange the whole
        # infeasible set while the infeasibility count keeps dropping (or ``p`` retries
        # remain), otherwise flip only the first infeasible row (Murty's least-index rule).
        delta = (au0 != nu) | (al0 != nl)
        ninf = jnp.sum(delta)
        improve = ninf < best
        full = (k == 0) | improve | (p > 0)
        first = jax.nn.one_hot(jnp.argmax(delta), m, dtype=bool)
        take = jnp.where(full, delta, first & delta)
        au = jnp.where(take, nu, au0)
        al = jnp.where(take, nl, al0)
        best = jnp.where(improve, ninf, best)
        p = jnp.where(improve, n_retry, jnp.where(full & (k > 0), p - 1, p))
        lam, s, nu2, nl2 = iterate(au, al)
        return k + 1, au, al, nu2, nl2, lam, s, best, p

    au0 = warm_upper & jnp.isfinite(u)
    al0 = warm_lower & jnp.isfinite(l) & ~au0
    lam0, s0, nu0, nl0 = iterate(au0, al0)
    n_retry = 3
    init = (jnp.ones((), jnp.int32), au0, al0, nu0, nl0, lam0, s0, jnp.asarray(m + 1), jnp.asarray(n_retry))
    k, au, al, nu, nl, lam, s, _, _ = jax.lax.while_loop(cond, body, init)
    converged = ~(jnp.any(au != nu) | jnp.any(al != nl))
    x = x_free - struct.G @ lam
    if x_feasible is not None:
        n_fb = 3 * m + 10 if max_iter_fallback is None else max_iter_fallback

        def fallback(_):
            xp, lp, wu, wl, kp, done = _primal_active_set(struct, x_free, x_feasible, l, u,
                                                          n_fb, feas_tol, reg)
            return xp, lp, wu, wl, k + kp, done, struct.C @ xp

        def keep(_):
            return x, lam, au, al, k, converged, s

        x, lam, au, al, k, converged, s = jax.lax.cond(converged, keep, fallback, None)
    viol = jnp.maximum(0.0, jnp.maximum(jnp.max(s - u), jnp.max(l - s)))
    infeasible = jnp.any(l > u)
    status = jnp.where(infeasible, QP_INFEASIBLE, jnp.where(converged, QP_OPTIMAL, QP_MAX_ITER)).astype(jnp.int32)
    return QPSolution(x=x, lam=lam, status=status, active_upper=au, active_lower=al, iterations=k, max_violation=viol)


def _primal_active_set(struct: QPStructure, x_free, x0, l, u, max_iter, feas_tol, reg):
    """Primal active-set method (Nocedal & Wright 2006, Alg. 16.3) from a feasible ``x0``
    with an empty working set, in the same Schur-complement form: the equality-constrained
    minimiser on the working set W is ``x_f − G λ`` with ``M_WW λ_W = s_f,W − b_W``.
    Rows enter one at a time (the blocking row), so W stays linearly independent."""
    m = struct.M.shape[0]
    s_f = struct.C @ x_free
    ptol = 1e-12 * (1.0 + jnp.max(jnp.abs(x_free)))

    def body(c):
        k, x, wu, wl, lam, done = c
        w = wu | wl
        b = jnp.where(wu, u, jnp.where(wl, l, 0.0))
        lam = _solve_active(struct.M, s_f - b, w, reg)
        xs = x_free - struct.G @ lam
        p = xs - x
        small = jnp.max(jnp.abs(p)) <= ptol
        # multipliers of wrong sign: upper rows need λ ≥ 0, lower rows λ ≤ 0
        wrong = jnp.where(wu, -lam, jnp.where(wl, lam, -jnp.inf))
        j_drop = jnp.argmax(wrong)
        optimal = small & (wrong[j_drop] <= 1e-12 * (1.0 + jnp.max(jnp.abs(lam))))
        sx = struct.C @ x
        cp = struct.C @ p
        ratio_u = jnp.where(~w & (cp > 1e-15), (u - sx) / jnp.where(cp > 1e-15, cp, 1.0), jnp.inf)
        ratio_l = jnp.where(~w & (cp < -1e-15), (l - sx) / jnp.where(cp < -1e-15, cp, 1.0), jnp.inf)
        ratio = jnp.maximum(jnp.minimum(ratio_u, ratio_l), 0.0)
        j_add = jnp.argmin(ratio)
        alpha = jnp.minimum(1.0, ratio[j_add])
        blocked = alpha < 1.0
        x_new = jnp.where(small, x, x + alpha * p)
        add = ~small & blocked
        onehot_add = jax.nn.one_hot(j_add, m, dtype=bool) & add
        onehot_drop = jax.nn.one_hot(j_drop, m, dtype=bool) & small & ~optimal
        wu_new = (wu | (onehot_add & (ratio_u <= ratio_l))) & ~onehot_drop
        wl_new = (wl | (onehot_add & (ratio_l < ratio_u))) & ~onehot_drop
        return k + 1, x_new, wu_new, wl_new, lam, optimal

    def cond(c):
        return (c[0] < max_iter) & ~c[5]

    init = (jnp.zeros((), jnp.int32), x0, jnp.zeros(m, bool), jnp.zeros(m, bool), jnp.zeros(m), jnp.asarray(False))
    k, x, wu, wl, lam, done = jax.lax.while_loop(cond, body, init)
    return x, lam, wu, wl, k, done


def qp_solve(struct: QPStructure, q: jax.Array, l: jax.Array, u: jax.Array,
             warm_upper: jax.Array | None = None, warm_lower: jax.Array | None = None,
             max_iter: int = 10, tol: float = 1e-9, x_feasible: jax.Array | None = None,
             max_iter_fallback: int | None = None) -> QPSolution:
    """Solve ``min ½xᵀHx + qᵀx s.t. l ≤ Cx ≤ u`` with the structure from :func:`qp_prepare`.

    Parameters
    ----------
    struct : QPStructure
    q : float64 (n,)
    l, u : float64 (m,)
        Bounds; ±inf allowed (such a side never becomes active).
    warm_upper, warm_lower : bool (m,), optional
        Initial active set (e.g. the previous solution's).
    max_iter : int
        Maximum PDAS iterations.
    tol : float
        Relative primal feasibility tolerance for entering the active set.
    x_feasible : float64 (n,), optional
        A feasible point. If given and PDAS has not settled after ``max_iter``
        iterations, the primal active-set method restarts from it (finite, one
        working-set change per iteration, at most ``max_iter_fallback`` iterations,
        default 3m + 10).

    Returns
    -------
    QPSolution
    """
    x_free = -jax.scipy.linalg.cho_solve((struct.LH, True), q)
    return qp_solve_free(struct, x_free, l, u, warm_upper, warm_lower, max_iter, tol, x_feasible,
                         max_iter_fallback)
