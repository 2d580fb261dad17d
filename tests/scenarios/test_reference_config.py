"""A scenario's ``[reference]`` table is built by the reference class's own ``from_config``: the
built-in kinds read their tables, a declared-parameter reference is resolved by the default, and
a plugin's reference that overrides ``from_config`` is used by a scenario without any change there."""

from __future__ import annotations

import copy
import tomllib
from importlib import resources
from typing import ClassVar

import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core import registry
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.params import param
from fuzzyflight.core.pytree import pytree_dataclass, static
from fuzzyflight.core.reference import Reference, Setpoint, WaveformReference
from fuzzyflight.core.signals import Signal
from fuzzyflight.scenarios import from_dict


def _oscillator(reference: dict) -> dict:
    f = resources.files("fuzzyflight.scenarios") / "core" / "oscillator-regulation.toml"
    d = tomllib.loads(f.read_text(encoding="utf-8"))
    d["reference"] = copy.deepcopy(reference)
    return d


@pytree_dataclass
class Ramp(Reference):
    """q = q0 + v t: parameters read by the default ``from_config``."""

    kind: ClassVar[str] = "test-ramp"
    q0: jnp.ndarray = param(0.0, unit="m", doc="start", bounds=(-10.0, 10.0))
    v: jnp.ndarray = param(1.0, unit="m/s", doc="rate", bounds=(-5.0, 5.0))
    order: int = static(1)

    def base_signals(self):
        return (Signal("q", "m"),)

    def base(self, t):
        return jnp.stack([self.q0 + self.v * t])


@pytree_dataclass
class Pair(Reference):
    """A plugin-style reference with its own table layout: ``pair = [a, b]`` is q = a + b."""

    kind: ClassVar[str] = "test-pair"
    total: jnp.ndarray = None
    order: int = static(0)

    @classmethod
    def from_config(cls, config, *, source=None, key_prefix="reference."):
        a, b = config["pair"]
        return cls(total=jnp.asarray(float(a) + float(b)))

    def base_signals(self):
        return (Signal("q", "m"),)

    def base(self, t):
        return jnp.stack([self.total + 0.0 * t])


@pytest.fixture
def kinds(monkeypatch):
    refs = registry.get()._references
    monkeypatch.setitem(refs, Ramp.kind, Ramp)
    monkeypatch.setitem(refs, Pair.kind, Pair)


def test_setpoint_from_its_table():
    ref = from_dict(_oscillator({"kind": "setpoint", "values": {"q": 0.5, "v": -1}, "units": {"q": "m"}})).reference()
    assert type(ref) is Setpoint
    assert (ref.names, ref.units, ref.order) == (("q", "v"), ("m", "-"), 2)
    np.testing.assert_array_equal(np.asarray(ref.values), [0.5, -1.0])
    out = ref(jnp.asarray(3.0))
    assert {k: float(v) for k, v in out.items()} == {"q": 0.5, "dq": 0.0, "d2q": 0.0, "v": -1.0, "dv": 0.0, "d2v": 0.0}


def test_waveform_from_its_table():
    table = {"kind": "waveform", "order": 1, "signals": {"q": [{"kind": "ramp", "slope": 2.0, "t0": 1.0}]}}
    ref = from_dict(_oscillator(table)).reference()
    assert type(ref) is WaveformReference and ref.order == 1
    out = ref(jnp.asarray(3.0))
    assert (float(out["q"]), float(out["dq"])) == (4.0, 2.0)


def test_declared_parameters_by_the_default_from_config(kinds):
    ref = from_dict(_oscillator({"kind": "test-ramp", "q0": 0.25, "order": 0})).reference()
    assert type(ref) is Ramp and ref.order == 0
    assert (float(ref.q0), float(ref.v)) == (0.25, 1.0)
    assert float(ref(jnp.asarray(2.0))["q"]) == 2.25
    with pytest.raises(ConfigError) as e:
        from_dict(_oscillator({"kind": "test-ramp", "v": 9.0})).reference()
    assert e.value.key == "reference.v"


def test_a_reference_with_its_own_from_config(kinds):
    ref = from_dict(_oscillator({"kind": "test-pair", "pair": [0.5, 0.25]})).reference()
    assert type(ref) is Pair and float(ref(jnp.asarray(1.0))["q"]) == 0.75


@pytest.mark.parametrize(
    "table, key",
    [
        ({"kind": "setpoint", "values": {"q": 0.5}, "extra": 1}, "reference.extra"),
        ({"kind": "setpoint", "values": {"q": float("inf")}}, "reference.values.q"),
        ({"kind": "setpoint", "values": [0.5]}, "reference.values"),
        ({"kind": "setpoint", "values": {"q": 0.5}, "units": {"q": 1}}, "reference.units"),
        ({"kind": "setpoint", "values": {"q": 0.5}, "order": 7}, "reference.order"),
        ({"kind": "waveform", "signals": {"q": 1.0}}, "reference.signals.q"),
        (
            {"kind": "waveform", "signals": {"q": [{"kind": "sine", "amplitude": 1.0, "frequency": -1.0}]}},
            "reference.signals.q.frequency",
        ),
    ],
)
def test_errors_name_the_key(table, key):
    with pytest.raises(ConfigError) as e:
        from_dict(_oscillator(table)).reference()
    assert e.value.key == key
