"""Report statistics against hand computations; the report page and the CLI commands."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from fuzzyflight.campaign import cvar, load_results, summary


def test_cvar_by_hand():
    x = np.arange(1.0, 11.0)  # 1..10
    # worst 20 % of ten runs: 9 and 10
    assert cvar(x, 0.8) == pytest.approx(9.5)
    # worst 25 %: 10, 9 and half of 8 -> (10 + 9 + 4) / 2.5
    assert cvar(x, 0.75) == pytest.approx(9.2)
    assert cvar(np.array([3.0, np.nan, 1.0]), 0.5) == pytest.approx(3.0)
    assert math.isnan(cvar(np.array([]), 0.9))
    rng = np.random.default_rng(0)
    y = rng.standard_normal(200_000)  # standard normal: CVaR_0.95 = φ(1.645) / 0.05 = 2.0627
    assert cvar(y, 0.95) == pytest.approx(2.0627, abs=0.02)


def test_summary_per_controller_counts_failures():
    df = pd.DataFrame(
        {
            "scenario": "s",
            "controller": ["a"] * 5 + ["b"] * 3,
            "status": ["completed"] * 4 + ["non_finite"] + ["completed"] * 3,
            "metric.e": [1.0, 2.0, 3.0, 4.0, np.nan, 5.0, 5.0, 8.0],
        }
    )
    s = summary(df, level=0.5).set_index("controller")
    assert s.loc["a", "runs"] == 5 and s.loc["a", "failed"] == 1 and s.loc["b", "failed"] == 0
    assert s.loc["a", "mean"] == pytest.approx(2.5) and s.loc["a", "std"] == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    assert s.loc["a", "p50"] == pytest.approx(2.5) and s.loc["a", "max"] == 4.0
    assert s.loc["a", "cvar50"] == pytest.approx(3.5) and s.loc["b", "cvar50"] == pytest.approx((8 + 0.5 * 5) / 1.5)


def test_report_page_and_cli(tmp_path, monkeypatch):
    """`fuzzyflight campaign run` + `report` on a 2-parameter grid (two controllers): summary equals
    the store's numbers, one box plot per metric, the scatter and the heatmap are embedded."""
    from fuzzyflight.cli import main

    from .conftest import SCENARIO

    monkeypatch.setenv("FUZZYFLIGHT_JAX_CACHE", "0")
    spec = tmp_path / "grid.toml"
    spec.write_text(f'''name = "grid"
scenarios = ["{SCENARIO}"]
controllers = ["pd"]
runs = 2
seed = 3
chunk_size = 4
[params."controller.pd.kp"]
dist = "grid"
values = [10.0, 20.0]
[params."controller.pd.kd"]
dist = "grid"
low = 4.0
high = 8.0
n = 2
[params."plant.k"]
dist = "uniform"
rel = 0.2
[report]
cvar_level = 0.9
''')
    out = tmp_path / "out"
    assert main(["campaign", "run", str(spec), "--out", str(out), "--quiet"]) == 0
    assert main(["campaign", "report", str(out)]) == 0
    df = load_results(out)
    assert len(df) == 8
    summ = pd.read_csv(out / "report" / "summary.csv")
    row = summ[summ.metric == "rmse_q"].iloc[0]
    v = df["metric.rmse_q"].to_numpy()
    assert row["mean"] == pytest.approx(v.mean()) and row["p95"] == pytest.approx(np.percentile(v, 95))
    assert row["cvar90"] == pytest.approx(cvar(v, 0.9)) and row["unit"] == "m"
    figs = sorted(p.name for p in (out / "report" / "figures").glob("*.png"))
    assert figs == sorted(
        [
            "box-osc-short-rmse_q.png",
            "box-osc-short-control_energy_F.png",
            "box-osc-short-overshoot_q.png",
            "scatter-osc-short.png",
            "heatmap-osc-short.png",
        ]
    )
    page = (out / "report" / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 5 and "cvar90" in page and "<script" not in page
    assert main(["campaign", "run", str(spec), "--out", str(out), "--quiet"]) == 0  # resumed: nothing to do
    assert len(load_results(out)) == 8
