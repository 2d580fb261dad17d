"""Small dense convex QPs with two-sided linear constraints, in JAX.

Problem::

    minimise ½ xᵀ H x + qᵀ x   subject to   l ≤ C x ≤ u,        H ≻ 0 (n × n), C (m × n)

Everything that depends on (H, C) only is computed once (:func:`qp_prepare`):
``G = H⁻¹Cᵀ`` and the dual Schur complement ``M = C H⁻¹ Cᵀ``. With the signed multiplier
λ (λᵢ > 0 at an upper bound, λᵢ < 0 at a lower bound) every iterate is
``x = x_f − G λ`` with the unconstrained minimiser ``x_f = −H⁻¹ q`` and ``s = C x = s_f − M λ``.

Two stages:

1. **Primal–dual active set** (Hintermüller, Ito & Kunisch, SIAM J. Optim. 13(3):865–888,
   2003), warm-started from a previous active set (MPC: the last step's). For the active set
   A with bound values b_A it solves ``M_AA λ_A = s_f,A − b_A`` (λ = 0 off A) and takes as next
   active set the rows whose multiplier has the right sign or whose bound is violated. A
   block-principal-pivoting safeguard (Júdice & Pires 1994) flips only one row when the
   number of changes stops falling. At most ``max_iter`` iterations.
2. **Verification, then the dual method of Goldfarb & Idnani** (Math. Programming 27:1–33,
   1983) when the first stage did not end at a verified KKT point. The PDAS result is
   accepted only if its active set is unchanged *and* it is primal feasible and its
   active rows sit on their bounds within ``tol`` (a regularised solve on linearly
   dependent active rows can "converge" to an infeasible point). Goldfarb–Idnani starts
   from the unconstrained minimum (no feasible point needed), adds the most violated
   constraint, drops rows whose multiplier would turn negative, and keeps the active rows
   linearly independent. It terminates finitely, and it proves infeasibility: a violated
   row whose normal is a combination of the active normals with no multiplier able to
   decrease (no dual step direction) certifies an empty feasible set.

Status: ``QP_OPTIMAL`` (0: KKT verified: primal violation ≤ tol·scale),
``QP_MAX_ITER`` (1: neither stage finished within its iteration limit; the point is the
last iterate — check ``max_violation``), ``QP_INFEASIBLE`` (2: some ``l_i > u_i``, or a
Goldfarb–Idnani infeasibility certificate). The status is never optimal while a
constraint is violated beyond the tolerance.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from fuzzyflight.core.pytree import pytree_dataclass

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


def _masked_cholesky(M, a, reg):
    """Cholesky factor of M restricted to the rows ``a`` (identity elsewhere)."""
    af = a.astype(M.dtype)
    Ma = M * (af[:, None] * af[None, :]) + jnp.diag(1.0 - af + reg * af)
    return jnp.linalg.cholesky(Ma)


def _solve_active(M, rhs, a, reg):
    """Solve (M_AA + reg I) λ_A = rhs_A with λ = 0 off A, as one fixed-size SPD system."""
    Lc = _masked_cholesky(M, a, reg)
    return jax.scipy.linalg.cho_solve((Lc, True), rhs * a.astype(M.dtype))


def _pdas(struct, s_f, l, u, au0, al0, max_iter, feas_tol, reg):
    """Primal–dual active set iteration; returns (λ, s, upper, lower, iterations, converged)."""
    m = struct.M.shape[0]
    n_retry = 3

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
        return (k == 0) | ((k < max_iter) & changed)

    def body(c):
        k, au0, al0, nu, nl, _, _, best, p = c
        # block principal pivoting safeguard (Júdice & Pires 1994): exchange the whole
        # infeasible set while the infeasibility count keeps dropping (or ``p`` retries
        # remain), otherwise flip only the first infeasible row (Murty's least-index rule).
        # The first pass (k = 0) solves on the warm set itself: ``iterate`` appears once in
        # the graph (compile time).
        delta = ((au0 != nu) | (al0 != nl)) & (k > 0)
        ninf = jnp.sum(delta)
        improve = (ninf < best) & (k > 0)
        full = improve | (p > 0)
        first = jax.nn.one_hot(jnp.argmax(delta), m, dtype=bool)
        take = jnp.where(full, delta, first & delta)
        au = jnp.where(take, nu, au0)
        al = jnp.where(take, nl, al0)
        best = jnp.where(improve, ninf, best)
        p = jnp.where(improve, n_retry, jnp.where(full & (k > 0), p - 1, p))
        lam, s, nu2, nl2 = iterate(au, al)
        return k + 1, au, al, nu2, nl2, lam, s, best, p

    zm = jnp.zeros(m)
    init = (jnp.zeros((), jnp.int32), au0, al0, au0, al0, zm, zm, jnp.asarray(m + 1), jnp.asarray(n_retry))
    k, au, al, nu, nl, lam, s, _, _ = jax.lax.while_loop(cond, body, init)
    converged = ~(jnp.any(au != nu) | jnp.any(al != nl))
    return lam, s, au, al, k, converged


def _kkt_ok(s, lam, au, al, l, u, feas_tol):
    """Primal feasibility, active rows on their bounds, multiplier signs (stationarity and
    complementarity off the active set hold by construction: x = x_f − Gλ, λ = 0 off A)."""
    b = jnp.where(au, u, jnp.where(al, l, s))
    viol = jnp.maximum(jnp.max(s - u), jnp.max(l - s))
    on_bound = jnp.max(jnp.abs(s - b))
    signs = jnp.all(jnp.where(au, lam >= 0, True) & jnp.where(al, lam <= 0, True) & jnp.where(au | al, True, lam == 0))
    return (viol <= feas_tol) & (on_bound <= feas_tol) & signs & jnp.all(jnp.isfinite(s)) & jnp.all(jnp.isfinite(lam))


def _pick(x, i):
    """``x[..., i]`` for a traced index ``i``, as a masked sum: under ``vmap`` an index that
    differs per run is a ``gather``, one kernel each, whereas the masked sum fuses with its
    neighbours (fewer kernels to compile). Exact: one term, the rest zeros."""
    return jnp.sum(jnp.where(jnp.arange(x.shape[-1]) == i, x, 0.0), axis=-1)


def _goldfarb_idnani(struct, s_f, l, u, max_iter, feas_tol, reg, skip):
    """Dual active-set method of Goldfarb & Idnani (1983) in the Schur-complement form.

    Constraint i on side σ ∈ {+1 (Cᵢx ≤ uᵢ), −1 (Cᵢx ≥ lᵢ)} has violation
    ``σ sᵢ − bᵢ^σ`` and multiplier μᵢ = σλᵢ ≥ 0. Adding t of μ_p while keeping the active rows
    on their bounds changes λ_A by ``−σ_p t w`` with ``M_AA w = M_Ap``; the violation of p falls by
    ``t z`` with ``z = M_pp − M_pA w = dᵀHd`` (d the primal step direction; z = 0: p depends
    linearly on the active rows) and the
    active multipliers fall by ``t r``, ``r_j = σ_j σ_p w_j``. The step is the smaller of the
    full step v/z and the largest dual step min μ_j/r_j (r_j > 0); a partial step drops that
    row, a full step adds p. No full and no dual step means the problem is infeasible.
    Returns (λ, upper, lower, iterations, status).
    """
    M = struct.M
    m = M.shape[0]
    dM = jnp.diagonal(M)
    rownorm = jnp.sqrt(jnp.maximum(dM, 1e-300))
    z_tol = 1e-12 * dM

    def violations(s):
        return (s - u) / rownorm, (l - s) / rownorm

    # state: k, act (int8: +1 upper, -1 lower, 0 inactive), lam, s, p (-1 none), sigma_p, status (-1 running)
    def cond(c):
        k, act, lam, s, p, sp, status = c
        return (k < max_iter) & (status < 0)

    def body(c):
        k, act, lam, s, p, sp, status = c
        a = act != 0
        vu, vl = violations(s)
        vu = jnp.where(a | ~jnp.isfinite(u), -jnp.inf, vu)
        vl = jnp.where(a | ~jnp.isfinite(l), -jnp.inf, vl)
        need = p < 0
        i_u, i_l = jnp.argmax(vu), jnp.argmax(vl)
        vu_max, vl_max = jnp.max(vu), jnp.max(vl)  # = vu[i_u], vl[i_l]
        upper_first = vu_max >= vl_max
        p_new = jnp.where(upper_first, i_u, i_l)
        v_new = jnp.maximum(vu_max, vl_max) * _pick(rownorm, p_new)
        done = need & ~(v_new > feas_tol)
        p = jnp.where(need, p_new, p)
        sp = jnp.where(need, jnp.where(upper_first, 1.0, -1.0), sp)
        b_p = jnp.where(sp > 0, _pick(u, p), -_pick(l, p))
        v = sp * _pick(s, p) - b_p
        Lc = _masked_cholesky(M, a, reg)
        af = a.astype(M.dtype)
        w = jax.scipy.linalg.cho_solve((Lc, True), _pick(M, p) * af) * af  # M symmetric: row p = column p
        # z = M_pp − M_pA w computed as ‖L_Hᵀ d‖² with the primal direction d = H⁻¹(C_p − C_Aᵀw)ᵀ:
        # no cancellation of two O(M_pp) numbers, so linear dependence is detected reliably
        d = _pick(struct.G, p) - struct.G @ w
        z = jnp.sum((struct.LH.T @ d) ** 2)
        sig = act.astype(M.dtype)
        r = sig * sp * w
        mu = sig * lam
        dependent = z <= _pick(z_tol, p)
        t_full = jnp.where(dependent, jnp.inf, v / jnp.where(dependent, 1.0, z))
        ratios = jnp.where(a & (r > 1e-14 * (1.0 + jnp.max(jnp.abs(w)))), mu / jnp.where(r > 0, r, 1.0), jnp.inf)
        j = jnp.argmin(ratios)
        t_dual = jnp.min(ratios)  # = ratios[j]
        infeasible = ~done & jnp.isinf(t_full) & jnp.isinf(t_dual)
        partial = t_dual < t_full
        t = jnp.where(infeasible | done, 0.0, jnp.minimum(t_full, t_dual))
        t = jnp.maximum(t, 0.0)
        lam = lam - sp * t * w
        lam = lam + jnp.where(jnp.arange(m) == jnp.where(p < 0, p + m, p), sp * t, 0.0)  # lam.at[p].add (no scatter)
        onehot_j = jax.nn.one_hot(j, m, dtype=bool) & partial & ~infeasible & ~done
        lam = jnp.where(onehot_j, 0.0, lam)
        act = jnp.where(onehot_j, jnp.int8(0), act)
        add = ~partial & ~infeasible & ~done
        act = jnp.where(jax.nn.one_hot(p, m, dtype=bool) & add, jnp.where(sp > 0, jnp.int8(1), jnp.int8(-1)), act)
        s = s_f - M @ lam
        p = jnp.where(add | done, -1, p)
        status = jnp.where(done, QP_OPTIMAL, jnp.where(infeasible, QP_INFEASIBLE, -1)).astype(jnp.int32)
        return k + 1, act, lam, s, p, sp, status

    init = (
        jnp.zeros((), jnp.int32),
        jnp.zeros(m, jnp.int8),
        jnp.zeros(m),
        s_f,
        jnp.asarray(-1),
        jnp.asarray(1.0),
        jnp.where(skip, QP_OPTIMAL, -1).astype(jnp.int32),
    )
    k, act, lam, s, p, sp, status = jax.lax.while_loop(cond, body, init)
    status = jnp.where(status < 0, QP_MAX_ITER, status).astype(jnp.int32)
    return lam, act > 0, act < 0, k, status


def qp_solve_free(
    struct: QPStructure,
    x_free: jax.Array,
    l: jax.Array,
    u: jax.Array,
    warm_upper: jax.Array | None = None,
    warm_lower: jax.Array | None = None,
    max_iter: int = 10,
    tol: float = 1e-9,
    max_iter_dual: int | None = None,
) -> QPSolution:
    """Solve from the unconstrained minimiser ``x_free = −H⁻¹q`` (see the module docstring):
    PDAS from the warm active set, verified; Goldfarb–Idnani when not verified."""
    m, n = struct.C.shape
    s_f = struct.C @ x_free
    if warm_upper is None:
        warm_upper = s_f > u
        warm_lower = s_f < l
    reg = 1e-13 * jnp.max(jnp.abs(jnp.diagonal(struct.M)))
    finite = lambda b: jnp.where(jnp.isfinite(b), b, 0.0)  # noqa: E731
    scale = 1.0 + jnp.max(jnp.abs(finite(u))) + jnp.max(jnp.abs(finite(l))) + jnp.max(jnp.abs(s_f))
    feas_tol = tol * scale
    au0 = warm_upper & jnp.isfinite(u)
    al0 = warm_lower & jnp.isfinite(l) & ~au0
    lam_p, s_p, au_p, al_p, k_p, conv = _pdas(struct, s_f, l, u, au0, al0, max_iter, feas_tol, reg)
    verified = conv & _kkt_ok(s_p, lam_p, au_p, al_p, l, u, feas_tol)
    n_dual = 4 * m + 2 * n + 10 if max_iter_dual is None else max_iter_dual
    lam_d, au_d, al_d, k_d, st_d = _goldfarb_idnani(struct, s_f, l, u, n_dual, feas_tol, reg, verified)
    lam = jnp.where(verified, lam_p, lam_d)
    au = jnp.where(verified, au_p, au_d)
    al = jnp.where(verified, al_p, al_d)
    x = x_free - struct.G @ lam
    s = struct.C @ x
    viol = jnp.maximum(0.0, jnp.maximum(jnp.max(s - u), jnp.max(l - s)))
    status = jnp.where(verified, QP_OPTIMAL, st_d)
    # final guard: never "optimal" with a violated constraint (round-off in the last step)
    status = jnp.where((status == QP_OPTIMAL) & ~(viol <= 10.0 * feas_tol), QP_MAX_ITER, status)
    status = jnp.where(jnp.any(l > u), QP_INFEASIBLE, status).astype(jnp.int32)
    return QPSolution(
        x=x, lam=lam, status=status, active_upper=au, active_lower=al, iterations=k_p + k_d, max_violation=viol
    )


def qp_solve(
    struct: QPStructure,
    q: jax.Array,
    l: jax.Array,
    u: jax.Array,
    warm_upper: jax.Array | None = None,
    warm_lower: jax.Array | None = None,
    max_iter: int = 10,
    tol: float = 1e-9,
    max_iter_dual: int | None = None,
) -> QPSolution:
    """Solve ``min ½xᵀHx + qᵀx s.t. l ≤ Cx ≤ u`` with the structure from :func:`qp_prepare`.

    Parameters
    ----------
    struct : QPStructure
    q : float64 (n,)
    l, u : float64 (m,)
        Bounds; ±inf allowed (such a side never becomes active).
    warm_upper, warm_lower : bool (m,), optional
        Initial active set of the PDAS stage (e.g. the previous solution's).
    max_iter : int
        Maximum PDAS iterations.
    tol : float
        Relative primal feasibility tolerance (scaled by 1 + max|bounds| + max|C x_free|).
    max_iter_dual : int, optional
        Iteration limit of the Goldfarb–Idnani stage (default 4m + 2n + 10).

    Returns
    -------
    QPSolution
    """
    x_free = -jax.scipy.linalg.cho_solve((struct.LH, True), q)
    return qp_solve_free(struct, x_free, l, u, warm_upper, warm_lower, max_iter, tol, max_iter_dual)
