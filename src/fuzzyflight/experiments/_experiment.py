"""Named experiments: ``fuzzyflight experiment list`` and ``fuzzyflight experiment run NAME --out DIR``.

A plugin registers an experiment with ``reg.experiment(name, "module:function", description)``.
The function takes keyword-only options (their defaults are the experiment's defaults; ``seeds``,
when it has one, is what ``--seeds N`` sets) and returns an :class:`ExperimentReport`; it checks its
options and raises :class:`~fuzzyflight.core.errors.ConfigError` before simulating anything. The
results folder holds:

- ``report.html``: self-contained (description, options, tables, embedded figures);
- ``figures/NAME.png``;
- every table as ``NAME.csv``, ``NAME.md`` and ``NAME.tex`` (:mod:`fuzzyflight.report.tables`);
- the raw data frames as ``NAME.csv``;
- the experiment's other files (:attr:`ExperimentReport.files`) at their relative paths;
- ``manifest.json``: experiment, options as run, command, versions, git commit, files, wall time.

Unlike ``fuzzyflight run`` (whose figures never simulate), an experiment is where sweeps that need
their own simulations (e.g. seed 000's γ trade-off) produce a report.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd

from ..core.errors import ConfigError
from ._checks import set_value, unknown_name

__all__ = ["ExperimentReport", "experiment_options", "parse_options", "run_experiment"]


@dataclasses.dataclass(frozen=True)
class ExperimentReport:
    """What an experiment returns: a title and description, titled tables (written as CSV, Markdown
    and LaTeX and shown in the report), figures ``{name: (Figure, caption)}``, raw data
    ``{name: DataFrame}`` (CSV only) and other files ``{relative path: content}`` (e.g. a gains
    file), written as they are."""

    title: str
    description: str
    tables: dict[str, pd.DataFrame]
    figures: dict[str, tuple[Any, str]] = dataclasses.field(default_factory=dict)
    data: dict[str, pd.DataFrame] = dataclasses.field(default_factory=dict)
    files: dict[str, bytes] = dataclasses.field(default_factory=dict)


def experiment_options(name: str) -> dict[str, Any]:
    """The options of a registered experiment and their defaults (keyword-only parameters)."""
    from ..core import registry

    fn = registry.experiment_hook(name)
    return {
        p.name: p.default for p in inspect.signature(fn).parameters.values() if p.kind is inspect.Parameter.KEYWORD_ONLY
    }


def parse_options(name: str, seeds: int | None = None, sets: list[str] | tuple[str, ...] = ()) -> dict[str, Any]:
    """``--seeds`` and ``--set KEY=VALUE`` items checked against the experiment's options."""
    known = experiment_options(name)
    options: dict[str, Any] = {}
    if seeds is not None:
        if "seeds" not in known:
            raise ConfigError(f"experiment {name!r} takes no --seeds (its options: {', '.join(known) or 'none'})")
        options["seeds"] = seeds
    for item in sets:
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not key:
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE")
        if key not in known:
            raise ConfigError(unknown_name(key, list(known), "option", f" of experiment {name!r}"))
        options[key] = set_value(text.strip())
    return options


def run_experiment(
    name: str, out: str | Path, options: dict[str, Any] | None = None, *, argv: list[str] | None = None, dpi: int = 150
) -> tuple[Path, ExperimentReport]:
    """Run a registered experiment and write its results folder (replacing the files of a previous one)."""
    from ..core import registry
    from ..core.provenance import git_state, versions
    from ._checks import check_output_folder, previous_results

    options = dict(options or {})
    known = experiment_options(name)
    bad = sorted(set(options) - set(known))
    if bad:
        raise ConfigError(unknown_name(bad[0], list(known), "option", f" of experiment {name!r}"))
    out = check_output_folder(out)
    fn = registry.experiment_hook(name)
    t0 = time.perf_counter()
    rep = fn(**options)
    wall = time.perf_counter() - t0
    for p in previous_results(out) or []:  # only the files of the previous results: a user's stay
        (out / p).unlink(missing_ok=True)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    _write(rep, out, name, {**known, **options}, argv, wall, dpi, versions(), git_state())
    return out, rep


def _write(
    rep: ExperimentReport, out: Path, name: str, options: dict, argv, wall: float, dpi: int, versions: dict, git
) -> None:
    import datetime as _dt
    import html

    import matplotlib.pyplot as plt

    from ..report import html_page
    from ..report.tables import slug, write_table

    figs = {}
    for fname, (fig, caption) in rep.figures.items():
        path = out / "figures" / f"{fname}.png"
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        figs[fname] = ({"png": path}, caption)
    for title, df in rep.tables.items():
        write_table(df, title, out, slug(title))
    for dname, df in rep.data.items():
        df.to_csv(out / f"{dname}.csv", index=False)
    for rel, content in rep.files.items():
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_bytes(content)
    opts = ", ".join(f"<code>{html.escape(k)} = {html.escape(repr(v))}</code>" for k, v in options.items())
    intro = [
        f"<p>{html.escape(rep.description)}</p>",
        f"<p>experiment <code>{html.escape(name)}</code> · fuzzyflight <code>{versions['fuzzyflight']}</code>"
        f" · {wall:.1f} s</p>",
        f"<p>options: {opts or '(none)'}</p>",
    ]
    (out / "report.html").write_text(html_page(rep.title, intro, rep.tables, figs), encoding="utf-8")
    (out / "manifest.json").write_text(
        json.dumps(
            {
                "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                "experiment": name,
                "options": options,
                "command": argv if argv is not None else sys.argv,
                "versions": versions,
                "git": git,
                "wall_s": round(wall, 3),
                "figures": {n: c for n, (_, c) in figs.items()},
                "files": sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()) + ["manifest.json"],
            },
            indent=1,
            default=str,
        )
    )


# -- command-line handlers (fuzzyflight.cli names them as strings) ---------------------------
def cmd_list(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from ..core import registry

    t = Table(title="experiments")
    for c in ("name", "options (defaults)", "description"):
        t.add_column(c)
    for n, doc in registry.experiments().items():
        t.add_row(n, ", ".join(f"{k}={v!r}" for k, v in experiment_options(n).items()), doc)
    Console(width=None if sys.stdout.isatty() else 160).print(t)
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from ..core import registry

    registry.experiment_hook(args.name)  # an unknown name fails first
    options = parse_options(args.name, args.seeds, args.set or [])
    out = Path(args.out) if args.out else Path("results") / f"experiment-{args.name}"
    path, rep = run_experiment(args.name, out, options, argv=["fuzzyflight", *sys.argv[1:]])
    from rich.console import Console

    con = Console(width=None if sys.stdout.isatty() else 160)
    from ..report.tables import print_table

    for title, df in rep.tables.items():
        print_table(con, df, title, keys=1)
    con.print(
        f"results written to {path}/ (report.html, tables as CSV/Markdown/LaTeX, figures/)",
        markup=False,
        highlight=False,
    )
    return 0
