"""Immutable dataclasses that are JAX pytrees.

Fields are pytree leaves (traced under ``jit``/``vmap``) unless declared with
:func:`static`, which makes them compile-time metadata (shapes, names, flags).
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

import jax

__all__ = ["pytree_dataclass", "static", "replace"]

T = TypeVar("T")


def static(default: Any = dataclasses.MISSING, **kwargs: Any) -> Any:
    """A dataclass field that is static metadata, not a traced leaf."""
    return dataclasses.field(default=default, metadata={"static": True}, **kwargs)


def pytree_dataclass(cls: type[T]) -> type[T]:
    """Freeze ``cls`` as a dataclass and register it as a JAX pytree."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    fields = dataclasses.fields(cls)
    data = [f.name for f in fields if not f.metadata.get("static", False)]
    meta = [f.name for f in fields if f.metadata.get("static", False)]
    return jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=meta)


def replace(obj: T, **changes: Any) -> T:
    """Return a copy of a pytree dataclass with some fields replaced."""
    return dataclasses.replace(obj, **changes)  # type: ignore[type-var]
