"""`fuzzyflight reproduce`: the plan of each seed (every registered experiment kept under --quick),
the paper tables with their differences, and one seed reproduced with --quick: its index and
report parse, every file they name exists, and the report opens on the paper's table or a figure."""

from __future__ import annotations

import json
import math
from html.parser import HTMLParser
from pathlib import Path

import pandas as pd
import pytest

from fuzzyflight.cli import main
from fuzzyflight.core import registry
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.reproduce import SEEDS, seed_plan, with_differences
from fuzzyflight.reproduce._reproduce import _previous_files, _shortened


class _Page(HTMLParser):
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


def _parse(path: Path) -> _Page:
    p = _Page()
    p.feed(path.read_text(encoding="utf-8"))
    p.close()
    return p


def test_every_registered_experiment_of_a_seed_is_in_its_plan_quick_or_not():
    for seed, s in SEEDS.items():
        own = [n for n in registry.experiments() if registry.experiment_hook(n).__module__.startswith(s.package)]
        for quick in (False, True):
            plan = seed_plan(seed, quick)
            names = [i.name for i in plan]
            assert names[: len(s.scenarios)] == list(s.scenarios)
            for n in own:
                if quick and n == "table3":  # tuning: the shipped tuned gains instead, said so
                    tuned = [i for i in plan if i.kind == "tuned"]
                    assert tuned and "not re-tuned" in tuned[0].note
                else:
                    assert n in names, (seed, quick, n)
    with pytest.raises(ConfigError, match="unknown seed 'seed003'; did you mean 'seed00.'"):
        seed_plan("seed003")


def test_differences_are_ours_minus_the_papers_where_both_are_numbers():
    t = pd.DataFrame({"metric": ["a", "b"], "aflc": [1.5, "x"], "aflc paper": [1.0, 2.0], "afflc": [3.0, 4.0]})
    d = with_differences(t)
    assert list(d.columns) == ["metric", "aflc", "aflc paper", "aflc Δ", "afflc"]
    assert d["aflc Δ"].tolist() == [0.5, ""]
    medians = pd.DataFrame({"afflc": ["0.0262 [0.025, 0.027]", "inf [inf, inf]"], "afflc paper": [0.023, "< 3"]})
    assert with_differences(medians)["afflc Δ"].tolist() == [pytest.approx(0.0262 - 0.023, rel=1e-12), ""]
    t4 = pd.DataFrame({"controller": ["smpc"], "axis": ["phi"], "rmse": [0.15], "paper": [0.0412]})
    assert with_differences(t4)["Δ"].iloc[0] == pytest.approx(0.15 - 0.0412, rel=1e-15)


def test_a_shortened_scenario_drops_what_lies_beyond_its_end():
    sc = _shortened("quadrotor-payload-onpath", 35.0)
    assert sc.spec.time.duration == 35.0
    assert all(e.t < 35.0 for e in sc.spec.events)  # the payload's removal at 40 s is left out
    assert sc.spec.events  # its pick-up at 30 s is kept
    for m in sc.spec.metrics:
        assert (m.t_start or 0.0) < 35.0 and (m.t_end is None or m.t_end <= 35.0)
    full = _shortened("quadrotor-payload-onpath", 1e6)
    assert full.spec.time.duration == 60.0


@pytest.mark.slow
def test_reproduce_quick_writes_every_table_and_figure_its_index_lists(tmp_path):
    out = tmp_path / "rep"
    assert main(["reproduce", "seed002", "--quick", "--out", str(out)]) == 0
    man = json.loads((out / "manifest.json").read_text())
    assert man["kind"] == "reproduce" and man["seeds"] == ["seed002"] and man["quick"] is True
    for f in man["files"]:
        assert (out / f).is_file(), f
    index = _parse(out / "index.html")
    assert index.links == ["seed002/report.html"]
    for link in index.links:
        assert (out / link).is_file()
    summary = man["summaries"][0]
    assert summary["items"] == len(seed_plan("seed002", quick=True))
    for t in summary["tables"]:  # every table as CSV, Markdown and LaTeX
        stem = (out / "seed002" / t).with_suffix("")
        assert all(stem.with_suffix(x).is_file() for x in (".csv", ".md", ".tex")), t
    figs = sorted((out / "seed002" / "figures").iterdir())
    assert len(figs) == 2 * summary["figures"]  # each figure as PNG and SVG
    assert {p.suffix for p in figs} == {".png", ".svg"}
    for p in figs:
        assert p.with_suffix(".svg" if p.suffix == ".png" else ".png").is_file()
    report = _parse(out / "seed002" / "report.html")
    assert report.images and all(src.startswith("data:image/") for src in report.images)  # self-contained
    assert len(report.images) == summary["figures"]
    # read top-down: the paper's table or the headline figures come first, the details last
    first = report.sequence[0]
    assert first in ("table", "h2:Headline figures"), report.sequence[:5]
    assert report.sequence.index("details") > report.sequence.index("figure")
    assert "h2:Not reproduced" in report.sequence
    text = (out / "seed002" / "report.html").read_text()
    assert "Quick mode" in text and "survive as sentences" in text  # what is not reproduced, said plainly
    # a second run into the same folder removes first the files this one lists, and only those
    (out / "notes.txt").write_text("mine")
    assert _previous_files(out) == man["files"] and "notes.txt" not in _previous_files(out)
    assert math.isfinite(man["wall_s"])
