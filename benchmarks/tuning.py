"""Benchmark of the tuner (issue 6).

1. Goal: ``N`` (default 200) LAHC iterations, one chain, on the 60-s payload scenario
   (``quadrotor-payload``, RK4 at 1 kHz, control at 1 kHz, logs at 100 Hz): wall time with and
   without the one-off compilation, per-simulation time.
2. Throughput against the number of chains ``K`` (one batched simulation per iteration) on a
   10-s cut of the payload scenario: simulations per second for K = 1, 2, 4, 8.
3. Optimiser comparison on the same budget and cost: LAHC, random search, CMA-ES, TPE — best
   cost, evaluations to 95 % of the final improvement, wall time — on the PD validation problem
   and on the 10-s payload cut (``afflc``).

4. Equal wall-clock (``--wallclock SECONDS``, parts 1-3 skipped): LAHC (4 chains, L = 10, as for
   Table 3), CMA-ES (batch 4), Adam and L-BFGS through the differentiable closed loop, each given
   the same wall-clock time (compilation included) on the seed's Table 3 problem
   (``quadrotor-payload-onpath``, ``table3_cost()``, noise seed 0), from the scenario's gains.
   Best cost against time, median over ``--restarts`` optimiser seeds (the gradient methods are
   deterministic from the one start: one run each); figure ``--out``/tuning-wallclock.png, CSV of
   every history, and the Markdown table (stdout).

5. Gradient check (``--fd-check [NAMES]``, parts 1-3 skipped): the reverse-mode (or forward-mode)
   gradient of the default cost against central differences for every registered controller that
   declares tunable gains, on its scenario cut to 20 control periods (the cut, step and tolerance of
   ``tests/tuning/test_grad.py``); relative error per gain, CSV ``--out``/gradient-check.csv.

Timings are the minimum over ``--repeats`` runs (the 2-core machine is shared).

Run:  python benchmarks/tuning.py [--quick] [--controller afflc] [--iterations 200]
      python benchmarks/tuning.py --wallclock 240 --restarts 3 [--controller afflc] [--out docs/img]
"""

from __future__ import annotations

import argparse
import time
import tomllib
from importlib import resources

import numpy as np

import fuzzyflight  # noqa: F401

fuzzyflight.configure(devices="cores")  # batches sharded over every core (before JAX starts)
from fuzzyflight.core.sim import Batch, simulate_batch
from fuzzyflight.quadrotor.position.table3 import table3_cost
from fuzzyflight.scenarios import from_dict, load
from fuzzyflight.tuning import compare_methods, tune

PD = {
    "name": "pd-step",
    "controllers": ["pd"],
    "seed": 0,
    "time": {"duration": 3.0, "dt": 0.01, "control_period": 0.01, "log_period": 0.05},
    "plant": {"name": "damped-oscillator"},
    "controller": {"pd": {"kp": 0.2, "kd": 0.02, "u0": 0.0}},
    "reference": {"kind": "setpoint", "values": {"q": 0.0}},
    "initial_state": {"q": 1.0},
    "bounds": {"q": [-3.0, 3.0]},
}


def payload_cut(duration: float):
    """The payload scenario shortened to ``duration`` s (payload on at 40 %, off at 60 % of it)."""
    d = tomllib.loads(
        (resources.files("fuzzyflight.quadrotor.position") / "scenarios" / "quadrotor-payload.toml").read_text()
    )
    d["time"]["duration"] = duration
    d["events"] = [{"t": 0.4 * duration, "param": "m", "add": 2.0}, {"t": 0.6 * duration, "param": "m", "add": -2.0}]
    d["metrics"] = []
    d["name"] = f"quadrotor-payload-{duration:g}s"
    return from_dict(d)


def gains_batch(ctrl, K: int) -> Batch:
    """``K`` runs (seeds ``0..K-1``) of ``ctrl``'s own gains, each gain batched as in the tuner's program."""
    return Batch(seeds=K, gains={k: [getattr(ctrl, k)] * K for k in ctrl.parameters()})


