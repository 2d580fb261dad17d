"""Seed 002: flexible air-breathing hypersonic vehicle (FAHV) with adaptive fuzzy control,
minimal learning parameters and saturation compensation. See ``docs/hypersonic.md``.

Its plugin hook :func:`register` (entry point ``fuzzyflight.plugins: hypersonic``) registers the
plant ``fahv``, the controllers ``fahv-afc`` and ``fahv-afc-noaux``, the scenarios
``hypersonic-*``, the figures and the tables (imported only when a report is drawn).
Importing the package registers nothing.
"""

from __future__ import annotations

from importlib import resources as _resources

from fuzzyflight.core.lazy import lazy_namespace as _lazy_namespace

#: Public name → the private module that defines it (imported on first access, PEP 562: the
#: registry names this vehicle's plant and controllers without importing them).
_EXPORTS = {
    "FahvAFC": "_controllers",
    "FahvAFCAux": "_controllers",
    "FahvAFCNoAux": "_controllers",
    "AuxiliarySystems": "_controllers",
    "NoCompensation": "_controllers",
    "FAHV": "_model",
    "Trim": "_trim",
    "trim": "_trim",
    "solve_trim": "_trim",
    "linearize": "_trim",
}


__getattr__, __dir__ = _lazy_namespace(__name__, {n: (f".{m}", n) for n, m in _EXPORTS.items()}, globals())


def register(reg) -> None:
    """Plugin hook: fill the fuzzyflight registry ``reg`` with this vehicle's entries (the plant
    and controllers by name: their modules are imported when a scenario uses them)."""
    reg.plant(f"{__name__}._model:FAHV", name="fahv")
    reg.controller(f"{__name__}._controllers:FahvAFCAux", name="fahv-afc")
    reg.controller(f"{__name__}._controllers:FahvAFCNoAux", name="fahv-afc-noaux")
    reg.scenarios(_resources.files(__name__) / "scenarios")
    reg.figures("fahv", "fuzzyflight.hypersonic._figures:figures")
    reg.tables("fahv", "fuzzyflight.hypersonic._metrics:tables")


__all__ = [
    "register",
    "FAHV",
    "FahvAFC",
    "FahvAFCAux",
    "FahvAFCNoAux",
    "AuxiliarySystems",
    "NoCompensation",
    "Trim",
    "trim",
    "solve_trim",
    "linearize",
]
