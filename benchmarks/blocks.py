"""Benchmarks of the estimation/optimisation blocks against their references, as ratios
measured in the same process (FilterPy 2.0.0 for the UKF, DAQP for the MPC QP).

Run: ``python benchmarks/blocks.py`` (prints a table; see docs/performance.md).
"""

from __future__ import annotations

import platform
import sys
import time
from pathlib import Path

import daqp
import jax
import jax.numpy as jnp
import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

import fuzzyflight  # noqa: F401  (x64)
from fuzzyflight.estimation import merwe_scaled_sigma_points, ukf_init, ukf_predict, ukf_update
from fuzzyflight.optim import mpc_build, mpc_qp, mpc_solve

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "optim"))
from _seed001 import KW, plant  # noqa: E402

DT = 0.02


def best(f, reps=5):
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return min(ts), float(np.median(ts))


# ---------------------------------------------------------------- UKF, 6 states, 3 measurements
def fx_np(x, dt):
    p, v = x[:3], x[3:]
    return np.concatenate([p + dt * v, v + dt * (-np.sin(p) - 0.1 * v)])


def hx_np(x):
    return np.array([np.arctan2(x[1], 1.0 + x[0]), np.sqrt(1.0 + x[0] ** 2 + x[2] ** 2), x[2] + 0.1 * x[3]])


def fx_jx(x, dt):
    p, v = x[:3], x[3:]
    return jnp.concatenate([p + dt * v, v + dt * (-jnp.sin(p) - 0.1 * v)])


def hx_jx(x):
    return jnp.array([jnp.arctan2(x[1], 1.0 + x[0]), jnp.sqrt(1.0 + x[0] ** 2 + x[2] ** 2), x[2] + 0.1 * x[3]])


def bench_ukf(n_steps=2000, batch=1000, batch_steps=200):
    rng = np.random.default_rng(0)
    zs = rng.normal(0, 0.1, (n_steps, 3)) + np.array([0.0, 1.0, 0.0])
    Q, R = np.eye(6) * 1e-4, np.eye(3) * 1e-2
    kf = UnscentedKalmanFilter(
        dim_x=6, dim_z=3, dt=DT, hx=hx_np, fx=fx_np, points=MerweScaledSigmaPoints(6, 0.3, 2.0, 0.0)
    )
    kf.Q, kf.R, kf.x, kf.P = Q, R, np.full(6, 0.1), np.eye(6) * 0.1
    n_fp = 300

    def run_fp():
        for z in zs[:n_fp]:
            kf.predict()
            kf.update(z)

    t_fp = best(run_fp, 3)[0] / n_fp
    pts = merwe_scaled_sigma_points(6, 0.3, 2.0, 0.0)
    Qj, Rj = jnp.asarray(Q), jnp.asarray(R)

    def step(st, z):
        return ukf_update(ukf_predict(st, fx_jx, Qj, pts, DT), z, hx_jx, Rj, pts), None

    run = jax.jit(lambda st, zs: jax.lax.scan(step, st, zs)[0])
    st0 = ukf_init(jnp.full(6, 0.1), jnp.eye(6) * 0.1, pts, 3)
    zj = jnp.asarray(zs)
    jax.block_until_ready(run(st0, zj))
    t_j = best(lambda: jax.block_until_ready(run(st0, zj)))[0] / n_steps
    stb = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (batch,) + a.shape), st0)
    zb = jnp.asarray(rng.normal(0, 0.1, (batch_steps, batch, 3)))
    runb = jax.jit(
        lambda st, zs: jax.lax.scan(lambda s, z: (jax.vmap(lambda a, b: step(a, b)[0])(s, z), None), st, zs)[0]
    )
    jax.block_until_ready(runb(stb, zb))
    t_b = best(lambda: jax.block_until_ready(runb(stb, zb)), 3)[0] / (batch * batch_steps)
    return t_fp, t_j, t_b


