"""Quadrotor benchmark (issue 5 goals): the 60-s payload scenario at 1 kHz.

Prints, per controller, the run time after compilation and the cost per simulated step
(single run), the batched throughput in vehicle-steps per second, and a side-by-side timing
against RotorPy (if installed) simulating a comparable 60-s flight at 1 kHz.

    python benchmarks/quadrotor.py [--batch 256] [--rotorpy-seconds 60] [--no-rotorpy]

Pin to one core for the "one core" numbers, e.g. ``taskset -c 0 python benchmarks/quadrotor.py``
(XLA's CPU backend runs a single simulation on one thread anyway).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import jax
import numpy as np

import fuzzyflight  # noqa: F401  (x64)

fuzzyflight.configure(devices="cores")  # batches sharded over every core (before JAX starts)
from fuzzyflight.core.sim import _batched, _key, _run
from fuzzyflight.runtime.batch import _shard
from fuzzyflight.scenarios import load

CONTROLLERS = ("smc", "flc", "aflc", "afflc")
DESIGN_ROTORPY_US = 2066.0  # RotorPy 3.0 per-step cost measured when the design was sketched (docs/performance.md)


def best_of(fn, n):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t0)
    return min(ts)


def single(sc, repeats):
    plant = sc.true_plant()
    setup = sc.setup(plant)
    steps = setup.timing.n_log * setup.timing.n_cpl * setup.timing.n_sub
    out = {}
    for name in CONTROLLERS:
        c = sc.controller(name)
        t0 = time.perf_counter()
        jax.block_until_ready(_run(plant, c, setup, _key(0)))
        compile_s = time.perf_counter() - t0
        run_s = best_of(lambda: _run(plant, c, setup, _key(1)), repeats)
        out[name] = (compile_s, run_s, run_s / steps * 1e6)
    return out, steps


def batched(sc, name, batch, repeats):
    plant = sc.true_plant()
    setup = sc.setup(plant)
    steps = setup.timing.n_log * setup.timing.n_cpl * setup.timing.n_sub
    fn = _batched(None, None, None)
    keys = jax.vmap(jax.random.key)(np.arange(batch))
    c = sc.controller(name)
    # as simulate_batch does: the batch is split over the host devices (one per core)
    args = _shard((plant, c, setup, keys), (False, False, False, True), batch)
    jax.block_until_ready(fn(*args))
    run_s = best_of(lambda: fn(*args), repeats)
    return batch * steps / run_s, run_s


def rotorpy_flight(seconds, rate=1000):
    """RotorPy's own example stack (Hummingbird params, SE3 controller, circular trajectory)."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    from rotorpy.vehicles.hummingbird_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.world import World

    world = World.empty([-10, 10, -10, 10, -10, 10])
    traj = ThreeDCircularTraj(radius=np.array([1.0, 1.0, 0.0]), freq=np.array([0.3 / (2 * np.pi)] * 3))
    env = Environment(
        vehicle=Multirotor(quad_params), controller=SE3Control(quad_params), trajectory=traj, world=world, sim_rate=rate
    )
    t0 = time.perf_counter()
    env.run(t_final=seconds, plot=False, animate_bool=False, verbose=False)
    dt = time.perf_counter() - t0
    return dt, dt / (seconds * rate) * 1e6


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rotorpy-seconds", type=float, default=60.0)
    ap.add_argument("--no-rotorpy", action="store_true")
    args = ap.parse_args()
    print(
        f"platform {platform.platform()}, {os.cpu_count()} CPUs visible, jax {jax.__version__}, "
        f"backend {jax.default_backend()}"
    )
    sc = load("quadrotor-payload")
    res, steps = single(sc, args.repeats)
    print(f"\nquadrotor-payload: 60 s at dt = 1 ms = {steps} steps, RK4, control 1 kHz, log 100 Hz")
    print(f"{'controller':10s} {'compile+1st [s]':>16s} {'run [s]':>9s} {'µs/step':>9s}")
    for n, (c, r, us) in res.items():
        print(f"{n:10s} {c:16.2f} {r:9.3f} {us:9.3f}")
    total = sum(r for _, r, _ in res.values())
    print(f"all four after compile: {total:.3f} s (goal < 1 s); afflc {res['afflc'][2]:.3f} µs/step (goal ≤ 2)")
    thr, bt = batched(sc, "afflc", args.batch, max(2, args.repeats // 2))
    print(f"batched afflc, B = {args.batch}: {bt:.3f} s → {thr / 1e6:.2f} M vehicle-steps/s (goal ≥ 1)")
    if not args.no_rotorpy:
        try:
            import importlib.metadata as md

            ver = md.version("rotorpy")
            rs, rus = rotorpy_flight(args.rotorpy_seconds)
            print(
                f"\nRotorPy {ver}: {args.rotorpy_seconds:.0f}-s flight at 1 kHz in {rs:.2f} s = {rus:.1f} µs/step; "
                f"ratio to afflc single run: {rus / res['afflc'][2]:.0f}×"
            )
        except ImportError as e:
            print(
                f"\nRotorPy not available ({e}); design-doc reference: {DESIGN_ROTORPY_US} µs/step → ratio "
                f"{DESIGN_ROTORPY_US / res['afflc'][2]:.0f}×"
            )


if __name__ == "__main__":
    main()
