"""Physically inconsistent inputs are refused before anything compiles: the cases that used to
run (exit 0) to a failed or meaningless run, each as a user meets it, through the command line."""

from __future__ import annotations

import copy
import tomllib

import pytest
import tomli_w

from fuzzyflight.cli import main
from fuzzyflight.core import registry


@pytest.fixture(autouse=True)
def _no_compile(monkeypatch):
    import fuzzyflight.experiments._run as run

    def refuse(*a, **k):
        raise AssertionError("the input should have been refused before compiling")

    monkeypatch.setattr(run, "_compile_and_run", refuse)
    monkeypatch.setattr(run, "_program", refuse)


def _builtin(name: str) -> dict:
    return tomllib.loads(registry.scenario_file(name).read_text(encoding="utf-8"))


def _refused(tmp_path, capsys, d: dict) -> str:
    f = tmp_path / "s.toml"
    f.write_text(tomli_w.dumps(d))
    rc = main(["run", str(f), "--out", str(tmp_path / "o"), "--no-figures"])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("fuzzyflight: error: ") and "Traceback" not in err and err.count("\n") <= 3
    assert not (tmp_path / "o").exists()
    return err


def _hyper(**initial):
    d = _builtin("hypersonic-square-case1")
    d.setdefault("initial_state", {}).update(initial)
    return d


@pytest.mark.parametrize(
    "initial, words",
    [
        ({"h": 0.0}, "initial h = 0 is outside the scenario's bounds [60000, 110000]"),
        ({"h": -1000.0}, "initial h = -1000 is outside"),
        ({"V": 0.0}, "initial V = 0 is outside the scenario's bounds [5000, 12000]"),
    ],
)
def test_an_initial_state_outside_the_scenarios_bounds(tmp_path, capsys, initial, words):
    err = _refused(tmp_path, capsys, _hyper(**initial))
    assert words in err and f"initial_state.{next(iter(initial))}" in err


def test_an_initial_attitude_outside_the_bounds(tmp_path, capsys):
    d = _builtin("attitude-tracking")
    d.setdefault("initial_state", {})["phi"] = 2.0
    assert "initial phi = 2 is outside the scenario's bounds [-1.4, 1.4]" in _refused(tmp_path, capsys, d)


@pytest.mark.parametrize(
    "scenario, params, words",
    [
        ("quadrotor-payload", {"omega_min": 900.0}, "omega_min = 900 exceeds omega_max = 800"),
        ("hypersonic-square-case1", {"Phi_min": 0.3}, "Phi_min = 0.3 exceeds Phi_max = 0.285"),
    ],
)
def test_a_minimum_above_its_maximum(tmp_path, capsys, scenario, params, words):
    d = _builtin(scenario)
    d["plant"].setdefault("params", {}).update(params)
    assert words in _refused(tmp_path, capsys, d)


def test_an_event_that_takes_a_parameter_out_of_its_range(tmp_path, capsys):
    d = _builtin("quadrotor-payload")
    d["events"][0]["add"] = -5.0  # on a 2-kg vehicle: m = -3 kg
    err = _refused(tmp_path, capsys, d)
    assert "events.0" in err and "the event at t = 30 s (add -5) makes m = -3.0 is outside its admissible range" in err


def test_an_event_that_orders_a_limit_pair_wrongly(tmp_path, capsys):
    d = _builtin("quadrotor-payload")
    d["events"].append({"t": 5.0, "param": "omega_max", "set": 100.0})
    d["plant"].setdefault("params", {})["omega_min"] = 200.0
    assert "omega_min = 200 exceeds omega_max = 100 after the event at t = 5 s" in _refused(tmp_path, capsys, d)


def test_an_event_after_the_end_and_two_events_at_one_time(tmp_path, capsys):
    d = _builtin("quadrotor-payload")
    d["events"][1]["t"] = 75.0
    assert "event at t = 75 s is at or after the end of the run (60 s)" in _refused(tmp_path, capsys, copy.deepcopy(d))
    d = _builtin("quadrotor-payload")
    d["events"][1]["t"] = d["events"][0]["t"]
    assert "two events change 'm' at t = 30 s (events 0 and 1)" in _refused(tmp_path, capsys, d)


def test_a_metric_window_beyond_the_run(tmp_path, capsys):
    d = _builtin("quadrotor-payload")
    d["metrics"][0]["t_end"] = 100.0
    err = _refused(tmp_path, capsys, d)
    assert "metrics.0.t_end" in err and "t_end = 100 s is outside the run (0 to 60 s)" in err


def test_a_nan_in_a_reference_waveform(tmp_path, capsys):
    d = _builtin("attitude-tracking")
    d["reference"]["signals"]["phi"][0]["amplitude"] = float("nan")
    err = _refused(tmp_path, capsys, d)
    assert "reference.signals.phi" in err and "amplitude" in err and "finite" in err


def test_a_gust_that_ends_before_it_starts(tmp_path, capsys):
    d = _builtin("quadrotor-payload")
    d["disturbances"] = [{"channel": "dynamics.F_x", "kind": "gust", "value": 1.0, "t0": 12.0, "t1": 11.0}]
    err = _refused(tmp_path, capsys, d)
    assert "disturbances.0" in err and "a gust needs its end t1 after its start t0 (t0 = 12 s, t1 = 11.0 s)" in err


def test_a_switch_given_as_one_half(tmp_path, capsys):
    d = _builtin("quadrotor-payload")
    d["controllers"] = ["afflc"]
    d.setdefault("controller", {}).setdefault("afflc", {})["gaussian_out"] = 0.5
    assert "gaussian_out is a switch: 0 (off) or 1 (on), got 0.5" in _refused(tmp_path, capsys, d)
