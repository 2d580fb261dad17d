"""Scenario validation: every bad input gets a ConfigError naming the file, the key and the problem."""

from __future__ import annotations

import pytest

from fuzzyflight.core.errors import ConfigError, UnknownNameError
from fuzzyflight.scenarios import builtin_names, from_dict, load

T = {"duration": 2.0, "dt": 0.01, "control_period": 0.01, "log_period": 0.01}


@pytest.mark.parametrize(
    "changes, key, words",
    [
        ({"colour": "red"}, "colour", "unknown key"),
        ({"time": {**T, "dt": -0.01}}, "time.dt", "greater than 0"),
        ({"time": {**T, "dt": 0.0}}, "time.dt", "greater than 0"),
        ({"time": {**T, "dt": "fast"}}, "time.dt", "valid number"),
        ({"time": {**T, "log_period": 0.015}}, "time.log_period", "not a multiple of the step"),
        (
            {"time": {**T, "control_period": 0.02, "log_period": 0.03}},
            "time.log_period",
            "not a multiple of the control period",
        ),
        ({"time": {**T, "control_period": 0.025}}, "time.control_period", "not a multiple of the step"),
        (
            {"time": {**T, "duration": 0.001, "control_period": None, "log_period": None}},
            "time.duration",
            "shorter than one step",
        ),
        ({"time": {"dt": 0.01}}, "time.duration", "missing"),
        ({"time": {**T, "integrator": "rk45"}}, "time.integrator", "rk4"),
        ({"controllers": ["pid-magic"]}, "controllers", "unknown controller 'pid-magic'"),
        ({"plant": {"name": "zeppelin"}}, "plant.name", "unknown plant 'zeppelin'"),
        (
            {"plant": {"name": "damped-oscillator", "params": {"mass": 1.0}}},
            "plant.params.mass",
            "unknown parameter 'mass'",
        ),
        ({"plant": {"name": "damped-oscillator", "params": {"m": -1.0}}}, "plant.params.m", "outside"),
        ({"plant": {"name": "damped-oscillator", "true_scale": {"mm": 1.1}}}, "plant.true_scale.mm", "unknown"),
        ({"controller": {"state-feedback": {"Kp": 1.0}}}, "controller.state-feedback.Kp", "unknown parameter"),
        ({"controller": {"state-feedback": {"K": [[1.0, 2.0, 3.0]]}}}, "K", "shape"),
        ({"initial_state": {"altitude": 1.0}}, "initial_state.altitude", "unknown state"),
        ({"bounds": {"q": [1.0, -1.0]}}, "bounds", "lower < upper"),
        ({"noise": {"q": -0.1}}, "noise", ">= 0"),
        ({"noise": {"w": 0.1}}, "noise.w", "unknown output"),
        ({"events": [{"t": 1.0, "param": "m", "set": 2.0, "add": 1.0}]}, "events.0", "exactly one"),
        ({"events": [{"t": 1.0, "param": "mass", "set": 2.0}]}, "events.0.param", "unknown plant parameter"),
        ({"events": [{"t": -1.0, "param": "m", "set": 2.0}]}, "events.0.t", "greater than or equal"),
        ({"disturbances": [{"channel": "dynamics.F_d", "kind": "chirp"}]}, "disturbances.0.kind", "unknown waveform"),
        ({"disturbances": [{"channel": "wind.F_d", "kind": "constant"}]}, "disturbances.0.channel", "dynamics"),
        ({"disturbances": [{"channel": "input.Q", "kind": "constant"}]}, "disturbances.0.channel", "unknown input"),
        ({"reference": {"kind": "spiral"}}, "reference.kind", "unknown reference kind"),
        ({"reference": {"kind": "helix", "radius": -1.0}}, "reference.radius", "outside"),
        ({"reference": {"kind": "helix", "pitch": 1.0}}, "reference.pitch", "unknown parameter"),
        ({"metrics": [{"kind": "rmse", "signals": ["state.q"]}]}, "metrics.0.references", "needs 'references'"),
        ({"metrics": [{"kind": "jerk", "signals": ["state.q"]}]}, "metrics.0.kind", "unknown metric kind"),
    ],
)
def test_bad_input_names_file_key_and_problem(changes, key, words, scenario_dict):
    with pytest.raises(ConfigError) as err:
        from_dict(scenario_dict(**changes), source="bad.toml")
    msg = str(err.value)
    assert msg.startswith("bad.toml: ")
    assert key in msg, msg
    assert words in msg, msg


def test_invalid_toml_file(tmp_path):
    f = tmp_path / "broken.toml"
    f.write_text("name = 'x'\n[time\n")
    with pytest.raises(ConfigError, match="broken.toml: not valid TOML"):
        load(f)


def test_missing_file_and_unknown_builtin(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load(tmp_path / "nope.toml")
    with pytest.raises(UnknownNameError, match="unknown scenario 'nope'"):
        load("nope")


def test_every_builtin_loads_and_hash_is_stable():
    names = builtin_names()
    assert "oscillator-regulation" in names
    for n in names:
        sc = load(n)
        assert sc.name == n
        assert sc.digest() == load(n).digest()


def test_defaults_resolved_and_time_grid(make_scenario):
    sc = make_scenario(time={"duration": 1.0, "dt": 0.001, "control_period": 0.01, "log_period": 0.05})
    tm = sc.timing()
    assert (tm.n_sub, tm.n_cpl, tm.n_log) == (10, 5, 20)
    assert tm.duration == pytest.approx(1.0)
    resolved = sc.resolved()
    assert resolved["time"]["integrator"] == "rk4"
    assert resolved["seed"] == 0


def test_true_plant_mismatch_does_not_reach_controller(make_scenario):
    sc = make_scenario(
        plant={"name": "damped-oscillator", "params": {"m": 2.0}, "true_scale": {"m": 1.5}, "true_params": {"k": 9.0}}
    )
    assert float(sc.nominal_plant().m) == 2.0 and float(sc.nominal_plant().k) == 4.0
    assert float(sc.true_plant().m) == 3.0 and float(sc.true_plant().k) == 9.0
