"""The command line through a subprocess: the results-folder contract and clean errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pandas as pd
import pytest


def cli(*args, cwd=None):
    env = {**os.environ, "FUZZYFLIGHT_JAX_CACHE": "0"}
    return subprocess.run([sys.executable, "-m", "fuzzyflight.cli", *args], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("res") / "osc"
    p = cli("run", "oscillator-regulation", "--out", str(out), "--seed", "3")
    assert p.returncode == 0, p.stderr
    return out, p


def test_run_prints_metrics_table(results):
    _, p = results
    assert "rmse_q" in p.stdout and "state-feedback" in p.stdout and "results written" in p.stdout


def test_results_folder_contract(results):
    out, _ = results
    df = pd.read_csv(out / "metrics.csv")
    assert list(df.columns) == ["scenario", "controller", "metric", "value", "unit"]
    assert set(df.scenario) == {"oscillator-regulation"} and "settling_time_q" in set(df.metric)
    js = json.loads((out / "metrics.json").read_text())
    assert len(js) == len(df) and js[0].keys() == {"scenario", "controller", "metric", "value", "unit"}
    traj = pd.read_parquet(out / "trajectories.parquet")
    assert list(traj.columns[:2]) == ["controller", "t"] and "state.q" in traj.columns and len(traj) == 1000
    pngs = sorted((out / "figures").glob("*.png"))
    assert pngs and all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == len(pngs) and "rmse_q" in html and "<script" not in html
    man = json.loads((out / "manifest.json").read_text())
    assert man["seed"] == 3 and len(man["scenario_sha256"]) == 64 and man["versions"]["jax"]
    assert man["scenario"]["name"] == "oscillator-regulation"
    assert man["controllers"]["state-feedback"]["status"] == "completed"


def test_same_seed_reproduces_metrics(results, tmp_path):
    out, _ = results
    p = cli("run", "oscillator-regulation", "--out", str(tmp_path / "again"), "--seed", "3")
    assert p.returncode == 0
    pd.testing.assert_frame_equal(pd.read_csv(out / "metrics.csv"), pd.read_csv(tmp_path / "again" / "metrics.csv"))


def test_list_and_show():
    p = cli("list")
    assert p.returncode == 0 and "oscillator-regulation" in p.stdout and "state-feedback" in p.stdout
    p = cli("show", "damped-oscillator")
    assert p.returncode == 0 and "F [N]" in p.stdout and "stiffness" in p.stdout
    p = cli("show", "oscillator-regulation")
    assert p.returncode == 0 and "duration = 10.0" in p.stdout


@pytest.mark.parametrize(
    "toml, expect",
    [
        ("name = 'x'\n[time\n", "not valid TOML"),
        ("name='x'\ncontrollers=['state-feedback']\n[time]\nduration=1.0\ndt=-0.1\n[plant]\nname='double-integrator'\n",
         "time.dt"),
        ("name='x'\ncontrollers=['nope']\n[time]\nduration=1.0\ndt=0.1\n[plant]\nname='double-integrator'\n",
         "unknown controller 'nope'"),
    ],
)
def test_bad_scenario_file_exits_2_without_traceback(tmp_path, toml, expect):
    f = tmp_path / "bad.toml"
    f.write_text(toml)
    p = cli("run", str(f), "--out", str(tmp_path / "o"))
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and expect in p.stderr and "bad.toml" in p.stderr
    assert len(p.stderr.strip().splitlines()) <= 2
    assert not (tmp_path / "o").exists()


def test_unknown_controller_option_and_negative_seed(tmp_path):
    p = cli("run", "oscillator-regulation", "--controllers", "smc9", "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and "unknown controller 'smc9'" in p.stderr and "Traceback" not in p.stderr
    p = cli("run", "oscillator-regulation", "--seed", "-1", "--out", str(tmp_path / "o"))
    assert p.returncode == 2 and "seed" in p.stderr
