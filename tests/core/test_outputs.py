"""Measurements by name (:class:`~fuzzyflight.core.controller.Outputs`): the values of indexing by
position, the same program (a slice, no gather), and a clear error for a name the plant lacks."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core.controller import Outputs
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.signals import Signal


class FivePlant:
    output_signals = tuple(Signal(n, "-") for n in ("a", "b", "c", "d", "e"))


Y = Outputs.of(FivePlant)
y = jnp.asarray([10.0, 11.0, 12.0, 13.0, 14.0])


def _primitives(fn):
    return [e.primitive.name for e in jax.make_jaxpr(fn)(y).jaxpr.eqns]


def test_names_read_the_values_at_their_positions():
    assert Y.names == ("a", "b", "c", "d", "e") and Y.index("d") == 3
    assert float(Y(y, "c")) == 12.0
    assert [float(v) for v in Y.values(y, "e", "a")] == [14.0, 10.0]
    np.testing.assert_array_equal(Y.vector(y, "b", "c", "d"), [11.0, 12.0, 13.0])
    np.testing.assert_array_equal(Y.vector(y, "d", "a"), [13.0, 10.0])
    assert Y.vector(y, *Y.names) is y


def test_a_run_of_names_is_one_slice_and_a_name_the_same_program_as_its_index():
    assert _primitives(lambda v: Y.vector(v, "b", "c", "d")) == _primitives(lambda v: v[1:4]) == ["slice"]
    assert _primitives(lambda v: Y(v, "c")) == _primitives(lambda v: v[2])
    assert "gather" not in _primitives(lambda v: Y.vector(v, "d", "a"))
    assert _primitives(lambda v: Y.vector(v, *Y.names)) == []


def test_an_unknown_name_lists_the_outputs():
    with pytest.raises(ConfigError, match=r"no measured output 'z'; the plant measures a, b, c, d, e"):
        Y(y, "z")


def test_hashable_so_a_static_field():
    assert hash(Outputs.of(FivePlant)) == hash(Y) and Outputs.of(FivePlant) == Y
