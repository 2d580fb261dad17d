"""Every bad input to the command line: exit status 2, one clear message naming the culprit, no
traceback, nothing compiled or written. Run in-process through :func:`fuzzyflight.cli.main`."""

from __future__ import annotations

import json
import re

import pytest

from fuzzyflight.cli import main

OSC = """name = "osc"
controllers = ["state-feedback"]
[time]
duration = 1.0
dt = 0.001
control_period = 0.01
[plant]
name = "damped-oscillator"
[controller.state-feedback]
K = [[20.0, 6.0]]
[reference]
kind = "setpoint"
values = { q = 0.5 }
"""

QUAD = """name = "quad"
controllers = ["flc"]
[time]
duration = 0.1
dt = 0.001
[plant]
name = "quadrotor-6dof"
[reference]
kind = "helix"
order = 2
"""
QUAD_Z = QUAD.replace('kind = "helix"', 'kind = "setpoint"\nvalues = { z = 1.0 }')


@pytest.fixture(autouse=True)
def _no_compile(monkeypatch):
    """Any attempt to simulate fails the test: every error must come before the first compile."""
    import fuzzyflight.experiments._run as run

    def boom(*a, **k):
        raise AssertionError("simulated although the input was bad")

    monkeypatch.setattr(run, "_compile_and_run", boom)
    monkeypatch.setenv("FUZZYFLIGHT_JAX_CACHE", "0")


def fails(capsys, *argv) -> str:
    """Run the CLI, assert exit status 2 and no traceback; return stderr."""
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err and err.startswith("fuzzyflight: error:")
    return err


def scenario(tmp_path, text=OSC, name="s.toml"):
    f = tmp_path / name
    f.write_text(text)
    return f


# -- gains files ------------------------------------------------------------------------------
def test_gain_of_wrong_type_names_the_gains_file(tmp_path, capsys):
    g = tmp_path / "gains.toml"
    g.write_text('[controller.state-feedback]\nu0 = "abc"\n')
    err = fails(capsys, "run", scenario(tmp_path), "--gains", g, "--out", tmp_path / "o")
    assert "gains.toml: controller.state-feedback.u0: expected a number for 'u0', got 'abc'" in err
    assert not (tmp_path / "o").exists()


def test_unknown_gain_names_the_gains_file_with_did_you_mean(tmp_path, capsys):
    g = tmp_path / "gains.toml"
    g.write_text("[controller.state-feedback]\nKK = [[1.0, 2.0]]\n")
    err = fails(capsys, "run", scenario(tmp_path), "--gains", g)
    assert "gains.toml: controller.state-feedback.KK: unknown gain 'KK' for controller 'state-feedback'" in err
    assert "did you mean 'K'?" in err and "/s.toml" not in err


def test_out_of_range_gain_names_the_gains_file(tmp_path, capsys):
    g = tmp_path / "gains.toml"
    g.write_text("[controller.aflc]\ngamma = -1.0\n")
    err = fails(capsys, "run", scenario(tmp_path, QUAD), "--gains", g)
    assert "gains.toml: controller.aflc.gamma: gamma = -1.0 is outside its admissible range" in err


def test_a_list_for_a_scalar_gain_is_refused_before_tracing(tmp_path, capsys):
    g = tmp_path / "gains.toml"
    g.write_text("[controller.flc]\nkp_z = [1.0, 2.0]\n")
    err = fails(capsys, "run", scenario(tmp_path, QUAD), "--gains", g)
    assert f"{g}: controller.flc.kp_z: expected a number for 'kp_z', got [1.0, 2.0]" in err


@pytest.mark.parametrize("order", [("smc", "flc", "aflc"), ("flc", "smc", "aflc")])
def test_a_controller_that_cannot_run_is_named_inside_a_group(tmp_path, capsys, monkeypatch, order):
    # several controllers in one program: the error names the one that fails while tracing, wherever it is
    import fuzzyflight.experiments._run as run
    from fuzzyflight.core import registry

    monkeypatch.setattr(run, "_groups", lambda names, n_devices: [tuple(names)])
    flc = registry.controller("flc")

    def step(self, *args, **kwargs):
        raise ValueError("needs a signal this scenario does not give")

    monkeypatch.setattr(flc, "step", step)
    err = fails(capsys, "run", scenario(tmp_path, QUAD), "--controllers", ",".join(order))
    assert "/s.toml: controller 'flc' cannot run this scenario: ValueError: needs a signal" in err
    assert "'smc'" not in err and "'aflc'" not in err


