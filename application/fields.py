"""Where a validation error points, as the client wrote it, and the bound it broke (the
service's error bodies and the command line's messages name fields and limits this way)."""

from __future__ import annotations

import types
import typing
from typing import Any

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo


def field_of(item: dict, body: Any) -> str:
    """The dotted input path of a pydantic error, as the client wrote it.

    Pydantic puts a tagged union's tag into the location (``path.joint.waypoints``); the client
    wrote ``path.waypoints``, so a location part that is the ``kind`` of the object there and not
    one of its keys is dropped. An unknown tag is reported on the tag field itself.
    """
    location = list(item.get("loc", ()))
    if location[:1] == ["body"]:
        location = location[1:]
    parts, node = [], body
    for part in location:
        if isinstance(node, dict) and part not in node and node.get("kind") == part:
            continue
        parts.append(str(part))
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        else:
            node = None
    if item.get("type") == "union_tag_invalid":
        parts.append(str(item.get("ctx", {}).get("discriminator", "kind")).strip("'"))
    return ".".join(parts)



# The context keys of pydantic's errors that carry the bound broken (``le=5000`` → 5000, a
# literal's choices, a length, a pattern; ``limit``: a validator's own, e.g. a range).
BOUND_KEYS = ("le", "lt", "ge", "gt", "max_length", "min_length", "expected", "pattern",
              "multiple_of", "max_digits", "decimal_places", "limit")


def bound_of(item: dict, model: type[BaseModel] | None = None) -> Any:
    """The bound a pydantic error names in its context, or None (a type error has none). With
    the ``model`` validated, two errors that name none get the schema's: a number that is not
    finite the field's range ([low, high]; None for an open side), a field the schema does not
    have the names it has there."""
    context = item.get("ctx") or {}
    for key in BOUND_KEYS:
        if key in context:
            return context[key]
    if model is None or item.get("type") not in ("finite_number", "extra_forbidden"):
        return None
    location = [part for part in item.get("loc", ()) if part != "body"]
    if item["type"] == "extra_forbidden":
        names = {name for kind, leaf, _ in _leaves(model, location[:-1], ()) if kind == "model"
                 for name in leaf.model_fields}
        return sorted(names) or None
    ranges = {_range(metadata) for kind, _, metadata in _leaves(model, location, ())
              if kind == "value"}
    ranges.discard((None, None))
    return list(ranges.pop()) if len(ranges) == 1 else None


def _range(metadata) -> tuple:
    """(low, high) of the constraints ``metadata`` (annotated_types' Ge, Gt, Le, Lt)."""
    low = high = None
    for constraint in metadata:
        if isinstance(constraint, (annotated_types.Ge, annotated_types.Gt)):
            low = getattr(constraint, "ge", getattr(constraint, "gt", None))
        elif isinstance(constraint, (annotated_types.Le, annotated_types.Lt)):
            high = getattr(constraint, "le", getattr(constraint, "lt", None))
    return low, high


def _leaves(annotation, location: list, metadata: tuple):
    """What a location (field names, list indices, the tags of tagged unions) may point at in
    ``annotation``: ("model", the model class, ()) or ("value", its type, its constraints)."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        inner, *extra = typing.get_args(annotation)
        found = tuple(m for e in extra for m in (e.metadata if isinstance(e, FieldInfo) else [e]))
        yield from _leaves(inner, location, metadata + found)
    elif origin in (typing.Union, types.UnionType):
        for member in typing.get_args(annotation):
            if member is not type(None):
                yield from _leaves(member, location, metadata)
    elif isinstance(annotation, type) and issubclass(annotation, BaseModel):
        if not location:
            yield "model", annotation, ()
            return
        part, rest = location[0], location[1:]
        fields = annotation.model_fields
        if part in fields:
            yield from _leaves(fields[part].annotation, rest, tuple(fields[part].metadata))
        elif "kind" in fields and part in typing.get_args(fields["kind"].annotation):
            yield from _leaves(annotation, rest, ())        # a tagged union's tag
    elif origin in (list, tuple):
        if location and isinstance(location[0], int):
            for item in typing.get_args(annotation)[:1]:
                yield from _leaves(item, location[1:], ())
    elif not location:
        yield "value", annotation, metadata
