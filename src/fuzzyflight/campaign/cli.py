"""``fuzzyflight campaign run SPEC.toml --out DIR`` and ``fuzzyflight campaign report DIR``.

The handlers; the main CLI (:mod:`fuzzyflight.cli`) defines their arguments and imports this
module only to run them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fuzzyflight.errors import FuzzyflightError


def run(args: argparse.Namespace) -> int:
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


def report(args: argparse.Namespace) -> int:
    from rich.console import Console

    from . import write_report

    page = write_report(args.dir)
    Console(highlight=False).print(f"report written to {page} (summary.csv, statuses.csv, figures/)")
    return 0