def test_gains_combination_rejected_at_build_names_the_gains_file(tmp_path, capsys):
    g = tmp_path / "gains.toml"
    g.write_text("[controller.afflc]\ngamma_min = 3.0\ngamma_max = 2.5\n")
    err = fails(capsys, "run", scenario(tmp_path, QUAD), "--controllers", "afflc", "--gains", g)
    assert (
        "gains.toml: controller.afflc.gamma_min: gamma_min = 3 exceeds gamma_max = 2.5: a lower limit must "
        "not be above its upper limit"
    ) in err


def test_gains_for_an_unknown_controller(tmp_path, capsys):
    g = tmp_path / "gains.toml"
    g.write_text("[controller.flcc]\nc1 = 1.0\n")
    err = fails(capsys, "run", scenario(tmp_path), "--gains", g)
    assert "gains.toml: controller.flcc: unknown controller 'flcc'" in err


def test_gains_file_without_gains_and_with_stray_keys(tmp_path, capsys):
    g = tmp_path / "gains.toml"
    g.write_text("[meta]\nx = 1\n")
    assert "gains.toml: no [controller.NAME] table" in fails(capsys, "run", scenario(tmp_path), "--gains", g)
    g.write_text("[controllers.flc]\nc1 = 1.0\n")
    assert "gains.toml: controllers: unknown key" in fails(capsys, "run", scenario(tmp_path), "--gains", g)


def test_gains_for_a_controller_not_run(tmp_path, capsys):
    g = tmp_path / "gains.toml"
    g.write_text("[controller.pd]\nkp = 2.0\n")
    err = fails(capsys, "run", scenario(tmp_path), "--controllers", "state-feedback", "--gains", g)
    assert "gains given for controller 'pd', which is not run" in err


# -- --out, --controllers, --seed ---------------------------------------------------------------
def test_out_naming_a_file_fails_before_simulating(tmp_path, capsys):
    f = tmp_path / "taken"
    f.write_text("mine")
    err = fails(capsys, "run", scenario(tmp_path), "--out", f)
    assert "taken: exists and is not a folder" in err and f.read_text() == "mine"
    err = fails(capsys, "run", scenario(tmp_path), "--out", f / "sub")
    assert "is a file" in err


def test_empty_controllers_option(tmp_path, capsys):
    assert "--controllers is empty" in fails(capsys, "run", scenario(tmp_path), "--controllers", "")
    assert "has an empty name" in fails(capsys, "run", scenario(tmp_path), "--controllers", "state-feedback,")


def test_controller_given_twice(tmp_path, capsys):
    err = fails(capsys, "run", scenario(tmp_path), "--controllers", "state-feedback,state-feedback")
    assert "given twice: state-feedback" in err


def test_seed_out_of_range(tmp_path, capsys):
    assert "--seed must be in [0, 2**63)" in fails(capsys, "run", scenario(tmp_path), "--seed", 2**64)


# -- scenario files ----------------------------------------------------------------------------
def test_typo_lists_every_problem_unknown_key_first_with_did_you_mean(tmp_path, capsys):
    err = fails(capsys, "run", scenario(tmp_path, OSC.replace("duration = 1.0", "duraton = 1.0")))
    lines = err.strip().splitlines()
    assert "s.toml: 2 problems:" in lines[0]
    assert lines[1].strip() == "time.duraton: unknown key (did you mean 'duration'?)"
    assert lines[2].strip() == "time.duration: required key is missing"


def test_unknown_top_level_key_and_nested_event_key(tmp_path, capsys):
    text = OSC.replace('name = "osc"', 'name = "osc"\ncontroler = 1') + "[[events]]\nt = 0.5\nparam = 'm'\nsett = 2.0\n"
    err = fails(capsys, "run", scenario(tmp_path, text))
    assert "controler: unknown key (did you mean 'controller'?)" in err
    assert "events.0.sett: unknown key (did you mean 'set'?)" in err


def test_duration_not_a_multiple_of_dt(tmp_path, capsys):
    text = OSC.replace("duration = 1.0", "duration = 2.0005").replace("control_period = 0.01\n", "")
    err = fails(capsys, "run", scenario(tmp_path, text))
    assert "time.duration: duration 2.0005 s is not a multiple of the log period 0.001 s" in err
    assert "simulate 2 s" in err


