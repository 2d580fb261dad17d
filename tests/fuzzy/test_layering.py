"""Fuzzy layering: evaluation dispatches through each system type's own inference, and the
system types depend only on the shared layer (``_system``), never on each other."""

from __future__ import annotations

import ast
from pathlib import Path
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight import fuzzy as fz
from fuzzyflight import pytree_dataclass, static

PKG = Path(fz.__file__).parent


def _local_imports(module: str) -> set[str]:
    tree = ast.parse((PKG / f"{module}.py").read_text())
    return {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.level == 1 and n.module}


def test_system_types_import_only_the_shared_layers():
    assert "_mamdani" not in _local_imports("_sugeno")  # the T-S model reaches Sugeno without Mamdani
    assert "_sugeno" not in _local_imports("_mamdani")
    assert not {"_mamdani", "_sugeno"} & _local_imports("_system")


@pytree_dataclass
class NearestRule(fz.FuzzySystem):
    """A third system type defined outside the package: output = consequent of the strongest rule."""

    kind: ClassVar[str] = "nearest"
    name: str = static()
    inputs: tuple = ()
    outputs: tuple = ()
    rules: tuple = static(())
    weights: jax.Array = None
    values: jax.Array = None  # one crisp output per rule
    and_method: str = static("min")
    or_method: str = static("max")
    clip_inputs: bool = static(True)

    def _validate(self) -> None:
        pass

    def _evaluate_one(self, x):
        return self.values[jnp.argmax(fz.rule_firing(self, x))][None]


def test_evaluate_dispatches_to_the_systems_own_inference():
    x_var = fz.variable("x", (0.0, 1.0), {"lo": ("trimf", [0.0, 0.0, 1.0]), "hi": ("trimf", [0.0, 1.0, 1.0])})
    y_var = fz.variable("y", (0.0, 1.0), {"a": ("trimf", [0.0, 0.5, 1.0])})
    rules = tuple(fz.parse_rule(r, (x_var,), (y_var,)) for r in ("if x is lo then y is a", "if x is hi then y is a"))
    s = NearestRule(
        name="n", inputs=(x_var,), outputs=(y_var,), rules=rules, weights=jnp.ones(2), values=jnp.array([-3.0, 7.0])
    )
    xs = np.array([0.1, 0.4, 0.6, 0.9])
    np.testing.assert_array_equal(np.asarray(fz.evaluate(s, xs))[:, 0], np.where(xs < 0.5, -3.0, 7.0))
    np.testing.assert_array_equal(np.asarray(s(xs)), np.where(xs < 0.5, -3.0, 7.0))  # __call__ too


def test_a_system_type_must_define_its_inference():
    class Incomplete(fz.FuzzySystem):
        def _validate(self) -> None:
            pass

    with pytest.raises(TypeError, match="_evaluate_one"):
        Incomplete()
