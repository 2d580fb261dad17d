"""Declarative scenarios: load a TOML file (or a built-in by name), validate it, and build
the plant, the controllers and the run-time :class:`~fuzzyflight.core.run_setup.Setup`.

>>> from fuzzyflight.scenarios import load
>>> sc = load("oscillator-regulation")
>>> plant = sc.true_plant(); ctrl = sc.controller("state-feedback")
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ..core import registry
from ..core import tomlio as _toml
from ..core.config import format_validation_error
from ..core.controller import Controller
from ..core.errors import ConfigError
from ..core.plant import Plant
from ..core.reference import Reference
from ..core.run_setup import Channels, Events, Setup, Timing
from ..core.signals import names, waveform
from ..runtime.devices import jit
from ..runtime.devices import to_device as _device
from ._schema import MetricSpec, ScenarioSpec

__all__ = ["Scenario", "load", "builtin_names", "from_dict", "disturbance_channels", "MetricSpec", "ScenarioSpec"]

_REL = 1e-9  # tolerance for "multiple of" checks


#: x0 of a plant in one (cached) compilation instead of a dozen eager ones
_initial_state = jit(lambda plant: plant.initial_state())


def disturbance_channels(cls: type) -> dict[str, tuple]:
    """The signals a ``[[disturbances]]`` channel ``<group>.<name>`` can name, by group."""
    return {"dynamics": cls.disturbance_signals, "input": cls.input_signals, "output": cls.output_signals}


def _disturbance_groups(spec, cls: type) -> dict[str, dict[int, list[int]]]:
    """``{group: {signal index: [entry indices, in file order]}}`` of the ``[[disturbances]]``
    entries: the Setup has one waveform per disturbed signal (in signal order) whose terms are
    that signal's entries."""
    sigs = {g: names(v) for g, v in disturbance_channels(cls).items()}
    acc: dict[str, dict[int, list[int]]] = {g: {} for g in sigs}
    for i, d in enumerate(spec.disturbances):
        group, _, sig = d.channel.partition(".")
        acc[group].setdefault(sigs[group].index(sig), []).append(i)
    return acc


def builtin_names() -> list[str]:
    """Names of the registered scenarios (the core's and every plugin's)."""
    return registry.scenario_names()


def load(name_or_path: str | Path) -> "Scenario":
    """Load a built-in scenario by name or a TOML file by path, validated.

    Raises
    ------
    ConfigError
        Naming the file, the key and what was expected.
    """
    s = str(name_or_path)
    path = Path(s)
    if path.suffix == ".toml" or path.exists():
        text, source = _toml.read_text(path, "scenario file"), str(path)
    else:
        res = registry.scenario_file(s)
        text, source = res.read_text(), f"<builtin>/{s}.toml"
    return from_dict(_toml.parse(text, source), source=source)


def from_dict(data: dict[str, Any], *, source: str = "<dict>") -> "Scenario":
    """Validate a scenario given as a (TOML-shaped) dictionary."""
    try:
        spec = ScenarioSpec.model_validate(data)
    except ValidationError as e:
        key, msg = format_validation_error(e, ScenarioSpec)
        raise ConfigError(msg, source=source, key=key) from None
    sc = Scenario(spec=spec, source=source)
    sc.check()
    return sc


