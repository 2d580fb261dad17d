"""A failed run never looks like a result: its status heads the output, every results file
carries it, its metrics are empty, the command exits with status 3."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from fuzzyflight.cli import EXIT_RUN_FAILED, main

# the oscillator under positive feedback (K < 0) grows as e^{σt} and leaves |q| ≤ 2 within the run;
# pd with the same plant is stable and stays inside: one failed and one completed run in one program
DIVERGES = """name = "diverges"
controllers = ["state-feedback", "pd"]
[time]
duration = 2.0
dt = 0.001
control_period = 0.01
[plant]
name = "damped-oscillator"
params = { m = 1.0, c = 0.4, k = 4.0, u_max = 50.0 }
[controller.state-feedback]
K = [[-20.0, -2.0]]
[controller.pd]
kp = 20.0
kd = 6.0
[reference]
kind = "setpoint"
values = { q = 0.5 }
[initial_state]
q = 1.0
[bounds]
q = [-2.0, 2.0]
[noise]
q = 0.001
[[metrics]]
kind = "rmse"
signals = ["state.q"]
references = ["ref.q"]
"""


@pytest.fixture(scope="module")
def failed(tmp_path_factory):
    d = tmp_path_factory.mktemp("fail")
    (d / "s.toml").write_text(DIVERGES)
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["run", str(d / "s.toml"), "--out", str(d / "res"), "--no-figures", "--noise-seeds", "2"])
    return rc, out.getvalue(), d / "res"


def _t_fail_analytic() -> float:
    """When q leaves 2.0: q̈ = (−k q − c q̇ + 20 (q − 0.5) + 2 q̇)/m, from q = 1, q̇ = 0 (no saturation
    before the exit: |u| ≤ 50 holds to q ≈ 2.9)."""
    from scipy.integrate import solve_ivp

    def f(t, x):
        u = np.clip(20.0 * (x[0] - 0.5) + 2.0 * x[1], -50.0, 50.0)
        return [x[1], (-4.0 * x[0] - 0.4 * x[1] + u) / 1.0]

    exit_ = lambda t, x: x[0] - 2.0  # noqa: E731
    exit_.terminal = True
    return float(solve_ivp(f, (0, 2), [1.0, 0.0], events=exit_, rtol=1e-10, atol=1e-12).t_events[0][0])


def test_a_failed_run_exits_3_and_says_so_before_the_tables(failed):
    rc, out, _ = failed
    assert rc == EXIT_RUN_FAILED == 3
    head = out.index("FAILED")
    assert head < out.index("rmse_q")  # at the top, before any table
    assert "state-feedback" in out[head : out.index("rmse_q")] and "out_of_bounds at t =" in out
    assert out.rstrip().splitlines()[-1].strip().startswith("state-feedback, seed")  # and again at the end


def test_metrics_csv_carries_status_and_t_fail_and_no_numbers_for_the_failed_run(failed):
    _, _, res = failed
    df = pd.read_csv(res / "metrics.csv")
    assert list(df.columns) == ["scenario", "controller", "metric", "value", "unit", "status", "t_fail"]
    bad = df[df.controller == "state-feedback"].iloc[0]
    good = df[df.controller == "pd"].iloc[0]
    assert bad.status == "out_of_bounds" and math.isnan(bad.value)
    # the status is checked once per log sample (10 ms here), t_fail is the end of that sample, and the
    # held control (10 ms) lags the continuous law by about half a period: within two samples after
    assert _t_fail_analytic() <= bad.t_fail <= _t_fail_analytic() + 0.02
    assert good.status == "completed" and math.isnan(good.t_fail) and 0 < good.value < 0.5
    seeds = pd.read_csv(res / "metrics_seeds.csv")
    assert set(seeds[seeds.controller == "state-feedback"].status) == {"out_of_bounds"}
    assert seeds[seeds.controller == "state-feedback"].value.isna().all()
    m = json.loads((res / "manifest.json").read_text())
    assert m["controllers"]["state-feedback"]["status"] == "out_of_bounds"
    assert m["controllers"]["pd"] == {"status": "completed", "t_fail": None}


def test_every_table_marks_the_failed_cell_and_the_report_says_it_first(failed):
    _, _, res = failed
    table = (res / "metrics_table.md").read_text()
    assert "failed at t = " in table
    page = (res / "report.html").read_text()
    body = page[page.index("<body>") :]
    assert body.index("FAILED") < body.index("<table")  # above the first table
    assert "failed at t = " in body


def test_a_run_too_large_for_the_machine_is_refused_with_its_estimate_before_compiling(tmp_path, capsys, monkeypatch):
    import fuzzyflight.experiments._run as run

    def no_compile(*a, **k):
        raise AssertionError("compiled")

    monkeypatch.setattr(run, "_compile_and_run", no_compile)
    f = tmp_path / "big.toml"
    f.write_text(DIVERGES.replace("duration = 2.0", "duration = 1e9"))
    rc = main(["run", str(f), "--out", str(tmp_path / "o"), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    # 1e9 s at dt = 1 ms: 1e12 steps; 1e11 log samples × 8 seeds × (2 controllers' signals) in float64
    assert "too large for the machine" in err and "1e+12 integration steps" in err and "GiB" in err
    assert "time.duration" in err
