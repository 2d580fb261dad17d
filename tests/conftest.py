"""Shared fixtures: small scenarios built from dictionaries."""

from __future__ import annotations

import copy

import pytest

import fuzzyflight  # noqa: F401  (enables float64)
from fuzzyflight.scenarios import from_dict

BASE = {
    "name": "test-oscillator",
    "controllers": ["state-feedback"],
    "time": {"duration": 2.0, "dt": 0.01, "control_period": 0.01, "log_period": 0.01},
    "plant": {"name": "damped-oscillator"},
    "controller": {"state-feedback": {"K": [[0.0, 0.0]], "u0": [0.0]}},
    "initial_state": {"q": 1.0},
}


def scenario_dict(**changes):
    """A deep copy of :data:`BASE` with top-level keys replaced (``None`` deletes)."""
    d = copy.deepcopy(BASE)
    for k, v in changes.items():
        if v is None:
            d.pop(k, None)
        else:
            d[k] = v
    return d


@pytest.fixture(name="scenario_dict")
def _scenario_dict():
    return scenario_dict


@pytest.fixture
def make_scenario():
    def make(**changes):
        return from_dict(scenario_dict(**changes), source="test.toml")

    return make
