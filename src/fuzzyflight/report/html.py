"""Self-contained HTML report (figures embedded as base64 PNG or SVG; opens offline)."""

from __future__ import annotations

import base64
import html
from pathlib import Path

import pandas as pd

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;
color:#222;padding:0 1em}
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;font-size:.9em;margin:.6em 0}th,td{border:1px solid #ccc;padding:.25em .6em;
text-align:right}th{background:#f4f4f4}td:first-child,th:first-child{text-align:left}
.bad{color:#b00;font-weight:600}.note{font-size:.85em;color:#555;margin:.1em 0}.ok{color:#080}
figure{margin:1em 0}figcaption{font-size:.85em;color:#555}details{margin:1.2em 0}summary{cursor:pointer}
img{max-width:100%}code{background:#f4f4f4;padding:0 .2em}
.scroll{overflow-x:auto;max-width:100%}
"""


_MIME = {"png": "image/png", "svg": "image/svg+xml"}


def table_html(df: pd.DataFrame) -> str:
    """One table as HTML (empty columns left out, cell notes below it), in a box that scrolls
    sideways when the table is wider than the page (the page itself never does)."""
    from .tables import cells, drop_empty_columns

    head, body, foot = cells(drop_empty_columns(df))
    rows = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in body)
    notes = "".join(f"<p class='note'>{html.escape(f)}</p>" for f in foot)
    return (
        "<div class='scroll'><table><thead><tr>"
        + "".join(f"<th>{html.escape(h)}</th>" for h in head)
        + "</tr></thead><tbody>"
        + rows
        + "</tbody></table></div>"
        + notes
    )


def figure_html(name: str, fig) -> str:
    """One embedded figure; ``fig`` is a file path or ``({format: path}, caption)``."""
    files, caption = fig if isinstance(fig, tuple) else ({Path(fig).suffix.lstrip(".") or "png": fig}, name)
    fmt = next((f for f in ("png", "svg") if f in files), None)
    if fmt is None:  # only PDF was asked for: link it
        links = ", ".join(
            f"<a href='figures/{html.escape(Path(p).name)}'>{html.escape(Path(p).name)}</a>" for p in files.values()
        )
        return f"<figure><figcaption><b>{html.escape(name)}</b>: {html.escape(caption)} ({links})</figcaption></figure>"
    data = base64.b64encode(Path(files[fmt]).read_bytes()).decode()
    return (
        f"<figure><img alt='{html.escape(name)}' src='data:{_MIME[fmt]};base64,{data}'>"
        f"<figcaption><b>{html.escape(name)}</b>: {html.escape(caption)}</figcaption></figure>"
    )


def document(title: str, parts: list[str]) -> str:
    """A self-contained HTML page of ``parts`` (HTML fragments, in order)."""
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"<style>{_CSS}</style></head><body>{''.join(parts)}</body></html>"
    )


def section_html(tables: dict[str, pd.DataFrame], figures: dict, *, figures_heading: str | None = "Figures") -> str:
    """Titled tables, then the embedded figures (under ``figures_heading``, if any)."""
    parts = [f"<h2>{html.escape(name)}</h2>" + table_html(df) for name, df in tables.items()]
    if figures and figures_heading:
        parts.append(f"<h2>{html.escape(figures_heading)}</h2>")
    parts += [figure_html(name, fig) for name, fig in figures.items()]
    return "".join(parts)


def details_html(summary: str, body: str) -> str:
    """``body`` folded under ``summary`` (opened by a click)."""
    return f"<details><summary><b>{html.escape(summary)}</b></summary>{body}</details>"


def html_page(title: str, intro: list[str], tables: dict[str, pd.DataFrame], figures: dict) -> str:
    """A self-contained page: ``intro`` HTML fragments, titled tables, embedded figures.

    ``figures`` maps a name to a PNG/SVG path or to ``({format: path}, caption)``.
    """
    return document(title, [f"<h1>{html.escape(title)}</h1>", *intro, section_html(tables, figures)])


#: Figures a run's report shows right after its own tables (the rest follow the metrics).
HEADLINE_FIGURES = 2


def render_report(result, figure_files: dict, path: Path) -> None:
    """Write ``report.html`` for a :class:`~fuzzyflight.experiments.RunResult`, in the order a reader
    wants it: failed runs (if any), the scenario's own tables (a paper's table next to ours) and the
    first figures, then every metric (with cell notes) and the other figures; the run statuses and
    the gains every controller ran with folded at the end."""
    from .. import __version__

    sc = result.scenario
    seeds = ", ".join(map(str, result.seeds)) if len(result.seeds) > 1 else str(result.seed)
    gains = f" · gains from <code>{html.escape(result.gains_source)}</code>" if result.gains_source else ""
    intro = [
        f"<p>{html.escape(sc.spec.description)}</p>",
        f"<p>fuzzyflight <code>{__version__}</code> · seed <code>{result.seed}</code>"
        + (f" (noise seeds {seeds})" if len(result.seeds) > 1 else "")
        + f" · scenario hash <code>{sc.digest()[:16]}</code> · plant <code>{html.escape(sc.spec.plant.name)}"
        f"</code>{gains}</p>",
    ]
    failed = result.failures()
    if failed:  # first, above everything: these numbers are not results
        items = "".join(
            f"<li><b>{html.escape(c)}</b>, seed {s}: {html.escape(st)} at t = {tf:.3f} s</li>"
            for c, s, st, tf in failed
        )
        intro.insert(
            0,
            f"<div class='bad'><p>{len(failed)} run(s) FAILED; their metrics are empty (NaN) and "
            f"marked in every table:</p><ul>{items}</ul></div>",
        )
    rows = []
    for name, tr in result.trajectories.items():
        cls = "ok" if tr.completed else "bad"
        tf = "" if tr.completed else f" at t = {tr.t_fail:.3f} s"
        rows.append(f"<tr><td>{html.escape(name)}</td><td class='{cls}'>{tr.status.name}{tf}</td></tr>")
    runs = "<table><tr><th>controller</th><th>status</th></tr>" + "".join(rows) + "</table>"
    names = list(figure_files)
    head = {n: figure_files[n] for n in names[:HEADLINE_FIGURES]}
    rest = {n: figure_files[n] for n in names[HEADLINE_FIGURES:]}
    gains = "Gains and parameters (as run; 'changed': set by the scenario or the gains file)"
    parts = [
        f"<h1>fuzzyflight — {html.escape(sc.name)}</h1>",
        *intro,
        section_html(result.tables, head),  # read top-down: the vehicle's (paper) tables and figures first
        section_html({"Metrics": result.metrics_table()}, rest, figures_heading="More figures"),
        details_html("Runs", runs),
        details_html(gains, table_html(result.gains_table())),
    ]
    path.write_text(document(f"fuzzyflight — {sc.name}", parts), encoding="utf-8")
