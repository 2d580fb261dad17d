"""The checks every seed of a ``fuzzyflight reproduce … --quick`` folder must pass (every seed's,
in the browser tests of ``reproduce all --quick``): the index
and the seed's report parse, every file the manifest, the index and the report name exists, every
table is written as CSV, Markdown and LaTeX and every figure as PNG and SVG, and the report reads
top-down (the paper's table or the headline figures first, the details folded last, what is not
reproduced said plainly)."""

from __future__ import annotations

import html
import json
import math
from html.parser import HTMLParser
from pathlib import Path

from fuzzyflight.reproduce import SEEDS, seed_plan


class Page(HTMLParser):
    """Links, image sources and the sequence of headings and figures of a page."""

    def __init__(self):
        super().__init__()
        self.links, self.images, self.sequence = [], [], []
        self._tag = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "a" and a.get("href"):
            self.links.append(a["href"])
        if tag == "img":
            self.images.append(a.get("src", ""))
        if tag in ("figure", "table", "details"):
            self.sequence.append(tag)
        self._tag = tag

    def handle_data(self, data):
        if self._tag == "h2" and data.strip():
            self.sequence.append(f"h2:{data.strip()}")
        self._tag = None


def parse(path: Path) -> Page:
    p = Page()
    p.feed(path.read_text(encoding="utf-8"))
    p.close()
    return p


def check_reproduced(out: Path, seed: str) -> dict:
    """Assert that ``out`` holds a complete quick reproduction of ``seed``; returns the manifest."""
    man = json.loads((out / "manifest.json").read_text())
    assert man["kind"] == "reproduce" and seed in man["seeds"] and man["quick"] is True
    for f in man["files"]:
        assert (out / f).is_file(), f
    assert math.isfinite(man["wall_s"])
    index = parse(out / "index.html")
    assert index.links == [f"{s}/report.html" for s in man["seeds"]]
    for link in index.links:
        assert (out / link).is_file()
    (summary,) = [s for s in man["summaries"] if s["seed"] == seed]
    assert summary["items"] == len(seed_plan(seed, quick=True))
    assert summary["tables"] and summary["figures"] > 0
    for t in summary["tables"]:  # every table as CSV, Markdown and LaTeX
        stem = (out / seed / t).with_suffix("")
        assert all(stem.with_suffix(x).is_file() for x in (".csv", ".md", ".tex")), t
    figs = sorted((out / seed / "figures").iterdir())
    assert len(figs) == 2 * summary["figures"]  # each figure as PNG and SVG
    assert {p.suffix for p in figs} == {".png", ".svg"}
    for p in figs:
        assert p.with_suffix(".svg" if p.suffix == ".png" else ".png").is_file()
        assert p.stat().st_size > 2_000, p.name
    report = parse(out / seed / "report.html")
    assert report.images and all(src.startswith("data:image/") for src in report.images)  # self-contained
    assert len(report.images) == summary["figures"]
    # read top-down: the paper's table or the headline figures come first, the details last
    content = [x for x in report.sequence if not x.startswith("h2:")]
    assert content[0] in ("table", "figure"), report.sequence[:5]
    if summary["paper_tables"]:
        assert report.sequence[0].startswith("h2:") and report.sequence[1] == "table", report.sequence[:5]
    else:
        assert report.sequence[0] == "h2:Headline figures", report.sequence[:5]
    assert report.sequence.index("details") > report.sequence.index("figure")
    assert "h2:Not reproduced" in report.sequence
    text = (out / seed / "report.html").read_text()
    assert "Quick mode" in text
    # a failed run is listed before any result (seed 002: the loop without the auxiliary systems departs)
    if summary["failed"]:
        assert text[text.index("FAILED runs") :].split("</ul>")[0].count("<li>") == summary["failed"]
    else:
        assert "FAILED runs" not in text
    for sentence in SEEDS[seed].not_reproduced:  # what is not reproduced, said plainly
        assert html.escape(sentence) in text, sentence
    return man
