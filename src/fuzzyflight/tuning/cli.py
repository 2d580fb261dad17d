"""``fuzzyflight tune CONTROLLER --scenario S [...]`` and ``fuzzyflight tune --table3`` (the alias of
the quadrotor plugin's experiment ``table3``): the handler (the main CLI, :mod:`fuzzyflight.cli`,
defines the arguments and imports this module only to run it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fuzzyflight.core.errors import FuzzyflightError


def _print_df(con, df, title: str) -> None:
    from fuzzyflight.report.tables import print_table

    print_table(con, df, title, keys=1)


def _progress() -> bool:
    return sys.stderr.isatty()


def _table3(args: argparse.Namespace, con) -> int:
    """``tune --table3 [CONTROLLERS] [--scenario S] [--budget ...]``: ``fuzzyflight experiment run table3``
    with these options."""
    from ..experiments import run_experiment

    options: dict = dict(budget=args.budget, chains=args.chains, history_length=args.history, seed=args.seed)
    options.update(quiet=args.quiet or not _progress())
    if args.controller:
        options["controllers"] = args.controller.split(",")
    if args.scenario:
        options["scenario"] = args.scenario
    if args.cost:
        options["cost"] = args.cost
    out, rep = run_experiment(
        "table3", args.out or Path("results") / "table3", options, argv=["fuzzyflight", *sys.argv[1:]]
    )
    for title, df in rep.tables.items():
        _print_df(con, df, title)
    con.print(f"written to {out}/ (report.html, table3.csv, tuned_gains.toml, one folder per controller)")
    return 0


def handler(args: argparse.Namespace) -> int:
    """Run ``tune`` (or ``--table3`` / ``--compare``) from parsed arguments."""
    import pandas as pd

    from fuzzyflight.cli import console

    con = console()
    for flag, least in (("budget", 1), ("chains", 1), ("history", 1), ("seed", 0)):
        v = getattr(args, flag)
        if v is not None and v < least:
            raise FuzzyflightError(f"--{flag} must be >= {least}, got {v}")
    if args.budget < args.chains:
        raise FuzzyflightError(
            f"--budget ({args.budget}) must be at least --chains ({args.chains}): each round "
            f"evaluates one candidate per chain"
        )
    if args.compare is not None and not any(m.strip() for m in args.compare.split(",")):
        raise FuzzyflightError("--compare is empty; give comma-separated methods")
    if args.controller is not None and not all(c.strip() for c in args.controller.split(",")):
        raise FuzzyflightError(f"controller {args.controller!r} has an empty name")
    rate = getattr(args, "learning_rate", None)
    if rate is not None and args.method != "adam":
        raise FuzzyflightError(f"--learning-rate is an option of --method adam, not {args.method}")
    if rate is not None and not (rate > 0 and rate < float("inf")):
        raise FuzzyflightError(f"--learning-rate must be a finite number > 0, got {rate}")
    options = {"learning_rate": rate} if rate is not None else None
    if args.out:
        from ..experiments import check_output_folder

        check_output_folder(args.out, results=False)
    common = dict(
        budget=args.budget,
        chains=args.chains,
        history_length=args.history,
        seed=args.seed,
        cost=args.cost,
        bounds=args.bounds,
    )
    if args.table3:
        return _table3(args, con)
    if not args.controller:
        raise FuzzyflightError("give a CONTROLLER (or --table3)")
    if not args.scenario:
        raise FuzzyflightError("give --scenario NAME_OR_TOML")
    from ..scenarios import load
    from ._tune import compare_methods, tune

    sc = load(args.scenario)
    if args.compare:
        methods = tuple(m.strip() for m in args.compare.split(",") if m.strip())
        table, results = compare_methods(
            args.controller,
            sc,
            methods,
            progress=_progress() and not args.quiet,
            **{k: v for k, v in common.items() if k != "history_length"},
            history_length=args.history,
        )
        _print_df(con, table, f"{args.controller} on {sc.name}: {args.budget} evaluations per method")
        out = Path(args.out) if args.out else Path("results") / f"tune-{args.controller}-{sc.name}"
        for m, r in results.items():
            r.write(out / m)
        out.mkdir(parents=True, exist_ok=True)
        table.to_csv(out / "comparison.csv", index=False)
        con.print(f"written to {out}/ (comparison.csv, one folder per method)")
        return 0
    out = Path(args.out) if args.out else Path("results") / f"tune-{args.controller}-{sc.name}"
    res = tune(
        args.controller,
        sc,
        method=args.method,
        progress=_progress() and not args.quiet,
        out=out,
        options=options,
        **common,
    )
    x0 = res.space.to_physical(res.space.initial())
    xb = res.space.to_physical(res.best_unit)
    gains = pd.DataFrame(
        [
            dict(gain=d.name, lo=d.lo, hi=d.hi, scale=d.scale, initial=float(a), best=float(b))
            for d, a, b in zip(res.space.dims, x0, xb)
        ]
    )
    _print_df(con, gains, f"{args.controller} on {sc.name} ({args.method})")
    con.print(
        f"cost {res.initial_cost:.6g} -> {res.best_cost:.6g} in {res.n_evaluations} evaluations "
        f"({res.n_rounds} rounds, {res.wall_time:.1f} s); 95 % of the improvement after "
        f"{res.evaluations_to(0.95)} evaluations"
    )
    for kind, smooth in res.settings.get("non_smooth", {}).items():
        con.print(
            f"[yellow]note[/yellow]: the cost term {kind!r} is piecewise constant in the gains (its gradient is "
            f"zero almost everywhere), so {args.method} follows only the other terms; {smooth!r} is a smooth "
            "equivalent (docs/tuning.md), or use a derivative-free --method"
        )
    status = res.settings.get("status")
    if status not in (None, "completed"):
        con.print(
            f"[yellow]{args.method} ended {status}[/yellow]: "
            + (
                "a step to a diverged candidate could not be undone by shorter steps"
                if status == "diverged"
                else "the line search found no decrease"
                if status == "stalled"
                else "see summary.json"
            )
        )
    if res.interrupted:
        con.print("[yellow]interrupted[/yellow]: the best gains so far were kept")
    con.print(
        f"written to {out}/ (best_gains.toml, history.parquet, convergence.png, summary.json); "
        f"use: fuzzyflight run {args.scenario} --gains {out / 'best_gains.toml'}"
    )
    return 130 if res.interrupted else 0