def goal(controller: str, iterations: int, repeats: int) -> None:
    sc = load("quadrotor-payload")
    print(f"\n== 1. {iterations} LAHC iterations, 1 chain, {controller} on {sc.name} (60 s simulated) ==")
    t0 = time.perf_counter()
    first = tune(controller, sc, budget=1, cost=table3_cost())  # compiles simulation and cost
    t_compile = time.perf_counter() - t0 - first.history["wall_s"].diff().iloc[-1]
    plant = sc.true_plant()
    setup = sc.setup(plant)
    c = sc.controller(controller)
    one = gains_batch(c, 1)
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        simulate_batch(plant, c, setup, one)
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
        chains = gains_batch(base, K)
        simulate_batch(plant, base, setup, chains)  # compile
        ts = []
        for _ in range(repeats):
            t = time.perf_counter()
            simulate_batch(plant, base, setup, chains)
            ts.append(time.perf_counter() - t)
        rate = K / min(ts)
        rate1 = rate1 or rate
        print(f"{K:>3} {min(ts):>12.3f} {rate:>8.2f} {rate / rate1:>9.2f}")


def comparison(name: str, controller: str, scenario, budget: int, chains: int, cost=None) -> None:
    print(f"\n== 3. optimisers, {controller} on {scenario.name}, budget {budget}, batch {chains} ==")
    table, _ = compare_methods(
        controller, scenario, ("lahc", "random", "cma", "tpe"), budget=budget, chains=chains, seed=0, cost=cost
    )
    # warm start of the compile is in the first method's wall time: rerun LAHC last for a fair time
    again = tune(controller, scenario, method="lahc", budget=budget, chains=chains, seed=0, cost=cost)
    table.loc[table.method == "lahc", "wall_time_s"] = again.wall_time
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))


def wallclock(controller: str, seconds: float, restarts: int, out: str) -> None:
    """Best cost against wall-clock time at an equal time budget per run (part 4)."""
    import platform
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    sc = load("quadrotor-payload-onpath")
    print(f"\n== 4. equal wall-clock ({seconds:g} s per run), {controller} on {sc.name}, table3_cost ==")
    print(f"machine: {platform.processor() or platform.machine()}")

    def stop_after(t0):
        def cb(info):
            if time.perf_counter() - t0 > seconds:
                raise KeyboardInterrupt

        return cb

    # interleaved, so that a change of the shared machine's load over the hour hits every method
    runs = [
        ("lahc", 0, dict(chains=4, history_length=10)),
        ("cma", 0, dict(chains=4)),
        ("adam", 0, dict(options={"learning_rate": 0.05})),
        ("lbfgs", 0, {}),
    ]
    for s in range(1, restarts):
        runs += [("lahc", s, dict(chains=4, history_length=10)), ("cma", s, dict(chains=4))]
    hist = []
    for method, seed, kw in runs:
        t0 = time.perf_counter()
        res = tune(
            controller, sc, method=method, budget=100000, seed=seed, cost=table3_cost(), callback=stop_after(t0), **kw
        )
        h = res.history.assign(method=method, restart=seed)
        hist.append(h)
        print(
            f"{method:6s} seed {seed}: {res.initial_cost:.5g} -> {res.best_cost:.5g} in {res.n_evaluations} "
            f"evaluations, {h['wall_s'].iloc[-1]:.0f} s (first result after {h['wall_s'].iloc[0]:.0f} s), "
            f"status {res.settings.get('status', 'completed')}"
        )
    H = pd.concat(hist, ignore_index=True)
    Path(out).mkdir(parents=True, exist_ok=True)
    H.to_csv(Path(out) / "tuning-wallclock.csv", index=False)
    grid = np.linspace(0.0, seconds, 121)
    fig, ax = plt.subplots(figsize=(7, 4))
    rows = []
    for method, g in H.groupby("method", sort=False):
        curves = []
        for _, r in g.groupby("restart"):
            best = np.minimum.accumulate(r["cost"].where(~r["diverged"].astype(bool), np.inf).to_numpy())
            idx = np.searchsorted(r["wall_s"].to_numpy(), grid, side="right") - 1
            curves.append(np.where(idx >= 0, best[np.maximum(idx, 0)], np.nan))
        C = np.array(curves)
        med = np.nanmedian(C, axis=0) if np.isfinite(C).any() else C[0]
        ax.step(grid, med, where="post", label=f"{method} ({len(curves)} run{'s' if len(curves) > 1 else ''})")
        if len(curves) > 1:
            ax.fill_between(grid, np.nanmin(C, axis=0), np.nanmax(C, axis=0), step="post", alpha=0.15)
        at = {f: np.nanmedian(C[:, int(f * (len(grid) - 1))]) for f in (1 / 3, 2 / 3, 1.0)}
        last = C[:, -1]
        rows.append(
            (
                method,
                len(curves),
                at[1 / 3],
                at[2 / 3],
                at[1.0],
                np.nanmin(last),
                np.nanmax(last),
                int(np.median([len(r) - 1 for _, r in g.groupby("restart")])),
            )
        )
    ax.set_yscale("log")
    ax.set_xlabel("wall-clock time (s, compilation included)")
    ax.set_ylabel("best cost so far")
    ax.set_title(f"{controller} on {sc.name}: equal wall-clock")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(Path(out) / "tuning-wallclock.png", dpi=110)
    start = float(H["cost"].iloc[0])
    print(f"start cost {start:.5g}")
    print(
        f"| method | runs | best at {seconds / 3:.0f} s | best at {2 * seconds / 3:.0f} s | best at {seconds:.0f} s "
        f"(median) | range at {seconds:.0f} s | evaluations (median) |\n|---|---|---|---|---|---|---|"
    )
    for m, n, a, b, c, lo, hi, ev in rows:
        print(f"| {m} | {n} | {a:.4g} | {b:.4g} | {c:.4g} | [{lo:.4g}, {hi:.4g}] | {ev} |")


