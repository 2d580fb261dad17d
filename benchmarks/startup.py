"""Start-up time of the command line: what a user waits for before anything is simulated.

Goals (issue 9): ``fuzzyflight --help`` ≤ 0.5 s and ``fuzzyflight list`` ≤ 1.5 s on the 2-core
machine. Each command runs ``--repeat`` times in a fresh interpreter; the median (and min/max)
wall time is printed next to its goal, with the load average before and after (the machine is
shared: read the numbers with the load). Baselines: the bare interpreter and ``import fuzzyflight``.
The last block lists the heavy packages each command imports (``sys.modules`` at exit).

Run:  python benchmarks/startup.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time

HEAVY = ("jax", "matplotlib", "pandas", "scipy", "pydantic", "optuna", "fuzzyflight.quadrotor")

#: (label, python code) — each run in a fresh interpreter; the CLI through its real entry point
CASES = [
    ("python -c pass", "pass", None),
    ("import fuzzyflight", "import fuzzyflight", None),
    ("fuzzyflight --help", "from fuzzyflight.cli import main; main(['--help'])", 0.5),
    ("fuzzyflight list", "from fuzzyflight.cli import main; main(['list'])", 1.5),
]


def _time(code: str, env: dict) -> float:
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-c", code], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    dt = time.perf_counter() - t0
    if p.returncode not in (0,) and "SystemExit" not in p.stderr:
        raise SystemExit(f"{code!r} failed:\n{p.stderr}")
    return dt


def _heavy(code: str, env: dict) -> list[str]:
    probe = (
        f"import sys\ntry:\n    {code}\nexcept SystemExit:\n    pass\n"
        f"print('HEAVY:', *(h for h in {HEAVY!r} if any(m == h or m.startswith(h + '.') for m in sys.modules)))"
    )
    p = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True)
    line = [ln for ln in p.stdout.splitlines() if ln.startswith("HEAVY:")]
    return line[-1].split()[1:] if line else []


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    env = {**os.environ, "FUZZYFLIGHT_JAX_CACHE": "0", "COLUMNS": "160"}
    load0 = os.getloadavg()
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores, entry point {shutil.which('fuzzyflight')}")
    print(f"load average before: {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}\n")
    print(f"{'command':<22} {'median (s)':>10} {'min':>7} {'max':>7} {'goal (s)':>9}  verdict")
    for label, code, goal in CASES:
        _time(code, env)  # warm the OS file cache
        ts = [_time(code, env) for _ in range(a.repeat)]
        med = statistics.median(ts)
        verdict = "" if goal is None else ("meets" if med <= goal else f"misses ({med / goal:.1f}× the goal)")
        print(f"{label:<22} {med:>10.3f} {min(ts):>7.3f} {max(ts):>7.3f} {goal if goal else '':>9}  {verdict}")
    load1 = os.getloadavg()
    print(f"\nload average after: {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}\n")
    for label, code, _ in CASES[1:]:
        print(f"{label:<22} imports: {', '.join(_heavy(code, env)) or '(none of ' + ', '.join(HEAVY) + ')'}")


if __name__ == "__main__":
    main()
