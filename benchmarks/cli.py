"""What a user waits for: ``fuzzyflight run SCENARIO`` end to end, cold and warm compilation cache.

Runs the command in a fresh interpreter (as a user would), first with an empty compilation cache,
then again with the cache it filled, and prints the wall time of each together with the phases
the results folder records (``manifest.json`` → ``timings_s``). Also prints the CPU load so that
numbers taken on a busy machine can be recognised.

    python benchmarks/cli.py                          # the README's main job, quadrotor-payload
    python benchmarks/cli.py oscillator-regulation --repeat 2
    python benchmarks/cli.py quadrotor-payload --profile prof.out   # cProfile of the warm run

Goals (issue 10): main job <= 10 s cold, <= 5 s warm, figures <= 2 s in total.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one_run(scenario: str, cache: Path, out: Path, extra: list[str], profile: str | None) -> dict:
    env = {**os.environ, "FUZZYFLIGHT_JAX_CACHE": str(cache)}
    cmd = [sys.executable]
    if profile:
        cmd += ["-m", "cProfile", "-o", profile]
    cmd += ["-m", "fuzzyflight.cli", "run", scenario, "--out", str(out), *extra]
    c0 = os.times()
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"run failed ({p.returncode}):\n{p.stderr[-3000:]}")
    c1 = os.times()
    timings = json.loads((out / "manifest.json").read_text()).get("timings_s", {})
    cpu = c1.children_user + c1.children_system - c0.children_user - c0.children_system
    return {"wall_s": wall, "cpu_s": cpu, **timings}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scenario", nargs="?", default="quadrotor-payload")
    ap.add_argument("--repeat", type=int, default=1, help="warm runs after the cold one (default 1)")
    ap.add_argument("--profile", help="write a cProfile of the last warm run to this file")
    # anything else (before or after the scenario) is passed on to `fuzzyflight run`
    a, extra = ap.parse_known_args()
    extra = [x for x in extra if x != "--"]
    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} CPUs, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} (1/5/15 min)")
    with tempfile.TemporaryDirectory() as tmp:
        cache, out = Path(tmp) / "cache", Path(tmp) / "out"
        rows = [("cold", one_run(a.scenario, cache, out, extra, None))]
        for i in range(a.repeat):
            prof = a.profile if a.profile and i == a.repeat - 1 else None
            rows.append((f"warm {i + 1}", one_run(a.scenario, cache, out, extra, prof)))
    keys = [
        "wall_s",
        "cpu_s",
        "trace",
        "compile_and_simulate",
        "metrics_and_tables",
        "draw_figures",
        "save_figures",
        "write_files",
    ]
    print(f"fuzzyflight run {a.scenario} {' '.join(extra)}".rstrip())
    print("phases [s]: " + ", ".join(keys))
    for label, r in rows:
        print(f"{label:8}" + "".join(f"{r.get(k, float('nan')):9.2f}" for k in keys))
    cold, warm = rows[0][1], rows[-1][1]
    figs = warm.get("draw_figures", 0.0) + warm.get("save_figures", 0.0)
    print(
        f"goals: cold {cold['wall_s']:.1f} s (<= 10), warm {warm['wall_s']:.1f} s (<= 5), figures {figs:.1f} s (<= 2)"
    )


if __name__ == "__main__":
    main()
