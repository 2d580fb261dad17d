"""Immutable dataclasses that are JAX pytrees.

Fields are pytree leaves (traced under ``jit``/``vmap``) unless declared with
:func:`static`, which makes them compile-time metadata (shapes, names, flags).
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar, dataclass_transform

import jax

__all__ = ["pytree_dataclass", "static", "replace"]

T = TypeVar("T")


def static(default: Any = dataclasses.MISSING, **kwargs: Any) -> Any:
    """A dataclass field that is static metadata, not a traced leaf."""
    return dataclasses.field(default=default, metadata={"static": True}, **kwargs)


@dataclass_transform(frozen_default=True, field_specifiers=(dataclasses.field, static))
def pytree_dataclass(cls: type[T]) -> type[T]:
    """Freeze ``cls`` as a dataclass and register it as a JAX pytree.

    The node's static data are its static fields' values; its leaves are the other fields, with
    attribute key paths (``controller.k_z``). It is registered as a custom node, not with
    ``jax.tree_util.register_dataclass``: jaxlib (0.10) compares the tree structures of two
    registered dataclasses by their static values and leaf counts only, not by their types, so
    two classes with the same fields (``smc`` and ``smc-sign``) would have *equal* structures,
    and a jitted function whose cache met the other class's entry (a hash bucket shared by
    chance) would reuse its trace for the wrong controller. Custom nodes are compared by their
    registration, so by type.
    """
    cls = dataclasses.dataclass(frozen=True)(cls)
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    data = tuple(f.name for f in fields if not f.metadata.get("static", False))
    meta = tuple(f.name for f in fields if f.metadata.get("static", False))
    keys = tuple(jax.tree_util.GetAttrKey(n) for n in data)
    new, set_ = object.__new__, object.__setattr__

    def flatten(obj):
        return [getattr(obj, n) for n in data], tuple(getattr(obj, n) for n in meta)

    def flatten_with_keys(obj):
        return [(k, getattr(obj, n)) for k, n in zip(keys, data)], tuple(getattr(obj, n) for n in meta)

    def unflatten(aux, children):
        obj = new(cls)  # the fields as they were: no __init__ (validation ran when it was built)
        for n, v in zip(data, children):
            set_(obj, n, v)
        for n, v in zip(meta, aux):
            set_(obj, n, v)
        return obj

    jax.tree_util.register_pytree_with_keys(cls, flatten_with_keys, unflatten, flatten)
    return cls


def replace(obj: T, **changes: Any) -> T:
    """Return a copy of a pytree dataclass with some fields replaced."""
    return dataclasses.replace(obj, **changes)  # type: ignore[type-var]
