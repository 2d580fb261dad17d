"""Peak memory of a metrics-only batch against a full-log batch (issue 9).

The 60-s quadrotor payload scenario (RK4 at 1 kHz, logs at 100 Hz), one controller, ``N`` noise
seeds. Each (mode, N) runs in a fresh subprocess, which reports its peak resident memory
(``ru_maxrss``: on the CPU backend the XLA buffers are host memory, so this includes the
logs inside the computation) and its wall time:

* ``full``: ``simulate_batch(...)``, every log kept and copied to the host (then the metrics);
* ``metrics``: ``batch_metrics(..., specs)``: chunks of ``--chunk`` runs, each chunk's
  metrics computed inside the jitted simulation; only ``(N, n_metrics)`` values reach the host.

The metrics-only peak should not grow with ``N`` (one chunk of logs at a time), the full-log
peak should grow by about the log size per run.

Run:  python benchmarks/metrics_batch.py [--n 16 64 256] [--full-n 16 64] [--chunk 16] [--controller smc]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

CHILD = r"""
import json, resource, sys, time
import fuzzyflight as ff
ff.configure(devices="cores")
import numpy as np
mode, n, chunk, ctrl_name, duration = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], float(sys.argv[5])
sc = ff.load_scenario("quadrotor-payload")
if duration < sc.spec.time.duration:
    from fuzzyflight.scenarios import from_dict
    d = sc.spec.model_dump(mode="json", exclude_none=True)
    d["time"]["duration"] = duration
    sc = from_dict(d)
plant = sc.true_plant(); setup = sc.setup(plant); ctrl = sc.controller(ctrl_name)
rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
t0 = time.perf_counter()
if mode == "metrics":
    bm = ff.batch_metrics(plant, ctrl, setup, n, sc.spec.metrics, chunk_size=chunk)
    vals = bm.values
else:
    tb = ff.simulate_batch(plant, ctrl, setup, n)
    bm = tb.metrics(sc.spec.metrics)
    vals = bm.values
    log_mb = sum(a.nbytes for a in tb.signals.values()) / 2**20
wall = time.perf_counter() - t0
from fuzzyflight.core.run_setup import signal_table
per_run_mb = 8 * setup.timing.n_log * (len(signal_table(plant, ctrl, setup)) + 1) / 2**20
print(json.dumps(dict(mode=mode, n=n, chunk=chunk if mode == "metrics" else n, wall_s=wall,
                      rss_before_mb=rss0, rss_peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      log_mb_per_run=per_run_mb, rmse_3d_mean=float(np.mean(vals["rmse_3d"])),
                      completed=int(np.sum(bm.status == 0)))))
"""


def run(mode: str, n: int, chunk: int, controller: str, duration: float) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", CHILD, mode, str(n), str(chunk), controller, str(duration)],
        capture_output=True,
        text=True,
        env={**os.environ, "FUZZYFLIGHT_JAX_CACHE": "0"},
    )
    if out.returncode != 0:
        raise SystemExit(out.stderr)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, nargs="+", default=[16, 64, 256], help="batch sizes, metrics-only mode")
    ap.add_argument("--full-n", type=int, nargs="+", default=[16, 64], help="batch sizes, full-log mode")
    ap.add_argument("--chunk", type=int, default=16)
    ap.add_argument("--controller", default="smc")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated time [s] (the scenario: 60)")
    ap.add_argument("--json", help="also write the rows to this file")
    a = ap.parse_args()
    print(
        f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; quadrotor-payload "
        f"({a.duration:g} s), controller {a.controller}, chunk {a.chunk}"
    )
    rows = []
    for mode, ns in (("metrics", a.n), ("full", a.full_n)):
        for n in ns:
            t0 = time.perf_counter()
            r = run(mode, n, a.chunk, a.controller, a.duration)
            rows.append(r)
            print(
                f"{mode:8s} N={n:5d}  peak RSS {r['rss_peak_mb']:8.0f} MiB (before the batch {r['rss_before_mb']:5.0f})"
                f"  logs of the whole batch {n * r['log_mb_per_run']:8.0f} MiB, of one chunk "
                f"{r['chunk'] * r['log_mb_per_run']:6.0f} MiB  batch {r['wall_s']:6.1f} s  "
                f"(process {time.perf_counter() - t0:5.1f} s)  mean rmse_3d {r['rmse_3d_mean']:.4f}  "
                f"completed {r['completed']}/{n}",
                flush=True,
            )
    m = [r for r in rows if r["mode"] == "metrics"]
    if len(m) > 1:
        grow = (m[-1]["rss_peak_mb"] - m[0]["rss_peak_mb"]) / (m[-1]["n"] - m[0]["n"])
        print(
            f"metrics-only: peak RSS grows {grow:.2f} MiB per extra run "
            f"(logs: {m[0]['log_mb_per_run']:.2f} MiB per run)"
        )
    f = [r for r in rows if r["mode"] == "full"]
    if len(f) > 1:
        grow = (f[-1]["rss_peak_mb"] - f[0]["rss_peak_mb"]) / (f[-1]["n"] - f[0]["n"])
        print(f"full logs:    peak RSS grows {grow:.2f} MiB per extra run")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
