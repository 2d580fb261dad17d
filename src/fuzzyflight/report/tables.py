"""Tables of a results folder as CSV, Markdown and LaTeX (booktabs), with cell notes.

A table is a :class:`pandas.DataFrame`; notes for some of its cells live in
``df.attrs["notes"]``: a list of ``(row, column, text)`` (``row`` a position, ``column`` a
name). Rendered tables mark such a cell with a letter (a, b, ...) and list the notes below.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd


def fmt(v) -> str:
    """A cell as text: numbers with 4 significant digits (never cut), ``inf`` as ∞, blanks empty."""
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(fmt(x) for x in np.asarray(v, dtype=object).ravel()) + "]"
    if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool):
        v = float(v) if isinstance(v, (float, np.floating)) else v
        if isinstance(v, float) and math.isnan(v):
            return ""
        if isinstance(v, float) and math.isinf(v):
            return "∞" if v > 0 else "−∞"
        return f"{v:.4g}"
    return "" if v is None else str(v)


def notes(df: pd.DataFrame) -> list[tuple[int, str, str]]:
    return list(df.attrs.get("notes", []))


def cells(df: pd.DataFrame) -> tuple[list[str], list[list[str]], list[str]]:
    """Header, body rows (text, with note marks) and the note lines of ``df``."""
    marks: dict[tuple[int, str], str] = {}
    texts: dict[str, str] = {}
    for row, col, text in notes(df):
        if text not in texts:
            texts[text] = chr(ord("a") + len(texts))
        marks[(row, col)] = texts[text]
    body = []
    for i, (_, r) in enumerate(df.iterrows()):
        body.append([fmt(v) + (f" ({marks[(i, c)]})" if (i, c) in marks else "") for c, v in zip(df.columns, r.values)])
    return [str(c) for c in df.columns], body, [f"({m}) {t}" for t, m in texts.items()]


def drop_empty_columns(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` without columns whose every cell is blank (NaN, None or "")."""
    keep = [c for c in df.columns if not all(fmt(v) == "" for v in df[c])]
    out = df[keep]
    out.attrs = dict(df.attrs)
    return out


def to_markdown(df: pd.DataFrame, title: str | None = None) -> str:
    """A GitHub-flavoured Markdown table (numbers right-aligned), notes below."""
    head, body, foot = cells(df)
    num = [all(_numeric(r[j]) for r in body if r[j]) for j in range(len(head))]
    lines = [f"**{title}**", ""] if title else []
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "|".join("---:" if n else ":---" for n in num) + "|")
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in body]
    if foot:
        lines += [""] + foot
    return "\n".join(lines) + "\n"


def _numeric(text: str) -> bool:
    return bool(re.fullmatch(r"[−+-]?(\d[\d.]*(e[+-]?\d+)?|∞)( \([a-z]\))?", text))


_TEX = {
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "\\": r"\textbackslash{}",
    "∞": r"$\infty$",
    "−": "$-$",
    "γ": r"$\gamma$",
    "Ω": r"$\Omega$",
    "·": r"$\cdot$",
    "²": r"$^2$",
    "m̂": r"$\hat m$",
    "φ": r"$\phi$",
    "θ": r"$\theta$",
    "ψ": r"$\psi$",
    "≤": r"$\le$",
    "≥": r"$\ge$",
}


def tex_escape(text: str) -> str:
    out = text.replace("m̂", "\x00")
    out = "".join(_TEX.get(ch, ch) for ch in out)
    return out.replace("\x00", _TEX["m̂"])


def to_latex(df: pd.DataFrame, caption: str | None = None, label: str | None = None) -> str:
    """A LaTeX ``table`` with ``booktabs`` rules (``\\usepackage{booktabs}``), notes below."""
    head, body, foot = cells(df)
    num = [all(_numeric(r[j]) for r in body if r[j]) for j in range(len(head))]
    spec = "".join("r" if n else "l" for n in num)
    lines = [r"\begin{table}[htbp]", r"\centering"]
    if caption:
        lines.append(rf"\caption{{{tex_escape(caption)}}}")
    if label:
        lines.append(rf"\label{{{label}}}")
    lines += [
        rf"\begin{{tabular}}{{{spec}}}",
        r"\toprule",
        " & ".join(tex_escape(h) for h in head) + r" \\",
        r"\midrule",
    ]
    lines += [" & ".join(tex_escape(c) for c in r) + r" \\" for r in body]
    lines += [r"\bottomrule", r"\end{tabular}"]
    if foot:
        lines.append(r"\par\smallskip{\footnotesize " + r" \\ ".join(tex_escape(f) for f in foot) + "}")
    lines.append(r"\end{table}")
    return "\n".join(lines) + "\n"


def slug(title: str) -> str:
    """A file name for a table title."""
    return re.sub(r"[^a-z0-9]+", "_", title.lower()).strip("_")


def write_table(df: pd.DataFrame, title: str, folder, name: str | None = None) -> list:
    """Write ``df`` as ``NAME.csv``, ``NAME.md`` and ``NAME.tex`` in ``folder``; returns the paths."""
    from pathlib import Path

    folder = Path(folder)
    name = name or slug(title)
    paths = [folder / f"{name}.{ext}" for ext in ("csv", "md", "tex")]
    df.to_csv(paths[0], index=False)
    paths[1].write_text(to_markdown(df, title), encoding="utf-8")
    paths[2].write_text(to_latex(df, title, f"tab:{name}"), encoding="utf-8")
    return paths


# -- terminal ---------------------------------------------------------------------------------
def _column_groups(columns: list[str], keys: int) -> list[list[int]]:
    """Value columns in groups that stay together ("flc" with "flc paper")."""
    groups: list[list[int]] = []
    for j, c in enumerate(columns[keys:], start=keys):
        if groups and c.startswith(columns[groups[-1][0]] + " "):
            groups[-1].append(j)
        else:
            groups.append([j])
    return groups


def print_table(con, df, title: str, keys: int = 2) -> None:
    """Print ``df`` on a rich console so that it fits the console's width (80 columns by
    default): when too wide, its value columns are split over several stacked tables, each
    repeating the first ``keys`` columns; cells are never cut (numbers as :func:`fmt` writes them)."""
    from rich.table import Table

    head, body, foot = cells(df)
    width = [max([len(head[j])] + [len(r[j]) for r in body]) + 3 for j in range(len(head))]
    room = max(40, (con.width or 80) - 1 - sum(width[:keys]))
    parts: list[list[int]] = [[]]
    for g in _column_groups(head, keys):
        need = sum(width[j] for j in g)
        if parts[-1] and sum(width[j] for j in parts[-1]) + need > room:
            parts.append([])
        parts[-1] += g
    for k, part in enumerate(parts):
        cols = list(range(keys)) + part
        t = Table(title=title + (f" ({k + 1}/{len(parts)})" if len(parts) > 1 else ""), title_justify="left")
        for j in cols:
            numeric = j >= keys
            t.add_column(head[j], justify="right" if numeric else "left", no_wrap=True, min_width=width[j] - 3)
        for r in body:
            t.add_row(*[r[j] for j in cols])
        con.print(t)
    for f in foot:
        con.print(f, markup=False, highlight=False)
