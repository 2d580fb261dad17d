"""Shared campaign fixtures: a 2-s oscillator scenario and a small campaign over it."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

import fuzzyflight  # noqa: F401  (float64)

HERE = Path(__file__).parent
SCENARIO = str(HERE / "osc-short.toml")

#: 2 grid points × 6 replicates = 12 runs of one controller; plant, scenario and gain paths.
BASE = {
    "name": "osc-mc",
    "scenarios": [SCENARIO],
    "controllers": ["pd"],
    "runs": 6,
    "seed": 7,
    "chunk_size": 4,
    "params": {
        "plant.k": {"dist": "uniform", "rel": 0.2},
        "controller.pd.kp": {"dist": "grid", "values": [10.0, 20.0]},
        "scenario.noise.q": {"dist": "loguniform", "low": 1e-4, "high": 1e-2},
        "scenario.events.0.value": {"dist": "normal", "std": 0.1},
    },
}


def campaign_dict(**changes):
    d = copy.deepcopy(BASE)
    d.update(changes)
    return d


@pytest.fixture(scope="session")
def reference_store(tmp_path_factory):
    """The base campaign run locally in chunks of 4: the reference every other store must equal."""
    from fuzzyflight.campaign import Campaign, load_results, run_campaign

    out = tmp_path_factory.mktemp("ref") / "store"
    run_campaign(Campaign.from_dict(campaign_dict()), out)
    return out, load_results(out)
