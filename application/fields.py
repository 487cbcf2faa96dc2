"""Where a validation error points, as the client wrote it, and the bound it broke (the
service's error bodies and the command line's messages name fields and limits this way)."""

from __future__ import annotations

from typing import Any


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


def bound_of(item: dict) -> Any:
    """The bound a pydantic error names in its context, or None (a type error has none)."""
    context = item.get("ctx") or {}
    for key in BOUND_KEYS:
        if key in context:
            return context[key]
    return None
