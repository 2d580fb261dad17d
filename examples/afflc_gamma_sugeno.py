"""A Sugeno approximation of AFFLC's γ(Z) Mamdani system, fitted by ANFIS, and its closed-loop difference.

1. Sample the normalised γ_n(Z_n) Mamdani system (``afflc_gamma()``, 201-point centroid) on
   Z_n ∈ [−1, 1]; even samples train, odd samples check.
2. Fit a first-order Sugeno system with ``--sets`` Gaussian input sets (one rule each) by ANFIS
   hybrid learning (``fuzzyflight.fuzzy.fit``); write it as ``.fis`` and report the error of the map.
3. Fly AFFLC on the on-path payload scenario (the seed's Table 3 scenario) with either system as
   γ_n, same seeds, and print the scenario's metrics side by side: median and range over the seeds.
4. Time one γ evaluation of each system inside a jitted loop (``online`` evaluation: the
   controller's table lookup is the same for both), alternated, as a ratio.

Run:  python examples/afflc_gamma_sugeno.py [--sets 5] [--epochs 200] [--seeds 3] [--duration 60] [--out DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd

import fuzzyflight as ff
from fuzzyflight import fuzzy as fz
from fuzzyflight.quadrotor.position import afflc_gamma
from fuzzyflight.quadrotor.position._inner import gamma_table
from fuzzyflight.scenarios import load


def fit_gamma(sets: int, epochs: int, out: Path):
    mam = afflc_gamma()
    z = np.linspace(-1.0, 1.0, 401)
    g = np.asarray(mam(z))
    start = fz.grid_sugeno(
        z[::2, None], g[::2], sets, kind="gaussmf", input_names=("Z",), output_name="gamma", name="afflc_gamma_sugeno"
    )
    res = fz.fit(
        start, z[::2], g[::2], X_check=z[1::2], y_check=g[1::2], method="hybrid", epochs=epochs, learning_rate=0.01
    )
    fz.save(res.fis, out / "afflc_gamma_sugeno.fis")
    res.plot(out / "afflc_gamma_sugeno_learning.png", title="ANFIS fit of γ_n(Z_n)")
    fine = np.linspace(-1.0, 1.0, 2001)
    err = np.asarray(res.fis(fine)) - np.asarray(mam(fine))
    print(
        f"Sugeno γ_n: {sets} rules, kept epoch {res.best_epoch} of {epochs} ({res.wall_time:.1f} s); "
        f"on 2001 points max |error| {np.max(np.abs(err)):.3g}, RMS {np.sqrt(np.mean(err**2)):.3g} "
        f"(γ_n ∈ [0, 1])"
    )
    return mam, res.fis


def closed_loop(sugeno, seeds: int, duration: float) -> pd.DataFrame:
    sc = load("quadrotor-payload-onpath")
    if duration < sc.spec.time.duration:
        from fuzzyflight.quadrotor.position.short import short_payload

        sc = short_payload(duration=duration)
    plant = sc.true_plant()
    base = sc.controller("afflc")
    variants = {"Mamdani γ(Z)": base, "Sugeno γ(Z)": dataclasses.replace(base, fis=sugeno, table=gamma_table(sugeno))}
    cols = {}
    for label, ctrl in variants.items():
        m = ff.batch_metrics(plant, ctrl, sc, ff.Batch(seeds=seeds), sc.spec.metrics)
        df = m.to_pandas()
        cols[label] = df
    a, b = (cols[k] for k in variants)
    rows = []
    for name in a.columns:
        if name in ("run", "status", "t_fail") or not np.issubdtype(a[name].dtype, np.number):
            continue
        va, vb = a[name].to_numpy(float), b[name].to_numpy(float)
        rel = (vb - va) / np.where(va != 0, np.abs(va), 1.0)
        rows.append(
            dict(
                metric=name,
                mamdani=np.median(va),
                sugeno=np.median(vb),
                rel_diff_median=np.median(rel),
                rel_diff_min=rel.min(),
                rel_diff_max=rel.max(),
            )
        )
    print(f"\nAFFLC on {sc.name}, {seeds} noise seeds (median; relative difference Sugeno − Mamdani per seed):")
    return pd.DataFrame(rows)


def timing(mam, sug, n: int = 20000, reps: int = 5) -> None:
    zs = jnp.linspace(-1.0, 1.0, n)

    def loop(fis):
        @jax.jit
        def run(zs):
            return jax.lax.scan(lambda acc, z: (acc + fz.evaluate(fis, z)[0], None), 0.0, zs)[0]

        return run

    runs = {"mamdani": loop(mam), "sugeno": loop(sug)}
    for f in runs.values():
        f(zs).block_until_ready()
    best = {k: np.inf for k in runs}
    for _ in range(reps):  # alternated
        for k, f in runs.items():
            t0 = time.perf_counter()
            f(zs).block_until_ready()
            best[k] = min(best[k], time.perf_counter() - t0)
    print(
        f"\nγ evaluation in a jitted loop ({platform.processor() or platform.machine()}, best of {reps}, "
        f"alternated): Mamdani {best['mamdani'] / n * 1e6:.3f} µs, Sugeno {best['sugeno'] / n * 1e6:.3f} µs, "
        f"ratio {best['mamdani'] / best['sugeno']:.1f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sets", type=int, default=7)
    ap.add_argument("--epochs", type=int, default=200)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--duration", type=float, default=60.0, help="60: the full scenario; less: its short cut (≥ 14)")
    ap.add_argument("--out", default="results/afflc-gamma-sugeno")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    mam, sug = fit_gamma(a.sets, a.epochs, out)
    table = closed_loop(sug, a.seeds, a.duration)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    table.to_csv(out / "closed_loop.csv", index=False)
    timing(mam, sug)


if __name__ == "__main__":
    main()
