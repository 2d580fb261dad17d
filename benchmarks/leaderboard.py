"""Cost of ``fuzzyflight benchmark quadrotor``: the command end to end in a fresh interpreter, first
with an empty compilation cache (cold), then with the cache it filled (warm). Prints wall time and
the CPU time of the child (user + system), the CPU model and the load average, so that numbers
taken on a busy machine can be recognised: on a shared machine the CPU time is the figure to
compare (wall ≈ CPU / cores used on an idle machine).

    python benchmarks/leaderboard.py                 # --quick (3 runs per cell), cold then warm
    python benchmarks/leaderboard.py --runs 20 --no-warm   # the full run's cost

Goal (issue 29): ``--quick`` <= 5 min on the 2-core machine with a cold cache.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one_run(cache: Path, out: Path, extra: list[str]) -> dict:
    env = {**os.environ, "FUZZYFLIGHT_JAX_CACHE": str(cache)}
    cmd = [sys.executable, "-m", "fuzzyflight.cli", "benchmark", "quadrotor", "--out", str(out), *extra]
    c0, t0 = os.times(), time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"benchmark failed ({p.returncode}):\n{p.stderr[-3000:]}")
    c1 = os.times()
    cpu = (c1.children_user - c0.children_user) + (c1.children_system - c0.children_system)
    return {"wall_s": wall, "cpu_s": cpu, "load": os.getloadavg()[0]}


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, help="runs per cell (default: --quick)")
    ap.add_argument("--no-warm", action="store_true", help="only the cold run")
    a = ap.parse_args()
    extra = ["--runs", str(a.runs)] if a.runs else ["--quick"]
    print(f"CPU: {cpu_model()}, {os.cpu_count()} cores; benchmark quadrotor {' '.join(extra)}")
    with tempfile.TemporaryDirectory() as tmp:
        cache = Path(tmp) / "cache"
        for what in ("cold",) + (() if a.no_warm else ("warm",)):
            r = one_run(cache, Path(tmp) / f"out-{what}", extra)
            print(f"{what}: wall {r['wall_s']:.1f} s, CPU {r['cpu_s']:.1f} s, load average {r['load']:.1f}")


if __name__ == "__main__":
    main()
