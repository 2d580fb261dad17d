"""A run's report.html reads top-down: the scenario's own (paper) tables and the first figures come
before the long metrics table, and the runs and gains are folded at the end."""

from __future__ import annotations

import pytest

from fuzzyflight.experiments import run_scenario, write_results


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    res = run_scenario("oscillator-regulation", noise_seeds=2)
    out = write_results(res, tmp_path_factory.mktemp("r") / "run", dpi=40)
    html = (out / "report.html").read_text()
    return html[html.index("<body>") :], res


def test_the_first_figure_comes_before_the_metrics_and_the_gains_are_folded(page):
    body, res = page
    assert not res.tables  # this scenario has no table of its own: a figure heads the report
    assert body.index("<figure") < body.index("<h2>Metrics</h2>") < body.index("<details>")
    assert body.index("<details>") < body.index("Gains and parameters")
    assert body.count("<figure") == body.count("<figcaption>") >= 3


def test_the_vehicles_own_table_comes_first(tmp_path, monkeypatch):
    import pandas as pd

    from fuzzyflight.report import render_report

    res = run_scenario("oscillator-regulation", noise_seeds=0)
    res.tables["Table 9 (ours vs paper)"] = pd.DataFrame({"metric": ["x"], "ours": [1.0], "paper": [2.0]})
    render_report(res, {}, tmp_path / "r.html")
    body = (tmp_path / "r.html").read_text()
    assert body.index("Table 9 (ours vs paper)") < body.index("<h2>Metrics</h2>")