def fd_check(names: list[str], out: str) -> None:
    """Part 5: per-gain relative error of the gradient against central differences."""
    import sys
    from pathlib import Path

    import pandas as pd

    from fuzzyflight.core.errors import FuzzyflightError

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "tuning"))
    from test_grad import FD_TOLERANCE, _tunable_controllers, fd_table

    rows = []
    for name in names or _tunable_controllers():
        t0 = time.perf_counter()
        try:
            table, value, bad, mode = fd_table(name)
        except FuzzyflightError as e:  # e.g. a gradient that is not finite
            print(f"{name:16s} no check: {e}", flush=True)
            continue
        size = np.maximum(table["grad"].abs(), table["fd"].abs())
        checked = size >= 1e-2 * size.max()
        worst = float(table.loc[checked, "rel_error"].max()) if checked.any() else float("nan")
        print(
            f"{name:16s} {mode:8s} J = {value:.4g}  {int(checked.sum())}/{len(table)} gains checked, "
            f"max rel. error {worst:.2e} ({'ok' if worst < FD_TOLERANCE else 'ABOVE'} {FD_TOLERANCE:g}), "
            f"{time.perf_counter() - t0:.0f} s",
            flush=True,
        )
        rows.append(table.assign(controller=name, mode=mode, cost=value, checked=checked))
        Path(out).mkdir(parents=True, exist_ok=True)
        pd.concat(rows).to_csv(Path(out) / "gradient-check.csv", index=False)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="smaller budgets")
    ap.add_argument("--controller", default="afflc")
    ap.add_argument("--iterations", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip", default="", help="comma-separated parts to skip (1,2,3)")
    ap.add_argument("--wallclock", type=float, help="part 4 only: seconds per run at equal wall-clock")
    ap.add_argument("--restarts", type=int, default=3, help="part 4: LAHC / CMA-ES optimiser seeds")
    ap.add_argument("--out", default="docs/img", help="part 4: folder of the figure and CSV")
    ap.add_argument("--fd-check", nargs="*", metavar="NAME", help="part 5 only: gradient check (default: all)")
    a = ap.parse_args()
    if a.fd_check is not None:
        fd_check(a.fd_check, a.out)
        return
    if a.wallclock:
        wallclock(a.controller, a.wallclock, a.restarts, a.out)
        return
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
