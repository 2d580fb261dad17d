"""The QP solver on general (not MPC-shaped) problems, against DAQP: the two infeasible
problems of the defect report, generated infeasible problems, degenerate problems
(duplicated and linearly dependent rows, more rows than variables, equalities) and random
cold-start problems. Status must agree with DAQP and "optimal" must never come with a
violated constraint."""

import daqp
import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.optim import QP_INFEASIBLE, QP_MAX_ITER, QP_OPTIMAL, qp_prepare, qp_solve

_solve = jax.jit(lambda H, C, q, l, u: qp_solve(qp_prepare(H, C), q, l, u))
_solve_batch = jax.jit(jax.vmap(lambda H, C, q, l, u: qp_solve(qp_prepare(H, C), q, l, u)))

DAQP_OPTIMAL = (1, 2)  # 1 optimal, 2 soft optimal
DAQP_INFEASIBLE = -1


def _daqp(H, q, C, l, u):
    x, _, flag, _ = daqp.solve(
        np.array(H, float), np.array(q, float), np.array(C, float), np.array(u, float), np.array(l, float)
    )
    return x, flag


def _violation(C, x, l, u):
    s = np.asarray(C) @ np.asarray(x)
    return max(0.0, np.max(s - u), np.max(l - s))


def test_defect_report_cases_are_infeasible():
    H = jnp.eye(2)
    cases = [
        (jnp.array([[1.0, 0], [0, 1], [1, 1]]), jnp.array([-1.0, -1, 3]), jnp.array([1.0, 1, jnp.inf])),
        (jnp.array([[1.0, 0], [1, 0]]), jnp.array([0.0, 2]), jnp.array([1.0, 3])),
    ]
    for C, l, u in cases:
        s = _solve(H, C, jnp.zeros(2), l, u)
        _, flag = _daqp(H, np.zeros(2), C, l, np.where(np.isfinite(u), u, 1e30))
        assert flag == DAQP_INFEASIBLE
        assert int(s.status) == QP_INFEASIBLE


def _random_problem(rng, n, m, kind):
    A = rng.normal(size=(n, n))
    H = A @ A.T + 0.1 * np.eye(n)
    q = rng.normal(size=n) * 5
    C = rng.normal(size=(m, n))
    if kind == "degenerate":
        # duplicated rows, a row that is a combination of two others, an equality row
        C[1] = C[0]
        C[3] = C[0] + 2.0 * C[2]
    x0 = rng.normal(size=n)
    s0 = C @ x0
    w = rng.uniform(0.05, 1.0, m)
    l, u = s0 - w, s0 + w  # feasible: x0 satisfies every row
    if kind == "degenerate":
        l[1], u[1] = l[0], u[0]
        l[3], u[3] = s0[3] - w[3], s0[3] + w[3]
        l[5] = u[5] = s0[5]
        u[6] = np.inf
    if kind == "infeasible":
        # row 0 and a shifted copy of it with disjoint intervals, or a pair of opposite half
        # spaces through a combination of rows: both leave the feasible set empty
        if rng.uniform() < 0.5:
            C[1] = C[0]
            l[1], u[1] = u[0] + 0.1, u[0] + 1.0
        else:
            C[2] = C[0] + C[1]
            l[2], u[2] = u[0] + u[1] + 0.2, np.inf
    return H, q, C, l, u


def _check_batch(kind, n, m, N, seed):
    rng = np.random.default_rng(seed)
    probs = [_random_problem(rng, n, m, kind) for _ in range(N)]
    sol = _solve_batch(*(jnp.asarray(np.array([p[i] for p in probs])) for i in (0, 2, 1, 3, 4)))
    status = np.asarray(sol.status)
    for k, (H, q, C, l, u) in enumerate(probs):
        x_ref, flag = _daqp(H, q, C, np.where(np.isfinite(l), l, -1e30), np.where(np.isfinite(u), u, 1e30))
        if flag in DAQP_OPTIMAL:
            assert status[k] == QP_OPTIMAL, (kind, k, status[k])
            np.testing.assert_allclose(np.asarray(sol.x[k]), x_ref, atol=1e-6)
        else:
            assert flag == DAQP_INFEASIBLE
            assert status[k] == QP_INFEASIBLE, (kind, k, status[k])
        if status[k] == QP_OPTIMAL:
            assert _violation(C, sol.x[k], l, u) < 1e-8
    return status


def test_random_cold_start_problems_match_daqp():
    # more rows than variables, random bounds, no warm start: PDAS alone left most of these
    # at the iteration limit; the verified dual fallback solves every one
    status = _check_batch("random", n=6, m=14, N=80, seed=1)
    assert np.all(status == QP_OPTIMAL)


def test_degenerate_problems_match_daqp():
    status = _check_batch("degenerate", n=5, m=12, N=80, seed=2)
    assert np.all(status == QP_OPTIMAL)


def test_generated_infeasible_problems_are_reported_infeasible():
    status = _check_batch("infeasible", n=5, m=10, N=80, seed=3)
    assert np.all(status == QP_INFEASIBLE)


def test_iteration_limit_is_never_optimal():
    rng = np.random.default_rng(4)
    H, q, C, l, u = _random_problem(rng, 6, 14, "random")
    s = qp_solve(
        qp_prepare(jnp.asarray(H), jnp.asarray(C)),
        jnp.asarray(q),
        jnp.asarray(l),
        jnp.asarray(u),
        max_iter=1,
        max_iter_dual=1,
    )
    x_ref, _ = _daqp(H, q, C, l, u)
    if int(s.status) == QP_OPTIMAL:
        np.testing.assert_allclose(np.asarray(s.x), x_ref, atol=1e-6)
    else:
        assert int(s.status) == QP_MAX_ITER
