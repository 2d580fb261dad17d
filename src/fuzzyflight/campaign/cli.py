"""``fuzzyflight campaign run SPEC.toml --out DIR`` and ``fuzzyflight campaign report DIR``.

The handlers; the main CLI (:mod:`fuzzyflight.cli`) defines their arguments and imports this
module only to run them.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from fuzzyflight.core.errors import FuzzyflightError


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from . import Campaign, DaskBackend, LocalBackend, Store, load_spec, run_campaign

    con = Console(highlight=False, width=None if sys.stdout.isatty() else 160)
    if args.chunk_size is not None and args.chunk_size < 1:
        raise FuzzyflightError(f"--chunk-size must be >= 1, got {args.chunk_size}")
    if args.workers is not None and args.workers < 1:
        raise FuzzyflightError(f"--workers must be >= 1, got {args.workers}")
    if args.runs is not None and args.runs < 1:
        raise FuzzyflightError(f"--runs must be >= 1, got {args.runs}")
    if args.dask and args.scheduler:
        raise FuzzyflightError("give either --dask local or --scheduler ADDRESS, not both")
    spec = load_spec(args.spec)
    if args.runs is not None:  # another campaign (its digest changes): a store of the spec's runs is not resumed
        spec = spec.model_copy(update={"runs": args.runs})
    camp = Campaign.build(spec, source=args.spec)  # every path and bound checked before anything compiles
    out = Path(args.out) if args.out else Path("results") / f"campaign-{camp.spec.name}"
    if args.scheduler:
        backend = DaskBackend(args.scheduler, devices_per_worker=args.devices_per_worker)
    elif args.dask:
        backend = DaskBackend(n_workers=args.workers, devices_per_worker=args.devices_per_worker)
    else:
        backend = LocalBackend()
    stored = _stored(Store(out), camp.digest())
    con.print(
        f"campaign {camp.spec.name}: {camp.n_runs} runs = {len(camp.cases)} scenario × controller "
        f"pairs × {camp.designs[0].n_grid} grid points × {camp.spec.runs} replicates; backend {backend.name}; "
        f"{camp.n_runs - stored} to simulate" + (f" ({stored} already stored)" if stored else "")
    )
    left = [camp.n_runs - stored]
    t0 = time.perf_counter()

    def eta(runs, rows) -> None:  # after the first chunk: what the rest should take at its pace
        first = left[0] == camp.n_runs - stored
        left[0] -= len(rows)
        if first and left[0] > 0 and not args.quiet:
            dt = time.perf_counter() - t0
            con.print(
                f"first chunk: {len(rows)} runs in {dt:.1f} s, compiling included; the {left[0]} runs left "
                f"should take at most about {dt / len(rows) * left[0]:.0f} s"
            )

    res = run_campaign(
        camp,
        out,
        backend=backend,
        chunk_size=args.chunk_size,
        progress=sys.stderr.isatty() and not args.quiet,
        on_chunk=eta,
    )
    con.print(
        f"{res.simulated} runs simulated in {res.wall_s:.1f} s ({res.skipped} already stored), "
        f"{res.failed} failed; results in {out}/runs/ (report: fuzzyflight campaign report {out})"
    )
    return 0


def _stored(store, digest: str) -> int:
    """Runs of the campaign ``digest`` already in ``store`` (0 if it holds none, or another campaign)."""
    import json

    try:
        if json.loads(store.meta_file.read_text()).get("digest") != digest:
            return 0
    except (OSError, ValueError):
        return 0
    return len(store.done_runs())


def report(args: argparse.Namespace) -> int:
    from rich.console import Console

    from . import write_report

    page = write_report(args.dir)
    Console(highlight=False).print(f"report written to {page} (summary.csv, statuses.csv, figures/)")
    return 0
