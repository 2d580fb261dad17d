"""Benchmark of the tuner (issue 6).

1. Goal: ``N`` (default 200) LAHC iterations, one chain, on the 60-s payload scenario
   (``quadrotor-payload``, RK4 at 1 kHz, control at 1 kHz, logs at 100 Hz): wall time with and
   without the one-off compilation, per-simulation time.
2. Throughput against the number of chains ``K`` (one batched simulation per iteration) on a
   10-s cut of the payload scenario: simulations per second for K = 1, 2, 4, 8.
3. Optimiser comparison on the same budget and cost: LAHC, random search, CMA-ES, TPE — best
   cost, evaluations to 95 % of the final improvement, wall time — on the PD validation problem
   and on the 10-s payload cut (``afflc``).

Timings are the minimum over ``--repeats`` runs (the 2-core machine is shared).

Run:  python benchmarks/tuning.py [--quick] [--controller afflc] [--iterations 200]
"""

from __future__ import annotations

import argparse
import time
import tomllib
from importlib import resources

import numpy as np

import fuzzyflight  # noqa: F401
fuzzyflight.configure(devices="cores")  # batches sharded over every core (before JAX starts)
from fuzzyflight.scenarios import from_dict, load
from fuzzyflight.sim import simulate_batch, stack
from fuzzyflight.quadrotor.position.table3 import table3_cost
from fuzzyflight.tuning import compare_methods, tune

PD = {
    "name": "pd-step", "controllers": ["pd"], "seed": 0,
    "time": {"duration": 3.0, "dt": 0.01, "control_period": 0.01, "log_period": 0.05},
    "plant": {"name": "damped-oscillator"}, "controller": {"pd": {"kp": 0.2, "kd": 0.02, "u0": 0.0}},
    "reference": {"kind": "setpoint", "values": {"q": 0.0}}, "initial_state": {"q": 1.0},
    "bounds": {"q": [-3.0, 3.0]},
}


def payload_cut(duration: float):
    """The payload scenario shortened to ``duration`` s (payload on at 40 %, off at 60 % of it)."""
    d = tomllib.loads((resources.files("fuzzyflight.quadrotor.position") / "scenarios" / "quadrotor-payload.toml").read_text())
    d["time"]["duration"] = duration
    d["events"] = [{"t": 0.4 * duration, "param": "m", "add": 2.0}, {"t": 0.6 * duration, "param": "m", "add": -2.0}]
    d["metrics"] = []
    d["name"] = f"quadrotor-payload-{duration:g}s"
    return from_dict(d)


def goal(controller: str, iterations: int, repeats: int) -> None:
    sc = load("quadrotor-payload")
    print(f"\n== 1. {iterations} LAHC iterations, 1 chain, {controller} on {sc.name} (60 s simulated) ==")
    t0 = time.perf_counter()
    first = tune(controller, sc, budget=1, cost=table3_cost())  # compiles simulation and cost
    t_compile = time.perf_counter() - t0 - first.history["wall_s"].diff().iloc[-1]
    plant = sc.true_plant()
    setup = sc.setup(plant)
    c = stack([sc.controller(controller)])
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        simulate_batch(plant, c, setup, [0], batched_controller=True)
        ts.append(time.perf_counter() - t)
    per_sim = min(ts)
    t = time.perf_counter()
    res = tune(controller, sc, budget=iterations, cost=table3_cost())
    wall = time.perf_counter() - t
    print(f"compile (first call, approx.)   {t_compile:8.1f} s")
    print(f"one 60-s simulation (min of {repeats}) {per_sim:8.3f} s  ({per_sim / 60000 * 1e6:.1f} us per 1-ms step)")
    print(f"{iterations} iterations (compiled)     {wall:8.1f} s  ({wall / (iterations + 1):.3f} s per iteration)")
    print(f"goal < 60 s: {'met' if wall < 60 else 'NOT met'}; cost {res.initial_cost:.4g} -> {res.best_cost:.4g}")


def scaling(controller: str, repeats: int, chains=(1, 2, 4, 8)) -> None:
    sc = payload_cut(10.0)
    print(f"\n== 2. throughput vs chains K ({controller}, {sc.name}, one batched simulation per iteration) ==")
    plant = sc.true_plant()
    setup = sc.setup(plant)
    base = sc.controller(controller)
    rate1 = None
    print(f"{'K':>3} {'s/iteration':>12} {'sims/s':>8} {'speed-up':>9}")
    for K in chains:
        c = stack([base] * K)
        simulate_batch(plant, c, setup, list(range(K)), batched_controller=True)  # compile
        ts = []
        for _ in range(repeats):
            t = time.perf_counter()
            simulate_batch(plant, c, setup, list(range(K)), batched_controller=True)
            ts.append(time.perf_counter() - t)
        rate = K / min(ts)
        rate1 = rate1 or rate
        print(f"{K:>3} {min(ts):>12.3f} {rate:>8.2f} {rate / rate1:>9.2f}")


def comparison(name: str, controller: str, scenario, budget: int, chains: int, cost=None) -> None:
    print(f"\n== 3. optimisers, {controller} on {scenario.name}, budget {budget}, batch {chains} ==")
    table, _ = compare_methods(controller, scenario, ("lahc", "random", "cma", "tpe"), budget=budget,
                               chains=chains, seed=0, cost=cost)
    # warm start of the compile is in the first method's wall time: rerun LAHC last for a fair time
    again = tune(controller, scenario, method="lahc", budget=budget, chains=chains, seed=0, cost=cost)
    table.loc[table.method == "lahc", "wall_time_s"] = again.wall_time
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="smaller budgets")
    ap.add_argument("--controller", default="afflc")
    ap.add_argument("--iterations", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip", default="", help="comma-separated parts to skip (1,2,3)")
    a = ap.parse_args()
    skip = set(a.skip.split(","))
    if "1" not in skip:
        goal(a.controller, 20 if a.quick else a.iterations, a.repeats)
    if "2" not in skip:
        scaling(a.controller, a.repeats, (1, 2, 4) if a.quick else (1, 2, 4, 8))
    if "3" not in skip:
        comparison("pd", "pd", from_dict(PD), 60 if a.quick else 200, 4)
        comparison("payload", a.controller, payload_cut(10.0), 24 if a.quick else 100, 4, cost=table3_cost())
    np.set_printoptions()


if __name__ == "__main__":
    main()
