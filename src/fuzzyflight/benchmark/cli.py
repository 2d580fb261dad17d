"""``fuzzyflight benchmark NAME``: run a registered benchmark (the experiment ``benchmark-NAME``),
print its leaderboard and write its results folder (report.html, tables as CSV/Markdown/LaTeX,
the heatmap, every run as CSV, manifest.json)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..core.errors import ConfigError
from . import PREFIX


def names() -> list[str]:
    """The registered benchmarks (experiments named ``benchmark-<NAME>``)."""
    from ..core import registry

    return sorted(n.removeprefix(PREFIX) for n in registry.experiments() if n.startswith(PREFIX))


def handler(args: argparse.Namespace) -> int:
    from rich.console import Console

    from ..experiments import run_experiment
    from ..report.tables import print_table

    known = names()
    if args.name not in known:
        raise ConfigError(f"unknown benchmark {args.name!r}; registered: {', '.join(known) or '(none)'}")
    if args.runs is not None and args.runs < 1:
        raise ConfigError(f"--runs must be >= 1, got {args.runs}")
    options = {"quick": bool(args.quick), "seed": int(args.seed)}
    if args.runs is not None:
        options["runs"] = int(args.runs)
    if args.dask:
        options["dask"] = args.dask
    if args.store:
        options["store"] = args.store
    out = Path(args.out) if args.out else Path("results") / f"benchmark-{args.name}"
    path, rep = run_experiment(PREFIX + args.name, out, options, argv=["fuzzyflight", *sys.argv[1:]])
    con = Console(width=None if sys.stdout.isatty() else 160)
    title, df = next(iter(rep.tables.items()))
    print_table(con, df, title, keys=2)
    con.print(
        f"results written to {path}/ (report.html, tables as CSV/Markdown/LaTeX, figures/, runs.csv)",
        markup=False,
        highlight=False,
    )
    return 0