# ---------------------------------------------------------------- MPC QP, seed-001 shape
def bench_mpc(n=300, batch=100):
    A, B = plant()
    mpc = mpc_build(A, B, **KW)
    refs = np.array([[0.5 * np.sign(np.sin(k / 40)), 0, 0.3 * np.sign(np.cos(k / 55)), 0] for k in range(n)])

    @jax.jit
    def loop(mpc, x0, refs):
        def body(c, r):
            x, up, warm = c
            s = mpc_solve(mpc, x, up, r, warm=warm)
            return (mpc.A @ x + mpc.B @ s.u, s.u, s), (x, up, s.U.reshape(-1), s.status, s.iterations)

        s0 = mpc_solve(mpc, x0, jnp.zeros(3), refs[0])
        return jax.lax.scan(body, (x0, jnp.zeros(3), s0), refs)[1]

    @jax.jit
    def loop_qp_only(mpc, xs, ups, refs):  # same QPs, solver only (no plant), warm-started
        def body(warm, a):
            x, up, r = a
            s = mpc_solve(mpc, x, up, r, warm=warm)
            return s, s.U

        s0 = mpc_solve(mpc, xs[0], ups[0], refs[0])
        return jax.lax.scan(body, s0, (xs, ups, refs))[1]

    x0, rj = jnp.zeros(4), jnp.asarray(refs)
    out = jax.block_until_ready(loop(mpc, x0, rj))
    xs, ups, Us, st, its = (np.asarray(o) for o in out)
    t_loop = best(lambda: jax.block_until_ready(loop(mpc, x0, rj)))[0] / n
    xsj, upsj = jnp.asarray(xs), jnp.asarray(ups)
    jax.block_until_ready(loop_qp_only(mpc, xsj, upsj, rj))
    t_qp = best(lambda: jax.block_until_ready(loop_qp_only(mpc, xsj, upsj, rj)))[0] / n
    qpf = jax.jit(lambda m, x, u, r: mpc_qp(m, x, u, r))
    qps = [[np.array(a) for a in qpf(mpc, xs[k], ups[k], refs[k])] for k in range(n)]
    err, n_act, it_d = 0.0, [], []
    for k, (H, q, C, l, u) in enumerate(qps):
        x, _, flag, info = daqp.solve(H, q, C, u, l)
        err = max(err, float(np.max(np.abs(x - Us[k]))))
        n_act.append(int(np.sum(np.abs(info["lam"]) > 1e-9)))
        it_d.append(info["iterations"])

    def run_daqp():
        for H, q, C, l, u in qps:
            daqp.solve(H, q, C, u, l)

    t_daqp = best(run_daqp)[0] / n
    # batched cost: vmap over `batch` independent closed loops (different references)
    rb = jnp.asarray(np.stack([refs * (0.5 + i / batch) for i in range(batch)], axis=1))
    loopb = jax.jit(lambda m, x0, r: jax.vmap(lambda rr: loop(m, x0, rr)[2], in_axes=1)(r))
    jax.block_until_ready(loopb(mpc, x0, rb))
    t_b = best(lambda: jax.block_until_ready(loopb(mpc, x0, rb)), 3)[0] / (n * batch)
    return dict(
        t_loop=t_loop,
        t_qp=t_qp,
        t_daqp=t_daqp,
        err=err,
        status=np.bincount(st, minlength=3),
        iters_mean=float(np.mean(its)),
        iters_max=int(np.max(its)),
        n_active=float(np.mean(n_act)),
        daqp_iters=float(np.mean(it_d)),
        t_batch=t_b,
    )


def main():
    print(
        f"machine: {platform.processor() or platform.machine()}, {jax.devices()[0].device_kind}, "
        f"python {platform.python_version()}, jax {jax.__version__}"
    )
    t_fp, t_j, t_b = bench_ukf()
    print("\nUKF predict+update, 6 states, 3 measurements (Merwe α=0.3, β=2, κ=0)")
    print(f"  FilterPy 2.0.0 per step            {t_fp * 1e6:9.2f} µs")
    print(f"  fuzzyflight jitted scan per step   {t_j * 1e6:9.2f} µs   ratio {t_fp / t_j:7.1f}×  (goal ≥ 20×)")
    print(f"  fuzzyflight batch 1000, per filter-step {t_b * 1e6:6.3f} µs ratio {t_fp / t_b:7.1f}×  (goal ≥ 1000×)")
    r = bench_mpc()
    print("\nMPC QP, seed-001 shape (9 variables, 18 two-sided rows), 300-step closed loop, warm start")
    print(
        f"  DAQP native (prebuilt arrays)       {r['t_daqp'] * 1e6:9.2f} µs per solve (mean iterations {r['daqp_iters']:.1f})"
    )
    print(
        f"  fuzzyflight solver only, jitted     {r['t_qp'] * 1e6:9.2f} µs per solve   ratio to DAQP {r['t_qp'] / r['t_daqp']:5.2f}  (goal ≤ 2)"
    )
    print(f"  fuzzyflight closed loop incl. plant {r['t_loop'] * 1e6:9.2f} µs per step")
    print(f"  fuzzyflight batch 100 loops         {r['t_batch'] * 1e6:9.2f} µs per solve")
    print(
        f"  max |U - U_daqp| = {r['err']:.2e}; status counts (optimal, max-iter, infeasible) = {r['status'].tolist()}; "
        f"active rows mean {r['n_active']:.2f}; iterations mean {r['iters_mean']:.2f}, max {r['iters_max']}"
    )


if __name__ == "__main__":
    main()
