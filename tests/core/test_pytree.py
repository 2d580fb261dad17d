"""``pytree_dataclass``: tree structures that tell classes apart, leaves with attribute paths."""

from __future__ import annotations

from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core.pytree import pytree_dataclass, replace, static


@pytree_dataclass
class Sat:
    k: jnp.ndarray
    phi: jnp.ndarray = 0.1
    order: int = static(2)
    law: ClassVar = "sat"


@pytree_dataclass
class Sign:  # the same fields as Sat: only the type differs (smc / smc-sign)
    k: jnp.ndarray
    phi: jnp.ndarray = 0.1
    order: int = static(2)
    law: ClassVar = "sign"


def test_two_classes_with_the_same_fields_have_different_structures():
    # jaxlib compares registered dataclasses without their type; a jit cache that met the other
    # class's entry reused its trace (the wrong controller simulated, about once in 30 processes)
    a, b = jax.tree.structure(Sat(1.0)), jax.tree.structure(Sign(1.0))
    assert a != b
    assert a == jax.tree.structure(Sat(2.0, 0.5))
    assert a != jax.tree.structure(Sat(1.0, order=3))  # static fields are part of the structure


def test_a_jitted_function_traces_each_class_once_and_only_for_itself():
    traced = []

    @jax.jit
    def law(c, s):
        traced.append(c.law)
        return c.k * (jnp.clip(s / c.phi, -1, 1) if c.law == "sat" else jnp.sign(s))

    assert float(law(Sat(2.0), 0.05)) == pytest.approx(1.0)
    assert float(law(Sign(2.0), 0.05)) == pytest.approx(2.0)
    assert float(law(Sat(3.0), 0.05)) == pytest.approx(1.5)  # cached: a new value, same structure
    assert traced == ["sat", "sign"]


def test_flatten_unflatten_round_trip_keeps_type_values_and_key_paths():
    c = Sat(jnp.asarray([1.0, 2.0]), 0.3, order=4)
    leaves, tree = jax.tree.flatten(c)
    back = jax.tree.unflatten(tree, leaves)
    assert type(back) is Sat and back.order == 4 and float(back.phi) == 0.3
    np.testing.assert_array_equal(back.k, c.k)
    paths = [jax.tree_util.keystr(p) for p, _ in jax.tree_util.tree_flatten_with_path(c)[0]]
    assert paths == [".k", ".phi"]
    doubled = jax.tree.map(lambda v: 2 * v, c)
    assert type(doubled) is Sat and doubled.order == 4 and float(doubled.phi) == pytest.approx(0.6)
    assert replace(c, phi=0.5).phi == 0.5 and c.phi == 0.3  # frozen: replace copies
    with pytest.raises(AttributeError):
        c.phi = 1.0  # type: ignore[misc]


def test_vmap_over_a_stacked_batch_keeps_the_static_fields():
    batch = jax.tree.map(lambda *v: jnp.stack(v), Sat(1.0, order=5), Sat(2.0, order=5))
    out = jax.vmap(lambda c: c.k * c.order)(batch)
    np.testing.assert_allclose(out, [5.0, 10.0])


def test_one_jit_gives_each_of_many_same_shaped_classes_its_own_trace():
    # The fault behind "flc gave another trajectory in 1 of 40 runs": registered with jaxlib's
    # register_dataclass, classes of one field each, through one jitted function, got another
    # class's trace about once in seven (43 of 300 in one process; 60 here); pytree_dataclass
    # registers custom nodes, which compare by type.
    f = jax.jit(lambda c: c.out())
    wrong = []
    for i in range(60):
        cls = pytree_dataclass(
            type(f"C{i}", (), {"__annotations__": {"a": jnp.ndarray}, "out": lambda self, i=i: self.a * (i + 2)})
        )
        got = float(f(cls(jnp.float64(1.0))))
        if got != i + 2:
            wrong.append((i, got))
    assert wrong == []