def _multiple(a: float, b: float) -> int | None:
    """``a / b`` when it is (numerically) a positive integer, else ``None``."""
    n = round(a / b)
    return n if n >= 1 and abs(n * b - a) <= _REL * max(abs(a), 1e-300) * 10 + 1e-12 * b else None


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A validated scenario (see ``docs/scenarios.md`` for the file format)."""

    spec: ScenarioSpec
    source: str = "<dict>"

    # -- identity ---------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.spec.name

    def resolved(self) -> dict[str, Any]:
        """The scenario with every default filled in (JSON-compatible)."""
        return self.spec.model_dump(mode="json")

    def digest(self) -> str:
        """SHA-256 of the resolved scenario (stable across key order)."""
        return hashlib.sha256(json.dumps(self.resolved(), sort_keys=True).encode()).hexdigest()

    # -- checks -----------------------------------------------------------------------
    def _err(self, msg: str, key: str) -> ConfigError:
        return ConfigError(msg, source=self.source, key=key)

    def timing(self) -> Timing:
        ts = self.spec.time
        Tc = ts.control_period or ts.dt
        Tl = ts.log_period or Tc
        n_sub = _multiple(Tc, ts.dt)
        if n_sub is None:
            raise self._err(
                f"control period {Tc} s is not a multiple of the step dt = {ts.dt} s", "time.control_period"
            )
        if _multiple(Tl, ts.dt) is None:
            raise self._err(f"log period {Tl} s is not a multiple of the step dt = {ts.dt} s", "time.log_period")
        n_cpl = _multiple(Tl, Tc)
        if n_cpl is None:
            raise self._err(f"log period {Tl} s is not a multiple of the control period {Tc} s", "time.log_period")
        if ts.duration < ts.dt:
            raise self._err(f"duration {ts.duration} s is shorter than one step dt = {ts.dt} s", "time.duration")
        if ts.duration < Tl:
            raise self._err(f"duration {ts.duration} s is shorter than one log period ({Tl} s)", "time.duration")
        n_log = _multiple(ts.duration, Tl)
        if n_log is None:
            lo = math.floor(ts.duration / Tl) * Tl
            raise self._err(
                f"duration {ts.duration} s is not a multiple of the log period {Tl} s (the run would "
                f"simulate {lo:.12g} s); use {lo:.12g} or {lo + Tl:.12g}",
                "time.duration",
            )
        return Timing(dt=ts.dt, n_sub=n_sub, n_cpl=n_cpl, n_log=n_log, integrator=ts.integrator, unroll=ts.unroll)

    def plant_class(self) -> type:
        return registry.plant(self.spec.plant.name, source=self.source, key="plant.name")

    def check(self) -> None:
        """Semantic validation: names of plant, controllers, signals, parameters; the time grid."""
        self.timing()
        cls = self.plant_class()
        nominal = self.nominal_plant()
        self.true_plant()
        states, outputs = names(cls.state_signals), names(cls.output_signals)
        for k in self.spec.initial_state:
            if k not in states:
                raise self._err(
                    f"unknown state {k!r}; states of {cls.name!r}: {', '.join(states)}", f"initial_state.{k}"
                )
        for k in self.spec.bounds:
            if k not in states:
                raise self._err(f"unknown state {k!r}; states of {cls.name!r}: {', '.join(states)}", f"bounds.{k}")
        for k in self.spec.noise:
            if k not in outputs:
                raise self._err(f"unknown output {k!r}; outputs of {cls.name!r}: {', '.join(outputs)}", f"noise.{k}")
        params = cls.parameters()
        for i, ev in enumerate(self.spec.events):
            if ev.param not in params:
                raise self._err(
                    f"unknown plant parameter {ev.param!r}; known: {', '.join(params)}", f"events.{i}.param"
                )
        known = {g: names(v) for g, v in disturbance_channels(cls).items()}
        for i, d in enumerate(self.spec.disturbances):
            group, _, sig = d.channel.partition(".")
            if group not in known:
                raise self._err(
                    "channel must be 'dynamics.<name>', 'input.<name>' or 'output.<name>'", f"disturbances.{i}.channel"
                )
            if sig not in known[group]:
                raise self._err(
                    f"unknown {group} channel {sig!r}; known: {', '.join(known[group]) or '(none)'}",
                    f"disturbances.{i}.channel",
                )
        for name in self.spec.controllers:
            registry.controller(name, source=self.source, key="controllers")
        for name in self.spec.controller:
            registry.controller(name, source=self.source, key=f"controller.{name}")
        self.reference()
        if len(set(self.spec.controllers)) != len(self.spec.controllers):
            dup = sorted({n for n in self.spec.controllers if self.spec.controllers.count(n) > 1})
            raise self._err(f"controller(s) listed twice: {', '.join(dup)}", "controllers")
        for name in self.spec.controllers:
            self.controller(name, nominal)
        self._check_events()
        self._check_windows()

    def _check_events(self) -> None:
        """Every event inside the run, at most one per parameter and time, and every parameter
        value it sets admissible (its declared range and kind, every lower limit below its
        upper limit), applied in time order to the true plant."""
        cls = self.plant_class()
        info = cls.parameters()
        plant = self.true_plant()
        values = {k: np.asarray(getattr(plant, k), dtype=float) for k in info}
        duration = self.spec.time.duration
        seen: dict[tuple[str, float], int] = {}
        order = sorted(range(len(self.spec.events)), key=lambda i: self.spec.events[i].t)
        for i in order:
            ev = self.spec.events[i]
            if ev.t >= duration:
                raise self._err(
                    f"event at t = {ev.t:g} s is at or after the end of the run ({duration:g} s): it would never act",
                    f"events.{i}.t",
                )
            if (ev.param, ev.t) in seen:
                raise self._err(
                    f"two events change {ev.param!r} at t = {ev.t:g} s (events {seen[ev.param, ev.t]} "
                    f"and {i}); give one",
                    f"events.{i}",
                )
            seen[ev.param, ev.t] = i
            old = values[ev.param]
            new = {"set": np.full_like(old, ev.value), "add": old + ev.value, "scale": old * ev.value}[ev.op]
            p = info[ev.param]
            try:
                p.check(new)
            except ConfigError as e:
                raise self._err(
                    f"the event at t = {ev.t:g} s ({ev.op} {ev.value:g}) makes {e.detail}", f"events.{i}"
                ) from None
            values[ev.param] = new
            from ..core.params import check_order

            try:
                check_order(info, values, when=f" after the event at t = {ev.t:g} s")
            except ConfigError as e:
                raise self._err(e.detail, f"events.{i}") from None

    def _check_windows(self) -> None:
        """Every time a metric names (``t_start``, ``t_end``, any other ``t_*`` option) inside the run."""
        duration = self.spec.time.duration
        for i, m in enumerate(self.spec.metrics):
            for k, v in m.model_dump().items():
                if not (k.startswith("t_") and isinstance(v, (int, float)) and not isinstance(v, bool)):
                    continue
                if not 0 <= v <= duration or (k == "t_start" and v >= duration):
                    raise self._err(
                        f"{k} = {v:g} s is outside the run (0 to {duration:g} s); the metric's "
                        f"window must lie inside it",
                        f"metrics.{i}.{k}",
                    )

    # -- builders ---------------------------------------------------------------------
    def nominal_plant(self) -> Plant:
        """The plant as the controllers know it (preset + ``params``)."""
        ps = self.spec.plant
        return self.plant_class().from_config(ps.preset, source=self.source, key_prefix="plant.params.", **ps.params)

    def true_plant(self) -> Plant:
        """The simulated plant: nominal, then ``true_params`` and ``true_scale`` applied."""
        ps = self.spec.plant
        values = {**ps.params, **ps.true_params}
        params = self.plant_class().parameters()
        for k, s in ps.true_scale.items():
            if k not in params:
                raise self._err(f"unknown plant parameter {k!r}; known: {', '.join(params)}", f"plant.true_scale.{k}")
            base = values.get(
                k,
                self.plant_class()
                .presets.get(ps.preset or self.plant_class().default_preset or "", {})
                .get(k, params[k].default),
            )
            values[k] = (np.asarray(base, dtype=float) * s).tolist()
        return self.plant_class().from_config(ps.preset, source=self.source, key_prefix="plant.true_params.", **values)

    def controller(self, name: str, plant: Plant | None = None, **overrides: Any) -> Controller:
        """Build controller ``name`` from the nominal plant and ``[controller.<name>]`` (+ overrides)."""
        cls = registry.controller(name, source=self.source, key="controllers")
        plant_name = self.spec.plant.name
        if cls.plants and plant_name not in cls.plants:  # before its reference signals: the plant is the mistake
            fits = sorted(n for n, c in registry.controllers().items() if not c.plants or plant_name in c.plants)
            raise ConfigError(
                f"controller {name!r} belongs to plant {' or '.join(cls.plants)}; this scenario simulates "
                f"{plant_name!r} (its controllers: {', '.join(fits) or 'none'})",
                source=self.source,
                key="controllers",
            )
        self.check_reference_for(cls)
        config = {**self.spec.controller.get(name, {}), **overrides}
        return cls.build(
            plant if plant is not None else self.nominal_plant(),
            control_period=self.timing().control_period,
            source=self.source,
            key_prefix=f"controller.{name}.",
            **config,
        )

    def check_reference_for(self, cls: type[Controller]) -> None:
        """Raise if the reference lacks a signal that controller class ``cls`` reads."""
        have = {s.name for s in self.reference().signals()}
        missing = [n for n in cls.reference_signals if n not in have]
        if missing:
            raise self._err(
                f"controller {cls.name!r} reads reference signal(s) {', '.join(missing)}, which this "
                f"reference does not provide (it gives: {', '.join(sorted(have)) or 'none'}); add them "
                f"to [reference] (derivatives 'dz', 'd2z' come from the reference's 'order')",
                "reference",
            )

    def reference(self) -> Reference:
        """The reference generator of ``[reference]`` (:meth:`Reference.from_config` of its ``kind``)."""
        spec = dict(self.spec.reference)
        kind = spec.pop("kind", "setpoint")
        cls = registry.reference(kind, source=self.source, key="reference.kind")
        return cls.from_config(spec, source=self.source, key_prefix="reference.")

    def disturbance_slot(self, i: int) -> tuple[str, int, int]:
        """Where ``[[disturbances]]`` entry ``i`` lands in :meth:`setup`: the Setup field
        (``d_dynamics``, ``d_input`` or ``d_output``), its waveform and the term in it."""
        group = self.spec.disturbances[i].channel.partition(".")[0]
        acc = _disturbance_groups(self.spec, self.plant_class())[group]
        disturbed = sorted(acc)
        wave = next(w for w, sig in enumerate(disturbed) if i in acc[sig])
        return f"d_{group}", wave, acc[disturbed[wave]].index(i)

    def setup(self, plant: Plant | None = None) -> Setup:
        """The run-time :class:`~fuzzyflight.core.run_setup.Setup` for ``plant`` (default: the true plant)."""
        plant = plant if plant is not None else self.true_plant()
        cls = type(plant)
        states, outputs = names(cls.state_signals), names(cls.output_signals)
        x0 = np.asarray(_initial_state(plant), dtype=float).copy()
        for k, v in self.spec.initial_state.items():
            x0[states.index(k)] = v
        lower = np.full(len(states), -np.inf)
        upper = np.full(len(states), np.inf)
        for k, (lo, hi) in self.spec.bounds.items():
            lower[states.index(k)], upper[states.index(k)] = lo, hi
        for j in np.flatnonzero(~((lower <= x0) & (x0 <= upper))):
            k = states[j]
            given = k in self.spec.initial_state
            raise self._err(
                f"the initial {k} = {x0[j]:g}{' (the plant default)' if not given else ''} is outside "
                f"the scenario's bounds [{lower[j]:g}, {upper[j]:g}]: the run would fail at t = 0",
                f"initial_state.{k}" if given else f"bounds.{k}",
            )
        noise = np.zeros(len(outputs))
        for k, s in self.spec.noise.items():
            noise[outputs.index(k)] = s
        groups = _disturbance_groups(self.spec, cls)
        sizes = {g: len(v) for g, v in disturbance_channels(cls).items()}

        def channels(group: str) -> Channels:
            acc = groups[group]
            idx = tuple(sorted(acc))
            return Channels(
                size=sizes[group],
                index=idx,
                waves=tuple(waveform([self.spec.disturbances[j].as_dict() for j in acc[i]]) for i in idx),
            )

        evs = sorted(self.spec.events, key=lambda e: e.t)
        events = Events(
            params=tuple(e.param for e in evs),
            ops=tuple(e.op for e in evs),
            t=_device([e.t for e in evs]),
            value=_device([e.value for e in evs]),
        )
        return Setup(
            timing=self.timing(),
            reference=self.reference(),
            x0=_device(x0),
            events=events,
            d_dynamics=channels("dynamics"),
            d_input=channels("input"),
            d_output=channels("output"),
            noise_std=_device(noise),
            lower=_device(lower),
            upper=_device(upper),
            has_noise=bool(np.any(noise > 0)),
        )
