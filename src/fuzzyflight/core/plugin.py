"""The core's own registry entries: validation plants and controllers, generic references,
the generic scenarios and metric kinds. Loaded first, like any other plugin."""

from __future__ import annotations

from importlib import resources


def register(reg) -> None:
    from ..validation import PD, DampedOscillator, DoubleIntegrator, RigidBody12, StateFeedback, UnstableFirstOrder
    from . import metrics, reference

    for cls in (DampedOscillator, DoubleIntegrator, RigidBody12, UnstableFirstOrder):
        reg.plant(cls)
    reg.controller(StateFeedback)
    reg.controller(PD)
    reg.reference(reference.Setpoint)
    reg.reference(reference.WaveformReference)
    reg.scenarios(resources.files("fuzzyflight.scenarios") / "core")
    metrics.register_core(reg)
