"""Every kind of report, rendered by a headless Chromium at 1280 × 900: the first screen holds
the main table or figure (at least 200 px of it, or all of it), and nothing is wider than the
window. The kinds: a run's ``report.html`` (a figure first: the scenario has no table), an
experiment's (a table first), and ``reproduce all --quick``'s index, each seed's report and the
report of every item it ran (seed 002's report opens on its headline figures: its paper lost its
tables). The same ``reproduce all --quick`` folder is checked seed by seed
(``_reproduced.check_reproduced``: every table and figure its index lists, written and linked):
the end-to-end test of ``reproduce`` for every seed, run once in CI for both purposes.

These need a browser, which pip cannot install: they carry the ``browser`` mark, the default
selection leaves them out (``pyproject.toml``), and ``.ci/run`` installs Debian's ``chromium``
and runs them (``pytest -m browser``). ``FUZZYFLIGHT_BROWSER`` names another Chromium-family
executable.
"""

from __future__ import annotations

import html
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from _reproduced import check_reproduced
from fuzzyflight.cli import main
from fuzzyflight.reproduce import SEEDS

pytestmark = pytest.mark.browser

WIDTH, HEIGHT = 1280, 900
#: The smallest part of the main element the first screen must show [CSS px].
VISIBLE = 200

#: Run after the page has loaded: where the first table or figure lies, and the page's width.
_PROBE = """<script>addEventListener('load', () => {
  const el = document.querySelector('table, figure');
  const r = el ? el.getBoundingClientRect() : null;
  document.body.setAttribute('data-probe', JSON.stringify({
    tag: el ? el.tagName.toLowerCase() : null, top: r ? r.top : null, height: r ? r.height : null,
    screen: window.innerHeight, width: window.innerWidth,
    scroll_width: document.documentElement.scrollWidth}));
});</script>"""


def _browser() -> str:
    for name in (os.environ.get("FUZZYFLIGHT_BROWSER"), "chromium", "chromium-browser", "google-chrome"):
        if name and shutil.which(name):
            return shutil.which(name)
    pytest.fail(
        "no headless browser: install Chromium (Debian: apt-get install chromium; .ci/run does) "
        "or set FUZZYFLIGHT_BROWSER to a Chromium-family executable"
    )


def first_screen(page: Path, tmp_path: Path) -> dict:
    """Render ``page`` headless and return what :data:`_PROBE` measured."""
    probe = tmp_path / f"probe-{abs(hash(page))}.html"
    text = page.read_text(encoding="utf-8")
    assert "</body>" in text, page
    probe.write_text(text.replace("</body>", _PROBE + "</body>"), encoding="utf-8")
    cmd = [_browser(), "--headless", "--no-sandbox", "--disable-gpu", f"--window-size={WIDTH},{HEIGHT}"]
    cmd += ["--virtual-time-budget=5000", "--dump-dom", probe.as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True).stdout
    found = re.search(r'data-probe="([^"]*)"', dom)
    assert found, f"the browser rendered no probe for {page}:\n{dom[:500]}"
    return json.loads(html.unescape(found.group(1)))


def assert_opens_on_main_content(page: Path, tmp_path: Path, first: str | None = None) -> dict:
    m = first_screen(page, tmp_path)
    assert m["tag"] in ("table", "figure"), (page, m)
    if first is not None:
        assert m["tag"] == first, (page, m)
    shown = min(m["height"], VISIBLE)
    assert m["top"] + shown <= m["screen"], f"{page}: the main {m['tag']} starts at {m['top']:.0f} px of {m['screen']}"
    assert m["scroll_width"] <= m["width"], f"{page}: {m['scroll_width']} px wide in a {m['width']} px window"
    return m


def test_a_run_report_opens_on_its_first_figure(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "oscillator-regulation", "--out", str(out)]) == 0
    assert_opens_on_main_content(out / "report.html", tmp_path, first="figure")


def test_an_experiment_report_opens_on_its_table(tmp_path):
    out = tmp_path / "exp"
    sets = ["seeds=1", "gammas=[1.0]", "duration=3.0", "t_on=1.0", "t_off=2.0", "std_window=[0.2, 0.8]"]
    argv = ["experiment", "run", "gamma-tradeoff", "--out", str(out)]
    assert main([*argv, *[a for s in sets for a in ("--set", s)]]) == 0
    assert_opens_on_main_content(out / "report.html", tmp_path, first="table")


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    """The folder of ``fuzzyflight reproduce all --quick``."""
    out = tmp_path_factory.mktemp("reproduce") / "rep"
    assert main(["reproduce", "all", "--quick", "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("seed", list(SEEDS))
def test_reproduce_all_quick_writes_every_table_and_figure_each_seed_lists(reproduced, seed):
    check_reproduced(reproduced, seed)


@pytest.mark.parametrize("seed", list(SEEDS))
def test_reproduce_seed_report_and_its_items_reports_open_on_their_main_content(reproduced, seed, tmp_path):
    pages = [reproduced / seed / "report.html", *sorted(reproduced.glob(f"{seed}/*/report.html"))]
    (summary,) = [s for s in json.loads((reproduced / "manifest.json").read_text())["summaries"] if s["seed"] == seed]
    assert len(pages) == 1 + summary["items"]  # every scenario and experiment has its own report
    for page in pages:
        assert_opens_on_main_content(page, tmp_path)


def test_reproduce_index_opens_on_its_table_and_seed_002_on_its_figures(reproduced, tmp_path):
    assert_opens_on_main_content(reproduced / "index.html", tmp_path)
    # seed 002's paper lost its tables (its results survive as sentences): its report opens on the
    # headline figures, above the list of what is not reproduced and the folded details
    assert first_screen(reproduced / "seed002" / "report.html", tmp_path)["tag"] == "figure"
