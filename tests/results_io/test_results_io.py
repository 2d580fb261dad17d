"""Results folders read back (`ff.load_results`), compared (`fuzzyflight compare`), plotted
(`fuzzyflight plot`) and exported (`run --formats csv,mat`): each checked against the run in
memory that wrote the folder, or against the plain definition of what is written."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import scipy.io

import fuzzyflight as ff
from fuzzyflight.campaign import load_results as load_campaign
from fuzzyflight.cli import main
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.trajectory import mat_name
from fuzzyflight.experiments import run_scenario, write_results
from fuzzyflight.results_io import compare, load_run

SCENARIO = "oscillator-regulation"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two run folders of the same scenario, noise seeds 0 and 3, and the results in memory."""
    root = tmp_path_factory.mktemp("runs")
    out = {}
    for seed in (0, 3):
        res = run_scenario(SCENARIO, seed=seed, noise_seeds=0)
        out[seed] = (write_results(res, root / f"seed{seed}", figures=False), res)
    return out


def test_load_results_reads_back_what_run_wrote(runs):
    folder, res = runs[0]
    back = ff.load_results(folder)
    assert isinstance(back, ff.load_run(folder).__class__)
    assert back.scenario == SCENARIO and back.seed == 0 and back.controllers == list(res.trajectories)
    pd.testing.assert_frame_equal(
        back.metrics[["controller", "metric", "unit", "value"]],
        res.metrics[["controller", "metric", "unit", "value"]],
        check_dtype=False,
    )
    for name, tr in res.trajectories.items():
        got = back.trajectories[name]
        np.testing.assert_array_equal(got.t, tr.t)
        assert set(got.signals) == set(tr.signals)
        for k in tr.signals:
            np.testing.assert_array_equal(got.signals[k], tr.signals[k])
        assert got.units == tr.units
    rmse = res.metrics[res.metrics.metric == "rmse_q"].value.iloc[0]
    assert back.value("state-feedback", "rmse_q") == rmse
    assert back.metrics_wide().set_index("metric").loc["rmse_q", "state-feedback"] == rmse


def test_load_results_tells_folders_apart_by_their_manifest(runs, tmp_path):
    camp = tmp_path / "camp"
    (camp / "runs").mkdir(parents=True)
    (camp / "campaign.json").write_text("{}")
    pd.DataFrame({"run": [1, 0], "rmse": [0.2, 0.1]}).to_parquet(camp / "runs" / "part-0-2.parquet")
    got = ff.load_results(camp)
    pd.testing.assert_frame_equal(got, load_campaign(camp))
    assert list(got.run) == [0, 1] and list(got.rmse) == [0.1, 0.2]
    exp = tmp_path / "exp"
    exp.mkdir()
    pd.DataFrame({"gamma": [0.5, 1.0]}).to_csv(exp / "tradeoff.csv", index=False)
    (exp / "manifest.json").write_text(json.dumps({"experiment": "gamma-tradeoff", "files": ["tradeoff.csv"]}))
    e = ff.load_results(exp)
    assert e.experiment == "gamma-tradeoff" and list(e.tables["tradeoff"].gamma) == [0.5, 1.0]
    with pytest.raises(ConfigError, match="experiment 'gamma-tradeoff', not of `fuzzyflight run`"):
        load_run(exp)
    with pytest.raises(ConfigError, match="campaign results folder"):
        load_run(camp)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda p: None, "no such results folder"),
        (lambda p: p.write_text("x"), "is a file, not a results folder"),
        (lambda p: (p.mkdir(), (p / "notes.txt").write_text("x")), "no manifest.json"),
        (lambda p: (p.mkdir(), (p / "manifest.json").write_text("{")), "manifest.json is not JSON"),
        (lambda p: (p.mkdir(), (p / "manifest.json").write_text('{"files": []}')), "metrics.csv is missing"),
    ],
)
def test_a_folder_that_is_not_a_run_says_what_to_fix(tmp_path, make, message):
    p = tmp_path / "x"
    make(p)
    with pytest.raises(ConfigError, match=message):
        ff.load_results(p)


def test_compare_puts_the_metrics_side_by_side_with_their_differences(runs):
    (a, ra), (b, rb) = runs[0], runs[3]
    table = ff.compare_results([a, b])
    assert list(table.columns) == ["controller", "metric", "unit", "seed0", "seed3", "Δ seed3", "Δ% seed3"]
    for row in table.itertuples(index=False):
        va = ra.value(row.controller, row.metric)
        vb = rb.value(row.controller, row.metric)
        assert (row.seed0, row.seed3) == (va, vb)
        assert row._5 == pytest.approx(vb - va, rel=1e-12, abs=0)
        rel = row._6
        if va != 0:
            assert rel == pytest.approx(100 * (vb - va) / abs(va), rel=1e-12)
        else:
            assert math.isnan(rel)
    only = compare([a, b], metrics=["rmse_q"])
    assert list(only.metric) == ["rmse_q"]
    with pytest.raises(ConfigError, match="unknown metric 'rmse_qq'; did you mean 'rmse_q'"):
        compare([a, b], metrics=["rmse_qq"])
    with pytest.raises(ConfigError, match="two or more"):
        compare([a])


