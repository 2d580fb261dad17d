"""Short scenarios for the tuner tests: PD control of the damped oscillator (3 s, coarse logs)."""

from __future__ import annotations

import pytest

import fuzzyflight  # noqa: F401  (float64)
from fuzzyflight.scenarios import from_dict

#: A deliberately bad start: kp = 0.2, kd = 0.02 barely moves the mass from q = 1 m to 0.
PD_TOML = """
name = "pd-step"
controllers = ["pd"]
seed = 0

[time]
duration = 3.0
dt = 0.01
control_period = 0.01
log_period = 0.05

[plant]
name = "damped-oscillator"

[controller.pd]
kp = 0.2
kd = 0.02
u0 = 0.0

[reference]
kind = "setpoint"
values = { q = 0.0 }
units = { q = "m" }

[initial_state]
q = 1.0

[bounds]
q = [-3.0, 3.0]

[[metrics]]
kind = "rmse"
signals = ["state.q"]
references = ["ref.q"]
"""


@pytest.fixture
def pd_path(tmp_path):
    p = tmp_path / "pd-step.toml"
    p.write_text(PD_TOML)
    return p


@pytest.fixture
def pd_scenario(pd_path):
    from fuzzyflight.scenarios import load

    return load(pd_path)


@pytest.fixture
def sf_scenario():
    """State feedback (array gain K, not declared tunable) on the same plant."""
    return from_dict(
        {
            "name": "sf",
            "controllers": ["state-feedback"],
            "time": {"duration": 2.0, "dt": 0.01, "log_period": 0.05},
            "plant": {"name": "damped-oscillator"},
            "controller": {"state-feedback": {"K": [[1.0, 0.5]], "u0": [0.0]}},
            "initial_state": {"q": 1.0},
            "reference": {"kind": "setpoint", "values": {"q": 0.0}},
        },
        source="sf.toml",
    )
