"""The command line through a subprocess: the results-folder contract and clean errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest


def cli(*args, cwd=None):
    """``fuzzyflight ARGS`` in a fresh interpreter (on the test session's compilation cache)."""
    return subprocess.run(
        [sys.executable, "-m", "fuzzyflight.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=900
    )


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
    assert list(df.columns) == ["scenario", "controller", "metric", "value", "unit", "status", "t_fail"]
    assert set(df.status) == {"completed"} and df.t_fail.isna().all()
    assert set(df.scenario) == {"oscillator-regulation"} and "settling_time_q" in set(df.metric)
    js = json.loads((out / "metrics.json").read_text())
    assert len(js) == len(df) and js[0].keys() == {
        "scenario",
        "controller",
        "metric",
        "value",
        "unit",
        "status",
        "t_fail",
    }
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
        (
            "name='x'\ncontrollers=['state-feedback']\n[time]\nduration=1.0\ndt=-0.1\n[plant]\nname='double-integrator'\n",
            "time.dt",
        ),
        (
            "name='x'\ncontrollers=['nope']\n[time]\nduration=1.0\ndt=0.1\n[plant]\nname='double-integrator'\n",
            "unknown controller 'nope'",
        ),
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


# -- plugins -------------------------------------------------------------------------------------
PLUGIN = '''
"""A user's controller, outside the package: PI-D on the first output pair."""
from typing import ClassVar

import jax.numpy as jnp

from fuzzyflight import Controller, param, pytree_dataclass


@pytree_dataclass
class PIDState:
    integral: jnp.ndarray  # [m·s] integral of the position error


@pytree_dataclass
class MyPID(Controller):
    name: ClassVar[str] = "my-pid"
    description: ClassVar[str] = "a user's PI-D (plugin test)"
    plants: ClassVar[tuple[str, ...]] = ("double-integrator",)
    reference_signals: ClassVar[tuple[str, ...]] = ("q", "dq")
    kp: jnp.ndarray = param(4.0, unit="N/m", doc="proportional gain", bounds=(0.0, 1e3))
    ki: jnp.ndarray = param(1.0, unit="N/(m·s)", doc="integral gain", bounds=(0.0, 1e3))
    kd: jnp.ndarray = param(3.0, unit="N·s/m", doc="derivative gain", bounds=(0.0, 1e3))
    T: float = 0.01

    @classmethod
    def create(cls, plant, control_period, **gains):
        return cls(T=control_period, **gains)

    def init(self, y0, r0):
        return PIDState(integral=jnp.zeros(()))

    def step(self, state, t, y, r, key):
        e = r["q"] - y[0]
        integral = state.integral + self.T * e
        u = self.kp * e + self.ki * integral + self.kd * (r["dq"] - y[1])
        return PIDState(integral=integral), jnp.atleast_1d(u), {}


def register(reg):
    reg.controller(MyPID)
'''

PLUGIN_SCENARIO = """name = "plugin-step"
controllers = ["my-pid"]
[time]
duration = 2.0
dt = 0.01
control_period = 0.01
log_period = 0.01
integrator = "rk4"
[plant]
name = "double-integrator"
params = { m = 2.0 }
[controller.my-pid]
kp = 6.0
[reference]
kind = "setpoint"
values = { q = 1.0 }
units = { q = "m" }
[[metrics]]
kind = "rmse"
signals = ["state.q"]
references = ["ref.q"]
"""


def _pid_reference(n, T=0.01, m=2.0, kp=6.0, ki=1.0, kd=3.0, r=1.0):
    """Independent NumPy closed loop: exact ZOH discretisation of q'' = u/m under the same PI-D."""
    q = v = integral = 0.0
    out = []
    for _ in range(n):
        out.append(q)
        e = r - q
        integral += T * e
        u = kp * e + ki * integral + kd * (0.0 - v)
        q, v = q + T * v + 0.5 * T * T * u / m, v + T * u / m
    return np.array(out)


def test_plugin_module_runs_a_users_controller_from_a_toml_file(tmp_path):
    (tmp_path / "my_pid_plugin.py").write_text(PLUGIN)
    (tmp_path / "step.toml").write_text(PLUGIN_SCENARIO)
    env = {**os.environ, "FUZZYFLIGHT_JAX_CACHE": "0", "PYTHONPATH": str(tmp_path)}
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "fuzzyflight.cli",
            "--plugin",
            "my_pid_plugin",
            "run",
            str(tmp_path / "step.toml"),
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert p.returncode == 0, p.stderr
    traj = pd.read_parquet(tmp_path / "o" / "trajectories.parquet")
    assert set(traj.controller) == {"my-pid"} and len(traj) == 200
    want = _pid_reference(len(traj))
    np.testing.assert_allclose(traj["state.q"].to_numpy(), want, atol=1e-9)
    assert want[-1] > 0.9  # the reference loop really tracks (not a trivially equal zero signal)
    m = pd.read_csv(tmp_path / "o" / "metrics.csv").set_index("metric")
    assert float(m.loc["rmse_q", "value"]) == pytest.approx(float(np.sqrt(np.mean((want - 1.0) ** 2))), rel=1e-9)


def test_plugins_from_the_environment_variable_and_a_py_file(tmp_path):
    (tmp_path / "my_pid_plugin.py").write_text(PLUGIN)
    env = {**os.environ, "FUZZYFLIGHT_PLUGINS": str(tmp_path / "my_pid_plugin.py")}
    p = subprocess.run(
        [sys.executable, "-m", "fuzzyflight.cli", "show", "my-pid"],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert p.returncode == 0, p.stderr
    assert "a user's PI-D" in p.stdout and "integral gain" in p.stdout


@pytest.mark.parametrize(
    "source, expect",
    [
        (None, "cannot import plugin module 'no_such_plugin_mod'"),
        ("X = 1\n", "has no callable 'register'"),
        ("import no_such_dependency_xyz\n", "needs module 'no_such_dependency_xyz'"),
        (
            "def register(reg):\n    reg.controller(int)\n",
            "expected a subclass of fuzzyflight.core.controller.Controller",
        ),
        ("def register(reg):\n    raise RuntimeError('boom')\n", "register(reg) failed: RuntimeError: boom"),
    ],
)
def test_a_bad_plugin_exits_2_with_one_line(tmp_path, source, expect):
    name = "no_such_plugin_mod"
    if source is not None:
        name = "bad_plugin_mod"
        (tmp_path / f"{name}.py").write_text(source)
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    p = subprocess.run(
        [sys.executable, "-m", "fuzzyflight.cli", "--plugin", name, "list"],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert expect in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_help_imports_no_subcommand_code():
    """`fuzzyflight --help` builds every subcommand's parser without importing their code or JAX."""
    heavy = (
        "jax",
        "numpy",
        "matplotlib",
        "pandas",
        "pydantic",
        "fuzzyflight.fuzzy",
        "fuzzyflight.tuning",
        "fuzzyflight.quadrotor",
        "fuzzyflight.experiments",
        "fuzzyflight.core.registry",
    )
    code = (
        "import sys; from fuzzyflight import cli; p = cli.build_parser(); "
        "p.parse_args(['tune', 'pd', '--method', 'lahc']); p.parse_args(['fis', 'show', 'tipping']); "
        f"print(sorted(m for m in sys.modules if m.startswith({heavy!r})))"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"


def test_tune_method_choices_match_the_optimisers():
    from fuzzyflight import tuning
    from fuzzyflight.cli import TUNE_METHODS

    assert TUNE_METHODS == tuple(sorted(tuning.TUNE_METHODS))  # derivative-free and gradient methods
