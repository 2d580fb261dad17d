"""FAHV benchmark (seed 002 goals).

1. One 400-s square-wave run (``hypersonic-square-case2``, dt = 5 ms, control period 10 ms):
   compile time and run time after compilation (goal ≤ 1 s on one core).
2. The integration step: the same closed loop on 60 s at dt = 5 ms and at dt = 0.5 ms (10×
   finer, same control period); maximum differences of V, h, γ, η1 and of the commands.
3. 100 runs of ``hypersonic-step`` (300 s) with the aerodynamic coefficients of each simulated
   vehicle drawn uniformly within ±10 % of nominal, as one metrics-only ``simulate_batch``
   sharded over the host devices (goal ≤ 20 s).
4. ``period``: the control period, 10, 5, 2, 1 and 0.5 ms (integration step min(5 ms, period)),
   on the full seed scenarios; the measures of ``fuzzyflight.hypersonic._metrics.summary`` as
   Markdown rows and the largest relative difference of each period's row from the finest.
5. ``fraction``: ``nominal_fraction`` ∈ {0, 0.5, 0.8, 1} with the MLP terms on (the shipped
   r_V, r_h) and off (r_V = r_h = 0) on ``hypersonic-step`` and case 1.
6. ``elevator``: case 1 with tighter elevator limits, ``fahv-afc`` against ``fahv-afc-noaux``.

    taskset -c 0 python benchmarks/hypersonic.py --only single step --devices 1   # one core: goals 1, 2
    python benchmarks/hypersonic.py --only batch                                  # all cores: goal 3
    python benchmarks/hypersonic.py --only period fraction elevator               # the studies of docs/hypersonic.md
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import jax
import numpy as np

import fuzzyflight  # noqa: F401  (x64)
from fuzzyflight import scenarios
from fuzzyflight.core import sim
from fuzzyflight.core.sim import _key, _run
from fuzzyflight.hypersonic._trim import linearize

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
    c0 = time.process_time()
    t_r, out = timed(lambda: _run(plant, ctrl, setup, _key(0)), repeats)
    cpu = (time.process_time() - c0) / repeats
    steps = setup.timing.n_log * setup.timing.n_cpl * setup.timing.n_sub
    print(
        f"400-s run: compile+first {t_c:.1f} s, after compile {t_r:.3f} s wall (min of {repeats}), "
        f"{cpu:.3f} s CPU (mean) ({steps} RK4 steps, {1e6 * t_r / steps:.2f} µs/step), status {int(out['status'])}"
    )


def step_check(T=60.0):
    res = {}
    for dt in (0.005, 0.0005):
        sc = with_duration("hypersonic-square-case2", T, dt)
        plant = sc.true_plant()
        res[dt] = sim.simulate(plant, sc.controller("fahv-afc"), sc.setup(plant), 0)
    a, b = res[0.005], res[0.0005]
    print(f"integration step, {T:.0f} s, dt = 5 ms vs 0.5 ms (control period 10 ms both):")
    for s, unit in (
        ("state.V", "ft/s"),
        ("state.h", "ft"),
        ("state.gamma", "rad"),
        ("state.eta1", "ft·slug^0.5"),
        ("state.eta3", "ft·slug^0.5"),
        ("cmd.delta_e", "rad"),
        ("cmd.Phi", "-"),
    ):
        d = np.max(np.abs(a[s] - b[s]))
        print(f"  max |Δ{s}| = {d:.3e} {unit}  (signal range {np.ptp(b[s]):.3e})")


def batch(B, repeats):
    d = scenarios.load("hypersonic-step").resolved()
    sc = scenarios.from_dict(d)
    nominal = sc.nominal_plant()  # C0: what the controller knows; each vehicle is C0 (1 + Δ)
    ctrl = sc.controller("fahv-afc")
    rng = np.random.default_rng(0)
    draws = [{k: getattr(nominal, k) * (1.0 + rng.uniform(-0.1, 0.1)) for k in PERTURBED} for _ in range(B)]
    vehicles = sim.Batch(seeds=B, plant={k: [v[k] for v in draws] for k in PERTURBED})
    setup = sc.setup(nominal)

    def run():
        return sim.batch_metrics(nominal, ctrl, setup, vehicles, d["metrics"])

    t_c, _ = timed(run)
    c0 = time.process_time()
    t_r, out = timed(run, repeats)
    cpu = (time.process_time() - c0) / repeats
    ok = np.asarray(out.completed)
    print(
        f"batch of {B} perturbed hypersonic-step runs (300 s, metrics only): compile+first {t_c:.1f} s, "
        f"after compile {t_r:.2f} s wall (min of {repeats}), {cpu:.2f} s CPU of all threads (mean) on "
        f"{len(jax.local_devices())} device(s); completed {ok.sum()}/{B}"
    )
    if (~ok).any():
        tf = np.asarray(out.t_fail)[~ok]
        print(
            f"  failed runs: t_fail median {np.median(tf):.1f} s (min {tf.min():.1f}, max {tf.max():.1f}); "
            "mean perturbation (failed − completed):"
        )
        for k in PERTURBED:
            v = np.array([float(dr[k]) / float(getattr(nominal, k)) - 1.0 for dr in draws])
            print(f"    {k}: {np.mean(v[~ok]) - np.mean(v[ok]):+.3f}")
    for name in out.names:
        v = np.asarray(out.values[name])[ok]
        if v.size:
            print(f"  {name}: median {np.median(v):.4g}, max {np.max(v):.4g} {out.units.get(name, '')}")


COLUMNS = (
    "rms_e_h",
    "peak_e_h",
    "final_e_h",
    "rms_e_V",
    "peak_e_V",
    "final_e_V",
    "sat_time_Phi",
    "excess_Phi",
    "sat_time_delta_e",
    "excess_delta_e",
)


def measure(name, controller, *, period=None, timing=None, params=None, gains=None):
    """Run scenario ``name`` (``timing`` / plant ``params`` / controller ``gains`` overrides);
    (status, the failure time or NaN, the measures of ``summary``)."""
    from fuzzyflight.hypersonic._metrics import summary

    d = scenarios.load(name).resolved()
    if period is not None:
        d["time"].update(control_period=period, dt=min(0.005, period))
    d["time"].update(timing or {})
    d["plant"]["params"].update(params or {})
    sc = scenarios.from_dict(d)
    plant = sc.true_plant()
    tr = sim.simulate(plant, sc.controller(controller, **(gains or {})), sc.setup(plant), 0)
    return str(tr.status), float(tr.t_fail), summary(tr, plant)


def row(label, status, t_fail, m):
    cells = " | ".join(f"{m[k]:.4g}" for k in COLUMNS)
    return f"| {label} | {status}{'' if np.isnan(t_fail) else f' at {t_fail:.1f} s'} | {cells} |"


def header(first):
    print(f"| {first} | status | " + " | ".join(COLUMNS) + " |")
    print("|---" * (len(COLUMNS) + 2) + "|")


SEED_RUNS = (
    ("hypersonic-square-case1", "fahv-afc"),
    ("hypersonic-square-case2", "fahv-afc"),
    ("hypersonic-square-case3", "fahv-afc-noaux"),
    ("hypersonic-step", "fahv-afc"),
)


def period_study(periods=(0.01, 0.005, 0.002, 0.001, 0.0005)):
    for name, ctrl in SEED_RUNS:
        print(f"\ncontrol period: {name}, {ctrl}")
        header("period [ms]")
        rows = {T: measure(name, ctrl, period=T) for T in periods}
        fine = rows[periods[-1]][2]
        for T, (st, tf, m) in rows.items():
            print(row(f"{1e3 * T:g}", st, tf, m))
        for T, (_, _, m) in rows.items():
            rel = {k: abs(m[k] - fine[k]) / abs(fine[k]) for k in COLUMNS if abs(fine[k]) > 1e-9}
            k = max(rel, key=rel.get)
            print(f"  {1e3 * T:g} ms: largest relative difference from {1e3 * periods[-1]:g} ms: {rel[k]:.2%} ({k})")


def fraction_study(fractions=(0.0, 0.5, 0.8, 1.0), faster=((0.8, 10.0, 2e4), (0.8, 100.0, 2e5))):
    """``nominal_fraction`` × MLP on/off, then ``faster``: (fraction, r_V, r_h) with 10× and 100×
    the shipped adaptation gains."""
    for name in ("hypersonic-step", "hypersonic-square-case1"):
        print(f"\nnominal_fraction × MLP term: {name}, fahv-afc")
        header("nominal_fraction, MLP")
        for f in fractions:
            for mlp, g in (("on", {}), ("off", {"r_V": 0.0, "r_h": 0.0})):
                st, tf, m = measure(name, "fahv-afc", gains={"nominal_fraction": f, **g})
                print(row(f"{f:g}, {mlp}", st, tf, m))
        for f, r_V, r_h in faster:
            st, tf, m = measure(name, "fahv-afc", gains={"nominal_fraction": f, "r_V": r_V, "r_h": r_h})
            print(row(f"{f:g}, on, r_V = {r_V:g}, r_h = {r_h:g}", st, tf, m))


def _unstable_mode(plant):
    """Trim, λ_u > 0, left eigenvector w_u and b_u = w_uᵀB_δe of the linearised vehicle."""
    from fuzzyflight.hypersonic import trim

    tr0 = trim(plant)
    A, B = linearize(plant, tr0)
    lam, W = np.linalg.eig(A.T)
    i = int(np.argmax(lam.real))
    w = W[:, i].real
    return tr0, float(lam[i].real), w, float(w @ B[:, 1])


def _departure(name, lo, hi, duration, axes, window):
    """Both controllers on scenario ``name`` with δe ∈ [lo, hi]: when δe_c first leaves its limits,
    when x_u leaves its recoverable set; δe_c, x_u and α drawn on ``axes`` over ``window`` s from
    the first saturation."""
    from fuzzyflight.hypersonic._model import IX, N_MODES, N_RIGID

    d = scenarios.load(name).resolved()
    d["time"].update(duration=duration, log_period=0.01)
    d["plant"]["params"].update(de_min=lo, de_max=hi)
    sc = scenarios.from_dict(d)
    plant = sc.true_plant()
    tr0, lam_u, w, b_u = _unstable_mode(plant)
    edges = sorted((-b_u * (hi - tr0.delta_e) / lam_u, -b_u * (lo - tr0.delta_e) / lam_u))
    print(
        f"{name}, δe ∈ [{lo:g}, {hi:g}]: λ_u = {lam_u:.4f} 1/s, b_u = {b_u:.4f} 1/s, trim δe* = "
        f"{tr0.delta_e:.4f} rad; x_u recoverable in ({edges[0]:.3e}, {edges[1]:.3e})"
    )
    n = N_RIGID + 2 * N_MODES
    for ctrl, style in (("fahv-afc", "-"), ("fahv-afc-noaux", "--")):
        tr = sim.simulate(plant, sc.controller(ctrl), sc.setup(plant), 0)
        t = np.asarray(tr.t)
        x = np.stack([np.asarray(tr[f"state.{k}"]) for k in list(IX)[:n]], axis=1)
        x_u = (x - np.asarray(tr0.state[:n])) @ w
        c = np.asarray(tr["cmd.delta_e"])
        sat, out = (c > hi) | (c < lo), (x_u < edges[0]) | (x_u > edges[1])
        t_sat = float(t[sat][0]) if sat.any() else float("nan")
        t_out = float(t[out][0]) if out.any() else float("nan")
        back = t[(t > t_sat) & ~sat]
        print(
            f"  {ctrl}: {tr.status}{'' if np.isnan(tr.t_fail) else f' at {tr.t_fail:.2f} s'}; δe_c first beyond its "
            f"limits at {t_sat:.2f} s, {f'back inside at {back[0]:.2f} s' if back.size else 'never back inside'}; "
            f"x_u {f'leaves the recoverable set at {t_out:.2f} s' if out.any() else 'stays in the recoverable set'}"
        )
        m = (t > t_sat - 1.0) & (t < t_sat + window)
        axes[0].plot(t[m], c[m], style, label=ctrl)
        axes[1].plot(t[m], x_u[m], style, label=ctrl)
        axes[2].plot(t[m], np.degrees(np.asarray(tr["meas.alpha"])[m]), style, label=ctrl)
    axes[0].axhline(hi, color="k", lw=0.8, ls=":", label="δe_max")
    axes[0].set_ylim(tr0.delta_e - 1.5 * (hi - tr0.delta_e), hi + 0.6 * (hi - tr0.delta_e))
    axes[0].set_title(f"{name}, δe_max = {hi:g} rad", fontsize=9)
    axes[1].axhline(edges[1], color="k", lw=0.8, ls=":", label="edge of the recoverable set")
    axes[1].set_ylim(-0.5 * edges[1], 2.5 * edges[1])
    axes[2].set_xlabel("t [s]")


def elevator_study(
    limits=((0.18, 0.245), (0.18, 0.232), (0.18, 0.228), (0.2, 0.245)), figure="docs/img/seed002_elevator.png"
):
    """``hypersonic-step-elevator`` at two control periods; case 1 with tighter δe limits, with and
    without the auxiliary systems; and the mechanism: the linearised unstable short-period mode
    x_u = w_uᵀ(x − x*) (w_u the left eigenvector of λ_u > 0, b_u = w_uᵀB_δe) can be brought back
    with δe ∈ [δe_min, δe_max] only while λ_u |x_u| < |b_u| × (the elevator margin from the trim
    δe* on the restoring side)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    print("\nhypersonic-step-elevator")
    header("period [ms], controller")
    for T in (0.01, 0.002):
        for ctrl in ("fahv-afc", "fahv-afc-noaux"):
            st, tf, m = measure("hypersonic-step-elevator", ctrl, period=T)
            print(row(f"{1e3 * T:g}, {ctrl}", st, tf, m))
    print("\ncase 1 with tighter elevator limits")
    header("δe limits [rad], controller")
    for lo, hi in limits:
        for ctrl in ("fahv-afc", "fahv-afc-noaux"):
            st, tf, m = measure("hypersonic-square-case1", ctrl, params={"de_min": lo, "de_max": hi})
            print(row(f"[{lo:g}, {hi:g}], {ctrl}", st, tf, m))
    print()
    fig, ax = plt.subplots(3, 2, figsize=(10, 7))
    _departure("hypersonic-step-elevator", -0.35, 0.33, 12.0, ax[:, 0], 6.0)
    _departure("hypersonic-square-case1", 0.18, 0.228, 215.0, ax[:, 1], 5.0)
    ax[0, 0].set_ylabel("δe command [rad]")
    ax[1, 0].set_ylabel("unstable mode x_u")
    ax[2, 0].set_ylabel("α [deg]")
    for a in ax.flat:
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figure, dpi=100)
    print(f"figure: {figure}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    parts = ["single", "step", "batch", "period", "fraction", "elevator"]
    ap.add_argument("--only", nargs="*", default=["single", "step", "batch"], choices=parts)
    ap.add_argument("--devices", default="cores", help="host devices for the batch (fuzzyflight.configure)")
    a = ap.parse_args()
    fuzzyflight.configure(devices=int(a.devices) if a.devices.isdigit() else a.devices)
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores visible, "
        f"affinity {len(os.sched_getaffinity(0))}, jax {jax.__version__}, load {os.getloadavg()[0]:.1f}"
    )
    run = {
        "single": lambda: single(a.repeats),
        "step": step_check,
        "batch": lambda: batch(a.batch, a.repeats),
        "period": period_study,
        "fraction": fraction_study,
        "elevator": elevator_study,
    }
    for part in parts:
        if part in a.only:
            run[part]()


if __name__ == "__main__":
    main()
