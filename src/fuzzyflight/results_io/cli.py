"""``fuzzyflight compare`` and ``fuzzyflight plot``: command-line handlers (named as strings in
:mod:`fuzzyflight.cli`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..core.errors import ConfigError


def _names(text: str | None, option: str) -> list[str] | None:
    if text is None:
        return None
    names = [n.strip() for n in text.split(",")]
    if not all(names):
        raise ConfigError(f"{option} {text!r} has an empty name; give comma-separated names")
    return names


def _console():
    from ..cli import console

    return console()


def _save(fig, stem: Path, formats: list[str], dpi: int) -> list[Path]:
    from ..report.style import figure_style

    paths = []
    with figure_style():
        for f in formats:
            path = stem.with_suffix(f".{f}")
            fig.savefig(path, dpi=dpi, metadata={"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(f, {}))
            paths.append(path)
    return paths


def _figure_formats(text: str, dpi: int) -> list[str]:
    from ..experiments import check_formats

    return list(check_formats(text, dpi))


def cmd_compare(args: argparse.Namespace) -> int:
    """Print the comparison table; write it (CSV, Markdown, LaTeX), its figure and a manifest."""
    from .. import __version__
    from ..experiments import check_output_folder
    from ..report.tables import print_table, write_table
    from ._compare import compare, compare_figure, folder_labels
    from ._folder import load_run

    formats = _figure_formats(args.formats, args.dpi)
    runs = [load_run(d) for d in args.dirs]
    labels = folder_labels([r.path for r in runs])
    table = compare(
        runs, labels, metrics=_names(args.metrics, "--metrics"), controllers=_names(args.controllers, "--controllers")
    )
    out = check_output_folder(args.out or Path("results") / "compare")
    con = _console()
    title = "Metrics of " + ", ".join(labels) + f" (Δ: against {labels[0]})"
    print_table(con, table, title, keys=3)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    files = write_table(table, title, out, "compare")
    files += _save(compare_figure(table, labels), out / "figures" / "compare", formats, args.dpi)
    manifest = {
        "kind": "compare",
        "fuzzyflight": __version__,
        "command": ["fuzzyflight", *sys.argv[1:]],
        "folders": {lab: str(r.path) for lab, r in zip(labels, runs)},
        "files": sorted(str(p.relative_to(out)) for p in files),
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    con.print(
        f"comparison written to {out}/ (compare.csv, .md, .tex, figures/compare.*)", markup=False, highlight=False
    )
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """Draw the signals of a results folder; write the figure next to its results."""
    from ..report.tables import slug
    from ._compare import plot_folder
    from ._folder import load_run

    formats = _figure_formats(args.formats, args.dpi)
    run = load_run(args.dir)
    fig = plot_folder(run, args.signals, _names(args.controllers, "--controllers"))
    if args.out:
        stem = Path(args.out)
        if stem.suffix.lstrip(".").lower() in ("png", "svg", "pdf"):
            formats, stem = [stem.suffix.lstrip(".").lower()], stem.with_suffix("")
    else:
        stem = run.path / "plots" / slug("_".join(args.signals))
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = _save(fig, stem, formats, args.dpi)
    _console().print("figure written to " + ", ".join(map(str, paths)), markup=False, highlight=False)
    return 0
