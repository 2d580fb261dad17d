"""QP solver and condensed MPC against DAQP, closed forms and direct simulation."""

import daqp
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _seed001 import KW, plant

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.optim import (
    QP_INFEASIBLE,
    QP_OPTIMAL,
    mpc_build,
    mpc_prediction_matrices,
    mpc_qp,
    mpc_set_weights,
    mpc_solve,
    mpc_solve_tv,
    mpc_unconstrained,
    qp_prepare,
    qp_solve,
)


def _daqp(H, q, C, l, u):
    x, _, flag, info = daqp.solve(np.array(H), np.array(q), np.array(C), np.array(u), np.array(l))
    assert flag == 1
    return x, info["lam"]


def _random_mpc_problems(mpc, n, seed, scale_x=1.0):
    rng = np.random.default_rng(seed)
    umax = np.asarray(mpc.u_max)
    x0 = rng.normal(0, scale_x, (n, mpc.nx))
    up = rng.uniform(-1, 1, (n, mpc.nu)) * umax
    ref = rng.normal(0, 0.5, (n, mpc.Np_max, mpc.ny))
    return jnp.asarray(x0), jnp.asarray(up), jnp.asarray(ref)


@jax.jit
def _solve_batch(mpc, x0, up, ref, Np):
    return jax.vmap(lambda x, u, r: mpc_solve(mpc, x, u, r, Np=Np))(x0, up, ref)


_solve1 = jax.jit(mpc_solve)


@jax.jit
def _qp_batch(mpc, x0, up, ref, Np):
    return jax.vmap(lambda x, u, r: mpc_qp(mpc, x, u, r, Np=Np))(x0, up, ref)


def _check_against_daqp(mpc, x0, up, ref, Np=None, atol=1e-6):
    Np = jnp.asarray(mpc.Np_max if Np is None else Np)
    sols = _solve_batch(mpc, x0, up, ref, Np)
    qps = _qp_batch(mpc, x0, up, ref, Np)
    assert np.all(np.asarray(sols.status) == QP_OPTIMAL)
    n_active = 0
    for k in range(x0.shape[0]):
        H, q, C, l, u = (np.asarray(a[k]) for a in qps)
        x_ref, lam = _daqp(H, q, C, l, u)
        U = np.asarray(sols.U[k]).reshape(-1)
        np.testing.assert_allclose(U, x_ref, rtol=0, atol=atol)
        s = C @ U
        assert np.all(s <= u + 1e-9) and np.all(s >= l - 1e-9)  # never violated
        strong = np.abs(lam) > 1e-6
        act = np.asarray(sols.active_upper[k] | sols.active_lower[k])
        assert np.all(act[strong])  # DAQP's strictly active rows are reported active
        assert np.all(np.asarray(sols.active_upper[k])[lam > 1e-6])
        n_active += strong.sum()
    return n_active / x0.shape[0]


def test_seed001_shape_matches_daqp_on_random_problems():
    A, B = plant()
    mpc = mpc_build(A, B, **KW)
    assert mpc.n_var == 9 and mpc.qp.C.shape[1:] == (18, 9)
    mean_active = _check_against_daqp(mpc, *_random_mpc_problems(mpc, 400, 1))
    assert mean_active > 2  # the test exercises the constraints


def test_larger_horizon_and_runtime_horizon_match_daqp():
    A, B = plant()
    kw = dict(KW, Np=30, Nc=8)
    mpc = mpc_build(A, B, **kw)
    _check_against_daqp(mpc, *_random_mpc_problems(mpc, 100, 2))
    # a shorter horizon chosen at run time equals an MPC built for it
    x0, up, ref = _random_mpc_problems(mpc, 100, 3)  # same batch size: reuses the compiled solver
    short = mpc_build(A, B, **dict(kw, Np=12))
    a = _solve_batch(mpc, x0, up, ref, jnp.asarray(12))
    b = _solve_batch(short, x0, up, ref[:, :12], jnp.asarray(12))
    np.testing.assert_allclose(a.U, b.U, atol=1e-9)
    _check_against_daqp(mpc, x0, up, ref, Np=12)


def test_random_dense_qps_with_rate_structure_match_daqp():
    # harder than MPC: random H, large q, many rows active (degenerate vertices)
    rng = np.random.default_rng(0)
    n, nu = 9, 3
    D = np.eye(n) - np.eye(n, k=-nu)
    C = jnp.asarray(np.vstack([np.eye(n), D]))
    N = 300
    Hs, qs, ls, us, x0s = [], [], [], [], []
    for _ in range(N):
        M = rng.normal(size=(n, n))
        Hs.append(M @ M.T + 0.5 * np.eye(n))
        qs.append(rng.normal(size=n) * 3)
        umax = np.tile(rng.uniform(0.2, 1, nu), 3)
        dmax = np.tile(rng.uniform(0.05, 0.5, nu), 3)
        up = rng.uniform(-1, 1, nu) * umax[:nu]
        e = np.concatenate([up, np.zeros(n - nu)])
        ls.append(np.concatenate([-umax, -dmax + e]))
        us.append(np.concatenate([umax, dmax + e]))
        x0s.append(np.tile(up, 3))
    solve = jax.jit(jax.vmap(lambda H, q, l, u, x0: qp_solve(qp_prepare(H, C), q, l, u)))
    sol = solve(*(jnp.asarray(np.array(a)) for a in (Hs, qs, ls, us, x0s)))
    assert np.all(np.asarray(sol.status) == QP_OPTIMAL)
    assert np.max(np.asarray(sol.max_violation)) < 1e-9
    for k in range(N):
        x_ref, _ = _daqp(Hs[k], qs[k], C, ls[k], us[k])
        np.testing.assert_allclose(np.asarray(sol.x[k]), x_ref, atol=1e-6)


