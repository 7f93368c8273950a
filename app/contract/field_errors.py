"""Validation errors of a spec as ``{"field": dotted path, "message": ...}`` entries.

The one formatter every caller uses (the API's 422 body, the CLI's one-line errors, the
dashboard's check panel): a pydantic error location becomes a dotted field path without the
union tags; an unknown field gets the closest allowed name at its level ("did you mean"); a check
across fields names the field its message starts with.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Sequence
from typing import Any

from app.contract import catalog
from app.contract.spec import sibling_fields

__all__ = ["did_you_mean", "field_path", "format_errors", "sibling_fields"]

_UNION_TAGS = frozenset(
    {"number", "triangular", "trapezoidal", "cuts"}  # a parameter
    | {"iso8608", "profile", "crg"}  # the road
    | {"ammon", "identical", "independent"}  # the tracks' coherence
    | {"bilinear", "degressive", "table"}  # a damper (a nonlinear element)
    | set(catalog.MODEL_TYPES)  # the model
)
_UNION_FIELDS = frozenset(
    {"road", "coherence", "model", "damper"}
    | {p.field.rsplit(".", 1)[-1] for m in catalog.MODEL_TYPES for p in catalog.model_parameters(m)}
)
"""Fields whose value is a tagged union: the model, the road, its coherence, a damper (the
quarter car's or an axle's), and every parameter (a number or a fuzzy one)."""


def field_path(loc: tuple[int | str, ...]) -> str:
    """A dotted field path from a pydantic error location, without the union tags."""
    parts: list[str] = []
    for p in loc:
        if parts and p in _UNION_TAGS and parts[-1] in _UNION_FIELDS:
            continue
        parts.append(str(p))
    return ".".join(parts)


def did_you_mean(name: str, candidates: Sequence[str]) -> str:
    """``"; did you mean 'velocity'?"`` for the closest candidate (difflib), else ``""``."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def format_errors(exc: Any) -> list[dict[str, str]]:
    """pydantic errors as ``[{"field": "model.m1.lower", "message": ...}]``; an unknown field
    gets ``Extra inputs are not permitted; did you mean 'm1'?`` (the closest field name at its
    level, if one is close)."""
    out = []
    for err in exc.errors(include_url=False):
        raw_loc = tuple(err.get("loc", ()))
        loc = field_path(raw_loc)
        msg = str(err.get("msg", "invalid"))
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, ") :]
        if err.get("type") == "extra_forbidden" and raw_loc and isinstance(raw_loc[-1], str):
            msg += did_you_mean(raw_loc[-1], sibling_fields(raw_loc))
        # a check across fields names the field its message starts with (at the spec's level,
        # or a field inside the section the check belongs to: road.content in road's check)
        named = _NAMED_FIELD.match(msg)
        if named and (not loc or named.group(1).startswith(f"{loc}.")):
            loc = named.group(1)
            if msg.startswith(f"{loc}: "):
                msg = msg[len(loc) + 2 :]  # said once, as the field
        out.append({"field": loc or "(spec)", "message": msg})
    return out


_NAMED_FIELD = re.compile(r"([A-Za-z_][\w.]*(?:\[\d+\][\w.]*)*)(?: \('[^']*'\))?: ")
"""The field path a spec-level check's message starts with: ``design.variables.model.m1: ...``,
``limits[0] ('stroke'): ...``."""
