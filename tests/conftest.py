"""Shared fixtures: small scenarios built from dictionaries."""

from __future__ import annotations

import copy
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

import fuzzyflight  # noqa: F401  (enables float64)
from fuzzyflight.cli import _enable_compilation_cache
from fuzzyflight.scenarios import from_dict

# One compilation cache for the whole test session, in a temporary folder shared by the xdist
# workers and the subprocesses they start: the suite never reads or writes the user's cache
# (~/.cache/fuzzyflight), so every run of it starts as cold as a fresh machine. Tests that need
# no cache or their own set FUZZYFLIGHT_JAX_CACHE themselves (subprocesses). The tests that call the
# Python API use it too, as the command line does: a program one worker compiled, the other loads.
CACHE = Path(tempfile.gettempdir()) / f"fuzzyflight-tests-{os.environ.get('PYTEST_XDIST_TESTRUNUID', os.getpid())}"
os.environ.setdefault("FUZZYFLIGHT_JAX_CACHE", str(CACHE))
_enable_compilation_cache()

# Property tests draw the same examples in every run (derandomized): the suite gives the same
# verdict each time, and a failing example found while developing is kept as an explicit case.
settings.register_profile("fuzzyflight", derandomize=True, database=None, deadline=None)
settings.load_profile("fuzzyflight")


def pytest_collection_modifyitems(config, items):
    """The files that hold slow-marked tests first (a stable sort, the same in every worker): the
    suite is distributed by file (``--dist loadfile``, so a module's fixtures and compiled programs
    are made once), and the two workers then start on the long files and end on the short ones,
    instead of one of them ending alone on a long file."""
    slow = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow)


def pytest_sessionfinish(session):
    if not hasattr(session.config, "workerinput"):  # the controller, after every worker is done
        shutil.rmtree(CACHE, ignore_errors=True)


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
