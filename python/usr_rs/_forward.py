"""Read-only properties of the typed wrappers (:mod:`usr_rs.fluid`, :mod:`usr_rs.mbs`) that return
an attribute of the wrapped Rust object unchanged."""

from __future__ import annotations

from operator import attrgetter
from typing import Any


def forwarded(path: str, doc: str) -> Any:
    """A read-only property returning ``self.<path>`` (a dotted path, e.g. ``"_core.mass"``)."""
    return property(attrgetter(path), doc=doc)