def test_unconstrained_equals_closed_form_and_prediction_by_simulation():
    A, B = plant()
    kw = {k: v for k, v in KW.items() if not k.startswith(("u_", "du_"))}
    mpc = mpc_build(A, B, **kw)
    rng = np.random.default_rng(4)
    x0, up, r = rng.normal(size=4), rng.normal(size=3), rng.normal(size=(10, 4))
    c = rng.normal(size=4) * 0.1
    sol = _solve1(mpc, x0, up, r, c=c)
    assert int(sol.status) == QP_OPTIMAL and not np.any(sol.active_upper | sol.active_lower)
    # independent closed form: build the cost by simulating the model for unit inputs
    Q, W, S = np.diag(KW["Q"]), np.diag(KW["W"]), np.diag(KW["S"])

    def predict(U):
        x, ys = x0.copy(), []
        for k in range(10):
            x = A @ x + B @ U[min(k, 2)] + c
            ys.append(x)
        return np.concatenate(ys)

    base = predict(np.zeros((3, 3)))
    Gm = np.stack([predict(np.eye(9)[j].reshape(3, 3)) - base for j in range(9)], axis=1)
    D = np.eye(9) - np.eye(9, k=-3)
    e = np.concatenate([up, np.zeros(6)])
    Qb, Wb, Sb = np.kron(np.eye(10), Q), np.kron(np.eye(3), W), np.kron(np.eye(3), S)
    H = Gm.T @ Qb @ Gm + Wb + D.T @ Sb @ D
    g = Gm.T @ Qb @ (base - r.reshape(-1)) - D.T @ Sb @ e
    U_star = -np.linalg.solve(H, g)
    np.testing.assert_allclose(np.asarray(sol.U).reshape(-1), U_star, atol=1e-10)
    np.testing.assert_allclose(np.asarray(mpc_unconstrained(mpc, x0, up, r, c=c)).reshape(-1), U_star, atol=1e-10)
    Phi, Gc, G, _, _ = mpc_prediction_matrices(A, B, np.eye(4), 10, 3)
    np.testing.assert_allclose(np.asarray(Phi @ x0 + Gc @ c), base, atol=1e-12)
    np.testing.assert_allclose(np.asarray(G), Gm, atol=1e-12)


def test_closed_loop_warm_start_infeasible_status_and_weights():
    A, B = plant()
    mpc = mpc_build(A, B, **KW)
    refs = jnp.asarray([[0.5 * np.sign(np.sin(k / 40)), 0, 0.3, 0] for k in range(200)])

    @jax.jit
    def loop(mpc, x0):
        def body(c, r):
            x, up, warm = c
            s = mpc_solve(mpc, x, up, r, warm=warm)
            cold = mpc_solve(mpc, x, up, r)
            return (A @ x + B @ s.u, s.u, s), (s.U, cold.U, s.status, up)

        s0 = mpc_solve(mpc, x0, jnp.zeros(3), refs[0])
        return jax.lax.scan(body, (x0, jnp.zeros(3), s0), refs)[1]

    Uw, Uc, st, ups = loop(mpc, jnp.zeros(4))
    np.testing.assert_allclose(Uw, Uc, atol=1e-9)
    assert np.all(np.asarray(st) == QP_OPTIMAL)
    du = np.diff(np.concatenate([np.zeros((1, 3)), np.asarray(ups)]), axis=0)
    assert np.all(np.abs(du) <= np.asarray(KW["du_max"]) + 1e-9)
    # u_prev far outside the box: the rate bounds cannot bring u back within Nc steps
    bad = _solve1(mpc, jnp.zeros(4), jnp.array([1.0, 0.0, 0.0]), jnp.zeros(4))
    assert int(bad.status) == QP_INFEASIBLE and np.all(np.isfinite(np.asarray(bad.U)))
    # new weights inside jit equal a rebuild
    kw2 = dict(KW, Q=[1.0, 2.0, 3.0, 4.0], W=[0.5, 0.2, 0.1])
    m2 = jax.jit(lambda m: mpc_set_weights(m, Q=jnp.diag(jnp.array(kw2["Q"])), W=jnp.diag(jnp.array(kw2["W"]))))(mpc)
    m3 = mpc_build(A, B, **kw2)
    a = _solve1(m2, jnp.ones(4) * 0.1, jnp.zeros(3), jnp.zeros(4))
    b = _solve1(m3, jnp.ones(4) * 0.1, jnp.zeros(3), jnp.zeros(4))
    np.testing.assert_allclose(a.U, b.U, atol=1e-10)


