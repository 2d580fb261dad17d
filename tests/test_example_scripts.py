"""The example scripts of `examples/` (one per seed, one that adds a controller to an existing
scenario), each run with a shortened duration and checked against a plain definition or the
paper's published values."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def example(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up while they are built
    spec.loader.exec_module(mod)
    return mod


def _mean_error(traj, window: float) -> float:
    """Mean of q − q_ref over the last ``window`` seconds."""
    last = traj.t >= traj.t[-1] - window + 1e-9
    return float(np.mean(traj["state.q"][last] - traj["ref.q"][last]))


def test_custom_controller_is_state_feedback_with_its_gains_and_removes_the_offset():
    ex = example("custom_controller")
    # k_i = 0 and u0 = k q_ref: the scenario's state feedback K = [20, 6], u0 = 2, exactly
    same = ex.main({"kp": 20.0, "kd": 6.0, "ki": 0.0, "u0": 2.0})
    a, b = same.trajectories["state-feedback"], same.trajectories["oscillator-pid"]
    np.testing.assert_allclose(b["cmd.F"], a["cmd.F"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b["state.q"], a["state.q"], rtol=1e-12, atol=1e-12)
    # no feed-forward, no integral: the spring (k = 4 N/m) leaves e = −k q_ref/(k + k_p) = −2/24 m;
    # the last 2 s are one period of the 0.5-Hz disturbance, so its mean is zero there
    pd_only = ex.main({"ki": 0.0, "u0": 0.0}).trajectories["oscillator-pid"]
    assert _mean_error(pd_only, 2.0) == pytest.approx(-4.0 * 0.5 / (4.0 + 20.0), abs=2e-3)
    pid = ex.main().trajectories["oscillator-pid"]  # default k_i = 10 N/(m·s)
    assert abs(_mean_error(pid, 2.0)) < 0.1 * abs(_mean_error(pd_only, 2.0))
    assert np.all(np.diff(pid["tel.integral"][-200:]) != 0)  # its telemetry is logged


def test_seed000_example_prints_table2_next_to_the_paper():
    tables = example("seed000_payload").main(duration=6.0)
    ((title, t2),) = [(k, v) for k, v in tables.items() if k.startswith("Table 2")]
    rows = t2.set_index("metric")
    # the paper's Table 2 (seed 000): settling after the payload and the whole-run RMS
    assert rows.loc["settling time", "afflc paper"] == 2.6 and rows.loc["settling time", "aflc paper"] == 4.1
    assert rows.loc["RMS tracking error (whole run)", "afflc paper"] == 0.023
    ours = rows.loc["RMS tracking error (whole run)", ["aflc", "afflc"]].astype(float)
    m = tables["metrics"].set_index("metric")
    rms = [k for k in m.index if k.startswith("rmse_3d")][0]
    np.testing.assert_allclose(ours.to_numpy(), m.loc[rms, ["aflc", "afflc"]].astype(float).to_numpy(), rtol=1e-12)


def test_seed001_example_prints_table4_next_to_the_paper():
    t = example("seed001_table4").main(duration=2.0, seeds=2, controllers=("do-afsmpc",))
    assert list(t.axis) == ["roll", "pitch", "yaw"]
    assert list(t.paper) == [0.0269, 0.0291, 0.0301]  # the paper's Table 4, DO-AFSMPC
    assert np.all((t["min"] <= t["median"]) & (t["median"] <= t["max"]) & (t["min"] > 0))
    np.testing.assert_allclose(t["ours / paper"], t["median"] / t["paper"], rtol=1e-15)


def test_seed002_example_reports_the_same_rms_through_two_paths():
    tables = example("seed002_case2").main(duration=10.0)
    m = tables["metrics"].set_index("metric")["fahv-afc"]
    (summary,) = [v for k, v in tables.items() if k != "metrics"]
    # the scenario's rmse metric kind and the plugin's own summary compute e_h and e_V independently
    assert float(summary["rms_e_h"].iloc[0]) == pytest.approx(float(m["rmse_h"]), rel=1e-9)
    assert float(summary["rms_e_V"].iloc[0]) == pytest.approx(float(m["rmse_V"]), rel=1e-9)
