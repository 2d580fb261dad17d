"""Registries of plants, controllers and reference generators, looked up by name.

Built-in entries are registered by importing the vehicle packages listed in
``_VEHICLE_MODULES``; user code registers its own with :func:`register_plant`,
:func:`register_controller` and :func:`register_reference`.
"""

from __future__ import annotations

import importlib

from .errors import UnknownNameError

# Vehicle packages whose import registers their plants and controllers.
_VEHICLE_MODULES: tuple[str, ...] = ("fuzzyflight.quadrotor",)
_loaded = False
_plants: dict[str, type] = {}
_controllers: dict[str, type] = {}
_references: dict[str, type] = {}


def _ensure() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    from . import reference as _ref
    from .validation import PD, DampedOscillator, DoubleIntegrator, RigidBody12, StateFeedback, UnstableFirstOrder

    for cls in (DampedOscillator, DoubleIntegrator, RigidBody12, UnstableFirstOrder):
        register_plant(cls)
    register_controller(StateFeedback)
    register_controller(PD)
    for cls in (_ref.Setpoint, _ref.WaveformReference, _ref.Helix):
        register_reference(cls)
    for mod in _VEHICLE_MODULES:
        importlib.import_module(mod)


def register_plant(cls: type) -> type:
    """Register a :class:`~fuzzyflight.plant.Plant` subclass under ``cls.name`` (usable as a decorator)."""
    _plants[cls.name] = cls
    return cls


def register_controller(cls: type) -> type:
    """Register a :class:`~fuzzyflight.controller.Controller` subclass under ``cls.name``."""
    _controllers[cls.name] = cls
    return cls


def register_reference(cls: type) -> type:
    """Register a :class:`~fuzzyflight.reference.Reference` subclass under ``cls.kind``."""
    _references[cls.kind] = cls
    return cls


def plant(name: str, **kw: str | None) -> type:
    _ensure()
    if name not in _plants:
        raise UnknownNameError("plant", name, list(_plants), **kw)
    return _plants[name]


def controller(name: str, **kw: str | None) -> type:
    _ensure()
    if name not in _controllers:
        raise UnknownNameError("controller", name, list(_controllers), **kw)
    return _controllers[name]


def reference(kind: str, **kw: str | None) -> type:
    _ensure()
    if kind not in _references:
        raise UnknownNameError("reference kind", kind, list(_references), **kw)
    return _references[kind]


def plants() -> dict[str, type]:
    _ensure()
    return dict(_plants)


def controllers() -> dict[str, type]:
    _ensure()
    return dict(_controllers)


def references() -> dict[str, type]:
    _ensure()
    return dict(_references)
