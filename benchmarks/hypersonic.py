"""FAHV benchmark (seed 002 goals).

1. One 400-s square-wave run (``hypersonic-square-case2``, dt = 5 ms, control period 10 ms):
   compile time and run time after compilation (goal ≤ 0.5 s on one core).
2. The integration step: the same closed loop on 60 s at dt = 5 ms and at dt = 0.5 ms (10×
   finer, same control period); maximum differences of V, h, γ, η1 and of the commands.
3. 100 runs of ``hypersonic-step`` (300 s) with the aerodynamic coefficients of each simulated
   vehicle drawn uniformly within ±10 % of nominal, as one metrics-only ``simulate_batch``
   sharded over the host devices (goal ≤ 20 s).

    taskset -c 0 python benchmarks/hypersonic.py --skip batch --devices 1   # one core: goals 1, 2
    python benchmarks/hypersonic.py --skip single step                    # all cores: goal 3
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time

import jax
import numpy as np

import fuzzyflight  # noqa: F401  (x64)
from fuzzyflight import scenarios, sim
from fuzzyflight.sim import _key, _run

PERTURBED = ("C_L_a", "C_L_0", "C_D_a2", "C_D_a", "C_D_0", "C_M_a2", "C_M_a", "C_M_0", "c_e")


def timed(fn, n=1):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def with_duration(name, duration=None, dt=None):
    d = scenarios.load(name).resolved()
    if duration is not None:
        d["time"]["duration"] = duration
    if dt is not None:
        d["time"]["dt"] = dt
    return scenarios.from_dict(d)


def single(repeats):
    sc = with_duration("hypersonic-square-case2")
    plant, ctrl = sc.true_plant(), sc.controller("fahv-afc")
    setup = sc.setup(plant)
    t_c, _ = timed(lambda: _run(plant, ctrl, setup, _key(0)))
    t_r, out = timed(lambda: _run(plant, ctrl, setup, _key(0)), repeats)
    steps = setup.timing.n_log * setup.timing.n_cpl * setup.timing.n_sub
    print(f"400-s run: compile+first {t_c:.1f} s, after compile {t_r:.3f} s "
          f"({steps} RK4 steps, {1e6 * t_r / steps:.2f} µs/step), status {int(out['status'])}")


def step_check(T=60.0):
    res = {}
    for dt in (0.005, 0.0005):
        sc = with_duration("hypersonic-square-case2", T, dt)
        plant = sc.true_plant()
        res[dt] = sim.simulate(plant, sc.controller("fahv-afc"), sc.setup(plant), 0)
    a, b = res[0.005], res[0.0005]
    print(f"integration step, {T:.0f} s, dt = 5 ms vs 0.5 ms (control period 10 ms both):")
    for s, unit in (("state.V", "ft/s"), ("state.h", "ft"), ("state.gamma", "rad"), ("state.eta1", "ft·slug^0.5"),
                    ("state.eta3", "ft·slug^0.5"), ("cmd.delta_e", "rad"), ("cmd.Phi", "-")):
        d = np.max(np.abs(a[s] - b[s]))
        print(f"  max |Δ{s}| = {d:.3e} {unit}  (signal range {np.ptp(b[s]):.3e})")


def batch(B, repeats):
    d = scenarios.load("hypersonic-step").resolved()
    sc = scenarios.from_dict(d)
    nominal = sc.nominal_plant()  # C0: what the controller knows; each vehicle is C0 (1 + Δ)
    ctrl = sc.controller("fahv-afc")
    rng = np.random.default_rng(0)
    plants = [dataclasses.replace(nominal, **{k: getattr(nominal, k) * (1.0 + rng.uniform(-0.1, 0.1)) for k in PERTURBED})
              for _ in range(B)]
    stacked = sim.stack(plants)
    setup = sc.setup(nominal)

    def run():
        return sim.simulate_batch(stacked, ctrl, setup, B, batched_plant=True, metrics=d["metrics"], keep_logs=False)

    t_c, _ = timed(run)
    t_r, out = timed(run, repeats)
    ok = np.asarray(out.completed)
    print(f"batch of {B} perturbed hypersonic-step runs (300 s, metrics only): compile+first {t_c:.1f} s, "
          f"after compile {t_r:.2f} s on {len(jax.local_devices())} device(s); completed {ok.sum()}/{B}")
    if (~ok).any():
        tf = np.asarray(out.t_fail)[~ok]
        print(f"  failed runs: t_fail median {np.median(tf):.1f} s (min {tf.min():.1f}, max {tf.max():.1f}); "
              "mean perturbation (failed − completed):")
        for k in PERTURBED:
            v = np.array([float(getattr(pl, k)) / float(getattr(nominal, k)) - 1.0 for pl in plants])
            print(f"    {k}: {np.mean(v[~ok]) - np.mean(v[ok]):+.3f}")
    for name in out.names:
        v = np.asarray(out.values[name])[ok]
        if v.size:
            print(f"  {name}: median {np.median(v):.4g}, max {np.max(v):.4g} {out.units.get(name, '')}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip", nargs="*", default=[], choices=["single", "step", "batch"])
    ap.add_argument("--devices", default="cores", help="host devices for the batch (fuzzyflight.configure)")
    a = ap.parse_args()
    fuzzyflight.configure(devices=int(a.devices) if a.devices.isdigit() else a.devices)
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores visible, "
          f"affinity {len(os.sched_getaffinity(0))}, jax {jax.__version__}, load {os.getloadavg()[0]:.1f}")
    if "single" not in a.skip:
        single(a.repeats)
    if "step" not in a.skip:
        step_check()
    if "batch" not in a.skip:
        batch(a.batch, a.repeats)


if __name__ == "__main__":
    main()
