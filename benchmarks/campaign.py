"""Benchmark of campaigns (issue 14).

1. Goal: 1000 runs of ``quadrotor-payload`` (60 s, RK4 at 1 kHz) with ``afflc`` through the local
   backend, compile excluded (a warm-up chunk of the same shape runs first) and included; with the
   split between the batched simulation and the rest (metrics, store).
2. The same campaign path on the rigid-body closed loop of ``benchmarks/sim_core.py`` against a
   numba ``prange`` loop over the same batch (same model and law), in the same process.
3. The Dask backend on this machine (LocalCluster, one worker per core) against the local one,
   and its throughput for 1..n workers.
4. Peak memory (max RSS of a fresh process) for several run counts and chunk sizes.

Run:  python benchmarks/campaign.py [--runs 1000] [--chunk N] [--dask-runs 600] [--skip-memory]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

import fuzzyflight  # noqa: F401

sys.path.insert(0, str(Path(__file__).parent))


def payload_campaign(runs: int, chunk: int, duration: float | None = None):
    from fuzzyflight.campaign import Campaign, CampaignSpec
    from fuzzyflight.scenarios import from_dict, load

    sc = load("quadrotor-payload")
    if duration is not None:
        d = sc.resolved()
        d["time"]["duration"] = duration
        from fuzzyflight.core.tomlio import drop_none as _drop_none

        sc = from_dict(_drop_none(d), source="quadrotor-payload (shortened)")
    spec = CampaignSpec(
        name=f"bench-payload-{runs}",
        scenarios=["quadrotor-payload"],
        controllers=["afflc"],
        runs=runs,
        seed=0,
        chunk_size=chunk,
    )
    return Campaign.build(spec, scenarios=[sc])


def timed_campaign(camp, backend=None, chunk=None) -> tuple[float, object]:
    from fuzzyflight.campaign import run_campaign

    out = Path(tempfile.mkdtemp(prefix="ffcamp-"))
    try:
        t0 = time.perf_counter()
        res = run_campaign(camp, out, backend=backend, chunk_size=chunk)
        return time.perf_counter() - t0, res
    finally:
        shutil.rmtree(out, ignore_errors=True)


def load_note() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.1f} / {five:.1f} / {fifteen:.1f}"


def goal_local(runs: int, chunk: int | None) -> None:
    from fuzzyflight.core.metrics import default_chunk_size
    from fuzzyflight.core.sim import batch_metrics

    if chunk is None:  # the library's default, as `fuzzyflight campaign run` chooses it
        chunk = default_chunk_size(payload_campaign(1, 1).log_bytes_per_run(), jax.local_device_count(), runs)

    print(
        f"== 1. {runs} runs of quadrotor-payload (60 s, 1 kHz) with afflc, local backend, chunk {chunk} "
        f"({jax.local_device_count()} host devices; {load_note()})"
    )
    t_first, _ = timed_campaign(payload_campaign(chunk, chunk))
    camp = payload_campaign(runs, chunk)
    wall, res = timed_campaign(camp)
    steps = runs * 60_000
    # the simulation alone, same chunk shape, compiled
    sc = camp.scenarios[0]
    case = camp.cases[0]
    plant, setup, ctrl = camp.base(case)
    batch = camp.batch(case, np.arange(chunk))
    t0 = time.perf_counter()
    batch_metrics(plant, ctrl, setup, batch, sc.spec.metrics, chunk_size=chunk)
    t_sim = (time.perf_counter() - t0) * runs / chunk
    print(f"  warm-up chunk (compile + {chunk} runs): {t_first:.1f} s")
    print(
        f"  {runs} runs after compile: {wall:.1f} s = {steps / wall / 1e6:.2f} M vehicle-steps/s "
        f"(goal <= 15 s: {'met' if wall <= 15 else f'not met, {wall / 15:.1f}x over'}); failed {res.failed}"
    )
    print(
        f"  of which the metrics-only batched simulation: {t_sim:.1f} s ({steps / t_sim / 1e6:.2f} M steps/s); "
        f"campaign overhead (inputs, rows, Parquet): {wall - t_sim:.1f} s"
    )
    print(f"  with the compile: {wall + t_first:.1f} s  [{load_note()}]\n")


def numba_ratio(runs: int, duration: float) -> None:
    import numba
    from numba import prange

    from fuzzyflight.campaign import Campaign, CampaignSpec
    from fuzzyflight.core.tomlio import drop_none as _drop_none
    from fuzzyflight.scenarios import from_dict
    from sim_core import G, M, gain_matrix, make_numba, scenario

    d = _drop_none(scenario(duration, noise=1e-3).resolved())
    d["metrics"] = [
        dict(
            kind="rmse",
            signals=["state.x", "state.y", "state.z"],
            references=["ref.x", "ref.y", "ref.z"],
            per_signal=False,
            aggregate="norm",
            aggregate_name="rmse_3d",
        )
    ]
    sc = from_dict(d, source="bench-rigid-body + rmse")
    n = int(round(duration / 1e-3))
    spec = CampaignSpec(
        name="bench-rigid",
        scenarios=["bench-rigid-body"],
        controllers=["state-feedback"],
        runs=runs,
        seed=0,
        chunk_size=min(runs, 250),
    )
    camp = Campaign.build(spec, scenarios=[sc])
    print(
        f"== 2. rigid-body-12 + LQR, {runs} runs x {duration:g} s ({n} RK4 steps), campaign path vs numba prange "
        f"({load_note()})"
    )
    timed_campaign(Campaign.build(spec.model_copy(update={"runs": spec.chunk_size}), scenarios=[sc]))  # compile
    wall, _ = timed_campaign(camp)
    run1 = make_numba()

    @numba.njit(parallel=True)
    def batch(B, K, u0, xref, h, out):
        for b in prange(B):
            out[b] = run1(n, K, u0, xref[b], h)

    K, u0 = gain_matrix(), np.array([M * G, 0, 0, 0])
    xref = np.zeros((runs, 12))
    xref[:, :3] = [1.0, -0.5, 2.0]
    xref[:, :3] += 1e-3 * np.random.default_rng(0).standard_normal((runs, 3))  # runs differ, as with noise
    out = np.zeros((runs, 12))
    batch(2, K, u0, xref, 1e-3, out[:2])
    t_nb = min(_t(lambda: batch(runs, K, u0, xref, 1e-3, out)) for _ in range(3))
    steps = runs * n
    print(
        f"  campaign (local, chunks of {spec.chunk_size}, metric rmse_3d): {wall:.2f} s = "
        f"{steps / wall / 1e6:.2f} M steps/s"
    )
    print(
        f"  numba prange over the batch ({numba.get_num_threads()} threads): {t_nb:.3f} s = "
        f"{steps / t_nb / 1e6:.1f} M steps/s"
    )
    print(f"  ratio campaign / numba = {wall / t_nb:.1f}  [{load_note()}]\n")


def _t(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def dask_vs_local(runs: int, chunk: int, workers: list[int]) -> None:
    from fuzzyflight.campaign import DaskBackend

    print(f"== 3. Dask on this machine vs local: {runs} payload runs (60 s), chunk {chunk} ({load_note()})")
    timed_campaign(payload_campaign(chunk, chunk))  # local compile
    t_local, _ = timed_campaign(payload_campaign(runs, chunk))
    print(f"  local backend: {t_local:.1f} s ({runs / t_local:.2f} runs/s)")
    rates = {}
    for w in workers:
        with DaskBackend(n_workers=w) as b:
            timed_campaign(payload_campaign(chunk * w, chunk), backend=b)  # every worker compiles once
            t, _ = timed_campaign(payload_campaign(runs, chunk), backend=b)
        rates[w] = runs / t
        print(
            f"  dask, {w} worker(s) x 1 device: {t:.1f} s ({rates[w]:.2f} runs/s, "
            f"{rates[w] / rates[workers[0]]:.2f}x of {workers[0]} worker)  [{load_note()}]"
        )
        if w == os.cpu_count():
            print(
                f"  dask ({w} workers) / local = {t / t_local:.3f} (goal within 10 %: "
                f"{'met' if t <= 1.1 * t_local else 'not met'})"
            )
    print()


def memory(cases: list[tuple[int, int]]) -> None:
    print(f"== 4. peak memory (max RSS of a fresh process; payload scenario 60 s; {load_note()})")
    for runs, chunk in cases:
        p = subprocess.run(
            [sys.executable, __file__, "--memory-probe", str(runs), str(chunk)],
            capture_output=True,
            text=True,
            check=True,
        )
        print(f"  runs {runs:5d}, chunk {chunk:4d}: {p.stdout.strip()}")
    print()


def _peak_rss_mib() -> float:
    """High-water resident set size of this process (VmHWM: reset by exec, unlike ru_maxrss)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def memory_probe(runs: int, chunk: int) -> None:
    base = _peak_rss_mib()
    wall, _ = timed_campaign(payload_campaign(runs, chunk))
    print(f"peak RSS {_peak_rss_mib():.0f} MiB (after imports {base:.0f} MiB), {wall:.1f} s")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000, help="runs of the goal measurement (default 1000)")
    ap.add_argument(
        "--chunk",
        type=int,
        default=None,
        help="chunk size (default: the library's, 256 runs per device within 1 GiB of logs)",
    )
    ap.add_argument("--dask-runs", type=int, default=600, help="runs of the Dask comparison (default 600)")
    ap.add_argument("--rigid-runs", type=int, default=1000)
    ap.add_argument("--skip-memory", action="store_true")
    ap.add_argument("--only", choices=["goal", "numba", "dask", "memory"])
    ap.add_argument("--memory-probe", nargs=2, type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    fuzzyflight.configure("cores")  # first, before JAX starts: batches over one host device per core
    if args.memory_probe:
        memory_probe(*args.memory_probe)
        return
    print(f"machine: {os.cpu_count()} cores, jax {jax.__version__} on {jax.default_backend()}\n")
    if args.only in (None, "goal"):
        goal_local(args.runs, args.chunk)
    if args.only in (None, "numba"):
        numba_ratio(args.rigid_runs, 5.0)
    if args.only in (None, "dask"):
        dask_vs_local(args.dask_runs, min(args.chunk or 50, 50), list(range(1, (os.cpu_count() or 1) + 1)))
    if args.only in (None, "memory") and not args.skip_memory:
        memory([(40, 20), (160, 20), (160, 40)])


if __name__ == "__main__":
    main()