def test_duration_not_a_multiple_of_log_period(tmp_path, capsys):
    err = fails(capsys, "run", scenario(tmp_path, OSC.replace("duration = 1.0", "duration = 1.005")))
    assert "not a multiple of the log period 0.01 s" in err


def test_infinite_duration(tmp_path, capsys):
    assert "time.duration" in fails(capsys, "run", scenario(tmp_path, OSC.replace("duration = 1.0", "duration = inf")))


def test_reference_lacks_signals_the_controller_reads(tmp_path, capsys):
    err = fails(capsys, "run", scenario(tmp_path, QUAD_Z))
    assert "s.toml: reference: controller 'flc' reads reference signal(s) x, dx, d2x, y" in err
    assert "it gives: d2z, dz, z" in err


def test_reference_values_of_wrong_type(tmp_path, capsys):
    err = fails(capsys, "run", scenario(tmp_path, OSC.replace("q = 0.5", 'q = "half"')))
    assert "reference.values.q: expected a finite number, got 'half'" in err


def test_controller_gain_of_wrong_type_in_scenario(tmp_path, capsys):
    err = fails(capsys, "run", scenario(tmp_path, OSC.replace("K = [[20.0, 6.0]]", 'K = "stiff"')))
    assert "s.toml: controller.state-feedback.K: expected a number for 'K'" in err


def test_binary_scenario_file(tmp_path, capsys):
    f = tmp_path / "bin.toml"
    f.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00")
    assert "bin.toml: scenario file is not UTF-8 text" in fails(capsys, "run", f)


def test_scenario_that_is_a_folder(tmp_path, capsys):
    d = tmp_path / "dir.toml"
    d.mkdir()
    assert "scenario file not found (it is a folder)" in fails(capsys, "run", d)


def test_seed_in_scenario_negative(tmp_path, capsys):
    err = fails(capsys, "run", scenario(tmp_path, "seed = -3\n" + OSC))
    assert "seed: Input should be greater than or equal to 0" in err


# -- fuzzy systems and CSV inputs ----------------------------------------------------------------
def test_binary_fis_file(tmp_path, capsys):
    f = tmp_path / "x.fis"
    f.write_bytes(bytes(range(256)))
    assert "x.fis: fuzzy system file is not UTF-8 text" in fails(capsys, "fis", "show", f)


def test_fis_eval_binary_or_empty_csv(tmp_path, capsys):
    c = tmp_path / "in.csv"
    c.write_bytes(b"\xff\xfe\x00\x01")
    assert "in.csv: CSV file is not UTF-8 text" in fails(capsys, "fis", "eval", "tipping", "--input", c)
    c.write_text("service,quality\n")
    assert "in.csv: CSV has a header but no rows" in fails(capsys, "fis", "eval", "tipping", "--input", c)
    c.write_text("service,quality\nnan,3\n")
    assert "non-finite" in fails(capsys, "fis", "eval", "tipping", "--input", c)


def test_fis_eval_bad_grid_and_output(tmp_path, capsys):
    assert "--n must be >= 2" in fails(capsys, "fis", "eval", "tipping", "--grid", "--n", "0")
    assert "--output: not a file in an existing folder" in fails(
        capsys, "fis", "eval", "tipping", "--grid", "--output", tmp_path / "nope" / "o.csv"
    )
    assert "--plot needs a .png" in fails(capsys, "fis", "show", "tipping", "--plot", tmp_path / "m.pdf")


def test_fis_show_writes_nothing_unless_asked(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["fis", "show", "tipping"]) == 0
    assert "tipping: Mamdani system, 2 input(s)" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []
    assert main(["fis", "show", "tipping", "--plot", "m.png"]) == 0
    assert (tmp_path / "m.png").read_bytes()[:4] == b"\x89PNG"


# -- tune flags --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, expect",
    [
        (["--budget", "0"], "--budget must be >= 1, got 0"),
        (["--chains", "0"], "--chains must be >= 1"),
        (["--budget", "2", "--chains", "4"], "--budget (2) must be at least --chains (4)"),
        (["--compare", ","], "--compare is empty"),
    ],
)
def test_tune_flags(tmp_path, capsys, argv, expect):
    assert expect in fails(capsys, "tune", "state-feedback", "--scenario", scenario(tmp_path), *argv)


