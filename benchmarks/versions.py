"""Two code versions, the same speed benchmarks, alternated: does a change make anything slower?

Each round runs, for each version in turn (the order alternates between rounds), the version's
own benchmark scripts in a fresh interpreter with the version's ``src/`` first on ``PYTHONPATH``:

* ``benchmarks/cli.py``: the main job (``fuzzyflight run quadrotor-payload``) cold and warm;
* ``benchmarks/campaign.py --only goal``: 1000 payload runs in a campaign, after compile;
* ``benchmarks/attitude_mpc.py``: the seed-001 do-afsmpc step (µs, median, one core) and 100
  mismatch draws after compile;
* ``benchmarks/hypersonic.py --only single``: one 400-s FAHV run after compile.

It prints each measurement per round and, per version, the median over the rounds with the
ratio to the first version. A version is a git revision (checked out into a temporary worktree)
or ``.`` for this checkout::

    python benchmarks/versions.py --versions 4f9d905 . --rounds 2
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: name -> (script arguments, {measurement: regular expression of its value})
BENCHMARKS = {
    "main job": (["cli.py"], {"cold [s]": r"goals: cold ([\d.]+) s", "warm [s]": r"warm ([\d.]+) s \(<= 5\)"}),
    "campaign": (["campaign.py", "--only", "goal"], {"1000 payload runs [s]": r"1000 runs after compile: ([\d.]+) s"}),
    "seed 001": (
        ["attitude_mpc.py"],
        {
            "do-afsmpc step [µs]": r"inside a jitted scan: ([\d.]+) µs median",
            "100 draws [s]": r"after compile ([\d.]+) s",
        },
    ),
    "seed 002": (["hypersonic.py", "--only", "single"], {"400-s run [s]": r"after compile ([\d.]+) s wall"}),
}


def checkout(version: str, where: Path) -> Path:
    """The source tree of ``version``: this checkout for ``.``, else a detached worktree."""
    if version == ".":
        return ROOT
    path = where / version
    subprocess.run(
        ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-f", str(path), version],
        check=True,
        capture_output=True,
    )
    return path


def measure(tree: Path, args: list[str], patterns: dict[str, str]) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    out = subprocess.run(
        [sys.executable, str(tree / "benchmarks" / args[0]), *args[1:]],
        env=env,
        cwd=tree,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    if out.returncode != 0:
        raise SystemExit(f"{tree}: {' '.join(args)} failed:\n{out.stderr[-2000:]}")
    values = {}
    for name, pattern in patterns.items():
        m = re.search(pattern, out.stdout)
        values[name] = float(m.group(1)) if m else float("nan")
    return values


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--versions", nargs=2, default=["HEAD~1", "."], help="git revisions, '.' for this checkout")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--only", nargs="*", choices=sorted(BENCHMARKS), help="a subset of the benchmarks")
    a = ap.parse_args()
    names = a.only or list(BENCHMARKS)
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")), "?")
    print(f"machine: {os.cpu_count()} CPUs, {cpu}; load average {os.getloadavg()[0]:.2f} at the start")
    results: dict[str, dict[str, list[float]]] = {v: {} for v in a.versions}
    with tempfile.TemporaryDirectory(prefix="ff-versions-") as tmp:
        trees = {v: checkout(v, Path(tmp)) for v in a.versions}
        try:
            for r in range(a.rounds):
                order = a.versions if r % 2 == 0 else a.versions[::-1]
                for name in names:
                    for v in order:
                        vals = measure(trees[v], *BENCHMARKS[name])
                        for k, x in vals.items():
                            results[v].setdefault(k, []).append(x)
                        print(
                            f"round {r + 1} {v:>10} {name}: " + ", ".join(f"{k} {x:g}" for k, x in vals.items()),
                            f"(load {os.getloadavg()[0]:.1f})",
                            flush=True,
                        )
        finally:
            for tree in trees.values():
                if tree != ROOT:
                    subprocess.run(
                        ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], capture_output=True
                    )
    base = a.versions[0]
    print(f"\n| measurement | {' | '.join(a.versions)} | ratio |\n|---|" + "---|" * (len(a.versions) + 1))
    for k in results[base]:
        med = {v: statistics.median(results[v][k]) for v in a.versions}
        print(
            f"| {k} | " + " | ".join(f"{med[v]:g}" for v in a.versions) + f" | {med[a.versions[1]] / med[base]:.3f} |"
        )


if __name__ == "__main__":
    main()
