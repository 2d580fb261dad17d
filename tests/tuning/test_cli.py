"""``tune`` through a subprocess: outputs, the gains file into ``run --gains``, clear errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd


def _tune(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "fuzzyflight.cli", "tune", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=900,
    )


def test_tune_writes_outputs_that_run_accepts(pd_path, tmp_path):
    out = tmp_path / "tuned"
    p = _tune(
        "pd",
        "--scenario",
        pd_path,
        "--budget",
        12,
        "--chains",
        2,
        "--history",
        5,
        "--seed",
        1,
        "--out",
        out,
        "--quiet",
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    assert "cost" in p.stdout and "kp" in p.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["evaluations"] == 12 and summary["settings"]["chains"] == 2
    history = pd.read_parquet(out / "history.parquet")
    assert len(history) == 13 and summary["initial_cost"] == history["cost"].iloc[0]
    # the best of the history, and better than the bad start by the margin measured (0.80)
    assert summary["best_cost"] == history["cost"].min() < 0.9 * summary["initial_cost"]
    assert (out / "convergence.png").stat().st_size > 1000
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "fuzzyflight.cli",
            "run",
            str(pd_path),
            "--gains",
            str(out / "best_gains.toml"),
            "--out",
            str(tmp_path / "run"),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=900,
    )
    assert r.returncode == 0, r.stderr
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["controllers"]["pd"]["status"] == "completed"


def test_bad_bounds_file_and_unknown_names_exit_2_with_one_line(pd_path, tmp_path):
    bad = tmp_path / "bounds.toml"
    bad.write_text("[bounds]\nkpp = [0.1, 10.0]\n")
    p = _tune("pd", "--scenario", pd_path, "--bounds", bad, "--budget", 2, "--quiet", cwd=tmp_path)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "bounds.toml" in lines[0] and "unknown parameter 'kpp'" in lines[0]


def test_more_errors_in_process(pd_path, tmp_path, capsys):
    from fuzzyflight.cli import main

    bad = tmp_path / "bounds.toml"
    bad.write_text("[bounds]\nkp = [10.0, 0.1]\n")
    assert main(["tune", "pd", "--scenario", str(pd_path), "--bounds", str(bad), "--quiet"]) == 2
    assert "lo < hi" in capsys.readouterr().err
    assert main(["tune", "pd", "--scenario", str(pd_path), "--budget", "-1", "--quiet"]) == 2
    assert "--budget" in capsys.readouterr().err
    assert main(["tune", "pd", "--quiet"]) == 2
    assert "--scenario" in capsys.readouterr().err
