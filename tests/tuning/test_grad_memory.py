"""The memory of a gradient through the checkpointed closed loop grows with the log samples, not
with the control steps: a 60-s run at 1 kHz keeps its 6000 log-sample carries, not 60 000 steps of
residuals (XLA's buffer assignment of the compiled gradient, ``memory_analysis``)."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from fuzzyflight.runtime import fast_loop
from fuzzyflight.scenarios import from_dict


def _gradient_temp_bytes(duration: float, log_period: float, checkpoint: bool) -> int:
    sc = from_dict(
        {
            "name": "pd-1khz",
            "controllers": ["pd"],
            "time": {"duration": duration, "dt": 0.001, "control_period": 0.001, "log_period": log_period},
            "plant": {"name": "damped-oscillator"},
            "controller": {"pd": {"kp": 4.0, "kd": 2.0}},
            "reference": {"kind": "setpoint", "values": {"q": 0.0}},
            "initial_state": {"q": 1.0},
            "noise": {"q": 0.001},
        }
    )
    plant = sc.true_plant()
    setup = sc.setup(plant)
    ctrl = sc.controller("pd")
    key = jax.random.key(0)

    def loss(kp):
        run = dataclasses.replace(ctrl, kp=kp)
        out = fast_loop.grouped_closed_loop(plant, (run,), setup, key, checkpoint=checkpoint)[0]
        return jnp.sum(out["logs"]["x"] ** 2)

    return jax.jit(jax.grad(loss)).lower(jnp.asarray(4.0)).compile().memory_analysis().temp_size_in_bytes


def test_a_checkpointed_gradient_keeps_log_samples_not_steps():
    full = _gradient_temp_bytes(60.0, 0.01, checkpoint=False)
    kept = _gradient_temp_bytes(60.0, 0.01, checkpoint=True)
    coarse = _gradient_temp_bytes(60.0, 0.1, checkpoint=True)
    # 60 000 steps of residuals against 6000 carries (measured 1.79 against 0.35 MiB)
    assert kept < full / 3, (kept, full)
    # ten times fewer log samples, the same steps: the memory follows the samples (0.04 MiB)
    assert coarse < kept / 4, (coarse, kept)
