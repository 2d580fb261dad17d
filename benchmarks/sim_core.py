"""Benchmark of the simulator core (issue 2).

Closed loop: the 12-state rigid body (``rigid-body-12``) under linear state feedback
about hover, RK4 at 1 kHz, control at 1 kHz, logging at 100 Hz. The same model and
law are run, in this process, as (i) a NumPy Python loop and (ii) a numba scalar loop,
and per-step costs are printed as ratios. Then batched throughput (vehicle-steps per
second) for 1, 100 and 1000 runs, compile times, and the effect of the persistent
compilation cache on a second CLI invocation.

Run:  python benchmarks/sim_core.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import fuzzyflight  # noqa: F401

fuzzyflight.configure(devices="cores")  # batches sharded over every core (before JAX starts)
import jax

from fuzzyflight.core.sim import simulate, simulate_batch
from fuzzyflight.scenarios import from_dict

M, G, IXX, IYY, IZZ = 2.0, 9.81, 7.5e-3, 7.5e-3, 1.3e-2


def gain_matrix() -> np.ndarray:
    """LQR gain of the model linearised about hover (ẍ = gθ, ÿ = −gφ, z̈ = δU1/m, angular = τ/I)."""
    from scipy.linalg import solve_continuous_are

    A = np.zeros((12, 12))
    A[:6, 6:] = np.eye(6)
    A[6, 4], A[7, 3] = G, -G
    B = np.zeros((12, 4))
    B[8, 0], B[9, 1], B[10, 2], B[11, 3] = 1 / M, 1 / IXX, 1 / IYY, 1 / IZZ
    Q = np.diag([1, 1, 1, 1, 1, 1, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1])
    R = np.diag([0.1, 10.0, 10.0, 10.0])
    P = solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P)


def scenario(duration: float, n_log_every: int = 10, noise: float = 0.0):
    """The benchmark closed loop; ``noise`` > 0 adds measurement noise on x, y, z (so that the
    runs of a batch differ and vmap does real work)."""
    return from_dict(
        {
            "noise": {"x": noise, "y": noise, "z": noise} if noise > 0 else {},
            "name": "bench-rigid-body",
            "controllers": ["state-feedback"],
            "time": {"duration": duration, "dt": 1e-3, "control_period": 1e-3, "log_period": 1e-3 * n_log_every},
            "plant": {"name": "rigid-body-12"},
            "controller": {"state-feedback": {"K": gain_matrix().tolist(), "u0": [M * G, 0.0, 0.0, 0.0]}},
            "reference": {
                "kind": "setpoint",
                "values": {"x": 1.0, "y": -0.5, "z": 2.0},
                "units": {"x": "m", "y": "m", "z": "m"},
            },
        }
    )


# -- reference implementations of the same closed loop -----------------------------------
def f_numpy(x, u):
    phi, theta, psi = x[3], x[4], x[5]
    dphi, dtheta, dpsi = x[9], x[10], x[11]
    cph, sph, cth, sth, cps, sps = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    out = np.empty(12)
    out[:6] = x[6:]
    out[6] = (cph * sth * cps + sph * sps) * u[0] / M
    out[7] = (cph * sth * sps - sph * cps) * u[0] / M
    out[8] = cph * cth * u[0] / M - G
    out[9] = (IYY - IZZ) / IXX * dtheta * dpsi + u[1] / IXX
    out[10] = (IZZ - IXX) / IYY * dphi * dpsi + u[2] / IYY
    out[11] = (IXX - IYY) / IZZ * dphi * dtheta + u[3] / IZZ
    return out


def run_numpy(n_steps, K, u0, xref, h=1e-3):
    x = np.zeros(12)
    log = []
    for k in range(n_steps):
        u = u0 - K @ (x - xref)
        k1 = f_numpy(x, u)
        k2 = f_numpy(x + 0.5 * h * k1, u)
        k3 = f_numpy(x + 0.5 * h * k2, u)
        k4 = f_numpy(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if k % 10 == 0:
            log.append(x.copy())
    return x


def make_numba():
    import numba

    @numba.njit(cache=False, fastmath=False)
    def f(x, u, out):
        phi, theta, psi = x[3], x[4], x[5]
        dphi, dtheta, dpsi = x[9], x[10], x[11]
        cph, sph, cth, sth, cps, sps = (
            np.cos(phi),
            np.sin(phi),
            np.cos(theta),
            np.sin(theta),
            np.cos(psi),
            np.sin(psi),
        )
        for i in range(6):
            out[i] = x[6 + i]
        out[6] = (cph * sth * cps + sph * sps) * u[0] / M
        out[7] = (cph * sth * sps - sph * cps) * u[0] / M
        out[8] = cph * cth * u[0] / M - G
        out[9] = (IYY - IZZ) / IXX * dtheta * dpsi + u[1] / IXX
        out[10] = (IZZ - IXX) / IYY * dphi * dpsi + u[2] / IYY
        out[11] = (IXX - IYY) / IZZ * dphi * dtheta + u[3] / IZZ

    @numba.njit(cache=False)
    def run(n_steps, K, u0, xref, h):
        x = np.zeros(12)
        u = np.zeros(4)
        k1, k2, k3, k4, tmp = np.zeros(12), np.zeros(12), np.zeros(12), np.zeros(12), np.zeros(12)
        log = np.zeros((n_steps // 10 + 1, 12))
        for k in range(n_steps):
            for i in range(4):
                acc = u0[i]
                for j in range(12):
                    acc -= K[i, j] * (x[j] - xref[j])
                u[i] = acc
            f(x, u, k1)
            for i in range(12):
                tmp[i] = x[i] + 0.5 * h * k1[i]
            f(tmp, u, k2)
            for i in range(12):
                tmp[i] = x[i] + 0.5 * h * k2[i]
            f(tmp, u, k3)
            for i in range(12):
                tmp[i] = x[i] + h * k3[i]
            f(tmp, u, k4)
            for i in range(12):
                x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i])
            if k % 10 == 0:
                log[k // 10] = x
        return x

    return run


def best_of(fn, repeats=5):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def cli_cache_timing() -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env = {**os.environ, "FUZZYFLIGHT_JAX_CACHE": cache}
        cmd = [sys.executable, "-m", "fuzzyflight.cli", "run", "oscillator-regulation", "--out", out]
        t = []
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run(cmd, env=env, check=True, capture_output=True)
            t.append(time.perf_counter() - t0)
    return t[0], t[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="shorter runs (smoke test)")
    args = ap.parse_args()
    duration = 2.0 if args.quick else 20.0
    n_steps = int(round(duration / 1e-3))
    sc = scenario(duration)
    plant, ctrl = sc.true_plant(), sc.controller("state-feedback")
    setup = sc.setup(plant)
    K, u0 = gain_matrix(), np.array([M * G, 0, 0, 0])
    xref = np.zeros(12)
    xref[:3] = [1.0, -0.5, 2.0]
    print(f"machine: {os.cpu_count()} cores, jax {jax.__version__} on {jax.default_backend()}")
    print(f"closed loop: rigid-body-12 + state feedback, RK4 1 kHz, {duration:g} s = {n_steps} steps\n")

    from fuzzyflight.core.sim import _run

    t0 = time.perf_counter()
    tr = simulate(plant, ctrl, setup, 0)
    first = time.perf_counter() - t0
    t_api, tr = best_of(lambda: simulate(plant, ctrl, setup, 0))
    key = jax.random.key(0)
    t_jax, _ = best_of(lambda: jax.block_until_ready(_run(plant, ctrl, setup, key)))
    compile_s = first - t_api
    x_np = run_numpy(min(n_steps, 2000), K, u0, xref)
    n_np = min(n_steps, 5000)
    t_np, x_np = best_of(lambda: run_numpy(n_np, K, u0, xref), repeats=2)
    nb = make_numba()
    t0 = time.perf_counter()
    nb(10, K, u0, xref, 1e-3)
    nb_compile = time.perf_counter() - t0
    t_nb, x_nb = best_of(lambda: nb(n_steps, K, u0, xref, 1e-3))
    err = np.max(np.abs(x_nb - tr.x_final))
    if duration >= 10.0:  # (the 2-s --quick run has not settled yet)
        assert np.max(np.abs(tr.x_final[:3] - xref[:3])) < 1e-2, "benchmark loop did not converge to the set-point"
    per = {"jax": t_jax / n_steps * 1e6, "numpy": t_np / n_np * 1e6, "numba": t_nb / n_steps * 1e6}
    print("single run, per RK4 step (control + integration + logging):")
    print(
        f"  fuzzyflight (jit nested scan): {per['jax']:8.3f} µs   (through simulate(), with the Trajectory: "
        f"{t_api / n_steps * 1e6:.3f} µs)"
    )
    print(
        f"  numba scalar loop:             {per['numba']:8.3f} µs   -> fuzzyflight / numba = {per['jax'] / per['numba']:.2f}"
    )
    print(
        f"  NumPy Python loop:             {per['numpy']:8.3f} µs   -> NumPy / fuzzyflight = {per['numpy'] / per['jax']:.0f}x"
    )
    print(f"  final-state agreement with numba: {err:.2e}")
    print(f"  compile: fuzzyflight {compile_s:.2f} s, numba {nb_compile:.2f} s\n")

    print("batched throughput (vmap over noise seeds; measurement noise 1 mm on x, y, z):")
    for B in (1, 100, 1000):
        d = duration if B <= 100 else min(duration, 5.0)
        scb = scenario(d, noise=1e-3)
        sb = scb.setup(plant)
        n = int(round(d / 1e-3))
        t0 = time.perf_counter()
        simulate_batch(plant, ctrl, sb, B)
        c = time.perf_counter() - t0
        tb, _ = best_of(lambda: simulate_batch(plant, ctrl, sb, B), repeats=3)
        print(
            f"  B = {B:5d}: {B * n / tb / 1e6:7.2f} M vehicle-steps/s  ({tb:.3f} s for {B} x {n} steps, "
            f"first call {c:.2f} s)"
        )

    t1, t2 = cli_cache_timing()
    print(
        f"\nCLI `fuzzyflight run oscillator-regulation`: first {t1:.2f} s, second (compilation cache warm) {t2:.2f} s"
    )


if __name__ == "__main__":
    main()