def test_tune_out_naming_a_file(tmp_path, capsys):
    f = tmp_path / "f"
    f.write_text("")
    assert "exists and is not a folder" in fails(capsys, "tune", "pd", "--scenario", "x.toml", "--out", f)


def test_bad_cost_file(tmp_path, capsys):
    c = tmp_path / "cost.toml"
    c.write_bytes(b"\xff\x00")
    err = fails(capsys, "tune", "state-feedback", "--scenario", scenario(tmp_path), "--cost", c)
    assert "cost.toml: cost file is not UTF-8 text" in err


def test_manifest_untouched_by_failed_run(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "manifest.json").write_text(json.dumps({"old": True}))
    fails(capsys, "run", scenario(tmp_path, OSC.replace("dt = 0.001", "dt = -1.0")), "--out", out)
    assert json.loads((out / "manifest.json").read_text()) == {"old": True}


# -- the terminal ------------------------------------------------------------------------------
def test_show_toml_round_trips_through_run(tmp_path, capsys):
    """`show X --toml > my.toml` is a scenario file that loads to the same resolved scenario."""
    from fuzzyflight.scenarios import builtin_names, load

    for name in builtin_names():
        assert main(["show", name, "--toml"]) == 0
        f = tmp_path / f"{name}.toml"
        f.write_text(capsys.readouterr().out)
        assert load(str(f)).resolved() == load(name).resolved(), name
    assert "--toml applies to scenarios" in fails(capsys, "show", "smc", "--toml")


def test_wide_tables_are_stacked_at_80_columns_and_never_cut(monkeypatch, capsys):
    import pandas as pd
    from rich.console import Console

    from fuzzyflight.report.tables import print_table

    ctrls = ["smc", "flc", "aflc", "afflc"]
    df = pd.DataFrame(
        [
            {
                "metric": "settling_time_payload_z",
                "unit": "s",
                **{c: v for c, v in zip(ctrls, (0.0, float("inf"), 1.2712345, 1.0912345))},
                **{f"{c} paper": p for c, p in zip(ctrls, (3.6, 5.8, 4.1, 2.6))},
            },
            {
                "metric": "peak_deviation_payload_z",
                "unit": "m",
                **{c: v for c, v in zip(ctrls, (0.006329, 0.9811, 0.1839, 0.1579))},
                **{f"{c} paper": p for c, p in zip(ctrls, (0.18, 0.32, 0.23, 0.14))},
            },
        ]
    )
    df = df[["metric", "unit"] + [x for c in ctrls for x in (c, f"{c} paper")]]
    df.attrs["notes"] = [(0, "smc", "0: the signal never left the settling band in this window")]
    con = Console(width=80, record=True, force_terminal=False)
    print_table(con, df, "Table 2")
    text = con.export_text()
    assert all(len(line) <= 80 for line in text.splitlines())
    assert "…" not in text and "Table 2 (1/" in text
    for cell in (
        "settling_time_payload_z",
        "peak_deviation_payload_z",
        "0.006329",
        "0.9811",
        "1.271",
        "∞",
        "0 (a)",
        "(a) 0: the signal never left",
    ):
        assert cell in text, cell
    # "flc" stays in the same part as "flc paper"
    for part in text.split("Table 2 (")[1:]:
        for c in ctrls:
            assert bool(re.search(rf"┃ +{c} +┃", part)) == bool(re.search(rf"┃ +{c} paper +┃", part))


def test_tune_tables_fit_80_columns_and_never_cut():
    import pandas as pd
    from rich.console import Console

    from fuzzyflight.tuning.cli import _print_df

    gains = {f"gain_{i}": 1.0 / 7.0 * (i + 1) for i in range(12)}
    df = pd.DataFrame([{"controller": "afflc", **gains, "K": [0.123456, 2.5, 1e-5]}])
    con = Console(width=80, record=True, force_terminal=False)
    _print_df(con, df, "afflc on quadrotor-payload (lahc)")
    text = con.export_text()
    assert all(len(line) <= 80 for line in text.splitlines())
    assert "…" not in text and "(1/" in text
    for cell in ("gain_0", "gain_11", "0.1429", "1.714", "[0.1235, 2.5, 1e-05]"):
        assert cell in text, cell
    assert text.count("afflc") >= 2  # the key column is repeated in every stacked part
