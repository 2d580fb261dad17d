"""Seed 002: flexible air-breathing hypersonic vehicle (FAHV) with adaptive fuzzy control,
minimal learning parameters and saturation compensation. See ``docs/hypersonic.md``.

Its plugin hook :func:`register` (entry point ``fuzzyflight.plugins: hypersonic``) registers the
plant ``fahv``, the controllers ``fahv-afc`` and ``fahv-afc-noaux``, the scenarios
``hypersonic-*``, the figures and the tables (imported only when a report is drawn).
Importing the package registers nothing.
"""

from __future__ import annotations

from importlib import resources as _resources

from ._controllers import CONTROLLERS, AuxiliarySystems, FahvAFC, FahvAFCAux, FahvAFCNoAux, NoCompensation
from ._model import FAHV
from ._trim import Trim, linearize, solve_trim, trim


def register(reg) -> None:
    """Plugin hook: fill the fuzzyflight registry ``reg`` with this vehicle's entries."""
    reg.plant(FAHV)
    for c in CONTROLLERS:
        reg.controller(c)
    reg.scenarios(_resources.files(__name__) / "scenarios")
    reg.figures(FAHV.name, "fuzzyflight.hypersonic._figures:figures")
    reg.tables(FAHV.name, "fuzzyflight.hypersonic._metrics:tables")


__all__ = ["register", "FAHV", "FahvAFC", "FahvAFCAux", "FahvAFCNoAux", "AuxiliarySystems", "NoCompensation",
           "Trim", "trim", "solve_trim", "linearize"]
