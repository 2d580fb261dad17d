"""Bad campaign specs are rejected before anything compiles, with the key and a clear message."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from fuzzyflight.campaign import Campaign, load_spec
from fuzzyflight.core.errors import ConfigError

from .conftest import campaign_dict


def bad(match: str, key: str | None = None, **changes):
    with pytest.raises(ConfigError, match=match) as e:
        Campaign.from_dict(campaign_dict(**changes), source="spec.toml")
    if key is not None:
        assert e.value.key == key
    assert e.value.source is not None and e.value.source.startswith("spec.toml")
    return e.value


def params(**p):
    return {k.replace("__", "."): v for k, v in p.items()}


def test_unknown_paths_suggest_the_closest():
    e = bad(
        "unknown parameter path 'plant.kk'; did you mean 'plant.k'",
        "params.plant.kk",
        params=params(plant__kk={"dist": "uniform", "rel": 0.1}),
    )
    assert "controller.<name>.<gain>" in str(e)
    bad("did you mean 'controller.pd.kp'", params={"controller.pd.kpp": {"dist": "uniform", "low": 1, "high": 2}})
    bad("did you mean 'scenario.noise.q'", params={"scenario.noise.qq": {"dist": "uniform", "low": 0, "high": 1}})
    bad(
        "unknown parameter path 'scenario.events.3.value'",
        params={"scenario.events.3.value": {"dist": "uniform", "low": 0, "high": 1}},
    )
    bad("unknown parameter path 'vehicle.m'", params={"vehicle.m": {"dist": "uniform", "low": 0, "high": 1}})


def test_controller_paths_must_belong_to_a_run_controller():
    bad(
        "controller 'state-feedback' is not run by this campaign",
        params={"controller.state-feedback.u0[0]": {"dist": "uniform", "low": 0, "high": 1}},
    )


@pytest.mark.parametrize(
    "p, match",
    [
        ({"dist": "uniform", "low": 3.0, "high": 3.0}, r"finite low < high, got \[3.0, 3.0\]"),
        (
            {"dist": "uniform", "low": -1.0, "high": 2.0},
            r"draws reach \[-1, 2\], outside the declared range \[0, 1e\+09\] N/m",
        ),
        ({"dist": "loguniform", "low": 0.0, "high": 2.0}, "loguniform needs low > 0"),
        ({"dist": "normal", "std": 1.0}, r"normal\(mean, std\) reaches .* truncate it with low/high"),
        ({"dist": "normal", "std": 1.0, "low": 3.0, "high": 2.0}, "truncation needs low < high"),
        ({"dist": "uniform", "rel": 0.0}, "empty interval"),
        ({"dist": "grid", "values": [1.0, 1.0]}, "distinct"),
        ({"dist": "grid", "low": 1.0, "high": 2.0}, r"'grid' needs \{values\} or \{high, low, n\}"),
        ({"dist": "choice", "values": [1.0, -5.0]}, "outside the declared range"),
        ({"dist": "uniform", "low": 1.0, "high": 2.0, "std": 1.0}, "'uniform' needs"),
        ({"dist": "beta", "low": 1.0, "high": 2.0}, "Input should be"),
    ],
)
def test_impossible_bounds(p, match):
    bad(match, "params.plant.k" if p["dist"] != "beta" else "params.plant.k.dist", params={"plant.k": p})


def test_zero_runs_and_empty_lists():
    bad("runs must be >= 1", "runs", runs=0)
    bad("runs must be >= 1", "runs", runs=-3)
    bad("at least 1 item", "scenarios", scenarios=[])
    bad("unknown key", "sampler_kind", sampler_kind="lhs")


def test_unknown_names():
    bad("unknown controller 'pdd'", "controllers.0", controllers=["pdd"])
    with pytest.raises(ConfigError, match="missing.toml: scenario file not found"):
        Campaign.from_dict(campaign_dict(scenarios=["missing.toml"]), source="spec.toml")


def test_array_parameters_need_an_index_inside_their_shape():
    sf = dict(controllers=["state-feedback"])
    bad(
        r"is an array of shape \(1, 2\); address one element",
        **sf,
        params={"controller.state-feedback.K": {"dist": "uniform", "low": 0, "high": 1}},
    )
    bad(
        r"index \[0, 2\] is outside the shape \(1, 2\)",
        **sf,
        params={"controller.state-feedback.K[0,2]": {"dist": "uniform", "low": 0, "high": 1}},
    )
    bad("bad parameter name", **sf, params={"controller.state-feedback.K[x]": {"dist": "uniform", "low": 0, "high": 1}})
    camp = Campaign.from_dict(
        campaign_dict(**sf, params={"controller.state-feedback.K[0,1]": {"dist": "uniform", "low": 5.0, "high": 7.0}})
    )
    assert camp.n_runs == 6


def test_relative_scenario_paths_resolve_against_the_spec_file(tmp_path):
    (tmp_path / "sub").mkdir()
    scen = tmp_path / "sub" / "s.toml"
    from .conftest import SCENARIO

    scen.write_text(open(SCENARIO).read())
    spec = tmp_path / "c.toml"
    spec.write_text('name = "c"\nscenarios = ["sub/s.toml"]\nruns = 2\n')
    assert load_spec(spec).scenarios == [str(tmp_path / "sub" / "s.toml")]
    assert Campaign.load(spec).n_runs == 4  # the scenario's two controllers


def test_cli_rejects_a_bad_spec_in_one_line(tmp_path):
    spec = tmp_path / "bad.toml"
    from .conftest import SCENARIO

    spec.write_text(
        f'name = "bad"\nscenarios = ["{SCENARIO}"]\nruns = 4\n[params."plant.mm"]\ndist = "uniform"\nrel = 0.2\n'
    )
    env = {**os.environ, "FUZZYFLIGHT_JAX_CACHE": "0"}
    p = subprocess.run(
        [sys.executable, "-m", "fuzzyflight.cli", "campaign", "run", str(spec), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert p.returncode == 2
    assert "did you mean 'plant.m'" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()


def test_shipped_example_specs_validate():
    from pathlib import Path

    root = Path(__file__).parents[2] / "examples" / "campaigns"
    sizes = {p.stem: Campaign.load(p).n_runs for p in sorted(root.glob("*.toml"))}
    assert sizes == {
        "afflc-sensitivity": 120,
        "attitude-disturbance-sweep": 240,
        "effort-accuracy": 800,
        "payload-mismatch": 400,
    }
