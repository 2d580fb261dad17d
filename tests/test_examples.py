"""The worked example of examples/quadrotor_pid: a user's quadrotor controller in its own module,
loaded as a plugin, run and tuned from the command line (the commands of its README)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pandas as pd
import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "quadrotor_pid"


def cli(*args, cache):
    env = {**os.environ, "FUZZYFLIGHT_JAX_CACHE": str(cache)}
    env.pop("FUZZYFLIGHT_PLUGINS", None)
    p = subprocess.run(
        [sys.executable, "-m", "fuzzyflight.cli", "--plugin", "fl_pid", *args],
        capture_output=True,
        text=True,
        cwd=EXAMPLE,
        env=env,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    return p


@pytest.mark.slow
def test_example_plugin_runs_and_tunes_from_the_cli(tmp_path):
    cache = tmp_path / "jax-cache"
    cli("run", "payload-short.toml", "--out", str(tmp_path / "run"), cache=cache)
    m = pd.read_csv(tmp_path / "run" / "metrics.csv").pivot(index="metric", columns="controller", values="value")
    # fl-nominal keeps the payload's steady altitude error e = g (m − m̄)/(m̄ k_pz) = 9.81·2/(2·10) m ...
    assert m.loc["steady_state_error_z", "fl-nominal"] == pytest.approx(9.81 * 2.0 / (2.0 * 10.0), rel=0.03)
    # ... which the plugin's integral action removes
    assert m.loc["steady_state_error_z", "fl-pid"] < 0.1 * m.loc["steady_state_error_z", "fl-nominal"]
    assert m.loc["rmse_z", "fl-pid"] < 0.7 * m.loc["rmse_z", "fl-nominal"]

    tune_out = tmp_path / "tune"
    cli(
        "tune",
        "fl-pid",
        "--scenario",
        "payload-short.toml",
        "--bounds",
        "bounds.toml",
        "--budget",
        "4",
        "--chains",
        "2",
        "--quiet",
        "--out",
        str(tune_out),
        cache=cache,
    )
    summary = json.loads((tune_out / "summary.json").read_text())
    history = pd.read_parquet(tune_out / "history.parquet")
    # the best of the candidates, below the defaults' cost by the margin measured (1.631 / 1.698 = 0.96)
    assert summary["best_cost"] == history["cost"].min() < 0.98 * summary["initial_cost"]
    gains = tomllib.loads((tune_out / "best_gains.toml").read_text())["controller"]["fl-pid"]
    best = history.loc[history["cost"].idxmin()]
    assert [gains[k] for k in ("kp_z", "kd_z", "ki_z")] == pytest.approx(
        [best[f"gain.{k}"] for k in ("kp_z", "kd_z", "ki_z")], rel=1e-12
    )
    assert 0.1 <= gains["ki_z"] <= 50.0

    cli(
        "run",
        "payload-short.toml",
        "--controllers",
        "fl-pid",
        "--gains",
        str(tune_out / "best_gains.toml"),
        "--out",
        str(tmp_path / "tuned"),
        cache=cache,
    )
    manifest = json.loads((tmp_path / "tuned" / "manifest.json").read_text())
    assert manifest["controllers"]["fl-pid"]["status"] == "completed"
