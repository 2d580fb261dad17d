"""Campaign statistics with ±∞ and NaN against hand computations; the report's figures say what
they leave out, and nothing warns."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pandas as pd
import pytest

from fuzzyflight.campaign import Store, cvar, describe, quantile, summary, write_report

INF = math.inf


@pytest.fixture(autouse=True)
def _warnings_are_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


def test_settling_times_with_infinities_by_hand():
    """The case of the issue: smc's settling times 0, 0, ∞, ∞, ∞ (three runs never settled).

    Sorted x = (0, 0, ∞, ∞, ∞), n = 5. p5: h = 4·0.05 = 0.2 between x1 = x2 = 0 → 0. p50: h = 2,
    weight 0 → x3 = ∞. p95: h = 3.8 between x4 = x5 = ∞ → ∞. CVaR95: k = ⌈4.75⌉ = 5, the
    weight (5 − 4.75)/(0.05·5) = 1 is all on x5 = ∞ → ∞ (it was 0.0). Mean ∞, std ∞ (the values
    differ), min 0, max ∞."""
    d = describe(np.array([0.0, 0.0, INF, INF, INF]), 0.95)
    assert d == dict(n=5, infinite=3, mean=INF, std=INF, min=0.0, p5=0.0, p50=INF, p95=INF, max=INF, cvar95=INF)


def test_quantile_and_cvar_by_hand_with_one_infinity():
    x = np.array([4.0, 1.0, INF, 2.0, 3.0])  # sorted 1, 2, 3, 4, ∞
    assert quantile(x, 0.5) == 3.0  # h = 2: x3
    assert quantile(x, 0.7) == pytest.approx(3.8)  # h = 2.8: 3 + 0.8 (4 − 3)
    assert quantile(x, 0.75) == 4.0  # h = 3, weight 0: x4, not 0·∞
    assert quantile(x, 0.8) == INF  # h = 3.2: 0.8·4 + 0.2·∞
    # level 0.6: k = 3, weight (3 − 3)/(0.4·5) = 0 on x3, 0.5 on x4 and x5: (4 + ∞)/2
    assert cvar(x, 0.6) == INF
    assert cvar(np.array([1.0, 2.0, 3.0, 4.0, INF]), 0.2) == INF
    # without the ∞ the same rule: level 0.5 of 1, 2, 3, 4 → k = 2, weight 0 on x2, (3 + 4)/2
    assert cvar(np.array([1.0, 2.0, 3.0, 4.0]), 0.5) == pytest.approx(3.5)
    # an ∞ below the tail does not reach it: only a −∞ there, far from the worst share
    assert cvar(np.array([-INF, 1.0, 2.0, 3.0]), 0.5) == pytest.approx(2.5)


def test_cvar_level_outside_0_1_is_refused():
    from fuzzyflight.core.errors import ConfigError

    for level in (0.0, 1.0, 1.5):
        with pytest.raises(ConfigError, match=r"the CVaR level must lie in \(0, 1\)"):
            cvar(np.array([1.0, 2.0]), level)


def test_both_infinities_and_nan():
    d = describe(np.array([-INF, 1.0, INF, np.nan]))
    # NaN left out (n = 3); the mean of −∞ and ∞ is not defined; min/max/median are order statistics
    assert d["n"] == 3 and d["infinite"] == 2 and math.isnan(d["mean"]) and d["std"] == INF
    assert d["min"] == -INF and d["max"] == INF and d["p50"] == 1.0
    assert d["p5"] == -INF and d["p95"] == INF  # h = 0.1: 0.9·(−∞) + 0.1·1; h = 1.9: 0.1·1 + 0.9·∞
    e = describe(np.array([INF, INF]))
    assert e["mean"] == INF and e["std"] == 0.0 and e["p50"] == INF and e["cvar95"] == INF
    empty = describe(np.array([np.nan, np.nan]))
    assert empty["n"] == 0 and all(math.isnan(empty[k]) for k in ("mean", "std", "min", "p50", "max", "cvar95"))
    one = describe(np.array([2.0]))
    assert one["mean"] == 2.0 and math.isnan(one["std"]) and one["p95"] == 2.0 and one["cvar95"] == 2.0


def test_finite_values_agree_with_numpy():
    x = np.random.default_rng(4).standard_normal(57)
    for p in (0.0, 0.05, 0.31, 0.5, 0.95, 1.0):
        assert quantile(x, p) == pytest.approx(np.percentile(x, 100 * p), rel=1e-14, abs=1e-15)
    d = describe(x)
    assert d["mean"] == pytest.approx(np.mean(x), rel=1e-14) and d["std"] == pytest.approx(np.std(x, ddof=1), rel=1e-14)


def test_summary_counts_failed_undefined_infinite():
    df = pd.DataFrame(
        {
            "scenario": "s",
            "controller": ["smc"] * 6 + ["afflc"] * 3,
            "status": ["completed"] * 5 + ["out_of_bounds"] + ["completed"] * 3,
            "metric.settling_time_payload_z": [0.0, 0.0, INF, INF, INF, np.nan, 1.0, np.nan, 3.0],
        }
    )
    s = summary(df).set_index("controller")
    smc, afflc = s.loc["smc"], s.loc["afflc"]
    assert (smc["runs"], smc["failed"], smc["undefined"], smc["n"], smc["infinite"]) == (6, 1, 0, 5, 3)
    assert smc["p50"] == INF and smc["p95"] == INF and smc["cvar95"] == INF and smc["p5"] == 0.0
    assert (afflc["failed"], afflc["undefined"], afflc["n"]) == (0, 1, 2)
    assert afflc["mean"] == 2.0 and afflc["cvar95"] == 3.0


def _store(root, rows: pd.DataFrame, grid=()) -> Store:
    """A results folder holding ``rows`` (what `campaign run` would have stored)."""
    root.mkdir()
    (root / "runs").mkdir()
    meta = dict(
        name="inf",
        n_runs=len(rows),
        digest="0" * 64,
        grid=list(grid),
        spec=dict(description="", seed=0, sampler="random", runs=1, report={}),
    )
    (root / "campaign.json").write_text(json.dumps(meta))
    rows = rows.assign(run=np.arange(len(rows)))
    rows.attrs["units"] = {"settling_time_z": "s", "control_energy": "J"}
    Store(root).write(rows)
    return Store(root)


def test_report_figures_name_what_they_leave_out(tmp_path):
    """smc has no finite settling time: its box is empty and the figure and the page say why;
    a controller whose every run failed is named too; summary.csv holds inf, not blanks."""
    rows = pd.DataFrame(
        {
            "scenario": "s",
            "controller": ["smc"] * 5 + ["afflc"] * 3 + ["flc"] * 2,
            "status": ["completed"] * 8 + ["non_finite"] * 2,
            "metric.settling_time_z": [0.0, 0.0, INF, INF, INF, 1.0, 2.0, 3.0, np.nan, np.nan],
            "metric.control_energy": [1.0, 2.0, 3.0, 4.0, 5.0, 1.0, 2.0, 3.0, np.nan, np.nan],
        }
    )
    store = _store(tmp_path / "c", rows)
    page = write_report(store.root).read_text()
    summ = pd.read_csv(store.root / "report" / "summary.csv")
    smc = summ[(summ.controller == "smc") & (summ.metric == "settling_time_z")].iloc[0]
    assert smc["p50"] == INF and smc["p95"] == INF and smc["cvar95"] == INF and smc["infinite"] == 3
    note = "not shown: smc: 3 infinite (±∞) of 5 runs; flc: 2 failed of 2 runs"
    assert f"s: settling_time_z per controller (completed runs, finite values); {note}" in page
    assert (
        "s: control_energy per controller (completed runs, finite values); not shown: flc: 2 failed of 2 runs" in page
    )
    assert (store.root / "report" / "figures" / "box-s-settling_time_z.png").is_file()


def test_report_says_which_box_plot_it_could_not_draw(tmp_path):
    rows = pd.DataFrame(
        {
            "scenario": "s",
            "controller": ["smc"] * 2,
            "status": "completed",
            "metric.settling_time_z": [INF, INF],
            "metric.control_energy": [1.0, 2.0],
        }
    )
    store = _store(tmp_path / "c", rows)
    page = write_report(store.root).read_text()
    assert (
        "s: no box plot of settling_time_z, no completed run has a finite value "
        "(not shown: smc: 2 infinite (±∞) of 2 runs)"
    ) in page
    assert not (store.root / "report" / "figures" / "box-s-settling_time_z.png").exists()


def test_heatmap_leaves_non_finite_cells_blank_and_says_so(tmp_path):
    kp, kd = [1.0, 1.0, 2.0, 2.0], [1.0, 2.0, 1.0, 2.0]
    rows = pd.DataFrame(
        {
            "scenario": "s",
            "controller": "smc",
            "status": "completed",
            "param.kp": kp,
            "param.kd": kd,
            "metric.settling_time_z": [1.0, INF, 2.0, 3.0],
            "metric.control_energy": [1.0, 2.0, 3.0, 4.0],
        }
    )
    store = _store(tmp_path / "c", rows, grid=("kp", "kd"))
    page = write_report(store.root).read_text()
    assert (
        "s: mean settling_time_z over the kp × kd grid; not shown: smc: 1 infinite (±∞) of 4 runs; "
        "blank cells: no value, or a mean that is not finite"
    ) in page
    assert (store.root / "report" / "figures" / "heatmap-s.png").is_file()
