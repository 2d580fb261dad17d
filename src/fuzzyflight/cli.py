"""The ``fuzzyflight`` command: a thin layer over the Python API.

Exit status: 0 every run completed; 2 a user error (bad scenario files, unknown names,
out-of-range values, a plugin that cannot be loaded), printed in one or two lines, no traceback;
3 the command ran but a simulation failed (diverged or left the scenario's bounds): its status
and failure time head the output and every results file, and its metrics are empty; 130
interrupted.

The parser is built from this module alone: ``fuzzyflight --help`` imports no JAX, no vehicle and
no subcommand module. Each subcommand names its handler as ``"module:function"``, imported only
when that subcommand runs; plugins (``--plugin MODULE``, repeatable, and the environment variable
``FUZZYFLIGHT_PLUGINS``) are loaded after parsing, before the handler.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .core.errors import ConfigError, FuzzyflightError


def _enable_compilation_cache() -> None:
    """Persist XLA compilations between invocations (``FUZZYFLIGHT_JAX_CACHE=0`` disables it)."""
    where = os.environ.get("FUZZYFLIGHT_JAX_CACHE", str(Path.home() / ".cache" / "fuzzyflight" / "jax"))
    if where in ("", "0", "off"):
        return
    import jax

    jax.config.update("jax_compilation_cache_dir", where)
    # every compilation, however small: the ≈ 40 small eager ones of building a scenario load
    # from the cache in a third of the time they take to compile (1.8 -> 1.1 s for the payload scenario)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def console():
    """The rich console of the command line (and of the sub-commands' handlers): the terminal's width,
    or ``COLUMNS``, or 160 columns off a terminal."""
    from rich.console import Console

    # off a terminal (pipes, CI logs) rich would assume 80 columns; COLUMNS sets the width
    return Console(width=None if sys.stdout.isatty() or os.environ.get("COLUMNS") else 160)


def _scenario_summary(name: str) -> tuple[str, str]:
    """``(plant, controllers)`` of a registered scenario, read from its file (nothing validated or
    built: listing compiles nothing)."""
    from .core import registry
    from .core import tomlio as _toml

    f = registry.scenario_file(name)
    d = _toml.parse(f.read_text(encoding="utf-8"), str(f))
    plant = d.get("plant", {})
    return str(plant.get("name", "?") if isinstance(plant, dict) else "?"), ", ".join(
        map(str, d.get("controllers", []))
    )


def cmd_list(args: argparse.Namespace) -> int:
    from rich.table import Table

    from .core import registry

    con = console()
    t = Table(title="scenarios")
    t.add_column("name")
    t.add_column("plant")
    t.add_column("controllers")
    for n in registry.scenario_names():
        t.add_row(n, *_scenario_summary(n))
    con.print(t)
    for title, items in (("plants", registry.plants()), ("controllers", registry.controllers())):
        t = Table(title=title)
        t.add_column("name")
        t.add_column("description")
        for n, cls in sorted(items.items()):
            t.add_row(n, cls.description)
        con.print(t)
    plugins = registry.loaded_plugins()
    if plugins:
        con.print("plugins loaded: " + ", ".join(plugins), markup=False, highlight=False)
    return 0


def _param_table(title: str, info: dict) -> "object":
    from rich.table import Table

    t = Table(title=title)
    for c in ("parameter", "default", "unit", "range", "tunable", "description"):
        t.add_column(c)
    for p in info.values():
        t.add_row(
            p.name,
            str(p.default),
            p.unit,
            f"[{p.bounds[0]:g}, {p.bounds[1]:g}]",
            f"yes ({p.scale})" if p.tunable else "",
            p.doc,
        )
    return t


def cmd_show(args: argparse.Namespace) -> int:
    import tomli_w
    from rich.markup import escape

    from .core import registry
    from .core import tomlio as _toml
    from .core.errors import UnknownNameError
    from .scenarios import builtin_names, load

    con = console()
    name = args.name
    if name in builtin_names() or name.endswith(".toml"):
        sc = load(name)
        text = tomli_w.dumps(_toml.drop_none(sc.resolved()))
        if args.toml:  # exactly a scenario file: `show X --toml > my.toml` then `run my.toml`
            sys.stdout.write(f"# scenario {sc.name} ({sc.source}) with every default resolved\n{text}")
            return 0
        con.print(f"[bold]scenario {sc.name}[/bold] ({sc.source})\n{sc.spec.description}\n")
        con.print(text, markup=False, highlight=False, soft_wrap=True)
        return 0
    if args.toml:
        raise FuzzyflightError(f"--toml applies to scenarios; {name!r} is not one")
    plants, ctrls = registry.plants(), registry.controllers()
    if name in plants:
        cls = plants[name]
        con.print(f"[bold]plant {name}[/bold]: {cls.description}", soft_wrap=True)
        for group in ("state", "input", "output", "disturbance"):
            sigs = getattr(cls, f"{group}_signals")
            con.print(f"  {group}s: " + (escape(", ".join(s.label() for s in sigs)) or "(none)"))
        if cls.presets:
            con.print(f"  presets: {', '.join(cls.presets)} (default {cls.default_preset})")
        con.print(_param_table("parameters", cls.parameters()))
        return 0
    if name in ctrls:
        cls = ctrls[name]
        con.print(f"[bold]controller {name}[/bold]: {cls.description}", soft_wrap=True)
        con.print(f"  plants: {', '.join(cls.plants) or 'any'}")
        con.print("  telemetry: " + (escape(", ".join(s.label() for s in cls.telemetry_signals)) or "(none)"))
        con.print(_param_table("gains", cls.parameters()))
        return 0
    raise UnknownNameError("scenario, plant or controller", name, builtin_names() + list(plants) + list(ctrls))


def _controller_list(text: str | None) -> list[str] | None:
    """``--controllers a,b``: names in order; an empty list or an empty name is an error."""
    if text is None:
        return None
    names = [c.strip() for c in text.split(",")]
    if not any(names):
        raise FuzzyflightError(
            "--controllers is empty; give comma-separated names (or leave the option out "
            "for the scenario's controllers)"
        )
    if not all(names):
        raise FuzzyflightError(f"--controllers {text!r} has an empty name")
    return names


def cmd_run(args: argparse.Namespace) -> int:
    from .experiments import (
        check_formats,
        check_output_folder,
        check_sets_reach,
        load_gains,
        run_scenario,
        scenario_with,
        write_results,
    )
    from .results_io import add_trajectory_formats, split_formats
    from .scenarios import load

    ctrls = _controller_list(args.controllers)
    figure_formats, trajectory_formats = split_formats(args.formats)
    formats = check_formats(figure_formats, args.dpi)
    if not 0 <= args.noise_seeds <= 64:
        raise FuzzyflightError(f"--noise-seeds must be in [0, 64], got {args.noise_seeds}")
    if args.seed is not None and not 0 <= args.seed < 2**63:
        raise FuzzyflightError(f"--seed must be in [0, 2**63), got {args.seed}")
    if args.tuned and args.gains:
        raise ConfigError(
            "--tuned and --gains exclude each other: --tuned uses the gains file registered for the scenario's plant"
        )
    sc = scenario_with(load(args.scenario), args.set, args.duration)
    out = check_output_folder(args.out if args.out else Path("results") / sc.name)
    if args.tuned:
        from .core import registry

        args.gains = str(registry.tuned_gains_file(sc.spec.plant.name))
    gains = load_gains(args.gains) if args.gains else None
    con = console()
    if gains and ctrls is None:
        ctrls = [c for c in sc.spec.controllers if c in gains] or list(gains)
        if ctrls != list(sc.spec.controllers):
            con.print(
                f"note: running only {', '.join(ctrls)} (the controllers in {args.gains}); "
                f"use --controllers to run others with their scenario gains",
                markup=False,
                highlight=False,
                soft_wrap=True,
            )
    check_sets_reach(args.set or (), ctrls if ctrls is not None else sc.spec.controllers)
    replaced = (out / "manifest.json").is_file()
    if replaced:
        con.print(
            f"note: {out}/ holds earlier results: the files its manifest.json lists will be replaced, other files kept",
            markup=False,
            highlight=False,
            soft_wrap=True,
        )
    result = run_scenario(
        sc,
        ctrls,
        seed=args.seed,
        gains=gains,
        gains_source=args.gains,
        noise_seeds=args.noise_seeds,
        progress=sys.stderr.isatty(),
    )
    failed = result.failures()
    _print_failures(con, failed, len(result.seeds) * len(result.trajectories))
    _print_result(con, result)
    write_results(
        result,
        out,
        argv=["fuzzyflight", *sys.argv[1:]],
        formats=formats,
        dpi=args.dpi,
        figures=not args.no_figures,
        progress=sys.stderr.isatty(),
    )
    extra = add_trajectory_formats(out, trajectory_formats) if set(trajectory_formats) - {"parquet"} else []
    con.print(
        f"results written to {out}/ (report.html, metrics.csv, trajectories.parquet, "
        + "".join(f"{p.name}, " for p in extra)
        + "figures/)"
        + (" — the previous results' files replaced, other files kept" if replaced else ""),
        markup=False,
        highlight=False,
    )
    if failed:
        _print_failures(con, failed, len(result.seeds) * len(result.trajectories))
        return EXIT_RUN_FAILED
    return 0


#: Exit status of a command whose simulations ran but at least one failed (module docstring).
EXIT_RUN_FAILED = 3


def _print_failures(con, failed: list, n_runs: int) -> None:
    """The failed runs, one line each, in red: printed before the tables and again at the end."""
    if not failed:
        return
    con.print(
        f"[bold red]{len(failed)} of {n_runs} run(s) FAILED[/bold red] — their metrics are empty (NaN) and "
        f"marked 'failed at t = …' in every table:",
        highlight=False,
    )
    for c, seed, status, t_fail in failed:
        con.print(f"  [red]{c}[/red], seed {seed}: {status} at t = {t_fail:.3f} s", highlight=False)


def _print_result(con, result) -> None:
    from .report.tables import print_table

    print_table(con, result.metrics_table(), f"{result.scenario.name} (seed {result.seed})")
    for title, df in result.tables.items():
        print_table(con, df, title)


#: Optimisers of ``fuzzyflight tune --method`` (``fuzzyflight.tuning.TUNE_METHODS``; kept here so that
#: building the parser imports no tuning code; ``tests/test_cli.py`` checks they agree).
TUNE_METHODS = ("adam", "cma", "lahc", "lbfgs", "random", "tpe")


def _tune_parser(sub) -> None:
    s = sub.add_parser(
        "tune",
        help="tune a controller's gains (LAHC, random search, CMA-ES, TPE, Adam, L-BFGS)",
        description="Tune the declared tunable gains of CONTROLLER on a scenario. Writes "
        "best_gains.toml (for `run --gains`), history.parquet, convergence.png.",
    )
    s.add_argument("controller", nargs="?", help="controller name (with --table3: optional comma-separated list)")
    s.add_argument(
        "--scenario", help="built-in scenario name or TOML path (--table3: default quadrotor-payload-onpath)"
    )
    s.add_argument("--method", default="lahc", choices=TUNE_METHODS, help="optimiser (default lahc)")
    s.add_argument(
        "--budget",
        type=int,
        default=200,
        help="candidate evaluations after the start; adam/lbfgs: gradient steps (default 200)",
    )
    s.add_argument(
        "--learning-rate", type=float, help="adam: step size in the logistic coordinates of the gains (default 0.05)"
    )
    s.add_argument("--history", type=int, default=20, help="LAHC history length L (default 20)")
    s.add_argument(
        "--chains", type=int, default=1, help="LAHC chains / candidates simulated together in one batch (default 1)"
    )
    s.add_argument("--seed", type=int, default=0, help="optimiser seed (default 0)")
    s.add_argument("--cost", help="cost file (TOML with a [cost] table; default: ISE of the tracked signals)")
    s.add_argument("--bounds", help="bounds file (TOML: only/exclude lists and a [bounds] table)")
    s.add_argument("--out", help="output folder (default results/tune-CONTROLLER-SCENARIO)")
    s.add_argument("--compare", metavar="METHODS", help="comma-separated methods to compare on the same budget")
    s.add_argument(
        "--table3",
        action="store_true",
        help="reproduce the seed's Table 3 (LAHC on smc, flc, aflc, afflc; payload scenario): "
        "the alias of `fuzzyflight experiment run table3`",
    )
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func="fuzzyflight.tuning.cli:handler")


def _fis_parser(sub) -> None:
    fis = sub.add_parser("fis", help="inspect, evaluate and fit fuzzy inference systems (.fis / .toml)")
    fsub = fis.add_subparsers(dest="fis_command", required=True)
    show = fsub.add_parser("show", help="print a summary (and plot the membership functions with --plot)")
    show.add_argument("file", help=".fis or .toml file, or a built-in / registered name (tipping, afflc_gamma)")
    show.add_argument("--plot", help="PNG path for the membership plot (default: no plot)")
    show.set_defaults(func="fuzzyflight.fuzzy.cli:show")
    ev = fsub.add_parser("eval", help="evaluate on CSV inputs or on a grid; writes CSV")
    ev.add_argument("file", help=".fis or .toml file, or a built-in / registered name")
    g = ev.add_mutually_exclusive_group(required=True)
    g.add_argument("--input", help="CSV of inputs (header with input names, or bare numeric columns)")
    g.add_argument("--grid", action="store_true", help="sweep the (first two) inputs")
    ev.add_argument("--n", type=int, default=41, help="grid points per swept input (default 41)")
    ev.add_argument("--output", "-o", help="CSV output path (default stdout)")
    ev.add_argument("--plot", help="with --grid: PNG path for the control curve/surface (default: no plot)")
    ev.set_defaults(func="fuzzyflight.fuzzy.cli:evaluate")
    ft = fsub.add_parser(
        "fit",
        help="fit membership and consequent parameters to data (ANFIS hybrid / Adam)",
        description="Fit a system's input sets and output terms to CSV data; the fitted system "
        "is written as .fis (MATLAB) or .toml. docs/fuzzy.md, 'Learning from data'.",
    )
    ft.add_argument(
        "data", help="CSV with the input and output columns of --fis (header, or bare columns: inputs then outputs)"
    )
    ft.add_argument("--fis", required=True, help="start system: .fis or .toml file, or a built-in / registered name")
    ft.add_argument("--out", required=True, help="fitted system, .fis or .toml")
    ft.add_argument(
        "--method",
        choices=("hybrid", "adam"),
        default="hybrid",
        help="hybrid: least squares for Sugeno consequents + gradient for the sets (Jang 1993; "
        "default); adam: gradient for everything (Mamdani or Sugeno)",
    )
    ft.add_argument("--epochs", type=int, default=100, help="passes over the training rows (default 100)")
    ft.add_argument("--learning-rate", type=float, default=0.01, help="Adam step size (default 0.01)")
    ft.add_argument(
        "--check-fraction",
        type=float,
        default=0.5,
        help="last fraction of the rows kept for checking and early stopping (default 0.5; 0: none)",
    )
    ft.add_argument("--patience", type=int, help="stop after this many epochs without a better check RMSE")
    ft.add_argument("--plot", help="PNG path for the learning curves (default: no plot)")
    ft.set_defaults(func="fuzzyflight.fuzzy.cli:fit")


def _campaign_parser(sub) -> None:
    s = sub.add_parser(
        "campaign",
        help="Monte Carlo and parameter sweeps (run, report)",
        description="Run a campaign spec into a resumable Parquet results folder, or write the report of one.",
    )
    csub = s.add_subparsers(dest="campaign_command", required=True)
    r = csub.add_parser("run", help="run or resume a campaign (runs already stored are skipped)")
    r.add_argument("spec", help="campaign TOML file")
    r.add_argument("--out", help="results folder (default results/campaign-NAME)")
    r.add_argument(
        "--runs", type=int, help="replicates per scenario × controller × grid point (default: the spec's runs)"
    )
    r.add_argument(
        "--chunk-size",
        type=int,
        help="runs per vmapped batch (default: the spec's chunk_size, else 256 per device within 1 GiB of logs)",
    )
    r.add_argument("--dask", choices=["local"], help="start a Dask LocalCluster on 127.0.0.1")
    r.add_argument("--scheduler", metavar="ADDRESS", help="join an existing Dask cluster (e.g. tcp://HOST:8786)")
    r.add_argument("--workers", type=int, help="LocalCluster workers (default: one per core)")
    r.add_argument("--devices-per-worker", type=int, default=1, help="XLA host devices per Dask worker (default 1)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func="fuzzyflight.campaign.cli:run")
    p = csub.add_parser("report", help="summary statistics, figures and report.html of a results folder")
    p.add_argument("dir", help="campaign results folder")
    p.set_defaults(func="fuzzyflight.campaign.cli:report")


def _experiment_parser(sub) -> None:
    s = sub.add_parser(
        "experiment",
        help="named experiments that write a report (list, run)",
        description="Run an experiment a plugin registers (sweeps with their own simulations) into "
        "a results folder: report.html, figures/, tables as CSV/Markdown/LaTeX.",
    )
    esub = s.add_subparsers(dest="experiment_command", required=True)
    ls = esub.add_parser("list", help="registered experiments, their options and defaults")
    ls.set_defaults(func="fuzzyflight.experiments._experiment:cmd_list")
    r = esub.add_parser("run", help="run one experiment and write its results folder")
    r.add_argument("name", help="experiment name (see `fuzzyflight experiment list`)")
    r.add_argument("--out", help="results folder (default results/experiment-NAME)")
    r.add_argument("--seeds", type=int, help="noise seeds per configuration (default: the experiment's)")
    r.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="an experiment option, VALUE as TOML (e.g. --set 'gammas=[0.5, 1.0]'); repeatable",
    )
    r.set_defaults(func="fuzzyflight.experiments._experiment:cmd_run")


def _benchmark_parser(sub) -> None:
    s = sub.add_parser(
        "benchmark",
        help="every controller × every robustness scenario: a leaderboard",
        description="Run a benchmark a plugin registers (e.g. `quadrotor`): every controller on "
        "every scenario, each cell a Monte Carlo over seeds and sampled parameters; "
        "prints the leaderboard and writes report.html, tables as CSV/Markdown/LaTeX, "
        "a heatmap and every run (runs.csv).",
    )
    s.add_argument("name", help="benchmark name (registered as the experiment benchmark-NAME)")
    s.add_argument("--quick", action="store_true", help="a few runs per cell (the benchmark's quick setting)")
    s.add_argument("--runs", type=int, help="runs per cell (default: the benchmark's; overrides --quick)")
    s.add_argument("--seed", type=int, default=0, help="campaign seed of the draws and noise (default 0)")
    s.add_argument("--out", help="results folder (default results/benchmark-NAME)")
    s.add_argument(
        "--dask",
        metavar="local|ADDRESS",
        help="fly the controllers as tasks of a Dask cluster: 'local' starts a LocalCluster, else a scheduler address",
    )
    s.add_argument(
        "--store",
        metavar="DIR",
        help="keep each finished cell's runs in DIR, a campaign results store; the same benchmark run "
        "again with DIR simulates only what is missing (resumable)",
    )
    s.set_defaults(func="fuzzyflight.benchmark.cli:handler")


def _results_parsers(sub) -> None:
    s = sub.add_parser(
        "compare",
        help="metrics of several results folders side by side, with differences (table and figure)",
        description="Compare the metrics of two or more `fuzzyflight run` folders (tuned against default "
        "gains, two versions, two scenarios): each folder's value and its difference to the first, "
        "printed and written as compare.csv/.md/.tex with a bar figure.",
    )
    s.add_argument("dirs", nargs="+", metavar="DIR", help="results folders written by `fuzzyflight run`")
    s.add_argument("--metrics", help="comma-separated metric names (default: all)")
    s.add_argument("--controllers", help="comma-separated controller names (default: all)")
    s.add_argument("--out", help="folder for the table and figure (default results/compare)")
    s.add_argument("--formats", default="png", help="figure formats, comma-separated: png, svg, pdf (default png)")
    s.add_argument("--dpi", type=int, default=200, help="PNG resolution (default 200)")
    s.set_defaults(func="fuzzyflight.results_io.cli:cmd_compare")
    s = sub.add_parser(
        "plot",
        help="plot logged signals of a results folder",
        description="Draw any logged signal of a `fuzzyflight run` folder against time, one panel per "
        "signal, in the project's figure style (references dashed).",
    )
    s.add_argument("dir", help="results folder written by `fuzzyflight run`")
    s.add_argument("signals", nargs="+", metavar="SIGNAL", help="signal names, short (z) or full (state.z, tel.m_hat)")
    s.add_argument("--controllers", help="comma-separated controller names (default: all)")
    s.add_argument("--out", help="figure file (.png/.svg/.pdf) or stem (default DIR/plots/SIGNALS)")
    s.add_argument("--formats", default="png", help="figure formats without a suffix on --out (default png)")
    s.add_argument("--dpi", type=int, default=200, help="PNG resolution (default 200)")
    s.set_defaults(func="fuzzyflight.results_io.cli:cmd_plot")


def _reproduce_parser(sub) -> None:
    s = sub.add_parser(
        "reproduce",
        help="run every experiment of the seed papers: one report per seed and an index",
        description="Run the scenarios that carry a seed paper's tables and every experiment its plugin "
        "registers; write OUT/SEED/report.html (the paper's tables with ours and the difference, the "
        "headline figures, what is not reproduced), tables as CSV/Markdown/LaTeX, figures as PNG/SVG, "
        "and OUT/index.html.",
    )
    s.add_argument(
        "seed", nargs="?", default="all", choices=("seed000", "seed001", "seed002", "all"), help="default all"
    )
    s.add_argument(
        "--quick",
        action="store_true",
        help="shortened runs and fewer draws, every item kept (tuning replaced by the shipped tuned gains)",
    )
    s.add_argument("--out", help="output folder (default results/reproduce)")
    s.set_defaults(func="fuzzyflight.reproduce._reproduce:cmd_reproduce")


def build_parser() -> argparse.ArgumentParser:
    """The whole command line (every subcommand), built without importing any of their code."""
    from . import __version__

    p = argparse.ArgumentParser(
        prog="fuzzyflight",
        description="Adaptive fuzzy flight control: simulate, compare, tune.",
        epilog="Plugins add plants, controllers, references, metrics and scenarios: "
        "`fuzzyflight --plugin my_controller run my.toml` (see docs/extending.md).",
    )
    p.add_argument("--version", action="version", version=f"fuzzyflight {__version__}")
    p.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="MODULE",
        help="load a plugin before the command: a module name (on PYTHONPATH or installed), "
        "MODULE:FUNCTION or a .py file, defining register(reg); repeatable; also the "
        "FUZZYFLIGHT_PLUGINS environment variable (comma-separated)",
    )
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("list", help="list scenarios, plants and controllers (every plugin's)")
    s.set_defaults(func=cmd_list)
    s = sub.add_parser("show", help="show a scenario (resolved), a plant or a controller")
    s.add_argument("name")
    s.add_argument("--toml", action="store_true", help="a scenario as a TOML file only (for `run`)")
    s.set_defaults(func=cmd_show)
    s = sub.add_parser("run", help="simulate a scenario and write a results folder")
    s.add_argument("scenario", help="built-in scenario name or path of a TOML file")
    s.add_argument("--controllers", help="comma-separated controller names (default: the scenario's)")
    s.add_argument("--out", help="results folder (default results/<scenario>)")
    s.add_argument("--seed", type=int, help="noise seed (default: the scenario's)")
    s.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a scenario key, VALUE as TOML (e.g. --set plant.params.m=1.2, --set controller.afflc.gamma_max=2); "
        "repeatable",
    )
    s.add_argument("--duration", type=float, metavar="SECONDS", help="simulated time (default: the scenario's)")
    s.add_argument("--gains", help="TOML file of [controller.NAME] gains (e.g. written by `fuzzyflight tune`)")
    s.add_argument(
        "--tuned",
        action="store_true",
        help="use the tuned gains the scenario's plant ships (registered by its plugin; not with --gains)",
    )
    s.add_argument(
        "--noise-seeds",
        type=int,
        default=7,
        metavar="N",
        help="extra sensor-noise seeds simulated in the same batch, for the effort-accuracy "
        "figure and the seed-000 Table 2 medians (default 7: 8 seeds in all; 0: none; "
        "ignored without noise)",
    )
    s.add_argument(
        "--formats",
        default="png",
        help="comma-separated: figure formats png, svg, pdf (default png) and trajectory formats "
        "parquet (always), csv, mat (MATLAB/Octave, named signals with units), e.g. png,svg,csv,mat",
    )
    s.add_argument("--dpi", type=int, default=200, help="PNG resolution (default 200)")
    s.add_argument("--no-figures", action="store_true", help="write no figures")
    s.set_defaults(func=cmd_run)
    _results_parsers(sub)
    _reproduce_parser(sub)
    _fis_parser(sub)
    _tune_parser(sub)
    _campaign_parser(sub)
    _experiment_parser(sub)
    _benchmark_parser(sub)
    return p


def _handler(func):
    """A subcommand's handler: a function, or ``"module:function"`` imported now."""
    if callable(func):
        return func
    import importlib

    mod, _, name = func.partition(":")
    return getattr(importlib.import_module(mod), name)


def _interrupt_again() -> None:
    import time

    time.sleep(0.02)  # the main thread has left the callback (and this hook) by then
    import _thread

    _thread.interrupt_main()


def _unraisable(info) -> None:
    """``sys.unraisablehook``: a Ctrl-C (``KeyboardInterrupt``) that arrived while Python ran a
    callback whose exceptions it cannot raise (a garbage-collector callback, as JAX registers
    one; an at-fork handler; a finaliser) is delivered again from a helper thread, to be taken
    once that callback has returned, instead of being printed as ``Exception ignored …`` and
    lost. Anything else goes to the default hook."""
    if info.exc_type is not None and issubclass(info.exc_type, KeyboardInterrupt):
        import _thread

        _thread.start_new_thread(_interrupt_again, ())  # not threading.Thread: its start() waits
        return
    sys.__unraisablehook__(info)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``fuzzyflight`` command (all subcommands, ``fis`` and ``tune`` included)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    hook, sys.unraisablehook = sys.unraisablehook, _unraisable
    try:
        from .runtime.devices import DEVICES_ENV, configure

        configure(os.environ.get(DEVICES_ENV, "cores"), strict=False)  # batches use every core
        from .core import registry

        for spec in args.plugin:
            registry.load_plugin(spec)
        _enable_compilation_cache()
        return int(_handler(args.func)(args) or 0)
    except FuzzyflightError as e:
        print(f"fuzzyflight: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fuzzyflight: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        sys.unraisablehook = hook


def console_main() -> None:
    """The ``fuzzyflight`` command: :func:`main`, then a quick exit.

    Once the command has returned, its files are written and closed; the output streams are
    flushed and the exit handlers run, and the process then ends without tearing down the
    interpreter (freeing JAX's backends and every array one by one: 0.3 s after the main job).
    Where a thread other than a daemon is still alive, the process exits normally."""
    import atexit
    import threading

    rc = main()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except BrokenPipeError:
        pass
    if any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.main_thread()):
        sys.exit(rc)
    atexit._run_exitfuncs()
    os._exit(rc)


if __name__ == "__main__":
    console_main()
