"""``fuzzyflight experiment list / run``: registered experiments write a results folder (report.html,
figures, tables as CSV/Markdown/LaTeX, raw data, manifest); bad input exits 2 before simulating.
Exercised on seed 000's ``gamma-tradeoff`` in a short configuration (2 γ × 2 seeds, 4 s)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from fuzzyflight.cli import main

SHORT = [
    "--seeds",
    "2",
    "--set",
    "gammas=[1.0, 2.0]",
    "--set",
    "duration=4",
    "--set",
    "t_on=1.5",
    "--set",
    "t_off=3.5",
    "--set",
    "std_window=[0.5, 1.5]",
]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("exp") / "tradeoff"
    assert main(["experiment", "run", "gamma-tradeoff", "--out", str(out), *SHORT]) == 0
    return out


def test_list_names_the_experiment_and_its_options(capsys):
    assert main(["experiment", "list"]) == 0
    out = capsys.readouterr().out
    assert "gamma-tradeoff" in out and "gammas=" in out and "seeds=8" in out


def test_results_folder_holds_report_figures_and_tables(folder):
    files = set(json.loads((folder / "manifest.json").read_text())["files"])
    for t in ("trade_off_curve", "at_equal_payload_window_rms"):
        assert {f"{t}.csv", f"{t}.md", f"{t}.tex"} <= files
    assert {"report.html", "runs.csv", "figures/gamma_tradeoff.png", "manifest.json"} <= files
    assert all((folder / f).is_file() for f in files)
    html = (folder / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 1 and "Trade-off curve" in html and "γ(Z)" in html
    assert "\\begin{tabular}" in (folder / "trade_off_curve.tex").read_text()
    man = json.loads((folder / "manifest.json").read_text())
    assert man["experiment"] == "gamma-tradeoff" and man["options"]["seeds"] == 2
    assert man["options"]["gammas"] == [1.0, 2.0] and man["options"]["t_off"] == 3.5


def test_tables_are_the_seed_statistics_of_the_raw_runs(folder):
    runs = pd.read_csv(folder / "runs.csv")
    assert len(runs) == 2 * 2 + 2 and (runs.status == 0).all() and set(runs.seed) == {0, 1}
    curve = pd.read_csv(folder / "trade_off_curve.csv")
    for g, want in runs[runs.controller == "aflc"].groupby("gamma"):
        row = curve[(curve.controller == "aflc") & (curve["γ"].astype(str) == str(g))].iloc[0]
        assert row["RMS median (m)"] == pytest.approx(want.rms_payload.median(), rel=1e-12)
        assert row["std m̂ max (kg)"] == pytest.approx(want.m_hat_std.max(), rel=1e-12)
    # physics: the larger constant γ tracks the payload better and its m̂ is noisier
    a = runs[runs.controller == "aflc"].groupby("gamma").median(numeric_only=True)
    assert a.rms_payload[2.0] < 0.8 * a.rms_payload[1.0] and a.m_hat_std[2.0] > 1.5 * a.m_hat_std[1.0]
    at = pd.read_csv(folder / "at_equal_payload_window_rms.csv").iloc[0]
    f = runs[runs.controller == "afflc"]
    assert at["AFFLC RMS median (m)"] == pytest.approx(f.rms_payload.median(), rel=1e-12)
    # the curve's std at AFFLC's RMS, interpolated by hand between the two γ points
    x, y = a.rms_payload.to_numpy()[::-1], a.m_hat_std.to_numpy()[::-1]
    want = np.interp(f.rms_payload.median(), x, y) if x[0] <= f.rms_payload.median() <= x[-1] else np.nan
    assert at["curve std m̂ at that RMS (kg)"] == pytest.approx(want, rel=1e-9, nan_ok=True)


@pytest.mark.parametrize(
    "args, expect",
    [
        (["nope"], "unknown experiment 'nope'"),
        (
            ["gamma-tradeoff", "--set", "gama=[1.0]"],
            "unknown option 'gama' of experiment 'gamma-tradeoff'; did you mean 'gammas'",
        ),
        (["gamma-tradeoff", "--set", "gammas"], "expected KEY=VALUE"),
        (["gamma-tradeoff", "--seeds", "0"], "seeds must be an integer in [1, 64]"),
        (["gamma-tradeoff", "--set", "gammas=[-1.0]"], "gammas"),
        (["gamma-tradeoff", "--set", "gammas=[]"], "non-empty list"),
        (["gamma-tradeoff", "--set", "t_on=30"], "need 0 < t_on < t_off <= duration"),
        (["gamma-tradeoff", "--set", "std_window=[5, 1]"], "std_window"),
    ],
)
def test_bad_input_exits_2_before_simulating(tmp_path, capsys, args, expect):
    out = tmp_path / "x"
    assert main(["experiment", "run", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert expect in err and "Traceback" not in err and not out.exists()
