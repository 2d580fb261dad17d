"""The ``fuzzyflight`` command: a thin layer over the Python API.

User errors (bad scenario files, unknown names, out-of-range values) are printed in one
or two lines and exit with status 2; no traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .errors import FuzzyflightError


def _enable_compilation_cache() -> None:
    """Persist XLA compilations between invocations (``FUZZYFLIGHT_JAX_CACHE=0`` disables it)."""
    where = os.environ.get("FUZZYFLIGHT_JAX_CACHE", str(Path.home() / ".cache" / "fuzzyflight" / "jax"))
    if where in ("", "0", "off"):
        return
    import jax

    jax.config.update("jax_compilation_cache_dir", where)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def _console():
    from rich.console import Console

    # off a terminal (pipes, CI logs) rich would wrap tables at 80 columns
    return Console(width=None if sys.stdout.isatty() else 160)


def cmd_list(args: argparse.Namespace) -> int:
    from rich.table import Table

    from . import registry
    from .scenarios import builtin_names, load

    con = _console()
    t = Table(title="scenarios")
    t.add_column("name")
    t.add_column("plant")
    t.add_column("controllers")
    for n in builtin_names():
        sc = load(n)
        t.add_row(n, sc.spec.plant.name, ", ".join(sc.spec.controllers))
    con.print(t)
    for title, items in (("plants", registry.plants()), ("controllers", registry.controllers())):
        t = Table(title=title)
        t.add_column("name")
        t.add_column("description")
        for n, cls in sorted(items.items()):
            t.add_row(n, cls.description)
        con.print(t)
    return 0


def _param_table(title: str, info: dict) -> "object":
    from rich.table import Table

    t = Table(title=title)
    for c in ("parameter", "default", "unit", "range", "tunable", "description"):
        t.add_column(c)
    for p in info.values():
        t.add_row(p.name, str(p.default), p.unit, f"[{p.bounds[0]:g}, {p.bounds[1]:g}]",
                  f"yes ({p.scale})" if p.tunable else "", p.doc)
    return t


def cmd_show(args: argparse.Namespace) -> int:
    import tomli_w
    from rich.markup import escape

    from . import registry
    from .errors import UnknownNameError
    from .scenarios import builtin_names, load

    con = _console()
    name = args.name
    if name in builtin_names() or name.endswith(".toml"):
        sc = load(name)
        con.print(f"[bold]scenario {sc.name}[/bold] ({sc.source})\n{sc.spec.description}\n")
        con.print(tomli_w.dumps(_drop_none(sc.resolved())), markup=False, highlight=False)
        return 0
    plants, ctrls = registry.plants(), registry.controllers()
    if name in plants:
        cls = plants[name]
        con.print(f"[bold]plant {name}[/bold]: {cls.description}")
        for group in ("state", "input", "output", "disturbance"):
            sigs = getattr(cls, f"{group}_signals")
            con.print(f"  {group}s: " + (escape(", ".join(s.label() for s in sigs)) or "(none)"))
        if cls.presets:
            con.print(f"  presets: {', '.join(cls.presets)} (default {cls.default_preset})")
        con.print(_param_table("parameters", cls.parameters()))
        return 0
    if name in ctrls:
        cls = ctrls[name]
        con.print(f"[bold]controller {name}[/bold]: {cls.description}")
        con.print(f"  plants: {', '.join(cls.plants) or 'any'}")
        con.print("  telemetry: " + (escape(", ".join(s.label() for s in cls.telemetry_signals)) or "(none)"))
        con.print(_param_table("gains", cls.parameters()))
        return 0
    raise UnknownNameError("scenario, plant or controller", name, builtin_names() + list(plants) + list(ctrls))


def _drop_none(d):
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list):
        return [_drop_none(v) for v in d]
    return d


def cmd_run(args: argparse.Namespace) -> int:
    from rich.table import Table

    from .experiments import load_gains, run_scenario, write_results
    from .scenarios import load

    sc = load(args.scenario)
    ctrls = [c.strip() for c in args.controllers.split(",") if c.strip()] if args.controllers else None
    if args.seed is not None and args.seed < 0:
        raise FuzzyflightError(f"--seed must be >= 0, got {args.seed}")
    gains = load_gains(args.gains) if args.gains else None
    if gains and ctrls is None:
        ctrls = [c for c in sc.spec.controllers if c in gains] or list(gains)
    result = run_scenario(sc, ctrls, seed=args.seed, gains=gains, progress=sys.stderr.isatty())
    con = _console()
    wide = result.metrics_wide()
    t = Table(title=f"{sc.name} (seed {result.seed})")
    for c in wide.columns:
        t.add_column(str(c), justify="left" if c in ("metric", "unit") else "right")
    for _, row in wide.iterrows():
        t.add_row(*[f"{v:.4g}" if isinstance(v, float) else str(v) for v in row.values])
    con.print(t)
    for title, df in result.tables.items():
        tt = Table(title=title)
        for c in df.columns:
            tt.add_column(str(c))
        for _, row in df.iterrows():
            tt.add_row(*[f"{v:.4g}" if isinstance(v, float) else str(v) for v in row.values])
        con.print(tt)
    for n, tr in result.trajectories.items():
        if not tr.completed:
            con.print(f"[red]warning[/red]: run {n!r} ended as {tr.status.name} at t = {tr.t_fail:.3f} s")
    out = Path(args.out) if args.out else Path("results") / sc.name
    write_results(result, out, argv=["fuzzyflight", *sys.argv[1:]])
    con.print(f"results written to {out}/ (report.html, metrics.csv, trajectories.parquet, figures/)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(prog="fuzzyflight", description="Adaptive fuzzy flight control: simulate, compare, tune.")
    p.add_argument("--version", action="version", version=f"fuzzyflight {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("list", help="list built-in scenarios, plants and controllers")
    s.set_defaults(func=cmd_list)
    s = sub.add_parser("show", help="show a scenario (resolved), a plant or a controller")
    s.add_argument("name")
    s.set_defaults(func=cmd_show)
    s = sub.add_parser("run", help="simulate a scenario and write a results folder")
    s.add_argument("scenario", help="built-in scenario name or path of a TOML file")
    s.add_argument("--controllers", help="comma-separated controller names (default: the scenario's)")
    s.add_argument("--out", help="results folder (default results/<scenario>)")
    s.add_argument("--seed", type=int, help="noise seed (default: the scenario's)")
    s.add_argument("--gains", help="TOML file of [controller.NAME] gains (e.g. written by `fuzzyflight tune`)")
    s.set_defaults(func=cmd_run)
    from .campaign.cli import add_parser as add_campaign
    from .fuzzy.cli import add_parser as add_fis
    from .tuning.cli import add_parser as add_tune

    add_fis(sub)
    add_tune(sub)
    add_campaign(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``fuzzyflight`` command (all subcommands, ``fis`` and ``tune`` included)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        from ._devices import DEVICES_ENV, configure

        configure(os.environ.get(DEVICES_ENV, "cores"), strict=False)  # batches use every core
        _enable_compilation_cache()
        return int(args.func(args) or 0)
    except FuzzyflightError as e:
        print(f"fuzzyflight: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fuzzyflight: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
