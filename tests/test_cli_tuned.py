"""``fuzzyflight run --tuned``: a plugin registers a plant's tuned-gains file; ``run --tuned`` uses the
file registered for the scenario's plant, records it in the manifest, and refuses cleanly (exit 2,
nothing compiled or written) when none is registered or when ``--gains`` is given too."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

from fuzzyflight.cli import main

GAINS = """[controller.state-feedback]
K = [[7.5, 2.25]]
u0 = [1.5]
"""

PLUGIN = """from pathlib import Path


def register(reg):
    reg.tuned_gains("damped-oscillator", str(Path(__file__).with_name("osc_tuned.toml")))
"""


def test_tuned_runs_with_the_registered_file_and_the_manifest_names_it(tmp_path):
    (tmp_path / "osc_tuned.toml").write_text(GAINS)
    (tmp_path / "osc_plugin.py").write_text(PLUGIN)
    out = tmp_path / "res"
    env = {**os.environ, "FUZZYFLIGHT_JAX_CACHE": "0"}
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "fuzzyflight.cli",
            "--plugin",
            str(tmp_path / "osc_plugin.py"),
            "run",
            "oscillator-regulation",
            "--tuned",
            "--out",
            str(out),
            "--no-figures",
            "--noise-seeds",
            "0",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert p.returncode == 0, p.stderr
    man = json.loads((out / "manifest.json").read_text())
    assert man["gains_file"] == str(tmp_path / "osc_tuned.toml")
    ran = man["gains"]["state-feedback"]
    assert np.allclose(ran["K"], [[7.5, 2.25]]) and np.allclose(ran["u0"], [1.5])
    # the scenario's own gains (K = [[20, 6]]) were replaced: the steady state obeys the file's K
    # (q_ss = (u0 + K0 q_ref) / (k + K0) for this plant, q_ref = 0.5 m, k = 4 N/m; the disturbance is a sine)
    import pandas as pd

    traj = pd.read_parquet(out / "trajectories.parquet")
    q_end = traj[traj.t >= 6.0]["state.q"].mean()
    assert abs(q_end - (1.5 + 7.5 * 0.5) / (4.0 + 7.5)) < 0.02, q_end
    assert abs(q_end - (2.0 + 20.0 * 0.5) / (4.0 + 20.0)) > 0.02


def test_tuned_without_registered_gains_exits_2_before_compiling(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["run", "oscillator-regulation", "--tuned", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no tuned gains are registered for plant 'damped-oscillator'" in err and "--gains" in err
    assert "quadrotor-6dof" in err  # the plants that have some are listed
    assert "Traceback" not in err and not out.exists()


def test_tuned_with_gains_exits_2(tmp_path, capsys):
    g = tmp_path / "g.toml"
    g.write_text(GAINS)
    assert main(["run", "quadrotor-payload-onpath", "--tuned", "--gains", str(g), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "--tuned and --gains exclude each other" in err and not (tmp_path / "r").exists()
