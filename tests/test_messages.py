"""Messages that name the user's mistake (exit 2, one line, before anything compiles), and docs
that agree with the tool."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from fuzzyflight.cli import build_parser, main
from fuzzyflight.core.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


def fails(capsys, *argv) -> str:
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fuzzyflight: error: ") and "Traceback" not in err
    return err.strip()


def test_misspelt_scenario_gets_a_did_you_mean(tmp_path, capsys):
    err = fails(capsys, "run", "quadrotor-helixx", "--out", tmp_path / "o")
    assert err.startswith(
        "fuzzyflight: error: unknown scenario 'quadrotor-helixx'; did you mean 'quadrotor-helix'? known: "
    )
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "argv, expect",
    [
        (
            ["run", "quadrotor-helix", "--controllers", "aflcc"],
            "unknown controller 'aflcc'; did you mean 'aflc'? known: ",
        ),
        (["show", "afflcc"], "unknown scenario, plant or controller 'afflcc'; did you mean 'afflc'? known: "),
    ],
)
def test_misspelt_controller_gets_a_did_you_mean(tmp_path, capsys, argv, expect):
    assert expect in fails(capsys, *argv, *(["--out", tmp_path / "o"] if argv[0] == "run" else []))


def test_no_did_you_mean_for_a_name_like_none(tmp_path, capsys):
    err = fails(capsys, "run", "quadrotor-helix", "--controllers", "xyzzy", "--out", tmp_path / "o")
    assert "unknown controller 'xyzzy'; known: " in err and "did you mean" not in err


def test_controller_of_another_plant_names_its_plant(tmp_path, capsys):
    err = fails(capsys, "run", "quadrotor-payload", "--controllers", "smpc", "--out", tmp_path / "o")
    assert (
        "controllers: controller 'smpc' belongs to plant quadrotor-attitude; this scenario simulates "
        "'quadrotor-6dof' (its controllers: "
    ) in err
    assert "reference signal" not in err and "afflc" in err.split("its controllers: ")[1]


def _osc(tmp_path, old, new) -> Path:
    from fuzzyflight.core import registry

    text = registry.scenario_file("oscillator-regulation").read_text()
    assert old in text
    f = tmp_path / "osc.toml"
    f.write_text(text.replace(old, new, 1))
    return f


def test_unknown_metric_signal_names_the_scenario_file(tmp_path, capsys):
    f = _osc(tmp_path, '"state.q"', '"state.xx"')
    err = fails(capsys, "run", f, "--out", tmp_path / "o")
    assert err.startswith(f"fuzzyflight: error: {f}: metrics.0.signals: no signal named 'state.xx'; ")
    assert "known: state.q, state.v" in err


def test_unknown_metric_signal_in_a_campaign_is_refused_before_running(tmp_path):
    from fuzzyflight.campaign import Campaign

    f = _osc(tmp_path, '"state.q"', '"state.xx"')
    with pytest.raises(ConfigError, match=re.escape(f"{f}: metrics.0.signals: no signal named 'state.xx'")):
        Campaign.from_dict({"name": "c", "scenarios": [str(f)], "runs": 1})


def _tipping() -> str:
    from fuzzyflight.fuzzy._io import _BUILTIN_DIR

    return (_BUILTIN_DIR / "tipping.fis").read_text()


def test_fis_trimf_out_of_order_shows_plain_numbers():
    from fuzzyflight.fuzzy import from_fis

    text = _tipping()
    assert "MF2='average':'trimf',[0 5 10]" in text
    with pytest.raises(ConfigError) as e:
        from_fis(text.replace("MF2='average':'trimf',[0 5 10]", "MF2='average':'trimf',[5 0 10]", 1), source="t.fis")
    assert str(e.value) == (
        "t.fis: Input1 (quality).average: trimf parameters must be non-decreasing (a <= b <= c), got [5.0, 0.0, 10.0]"
    )


@pytest.mark.parametrize(
    "value, expect",
    [
        ("5", "t.fis: System.NumRules: NumRules=5 but [Rules] holds 3 rule(s)"),
        ("2", "t.fis: System.NumRules: NumRules=2 but [Rules] holds 3 rule(s)"),
        ("x", "t.fis: System.NumRules: NumRules must be a whole number >= 0, got 'x'"),
    ],
)
def test_fis_rule_count_must_match_its_rules(value, expect):
    from fuzzyflight.fuzzy import from_fis

    text = _tipping()
    assert "NumRules=3" in text
    from_fis(text, source="t.fis")  # the file as shipped reads
    with pytest.raises(ConfigError) as e:
        from_fis(text.replace("NumRules=3", f"NumRules={value}"), source="t.fis")
    assert str(e.value) == expect


def test_docs_state_the_cli_default_of_noise_seeds():
    default = build_parser().parse_args(["run", "any-scenario"]).noise_seeds
    text = (ROOT / "docs" / "scenarios.md").read_text()
    stated = [int(n) for n in re.findall(r"default (\d+) extra seeds", text)]
    assert stated == [default]


def test_campaign_docs_list_every_example_spec_with_its_run_count():
    from fuzzyflight.campaign import Campaign

    text = (ROOT / "docs" / "campaigns.md").read_text()
    assert "not addressable" not in text
    rows = dict(re.findall(r"^\| `([\w-]+\.toml)` \| (\d+) \|", text, flags=re.M))
    specs = sorted(p.name for p in (ROOT / "examples" / "campaigns").glob("*.toml"))
    assert sorted(rows) == specs
    # the one with disturbance paths is addressable as documented, and its count is the tool's
    spec = ROOT / "examples" / "campaigns" / "attitude-disturbance-sweep.toml"
    assert "scenario.disturbances.0.amplitude" in spec.read_text()
    assert Campaign.load(spec).n_runs == int(rows[spec.name])


def test_show_afflc_describes_its_fis_as_built(capsys):
    import fuzzyflight as ff

    fis = ff.load_scenario("quadrotor-payload").controller("afflc").fis
    assert main(["show", "afflc"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    words = {1: "one-input"}
    assert f"{words[len(fis.inputs)]} Mamdani FIS" in first
    assert f"({len(fis.inputs[0].terms)} sets on Z, {len(fis.outputs[0].terms)} on γ)" in first
    assert "5-in/3-out" not in first
