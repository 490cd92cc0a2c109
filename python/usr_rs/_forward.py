"""Read-only properties and argument-free methods of the typed wrappers (:mod:`usr_rs.fluid`,
:mod:`usr_rs.mbs`) that return an attribute or a call of the wrapped Rust object unchanged."""

from __future__ import annotations

from operator import attrgetter
from typing import Any


def forwarded(path: str, doc: str) -> Any:
    """A read-only property returning ``self.<path>`` (a dotted path, e.g. ``"_core.mass"``)."""
    return property(attrgetter(path), doc=doc)


def forwarded_call(path: str, doc: str) -> Any:
    """A method without arguments returning ``self.<path>()`` (named after the last part of ``path``)."""
    get = attrgetter(path)

    def method(self: Any) -> Any:
        return get(self)()

    method.__name__ = method.__qualname__ = path.rpartition(".")[2]
    method.__doc__ = doc
    return method
