"""Benchmark fuzzyflight.fuzzy against scikit-fuzzy ``ControlSystemSimulation.compute`` (same process).

Systems: the tipping problem, a 49-rule 7×7 PD-type controller (201-point universes in skfuzzy, as in
building-blocks.md §1.4) and the AFFLC 5-rule γ(Z) system.  fuzzyflight uses its default MATLAB
convention (discrete centroid; 101 points for tipping / PD, 201 for γ(Z)).

Reported per evaluation: (a) inside a jitted ``lax.scan`` loop, (b) batched over 10⁵ inputs with
``evaluate`` (vmapped) and ``evaluate_batch``, (c) a single call from Python (dispatch included).
Run: ``python benchmarks/fuzzy.py [--quick]``.

``python benchmarks/fuzzy.py --mackey-glass [--epochs N] [--out DIR]``: Jang's (1993) Mackey–Glass
benchmark instead (``fuzzyflight.fuzzy.mackey_glass_dataset``: 500 training and 500 checking pairs,
16 rules, two bell sets per input): NDEI of ANFIS hybrid learning and of Adam alone, a linear
least-squares predictor on the same four inputs as a baseline, the fit times, the learning curves
(``DIR/anfis-mackey-glass.png``) and the Markdown table (stdout).
"""

from __future__ import annotations

import argparse
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np
import skfuzzy as skf
from skfuzzy import control as ctrl

import fuzzyflight  # noqa: F401
from fuzzyflight import fuzzy as fz
from fuzzyflight.quadrotor.position import afflc_gamma

NAMES7 = ["NB", "NM", "NS", "ZE", "PS", "PM", "PB"]


def pd49():
    c = np.linspace(-1, 1, 7)
    terms = {n: ("trimf", [c[i] - 1 / 3, c[i], c[i] + 1 / 3]) for i, n in enumerate(NAMES7)}
    rules = []
    for i, a in enumerate(NAMES7):
        for j, b in enumerate(NAMES7):
            k = int(np.clip(i + j - 3, 0, 6))
            rules.append(f"if e is {a} and de is {b} then u is {NAMES7[k]}")
    return fz.mamdani([("e", (-1, 1), terms), ("de", (-1, 1), terms)], [("u", (-1, 1), terms)], rules, name="pd49")


def skfuzzy_of(fis, n_points):
    """Build the equivalent scikit-fuzzy simulation (universes of n_points, MFs sampled from ours)."""
    v = {}
    for var in fis.inputs:
        a = ctrl.Antecedent(np.linspace(*np.asarray(var.range), n_points), var.name)
        for t, mf in zip(var.term_names, var.terms):
            a[t] = np.asarray(mf(a.universe))
        v[var.name] = a
    for var in fis.outputs:
        c = ctrl.Consequent(np.linspace(*np.asarray(var.range), n_points), var.name)
        for t, mf in zip(var.term_names, var.terms):
            c[t] = np.asarray(mf(c.universe))
        v[var.name] = c
    rules = []
    for r in fis.rules:
        expr = None
        for var, a in zip(fis.inputs, r.antecedent):
            if a:
                term = v[var.name][var.term_names[abs(a) - 1]]
                term = ~term if a < 0 else term
                expr = term if expr is None else (expr & term if r.connective == "and" else expr | term)
        cons = [v[var.name][var.term_names[c - 1]] for var, c in zip(fis.outputs, r.consequent) if c]
        rules.append(ctrl.Rule(expr, cons))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)


def t_skfuzzy(sim, fis, X, reps):
    names = fis.input_names
    t0 = time.perf_counter()
    for i in range(reps):
        for n, x in zip(names, X[i % len(X)]):
            sim.input[n] = x
        sim.compute()
    return (time.perf_counter() - t0) / reps


