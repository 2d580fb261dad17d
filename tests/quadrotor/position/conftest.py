"""Shared, cached closed-loop runs for the quadrotor tests (compiled once per controller)."""

from __future__ import annotations

import functools

import pytest

from fuzzyflight.core import metrics as fm
from fuzzyflight.core.sim import simulate
from fuzzyflight.scenarios import load


@functools.cache
def run(scenario: str, controller: str, seed: int = 0):
    """(trajectory, {metric: value}) of one controller on a built-in scenario."""
    sc = load(scenario)
    plant = sc.true_plant()
    tr = simulate(plant, sc.controller(controller), sc.setup(plant), seed)
    return tr, {m.metric: m.value for m in fm.evaluate(tr, sc.spec.metrics)}


@pytest.fixture(scope="session")
def payload():
    return {c: run("quadrotor-payload", c) for c in ("smc", "fl-nominal", "aflc", "afflc")}


@pytest.fixture(scope="session")
def qrun():
    """The cached :func:`run` (scenario, controller, seed) → (trajectory, metrics)."""
    return run
