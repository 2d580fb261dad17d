"""``fuzzyflight run --set KEY=VALUE`` and ``--duration``: the scenario they give equals the one
written out by hand, and every bad override is refused before anything is compiled."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fuzzyflight.cli import main
from fuzzyflight.core import tomlio
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.experiments import run_scenario, scenario_with
from fuzzyflight.scenarios import from_dict, load


def by_hand(name: str, edit) -> object:
    """The built-in scenario ``name`` with ``edit(data)`` applied to its resolved dictionary."""
    data = tomlio.drop_none(load(name).resolved())
    edit(data)
    return from_dict(data)


def test_overrides_equal_the_scenario_edited_by_hand():
    sc = scenario_with(
        load("oscillator-regulation"),
        [
            "plant.params.m=1.5",
            "controller.pd.kp=30",
            "disturbances.0.frequency=0.7",
            "noise.q=0",
            "reference.values.q=0.25",
        ],
        duration=6.0,
    )

    def edit(d):
        d["plant"]["params"]["m"] = 1.5
        d["controller"]["pd"] = {"kp": 30}
        d["disturbances"][0]["frequency"] = 0.7
        d["noise"]["q"] = 0
        d["reference"]["values"]["q"] = 0.25
        d["time"]["duration"] = 6.0

    assert sc.digest() == by_hand("oscillator-regulation", edit).digest()
    assert float(sc.true_plant().m) == 1.5 and float(sc.controller("pd").kp) == 30.0
    assert sc.timing().duration == 6.0
    assert "--set plant.params.m=1.5" in sc.source and "--set time.duration=6.0" in sc.source
    base = load("oscillator-regulation")
    assert scenario_with(base) is base  # nothing to apply


@pytest.mark.parametrize(
    "sets, duration, message",
    [
        (["time.dtt=0.1"], None, "time.dtt"),
        (["time.dt=abc"], None, "time.dt"),
        (["plant.params.zz=1"], None, "zz"),
        (["disturbances.5.amplitude=1"], None, "'disturbances.5' is not an entry of a list of 1"),
        (["time.duration.x=1"], None, "'time.duration' is a value, not a table"),
        (["nokey"], None, "expected KEY=VALUE"),
        (["=3"], None, "expected KEY=VALUE"),
        (["time..dt=1"], None, "expected KEY=VALUE"),
        ([], -1.0, "--duration must be a number of seconds > 0"),
        ([], float("nan"), "--duration must be a number of seconds > 0"),
    ],
)
def test_bad_overrides_name_the_key(sets, duration, message):
    with pytest.raises(ConfigError) as e:
        scenario_with(load("oscillator-regulation"), sets, duration)
    assert message in str(e.value)


@pytest.fixture
def no_compile(monkeypatch):
    import fuzzyflight.experiments._run as run

    def boom(*a, **k):
        raise AssertionError("simulated although the input was bad")

    monkeypatch.setattr(run, "_compile_and_run", boom)
    monkeypatch.setenv("FUZZYFLIGHT_JAX_CACHE", "0")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--set", "time.dtt=0.1"], "time.dtt"),
        (["--controllers", "pd", "--set", "controller.pd.kp=-1"], "controller.pd.kp"),
        (["--duration", "0"], "--duration must be a number of seconds > 0"),
        (["--controllers", "pd", "--set", "controller.state-feedback.u0=[1.0]"], "'state-feedback' is not run here"),
    ],
)
def test_bad_overrides_on_the_command_line_exit_2_before_compiling(tmp_path, capsys, no_compile, argv, message):
    rc = main(["run", "oscillator-regulation", "--out", str(tmp_path / "r"), "--no-figures", *argv])
    err = capsys.readouterr().err
    assert rc == 2 and message in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()


def test_run_with_overrides_writes_the_overridden_scenario_and_its_results(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("FUZZYFLIGHT_JAX_CACHE", "0")
    out = tmp_path / "r"
    argv = ["run", "oscillator-regulation", "--controllers", "pd", "--noise-seeds", "0", "--no-figures"]
    assert main([*argv, "--set", "controller.pd.kp=30", "--duration", "6", "--out", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["scenario"]["time"]["duration"] == 6.0
    assert manifest["scenario"]["controller"]["pd"]["kp"] == 30
    assert "--set controller.pd.kp=30" in manifest["scenario_source"]

    def edit(d):
        d["controller"]["pd"] = {"kp": 30}
        d["time"]["duration"] = 6.0

    ref = run_scenario(by_hand("oscillator-regulation", edit), ["pd"], noise_seeds=0)
    rows = {r["metric"]: r["value"] for r in json.loads((out / "metrics.json").read_text())}
    for r in ref.metrics.itertuples():
        np.testing.assert_allclose(float(rows[r.metric]), r.value, rtol=1e-12, atol=0)