def best(f, reps=3):
    f()
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def mackey_glass(epochs: int, out: str) -> None:
    """Jang's Mackey–Glass table, ours beside the paper's ANFIS value."""
    import matplotlib

    matplotlib.use("Agg")
    from pathlib import Path

    import matplotlib.pyplot as plt

    X, y = fz.mackey_glass_dataset()
    Xt, yt, Xc, yc = X[:500], y[:500], X[500:], y[500:]
    start = fz.grid_sugeno(Xt, yt, 2)
    rows, fits = [], {}
    for method, lr in (("hybrid", 0.01), ("adam", 0.01)):
        t0 = time.perf_counter()
        res = fz.fit(start, Xt, yt, X_check=Xc, y_check=yc, method=method, epochs=epochs, learning_rate=lr)
        wall = time.perf_counter() - t0
        fits[method] = res
        first = res.history["wall_s"].iloc[1]
        rows.append(
            (
                f"ANFIS, {method} (ours, {epochs} epochs, kept epoch {res.best_epoch})",
                fz.ndei(yt, np.asarray(res.fis(Xt))),
                fz.ndei(yc, np.asarray(res.fis(Xc))),
                f"{wall:.1f} s ({first:.1f} s to the first epoch: compilation)",
            )
        )
    A = np.column_stack([Xt, np.ones(len(Xt))])
    theta, *_ = np.linalg.lstsq(A, yt, rcond=None)
    lin = lambda Z: np.column_stack([Z, np.ones(len(Z))]) @ theta  # noqa: E731
    rows.append(("linear least squares on the same 4 inputs (ours)", fz.ndei(yt, lin(Xt)), fz.ndei(yc, lin(Xc)), ""))
    rows.append(("ANFIS, Jang (1993)", float("nan"), 0.007, "not comparable"))
    print(f"machine: {platform.processor() or platform.machine()}, jax {jax.__version__}")
    print("| model | NDEI training | NDEI checking | fit time |\n|---|---|---|---|")
    for name, a, b, t in rows:
        fa = "—" if np.isnan(a) else f"{a:.4f}"
        print(f"| {name} | {fa} | {b:.4f} | {t} |")
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for method, res in fits.items():
        h = res.history
        ax.plot(h["epoch"][1:], h["train_rmse"][1:], label=f"{method}: training")
        ax.plot(h["epoch"][1:], h["check_rmse"][1:], ls="--", label=f"{method}: checking")
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("RMSE")
    ax.set_title("ANFIS on Mackey–Glass (τ = 17, 16 rules)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(out) / "anfis-mackey-glass.png"
    fig.savefig(path, dpi=110)
    print(f"learning curves: {path}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--mackey-glass", action="store_true", help="Jang's ANFIS benchmark instead")
    ap.add_argument("--epochs", type=int, default=500, help="--mackey-glass: epochs (default 500, Jang's)")
    ap.add_argument("--out", default="docs/img", help="--mackey-glass: folder of the figure")
    args = ap.parse_args()
    if args.mackey_glass:
        mackey_glass(args.epochs, args.out)
        return
    rng = np.random.default_rng(0)
    B = 20_000 if args.quick else 100_000
    steps = 2_000 if args.quick else 10_000
    cases = [
        ("tipping", fz.load_builtin("tipping"), 11, 300),
        ("pd49", pd49(), 201, 20),
        ("afflc_gamma", afflc_gamma(), 201, 300),
    ]
    print(
        f"machine: {platform.processor() or platform.machine()}, {jax.device_count()} JAX device(s) "
        f"{jax.devices()[0].platform}, jax {jax.__version__}, skfuzzy {skf.__version__}"
    )
    print(
        f"{'system':12s} {'skfuzzy':>10s} {'jit loop':>10s} {'x':>8s} {'vmap 1e5':>10s} {'x':>8s} "
        f"{'batch fn':>10s} {'x':>8s} {'1 call':>10s} {'x':>6s}"
    )
    for name, fis, n_sk, reps in cases:
        lo = np.array([float(v.range[0]) for v in fis.inputs])
        hi = np.array([float(v.range[1]) for v in fis.inputs])
        X = rng.uniform(lo, hi, (B, len(lo)))
        sim = skfuzzy_of(fis, n_sk)
        t_sk = t_skfuzzy(sim, fis, X, reps if not args.quick else max(5, reps // 10))
        Xj = jnp.asarray(X)

        @jax.jit
        def loop(xs):
            def body(acc, x):
                return acc + fz.evaluate(fis, x)[0], None

            return jax.lax.scan(body, 0.0, xs)[0]

        xs = Xj[:steps]
        t_loop = best(lambda: loop(xs).block_until_ready()) / steps
        t_vmap = best(lambda: fz.evaluate(fis, Xj).block_until_ready()) / B
        t_batch = best(lambda: fz.evaluate_batch(fis, Xj).block_until_ready()) / B
        x1 = Xj[0]
        fz.evaluate(fis, x1).block_until_ready()
        n1 = 2000
        t0 = time.perf_counter()
        for _ in range(n1):
            fz.evaluate(fis, x1).block_until_ready()
        t_one = (time.perf_counter() - t0) / n1
        us = lambda t: f"{t * 1e6:8.3f}us"  # noqa: E731
        print(
            f"{name:12s} {us(t_sk):>10s} {us(t_loop):>10s} {t_sk / t_loop:8.0f} {us(t_vmap):>10s} "
            f"{t_sk / t_vmap:8.0f} {us(t_batch):>10s} {t_sk / t_batch:8.0f} {us(t_one):>10s} {t_sk / t_one:6.1f}"
        )


if __name__ == "__main__":
    main()
