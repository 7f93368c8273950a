"""The optional sections of the contract's documents (a spec's and a result's ``limits`` and
``design``), and how a document leaves them out."""

from __future__ import annotations

from typing import Any

__all__ = ["omit_empty_sections"]


def omit_empty_sections(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` (a document's dump, changed in place and returned) without ``limits`` where it is
    empty and without ``design`` where it is None: documents that do not use these sections dump
    as they did before the sections existed."""
    if data.get("limits") == []:
        del data["limits"]
    if data.get("design", 0) is None:
        del data["design"]
    return data
