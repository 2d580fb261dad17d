"""Seed-001 speed goals: one jitted do-afsmpc control step, the compile time of a closed
loop, and 100 mismatch draws of a 60-s run in one batch.

    python benchmarks/attitude_mpc.py [--draws 100] [--duration 60]

Prints µs per control step (median of repeated calls, one core), compile time [s] and
batch wall time after compile [s]. Goals: ≤ 50 µs, ≤ 5 s, ≤ 5 s."""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np

from fuzzyflight import scenarios
from fuzzyflight.quadrotor.attitude import mismatch_plants
from fuzzyflight.sim import simulate_batch


def step_time(n_rep: int = 300) -> tuple[float, float]:
    sc = scenarios.load("attitude-disturbance")
    ctrl = sc.controller("do-afsmpc")
    r = sc.reference()
    st = ctrl.init(jax.numpy.zeros(3), r(0.0))
    step = jax.jit(ctrl.step)
    t0 = time.perf_counter()
    comp = step.lower(st, 0.0, jax.numpy.zeros(3), r(0.0), jax.random.key(0)).compile()
    t_compile = time.perf_counter() - t0
    y, rr, key = jax.numpy.array([0.1, -0.1, 0.05]), r(1.0), jax.random.key(1)
    out = comp(st, 1.0, y, rr, key)
    jax.block_until_ready(out)
    ts = []
    for _ in range(n_rep):
        t0 = time.perf_counter()
        jax.block_until_ready(comp(st, 1.0, y, rr, key))
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) * 1e6), t_compile


def batch_time(draws: int, duration: float) -> tuple[float, float]:
    sc = scenarios.load("attitude-mismatch")
    data = sc.spec.model_dump()
    data["time"]["duration"] = duration
    sc = scenarios.from_dict(data)
    ctrl = sc.controller("do-afsmpc")
    plants = mismatch_plants(draws)
    t0 = time.perf_counter()
    simulate_batch(plants, ctrl, sc.setup(sc.true_plant()), np.arange(draws), batched_plant=True)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate_batch(plants, ctrl, sc.setup(sc.true_plant()), np.arange(draws), batched_plant=True)
    return first, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--draws", type=int, default=100)
    ap.add_argument("--duration", type=float, default=60.0)
    a = ap.parse_args()
    us, tc = step_time()
    print(f"do-afsmpc control step (jitted, one call): {us:.1f} µs   (goal ≤ 50 µs); step compile {tc:.1f} s")
    first, again = batch_time(a.draws, a.duration)
    print(f"{a.draws} mismatch draws × {a.duration:.0f} s batched: first call {first:.1f} s (compile + run), "
          f"after compile {again:.2f} s   (goals: compile ≤ 5 s, run ≤ 5 s)")


if __name__ == "__main__":
    main()
