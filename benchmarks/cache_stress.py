"""Same command, same numbers? Two code versions sharing one compilation cache, many rounds.

Each version runs ``fuzzyflight run SCENARIO`` alone first, with no cache at all
(``FUZZYFLIGHT_JAX_CACHE=0``): its reference metrics. Then, in each round, both versions start
at the same moment on one fresh, empty cache folder (the cold pass), and again on the folder they
filled (the warm pass). Every run's ``metrics.csv`` is compared with its version's reference,
value by value and bit for bit; a run that differs is a deviation, printed with the metrics that
moved. A version is a git revision (checked out into a temporary worktree and run with its
``src/`` first on ``PYTHONPATH``, in this interpreter's environment) or ``.`` for this checkout.

    python benchmarks/cache_stress.py --versions 655cdb8 . --rounds 50      # 200 runs
    python benchmarks/cache_stress.py --versions 78851b3 --hashseeds 0:40   # one version, no cache,
                                                                            # PYTHONHASHSEED 0..39

``--hashseeds A:B`` runs each version alone without a cache once per ``PYTHONHASHSEED`` in
``[A, B)``: a fault that appears there needs no cache and no second process (string hashes, and
with them every hash table's buckets, are otherwise drawn anew in each process).
Options after ``--`` go to ``fuzzyflight run`` (default ``--no-figures``: the figures read the
same arrays and cost ≈ 1.5 s a run).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def checkout(version: str, where: Path) -> Path:
    """The source tree of ``version``: this checkout for ``.``, else a detached worktree."""
    if version == ".":
        return ROOT
    path = where / version
    if not path.exists():
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-f", str(path), version],
            check=True,
            capture_output=True,
        )
    return path


def start(tree: Path, scenario: str, out: Path, cache: str, extra: list[str], hashseed: str | None = None):
    env = {
        **os.environ,
        "FUZZYFLIGHT_JAX_CACHE": cache,
        "PYTHONPATH": os.pathsep.join([str(tree / "src"), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep),
    }
    if hashseed is not None:
        env["PYTHONHASHSEED"] = hashseed
    cmd = [sys.executable, "-m", "fuzzyflight.cli", "run", scenario, "--out", str(out), *extra]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def read_metrics(out: Path) -> dict[tuple[str, str], str]:
    """``(controller, metric) → value`` as written (text: compared exactly)."""
    with open(out / "metrics.csv", newline="") as fh:
        return {(r["controller"], r["metric"]): r["value"] for r in csv.DictReader(fh)}


def finish(p: subprocess.Popen, out: Path) -> dict | None:
    _, err = p.communicate()
    if p.returncode not in (0, 3):  # 3: a run failed (its metrics are still written)
        print(f"  run failed ({p.returncode}): {err.strip().splitlines()[-1:]}", file=sys.stderr)
        return None
    return read_metrics(out)


def differences(ref: dict, got: dict) -> list[str]:
    return [
        f"{c}/{m}: {ref.get((c, m))} -> {got.get((c, m))}"
        for c, m in sorted(set(ref) | set(got))
        if ref.get((c, m)) != got.get((c, m))
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--versions", nargs="+", default=["."], help="git revisions, '.' for this checkout")
    ap.add_argument("--scenario", default="quadrotor-payload")
    ap.add_argument("--rounds", type=int, default=0, help="two-version rounds on a shared cache (cold + warm)")
    ap.add_argument("--hashseeds", help="A:B, PYTHONHASHSEED values run alone with no cache")
    ap.add_argument("--json", help="write the summary here")
    ap.add_argument("extra", nargs="*", help="options for `fuzzyflight run` (after --)")
    a = ap.parse_args(argv)
    extra = a.extra or ["--no-figures"]
    work = Path(tempfile.mkdtemp(prefix="ff-stress-"))
    trees = {v: checkout(v, work) for v in a.versions}
    summary: dict = {"scenario": a.scenario, "versions": a.versions, "extra": extra, "runs": 0, "deviations": []}
    try:
        refs = {}
        for v, tree in trees.items():
            out = work / f"solo-{v.replace('/', '_')}"
            refs[v] = finish(start(tree, a.scenario, out, "0", extra), out)
            if refs[v] is None:
                raise SystemExit(f"the solo run of {v} failed")
            print(f"{v}: solo reference, {len(refs[v])} metrics", flush=True)
        if a.hashseeds:
            lo, hi = (int(x) for x in a.hashseeds.split(":"))
            for s in range(lo, hi):
                for v, tree in trees.items():
                    out = work / f"hash{s}-{v.replace('/', '_')}"
                    got = finish(start(tree, a.scenario, out, "0", extra, hashseed=str(s)), out)
                    summary["runs"] += 1
                    diff = differences(refs[v], got or {})
                    if diff:
                        summary["deviations"].append({"version": v, "hashseed": s, "differences": diff})
                    print(
                        f"PYTHONHASHSEED={s} {v}: {'DEVIATES ' + str(len(diff)) + ' metrics' if diff else 'equal'}"
                        + (f"  e.g. {diff[0]}" if diff else ""),
                        flush=True,
                    )
                    shutil.rmtree(out, ignore_errors=True)
        for r in range(a.rounds):
            cache = work / f"cache-{r}"
            for phase in ("cold", "warm"):
                t0 = time.perf_counter()
                procs = {
                    v: (
                        start(tree, a.scenario, work / f"r{r}-{phase}-{v.replace('/', '_')}", str(cache), extra),
                        work / f"r{r}-{phase}-{v.replace('/', '_')}",
                    )
                    for v, tree in trees.items()
                }
                line = []
                for v, (p, out) in procs.items():
                    got = finish(p, out)
                    summary["runs"] += 1
                    diff = differences(refs[v], got or {})
                    if diff:
                        summary["deviations"].append({"version": v, "round": r, "phase": phase, "differences": diff})
                    line.append(f"{v} {'DEVIATES ' + str(len(diff)) if diff else 'equal'}")
                    shutil.rmtree(out, ignore_errors=True)
                print(f"round {r} {phase} ({time.perf_counter() - t0:.1f} s): {', '.join(line)}", flush=True)
            shutil.rmtree(cache, ignore_errors=True)
    finally:
        for tree in trees.values():
            if tree != ROOT:
                subprocess.run(
                    ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], capture_output=True
                )
        shutil.rmtree(work, ignore_errors=True)
    n_dev = len(summary["deviations"])
    print(f"{summary['runs']} runs, {n_dev} deviation(s) from the solo references")
    for d in summary["deviations"]:
        print(f"  {d}")
    if a.json:
        Path(a.json).write_text(json.dumps(summary, indent=1))
    return 1 if n_dev else 0


if __name__ == "__main__":
    sys.exit(main())