def test_config_errors():
    A, B = plant()
    with pytest.raises(ConfigError, match="Np=2 must be >= control horizon Nc=3"):
        mpc_build(A, B, **dict(KW, Np=2))
    with pytest.raises(ConfigError, match="B must have shape"):
        mpc_build(A, B[:3], **KW)
    with pytest.raises(ConfigError, match="du_min <= 0 <= du_max"):
        mpc_build(A, B, **dict(KW, du_min=[0.01, 0, 0]))
    with pytest.raises(ConfigError, match="Q must have shape"):
        mpc_build(A, B, **dict(KW, Q=[1.0, 2.0]))
    with pytest.raises(ConfigError, match="positive semidefinite"):
        mpc_build(A, B, **dict(KW, W=[-1.0, 1.0, 1.0]))
    with pytest.raises(ConfigError, match="singular"):
        mpc_build(A, np.zeros((4, 3)), **dict(KW, W=[0.0] * 3, S=[0.0] * 3))


def _simulated_qp(A, B, c, x0, up, ref, Q, W, S, Nc, Np):
    """H, q of the MPC cost built by simulating the model column by column (independent of
    the condensed matrices): y_k = C_y x_k, u held after Nc, k = 1..Np."""
    nu = B.shape[1]
    n = Nc * nu

    def outputs(U):
        x, ys = x0, []
        for k in range(Np):
            x = A @ x + B @ U[min(k, Nc - 1)] + c
            ys.append(x[:3])
        return np.concatenate(ys)

    y0 = outputs(np.zeros((Nc, nu)))
    G = np.stack([outputs(np.eye(n)[j].reshape(Nc, nu)) - y0 for j in range(n)], axis=1)
    Qb = np.kron(np.eye(Np), Q)
    D = np.eye(n) - np.eye(n, k=-nu)
    E = np.eye(n, nu)
    H = 2 * (G.T @ Qb @ G + np.kron(np.eye(Nc), W) + D.T @ np.kron(np.eye(Nc), S) @ D)
    q = 2 * (G.T @ Qb @ (y0 - ref[:Np].reshape(-1)) - D.T @ np.kron(np.eye(Nc), S) @ E @ up)
    return H, q, D, E


@jax.jit
def _solve_tv(A, B, c, x0, up, ref, Q, W, S, Cy, Np, u_min, u_max, du_min, du_max):
    return mpc_solve_tv(
        A,
        B,
        c,
        x0,
        up,
        ref,
        Q=Q,
        W=W,
        S=S,
        Cy=Cy,
        Nc=3,
        Np_max=6,
        Np=Np,
        u_min=u_min,
        u_max=u_max,
        du_min=du_min,
        du_max=du_max,
    )[0]


@pytest.mark.parametrize("Np", [1, 2, 5])
def test_mpc_solve_tv_matches_daqp_also_below_the_control_horizon(Np):
    """Np < Nc is allowed at run time (seed 001's horizon floor is 1): the moves that reach no
    weighted output are set by the input weight alone."""
    rng = np.random.default_rng(7)
    A, B = plant()
    c = rng.normal(0, 1e-3, 4)
    Cy = np.eye(3, 4)
    Q, W, S = np.diag([10.0, 1.0, 5.0]), 0.1 * np.eye(3), 0.0 * np.eye(3)
    lim = np.array([0.35, 0.30, 0.40])
    dlim = np.array([0.02, 0.02, 0.03])
    n_active = 0
    for _ in range(30):
        x0, up = rng.normal(0, 1.0, 4), rng.uniform(-1, 1, 3) * lim
        ref = rng.normal(0, 0.5, (6, 3))
        sol = _solve_tv(A, B, c, x0, up, ref, Q, W, S, Cy, jnp.asarray(Np), -lim, lim, -dlim, dlim)
        H, q, D, E = _simulated_qp(A, B, c, x0, up, ref, Q, W, S, 3, Np)
        C = np.vstack([np.eye(9), D])
        lo = np.concatenate([np.tile(-lim, 3), np.tile(-dlim, 3) + E @ up])
        hi = np.concatenate([np.tile(lim, 3), np.tile(dlim, 3) + E @ up])
        x_ref, _ = _daqp(H, q, C, lo, hi)
        assert int(sol.status) == QP_OPTIMAL
        np.testing.assert_allclose(np.asarray(sol.U).reshape(-1), x_ref, atol=1e-6)
        n_active += int(np.any(np.asarray(sol.active_upper) | np.asarray(sol.active_lower)))
    assert n_active >= 10  # constrained problems, not only interior ones
