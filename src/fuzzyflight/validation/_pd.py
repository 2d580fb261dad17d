"""A PD(+feed-forward) position controller with scalar tunable gains, for tuning tests.

``u = u0 + kp (q_ref − q) + kd (v_ref − v)`` on the first input, where ``q`` and ``v`` are the
first two measured outputs (read by name), ``q_ref`` the reference signal named like ``q`` and
``v_ref`` its derivative ``d<q>`` (or a reference named like ``v``; zero when absent). Works with
the 2-state validation plants (damped oscillator, double integrator).
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from ..core.controller import Controller, Outputs
from ..core.errors import ConfigError
from ..core.params import param
from ..core.pytree import pytree_dataclass, static


@pytree_dataclass
class PD(Controller):
    """Proportional-derivative control of a position/velocity pair."""

    name: ClassVar[str] = "pd"
    description: ClassVar[str] = "u = u0 + kp (q_ref - q) + kd (v_ref - v), 2-state validation plants"
    plants: ClassVar[tuple[str, ...]] = ("damped-oscillator", "double-integrator")
    kp: jnp.ndarray = param(
        1.0,
        unit="N/m",
        doc="proportional gain",
        bounds=(0.0, 1e6),
        tunable=True,
        scale="log",
        tune_bounds=(0.1, 1000.0),
    )
    kd: jnp.ndarray = param(
        1.0,
        unit="N·s/m",
        doc="derivative gain",
        bounds=(0.0, 1e6),
        tunable=True,
        scale="log",
        tune_bounds=(0.01, 100.0),
    )
    u0: jnp.ndarray = param(
        0.0,
        unit="N",
        doc="feed-forward force",
        bounds=(-1e6, 1e6),
        tunable=True,
        scale="linear",
        tune_bounds=(-5.0, 5.0),
    )
    ref_names: tuple[str, ...] = static(())
    outputs: Outputs | None = static(None)

    @classmethod
    def create(cls, plant, control_period, *, kp, kd, u0):
        outs = tuple(s.name for s in plant.output_signals)
        if len(outs) < 2:
            raise ConfigError(f"pd needs a position and a velocity output, plant {plant.name!r} has {outs}")
        return cls(kp=kp, kd=kd, u0=u0, ref_names=outs[:2], outputs=Outputs.of(plant))

    def init(self, y0, r0):
        return ()

    def step(self, state, t, y, r, key):
        q_ref = r.get(self.ref_names[0], jnp.zeros(()))
        v_ref = r.get("d" + self.ref_names[0], r.get(self.ref_names[1], jnp.zeros(())))
        q, v = self.outputs.values(y, *self.ref_names)
        u = self.u0 + self.kp * (q_ref - q) + self.kd * (v_ref - v)
        return state, jnp.atleast_1d(u), {}
