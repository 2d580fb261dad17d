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
.bad{color:#b00;font-weight:600}.note{font-size:.85em;color:#555;margin:.1em 0}.ok{color:#080}figure{margin:1em 0}figcaption{font-size:.85em;color:#555}
img{max-width:100%}code{background:#f4f4f4;padding:0 .2em}
"""


_MIME = {"png": "image/png", "svg": "image/svg+xml"}


def _table(df: pd.DataFrame) -> str:
    from .tables import cells, drop_empty_columns

    head, body, foot = cells(drop_empty_columns(df))
    rows = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in body)
    notes = "".join(f"<p class='note'>{html.escape(f)}</p>" for f in foot)
    return (
        "<table><thead><tr>"
        + "".join(f"<th>{html.escape(h)}</th>" for h in head)
        + "</tr></thead><tbody>"
        + rows
        + "</tbody></table>"
        + notes
    )


def _figure(name: str, fig) -> str:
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


def html_page(title: str, intro: list[str], tables: dict[str, pd.DataFrame], figures: dict) -> str:
    """A self-contained page: ``intro`` HTML fragments, titled tables, embedded figures.

    ``figures`` maps a name to a PNG/SVG path or to ``({format: path}, caption)``.
    """
    parts = [f"<h1>{html.escape(title)}</h1>", *intro]
    for name, df in tables.items():
        parts.append(f"<h2>{html.escape(name)}</h2>" + _table(df))
    if figures:
        parts.append("<h2>Figures</h2>")
    parts += [_figure(name, fig) for name, fig in figures.items()]
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"<style>{_CSS}</style></head><body>{''.join(parts)}</body></html>"
    )


def render_report(result, figure_files: dict, path: Path) -> None:
    """Write ``report.html`` for a :class:`~fuzzyflight.experiments.RunResult`: runs, metrics (with
    cell notes), the scenario's own tables, the gains every controller ran with, captioned figures."""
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
    intro.append("<h2>Runs</h2><table><tr><th>controller</th><th>status</th></tr>" + "".join(rows) + "</table>")
    tables = {
        "Metrics": result.metrics_table(),
        **result.tables,
        "Gains and parameters (as run; 'changed': set by the scenario or the gains file)": result.gains_table(),
    }
    path.write_text(html_page(f"fuzzyflight — {sc.name}", intro, tables, figure_files), encoding="utf-8")
