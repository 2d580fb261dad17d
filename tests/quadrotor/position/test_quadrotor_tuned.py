"""The shipped tuned gains (``tuned_gains.toml``): registered for the plant (``run --tuned``), headed
by the exact command that wrote them, and rebuilt by the same writer the ``table3`` experiment (and its
alias ``tune --table3``) uses."""

from __future__ import annotations

import re
import shlex
import tomllib

import pytest

from fuzzyflight.cli import build_parser, main
from fuzzyflight.core import registry
from fuzzyflight.experiments import load_gains, run_experiment
from fuzzyflight.quadrotor.position.table3 import DEFAULT_CONTROLLERS, table3
from fuzzyflight.quadrotor.position.tuned import tuned_gains_path

HEADER = re.compile(r"^#   (fuzzyflight tune --table3 .*)$", re.M)
COUNTS = re.compile(r"^# (\S+): cost (\S+) -> (\S+) in (\d+) evaluations$", re.M)


def test_the_plugin_registers_the_shipped_file_for_its_plant():
    assert registry.tuned_gains_file("quadrotor-6dof") == tuned_gains_path()
    gains = load_gains(tuned_gains_path())
    assert tuple(gains) == DEFAULT_CONTROLLERS
    from fuzzyflight.scenarios import load

    sc = load("quadrotor-payload-onpath")
    for name, g in gains.items():  # every value is a declared, in-range gain of that controller
        ctrl = sc.controller(name).with_gains(**g)
        assert all(float(getattr(ctrl, k)) == pytest.approx(v, rel=1e-15) for k, v in g.items())


def test_the_header_is_a_valid_command_with_one_budget_for_every_controller():
    text = tuned_gains_path().read_text()
    cmd = HEADER.search(text).group(1)
    args = build_parser().parse_args(shlex.split(cmd)[1:])
    assert args.command == "tune" and args.table3 and args.controller is None and args.budget >= 100
    counts = COUNTS.findall(text)
    assert [c[0] for c in counts] == list(DEFAULT_CONTROLLERS)
    assert {int(c[3]) for c in counts} == {args.budget}  # equal terms: the same budget for each
    assert all(float(best) <= float(start) for _, start, best, _ in counts)


PD = """
name = "pd-step"
controllers = ["pd"]
[time]
duration = 2.0
dt = 0.01
log_period = 0.05
[plant]
name = "damped-oscillator"
[controller.pd]
kp = 0.2
kd = 0.02
[reference]
kind = "setpoint"
values = { q = 0.0 }
[initial_state]
q = 1.0
"""


def test_table3_writes_the_tuned_gains_file_with_its_command(tmp_path):
    sc = tmp_path / "pd.toml"
    sc.write_text(PD)
    out = tmp_path / "t3"
    _, results = table3(
        str(sc),
        ("pd",),
        budget=4,
        chains=2,
        history_length=3,
        seed=1,
        cost={"terms": [{"kind": "ise", "signals": ["q"]}]},
        out=out,
    )
    text = (out / "tuned_gains.toml").read_text()
    cmd = HEADER.search(text).group(1)
    assert cmd == f"fuzzyflight tune --table3 pd --scenario {sc} --budget 4 --chains 2 --history 3 --seed 1"
    args = build_parser().parse_args(shlex.split(cmd)[1:])
    assert (args.budget, args.chains, args.history, args.seed, args.scenario) == (4, 2, 3, 1, str(sc))
    assert "1 x ise(whole run)" in text
    assert (
        load_gains(out / "tuned_gains.toml")
        == tomllib.loads((out / "pd" / "best_gains.toml").read_text())["controller"]
    )
    assert load_gains(out / "tuned_gains.toml")["pd"] == results["pd"].best_gains
    assert COUNTS.findall(text) == [("pd", f"{results['pd'].initial_cost:.4g}", f"{results['pd'].best_cost:.4g}", "4")]


def test_table3_is_an_experiment_of_the_plugin_and_tune_table3_its_alias(tmp_path, capsys):
    assert "table3" in registry.experiments()
    sc = tmp_path / "pd.toml"
    sc.write_text(PD)
    cost = tmp_path / "cost.toml"
    cost.write_text('[cost]\nterms = [{ kind = "ise", signals = ["q"] }]\n')
    options = dict(scenario=str(sc), controllers=["pd"], budget=4, chains=2, history_length=3, seed=1, cost=str(cost))
    out, rep = run_experiment("table3", tmp_path / "exp", {**options, "quiet": True})
    direct, results = table3(str(sc), ("pd",), budget=4, chains=2, history_length=3, seed=1, cost=str(cost))
    row = rep.tables["table3"].iloc[0]
    assert (row.controller, row.evaluations, row.cost_best) == ("pd", 4, direct.iloc[0].cost_best)
    assert load_gains(out / "tuned_gains.toml")["pd"] == results["pd"].best_gains
    files = {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()}
    assert {"tuned_gains.toml", "pd/best_gains.toml", "pd/summary.json", "table3.csv", "report.html"} <= files
    alias = tmp_path / "alias"
    argv = ["tune", "--table3", "pd", "--scenario", str(sc), "--budget", "4", "--chains", "2", "--history", "3"]
    assert main([*argv, "--seed", "1", "--cost", str(cost), "--out", str(alias), "--quiet"]) == 0
    assert (alias / "tuned_gains.toml").read_text() == (out / "tuned_gains.toml").read_text()
    assert "table3" in capsys.readouterr().out