def test_compare_two_controllers_of_one_folder_each(runs, tmp_path):
    (a, _), (b, _) = runs[0], runs[3]
    other = tmp_path / "other"
    other.mkdir()
    for f in ("manifest.json", "trajectories.parquet"):
        (other / f).write_bytes((b / f).read_bytes())
    m = pd.read_csv(b / "metrics.csv")
    m["controller"] = "pd"
    m.to_csv(other / "metrics.csv", index=False)
    t = compare([a, other])
    assert set(t.controller) == {"state-feedback | pd"}
    assert np.isfinite(t["Δ other"]).any()


def test_compare_command_writes_table_and_figure(runs, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # one line per row: the headers are not wrapped
    (a, _), (b, _) = runs[0], runs[3]
    out = tmp_path / "cmp"
    assert main(["compare", str(a), str(b), "--out", str(out), "--formats", "png,svg"]) == 0
    printed = capsys.readouterr().out
    assert "Δ seed3" in printed and "rmse_q" in printed
    for f in ("compare.csv", "compare.md", "compare.tex", "figures/compare.png", "figures/compare.svg"):
        assert (out / f).is_file(), f
    csv = pd.read_csv(out / "compare.csv")
    pd.testing.assert_frame_equal(csv, compare([a, b]), check_dtype=False)
    assert sorted(json.loads((out / "manifest.json").read_text())["files"]) == sorted(
        ["compare.csv", "compare.md", "compare.tex", "figures/compare.png", "figures/compare.svg"]
    )
    assert main(["compare", str(a), str(out)]) == 2
    assert "comparison written by `fuzzyflight compare`" in capsys.readouterr().err


def test_plot_command_draws_any_signal_and_names_the_closest(runs, tmp_path, capsys):
    a, _ = runs[0]
    out = tmp_path / "q.svg"
    assert main(["plot", str(a), "q", "input.F", "--out", str(out)]) == 0
    svg = out.read_text()
    assert "q [m]" in svg and "F [N]" in svg and "state-feedback" in svg and "reference" in svg
    assert main(["plot", str(a), "qq"]) == 2
    assert "did you mean 'q'" in capsys.readouterr().err
    assert main(["plot", str(a), "F"]) == 2
    assert "ambiguous: use one of cmd.F, input.F" in capsys.readouterr().err
    assert main(["plot", str(a), "q", "--controllers", "afflc"]) == 2
    assert "unknown controller 'afflc'" in capsys.readouterr().err
    assert main(["plot", str(a), "q"]) == 0
    assert (a / "plots" / "q.png").is_file()


def test_run_formats_csv_and_mat_hold_the_parquet_trajectories(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", SCENARIO, "--out", str(out), "--no-figures", "--noise-seeds", "0", "--formats", "csv,mat"]) == 0
    back = load_run(out)
    listed = json.loads((out / "manifest.json").read_text())["files"]
    assert {"trajectories.csv", "signals.csv", "trajectories.mat"} <= set(listed)
    tr = back.trajectories["state-feedback"]
    csv = pd.read_csv(out / "trajectories.csv")
    assert list(csv.columns) == ["controller", "t", *tr.signals]
    for k, v in tr.signals.items():
        np.testing.assert_array_equal(csv[k].to_numpy(), v)  # 17 digits: float64 exactly
    units = pd.read_csv(out / "signals.csv").set_index("signal").unit
    assert units["t"] == "s" and all(units[k] == u for k, u in tr.units.items())
    mat = scipy.io.loadmat(out / "trajectories.mat", simplify_cells=True)
    var = mat_name("state-feedback")
    assert var == "state_feedback" and mat["variables"] == var and mat["runs"] == "state-feedback"
    s = mat[var]
    assert s["name"] == "state-feedback" and s["status"] == "completed" and s["units"]["t"] == "s"
    np.testing.assert_array_equal(s["t"], tr.t)
    for k, v in tr.signals.items():
        group, name = k.split(".", 1)
        np.testing.assert_array_equal(s[group][name], v)
        assert s["units"][group][name] == tr.units[k]
    assert mat["fuzzyflight"]["scenario"] == SCENARIO
    # a rerun without them removes them: they are files of the results, listed by the manifest
    assert main(["run", SCENARIO, "--out", str(out), "--no-figures", "--noise-seeds", "0"]) == 0
    assert not (out / "trajectories.mat").exists() and not (out / "trajectories.csv").exists()
    assert main(["run", SCENARIO, "--out", str(out), "--formats", "png,xls"]) == 2
    assert "unknown format(s) 'xls'" in capsys.readouterr().err


def test_mat_names_are_matlab_identifiers():
    assert mat_name("fl-nominal") == "fl_nominal"
    assert mat_name("2dof") == "x2dof"
    assert mat_name("a" * 80) == "a" * 63
