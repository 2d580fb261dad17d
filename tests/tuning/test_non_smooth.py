"""A gradient method told what it cannot see: a piecewise-constant cost term is reported with its
smooth equivalent (API and command line)."""

from __future__ import annotations

from fuzzyflight.cli import main
from fuzzyflight.tuning import NON_SMOOTH, cost_from_dict, tune

COST = """[cost]
[[cost.terms]]
kind = "rmse"
signals = ["state.q"]
references = ["ref.q"]
[[cost.terms]]
kind = "saturation_time"
signals = ["cmd.F"]
weight = 0.1
upper = 0.2
"""


def _cost():
    import tomllib

    return cost_from_dict(tomllib.loads(COST)["cost"])


def test_a_gradient_method_reports_the_terms_it_cannot_see(pd_scenario):
    res = tune("pd", pd_scenario, method="adam", budget=2, cost=_cost(), options={"learning_rate": 0.3})
    expected = {"saturation_time": "control_energy"}
    assert res.settings["non_smooth"] == {"saturation_time": NON_SMOOTH["saturation_time"]} == expected


def test_the_command_line_names_the_smooth_equivalent(pd_path, tmp_path, capsys):
    (tmp_path / "cost.toml").write_text(COST)
    rc = main(
        [
            "tune",
            "pd",
            "--scenario",
            str(pd_path),
            "--method",
            "adam",
            "--budget",
            "2",
            "--quiet",
            "--cost",
            str(tmp_path / "cost.toml"),
            "--out",
            str(tmp_path / "out"),
        ]
    )
    out = capsys.readouterr().out
    assert rc == 0
    assert "'saturation_time' is piecewise constant" in " ".join(out.split()) and "'control_energy'" in out
