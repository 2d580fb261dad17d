"""``fuzzyflight campaign run SPEC.toml --out DIR`` and ``fuzzyflight campaign report DIR``.

The main CLI (:mod:`fuzzyflight.cli`) calls :func:`add_parser`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fuzzyflight.errors import FuzzyflightError


def _run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from . import Campaign, DaskBackend, LocalBackend, run_campaign

    con = Console(highlight=False, width=None if sys.stdout.isatty() else 160)
    if args.chunk_size is not None and args.chunk_size < 1:
        raise FuzzyflightError(f"--chunk-size must be >= 1, got {args.chunk_size}")
    if args.workers is not None and args.workers < 1:
        raise FuzzyflightError(f"--workers must be >= 1, got {args.workers}")
    if args.dask and args.scheduler:
        raise FuzzyflightError("give either --dask local or --scheduler ADDRESS, not both")
    camp = Campaign.load(args.spec)  # every path and bound checked before anything compiles
    out = Path(args.out) if args.out else Path("results") / f"campaign-{camp.spec.name}"
    if args.scheduler:
        backend = DaskBackend(args.scheduler, devices_per_worker=args.devices_per_worker)
    elif args.dask:
        backend = DaskBackend(n_workers=args.workers, devices_per_worker=args.devices_per_worker)
    else:
        backend = LocalBackend()
    con.print(f"campaign {camp.spec.name}: {camp.n_runs} runs = {len(camp.cases)} scenario × controller "
              f"pairs × {camp.designs[0].n_grid} grid points × {camp.spec.runs} replicates; backend {backend.name}")
    res = run_campaign(camp, out, backend=backend, chunk_size=args.chunk_size,
                       progress=sys.stderr.isatty() and not args.quiet)
    con.print(f"{res.simulated} runs simulated in {res.wall_s:.1f} s ({res.skipped} already stored), "
              f"{res.failed} failed; results in {out}/runs/ (report: fuzzyflight campaign report {out})")
    return 0


def _report(args: argparse.Namespace) -> int:
    from rich.console import Console

    from . import write_report

    page = write_report(args.dir)
    Console(highlight=False).print(f"report written to {page} (summary.csv, statuses.csv, figures/)")
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``campaign`` subcommand (``run``, ``report``) to an ``argparse`` subparsers object."""
    s = subparsers.add_parser("campaign", help="Monte Carlo and parameter sweeps (run, report)",
                              description="Run a campaign spec into a resumable Parquet results folder, "
                                          "or write the report of one.")
    sub = s.add_subparsers(dest="campaign_command", required=True)
    r = sub.add_parser("run", help="run or resume a campaign (runs already stored are skipped)")
    r.add_argument("spec", help="campaign TOML file")
    r.add_argument("--out", help="results folder (default results/campaign-NAME)")
    r.add_argument("--chunk-size", type=int, help="runs per vmapped batch (default: the spec's chunk_size)")
    r.add_argument("--dask", choices=["local"], help="start a Dask LocalCluster on 127.0.0.1")
    r.add_argument("--scheduler", metavar="ADDRESS", help="join an existing Dask cluster (e.g. tcp://10.0.0.5:8786)")
    r.add_argument("--workers", type=int, help="LocalCluster workers (default: one per core)")
    r.add_argument("--devices-per-worker", type=int, default=1, help="XLA host devices per Dask worker (default 1)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_run)
    p = sub.add_parser("report", help="summary statistics, figures and report.html of a results folder")
    p.add_argument("dir", help="campaign results folder")
    p.set_defaults(func=_report)
    return s
