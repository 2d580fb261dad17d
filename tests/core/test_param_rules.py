"""The input rules, generated for every declared parameter of every registered plant and
controller: each bounded parameter refused just outside its range, each lower limit refused
above its upper limit, each integer refused as a fraction, each switch refused as 0.5, each
scalar refused as a list, NaN refused everywhere. One rule in one place
(:func:`fuzzyflight.core.params.resolve`, which every plant and controller is built through), checked
on everything that declares parameters, so that a new plugin parameter is covered too."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzyflight.core import registry
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.params import resolve

CLASSES = {
    **{f"plant {n}": c for n, c in registry.plants().items()},
    **{f"controller {n}": c for n, c in registry.controllers().items()},
}


def _violations(cls):
    """``(parameter, bad value, expected words)`` for every rule each declared parameter has."""
    for name, p in cls.parameters().items():
        shape = np.shape(p.default)
        lo, hi = p.bounds
        if math.isfinite(lo):
            yield name, np.full(shape, lo - max(1.0, abs(lo))).tolist(), "outside its admissible range"
        if math.isfinite(hi):
            yield name, np.full(shape, hi + max(1.0, abs(hi))).tolist(), "outside its admissible range"
        inside = np.clip(np.asarray(p.default, dtype=float), lo, hi)
        if p.kind == "integer" and np.all(np.floor(inside) + 0.5 <= hi):
            yield name, (np.floor(inside) + 0.5).tolist(), "must be a whole number"
        if p.kind == "flag":
            yield name, 0.5, "is a switch"
        if shape == () and not p.any_shape:
            yield name, [float(inside), float(inside)], "expected a number"
        yield name, np.full(shape, np.nan).tolist() if shape else float("nan"), "NaN"


def _pair_values(info, low, high):
    """Values of a limit pair inside both ranges with the lower limit above the upper one."""
    a = max(info[low].bounds[0], info[high].bounds[0])
    b = min(info[low].bounds[1], info[high].bounds[1])
    b = b if math.isfinite(b) else a + 4.0
    if b <= a:
        return np.full(np.shape(info[high].default), a).tolist(), np.full(np.shape(info[low].default), a).tolist()
    under, over = a + (b - a) / 4, a + (b - a) / 2
    if "integer" in (info[low].kind, info[high].kind):
        under, over = math.ceil(a), math.ceil(a) + 1
    full = lambda n, v: np.full(np.shape(info[n].default), v).tolist()  # noqa: E731
    return full(high, under), full(low, over)


@pytest.mark.parametrize("label", sorted(CLASSES))
def test_every_declared_parameter_refuses_every_violation(label):
    cls = CLASSES[label]
    wrong = []
    for name, value, words in _violations(cls):
        try:
            resolve(cls, {name: value}, what="test", source="file.toml", key_prefix="p.")
            wrong.append(f"{name} = {value}: accepted")
        except ConfigError as e:
            if words not in e.detail or e.key != f"p.{name}":
                wrong.append(f"{name} = {value}: {e.key}: {e.detail}")
    info = cls.parameters()
    for low, p in info.items():
        if p.at_most is None:
            continue
        assert p.at_most in info, f"{low} is declared at_most {p.at_most!r}, which {cls.__name__} does not declare"
        hi_v, lo_v = _pair_values(info, low, p.at_most)
        if hi_v == lo_v:  # the ranges meet in one point: they order the pair themselves
            continue
        try:
            resolve(cls, {p.at_most: hi_v, low: lo_v}, what="test", key_prefix="p.")
            wrong.append(f"{low} = {lo_v} above {p.at_most} = {hi_v}: accepted")
        except ConfigError as e:
            if f"exceeds {p.at_most}" not in e.detail or e.key != f"p.{low}":
                wrong.append(f"{low} above {p.at_most}: {e.key}: {e.detail}")
        resolve(cls, {p.at_most: hi_v, low: hi_v}, what="test")  # equal limits are allowed
    assert wrong == []


def test_every_lower_limit_names_its_upper_limit():
    # a parameter named like a lower limit must declare the one it may not exceed: the rule cannot be forgotten
    undeclared = [
        f"{label}.{n}"
        for label, cls in CLASSES.items()
        for n, p in cls.parameters().items()
        if n.endswith("_min") and p.at_most is None
    ]
    assert undeclared == []
    pairs = {(cls.name, n, p.at_most) for cls in CLASSES.values() for n, p in cls.parameters().items() if p.at_most}
    for expected in [
        ("quadrotor-6dof", "omega_min", "omega_max"),
        ("quadrotor-attitude", "omega_min", "omega_max"),
        ("fahv", "Phi_min", "Phi_max"),
        ("fahv", "de_min", "de_max"),
        ("afflc", "m_min", "m_max"),
        ("afflc", "gamma_min", "gamma_max"),
        ("afsmpc", "W_min", "W_max"),
        ("afsmpc", "Np_min", "Np_top"),
    ]:
        assert expected in pairs
