"""Frozen dataclasses registered as JAX pytrees.

``pytree_dataclass`` turns a class into a frozen dataclass whose fields are pytree
leaves, except those declared with ``static_field()`` which go into the treedef
(they must be hashable: ints, strings, tuples).
"""

from __future__ import annotations

import dataclasses

import jax


def static_field(**kwargs):
    """A dataclass field that is part of the pytree structure, not a leaf."""
    metadata = dict(kwargs.pop("metadata", {}))
    metadata["static"] = True
    return dataclasses.field(metadata=metadata, **kwargs)


def pytree_dataclass(cls):
    """Decorate ``cls`` as a frozen dataclass registered with JAX."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    fields = dataclasses.fields(cls)
    data = [f.name for f in fields if not f.metadata.get("static", False)]
    meta = [f.name for f in fields if f.metadata.get("static", False)]
    return jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=meta)


def replace(obj, **changes):
    """``dataclasses.replace`` re-exported for pytree dataclasses."""
    return dataclasses.replace(obj, **changes)
