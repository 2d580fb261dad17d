"""Self-contained HTML report (figures embedded as base64 PNG; opens offline)."""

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
.bad{color:#b00;font-weight:600}.ok{color:#080}figure{margin:1em 0}figcaption{font-size:.85em;color:#555}
img{max-width:100%}code{background:#f4f4f4;padding:0 .2em}
"""


def _table(df: pd.DataFrame) -> str:
    return df.to_html(index=False, border=0, float_format=lambda v: f"{v:.6g}", na_rep="—")


def html_page(title: str, intro: list[str], tables: dict[str, pd.DataFrame], figures: dict[str, Path]) -> str:
    """A self-contained page: ``intro`` HTML fragments, titled tables, embedded PNG figures."""
    parts = [f"<h1>{html.escape(title)}</h1>", *intro]
    for name, df in tables.items():
        parts.append(f"<h2>{html.escape(name)}</h2>" + _table(df))
    if figures:
        parts.append("<h2>Figures</h2>")
    for name, file in figures.items():
        data = base64.b64encode(Path(file).read_bytes()).decode()
        parts.append(f"<figure><img alt='{html.escape(name)}' src='data:image/png;base64,{data}'>"
                     f"<figcaption>{html.escape(name)}</figcaption></figure>")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{_CSS}</style></head><body>{''.join(parts)}</body></html>")


def render_report(result, figure_files: dict[str, Path], path: Path) -> None:
    """Write ``report.html`` for a :class:`~fuzzyflight.experiments.RunResult`."""
    sc = result.scenario
    intro = [f"<p>{html.escape(sc.spec.description)}</p>",
             f"<p>Seed <code>{result.seed}</code> · scenario hash <code>{sc.digest()[:16]}</code> · "
             f"plant <code>{html.escape(sc.spec.plant.name)}</code></p>"]
    rows = []
    for name, tr in result.trajectories.items():
        cls = "ok" if tr.completed else "bad"
        tf = "" if tr.completed else f" at t = {tr.t_fail:.3f} s"
        rows.append(f"<tr><td>{html.escape(name)}</td><td class='{cls}'>{tr.status.name}{tf}</td></tr>")
    intro.append("<h2>Runs</h2><table><tr><th>controller</th><th>status</th></tr>" + "".join(rows) + "</table>")
    tables = {"Metrics": result.metrics_wide(), **result.tables}
    path.write_text(html_page(f"fuzzyflight — {sc.name}", intro, tables, figure_files), encoding="utf-8")
