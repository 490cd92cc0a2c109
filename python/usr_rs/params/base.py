"""Parameter dataclasses: validation, JSON round-trip and ``key=value`` overrides.

Every parameter is a dataclass field whose ``metadata`` carries its unit, its allowed range and a
one-line description::

    m: float = param(1.56, "kg", "link mass", gt=0.0)

Validation happens in ``__post_init__``: a bad value raises ``ValueError`` naming the parameter and
the allowed range, so nothing non-finite or out of range ever reaches the solvers.
"""

from __future__ import annotations

import dataclasses
import json
import math
import types
import typing
from dataclasses import dataclass, field, fields
from typing import Any, TypeVar, get_type_hints

P = TypeVar("P", bound="Params")

_MISSING = object()


def param(
    default: Any,
    unit: str = "",
    doc: str = "",
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: tuple[Any, ...] | None = None,
    integer: bool = False,
) -> Any:
    """A dataclass field with unit, description and an allowed range.

    ``gt``/``ge``/``lt``/``le`` are strict/non-strict bounds; ``choices`` restricts to a set;
    ``integer`` demands an integral value. ``None`` is always allowed when the default is ``None``.
    """
    meta = {
        "unit": unit,
        "doc": doc,
        "gt": gt,
        "ge": ge,
        "lt": lt,
        "le": le,
        "choices": choices,
        "integer": integer,
    }
    if isinstance(default, (list, dict, tuple)):
        return field(default_factory=lambda d=default: _copy(d), metadata=meta)
    return field(default=default, metadata=meta)


def _copy(x: Any) -> Any:
    return json.loads(json.dumps(x)) if isinstance(x, (list, dict)) else x


def allowed_range(f: dataclasses.Field) -> str:
    """Human-readable allowed range of a field, e.g. ``'> 0'`` or ``'in [0, 1)'``."""
    m = f.metadata
    if m.get("choices"):
        return "one of " + ", ".join(repr(c) for c in m["choices"])
    lo = hi = None
    if m.get("gt") is not None:
        lo = f"({m['gt']:g}"
    elif m.get("ge") is not None:
        lo = f"[{m['ge']:g}"
    if m.get("lt") is not None:
        hi = f"{m['lt']:g})"
    elif m.get("le") is not None:
        hi = f"{m['le']:g}]"
    kind = "an integer" if m.get("integer") else "a finite number"
    if lo and hi:
        return f"{kind} in {lo}, {hi}"
    if lo:
        return f"{kind} {'>' if lo[0] == '(' else '>='} {lo[1:]}"
    if hi:
        return f"{kind} {'<' if hi[-1] == ')' else '<='} {hi[:-1]}"
    return kind


def _check_number(name: str, value: Any, f: dataclasses.Field) -> None:
    m = f.metadata
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} must be a number ({allowed_range(f)}), got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be {allowed_range(f)}, got {value!r}")
    if m.get("integer") and int(value) != value:
        raise ValueError(f"{name} must be {allowed_range(f)}, got {value!r}")
    bad = (
        (m.get("gt") is not None and not value > m["gt"])
        or (m.get("ge") is not None and not value >= m["ge"])
        or (m.get("lt") is not None and not value < m["lt"])
        or (m.get("le") is not None and not value <= m["le"])
    )
    if bad:
        raise ValueError(f"{name} must be {allowed_range(f)}, got {value!r}")


@dataclass(frozen=True)
class Params:
    """Base class of all parameter sets. Subclasses are frozen dataclasses built with :func:`param`."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.default is None:
                continue
            if f.metadata.get("choices"):
                if value not in f.metadata["choices"]:
                    raise ValueError(f"{f.name} must be {allowed_range(f)}, got {value!r}")
                continue
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                _check_number(f.name, value, f)
            elif isinstance(value, (list, tuple)):
                for i, v in enumerate(value):
                    if isinstance(v, (int, float)) and not isinstance(v, bool):
                        _check_number(f"{f.name}[{i}]", v, f)
        self.validate()

    def validate(self) -> None:
        """Cross-field checks; subclasses override. Raise ``ValueError`` naming the parameters."""

    # ---- round trips -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary of all parameters."""
        return {f.name: _copy(getattr(self, f.name)) for f in fields(self)}

    def to_json(self, indent: int = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_dict(cls: type[P], data: dict[str, Any]) -> P:
        """Build from a dictionary; unknown keys raise ``ValueError`` listing the valid ones."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(
                f"unknown parameter(s) {', '.join(unknown)} for {cls.__name__}; "
                f"valid: {', '.join(sorted(names))}"
            )
        hints = get_type_hints(cls)
        kw = {}
        for k, v in data.items():
            if isinstance(v, list) and _is_tuple_type(hints.get(k)):
                v = tuple(v)
            kw[k] = v
        return cls(**kw)

    @classmethod
    def from_json(cls: type[P], text: str) -> P:
        return cls.from_dict(json.loads(text))

    def replace(self: P, **changes: Any) -> P:
        """A copy with some parameters changed (validated), e.g. for sweeps."""
        names = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise ValueError(
                f"unknown parameter(s) {', '.join(unknown)} for {type(self).__name__}; "
                f"valid: {', '.join(sorted(names))}"
            )
        return dataclasses.replace(self, **changes)

    def with_overrides(self: P, assignments: list[str] | tuple[str, ...]) -> P:
        """Apply CLI-style ``key=value`` strings, parsed by the field's type."""
        hints = get_type_hints(type(self))
        byname = {f.name: f for f in fields(self)}
        changes: dict[str, Any] = {}
        for a in assignments:
            if "=" not in a:
                raise ValueError(f"--set expects key=value, got {a!r}")
            key, text = (s.strip() for s in a.split("=", 1))
            if key not in byname:
                raise ValueError(
                    f"unknown parameter {key!r} for {type(self).__name__}; valid: {', '.join(sorted(byname))}"
                )
            changes[key] = parse_value(text, hints[key], key)
        return self.replace(**changes)

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """One row per parameter: name, default, unit, allowed range, description."""
        rows = []
        for f in fields(cls):
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            rows.append(
                {
                    "name": f.name,
                    "default": default,
                    "unit": f.metadata.get("unit", ""),
                    "range": allowed_range(f),
                    "doc": f.metadata.get("doc", ""),
                }
            )
        return rows


def _is_tuple_type(tp: Any) -> bool:
    origin = typing.get_origin(tp)
    if origin is tuple:
        return True
    if origin in (typing.Union, types.UnionType):
        return any(_is_tuple_type(a) for a in typing.get_args(tp))
    return False


def parse_value(text: str, tp: Any, name: str) -> Any:
    """Parse a CLI string into the annotated type of parameter ``name``."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if text.lower() in ("none", "null") and type(None) in args:
            return None
        for a in args:
            if a is type(None):
                continue
            try:
                return parse_value(text, a, name)
            except ValueError:
                continue
        raise ValueError(f"cannot parse {name}={text!r} as {tp}")
    if origin is tuple or tp is tuple:
        parts = [p for p in text.strip("()[] ").split(",") if p.strip()]
        inner = args[0] if args else float
        return tuple(parse_value(p.strip(), inner, name) for p in parts)
    if tp is bool:
        low = text.lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        raise ValueError(f"{name} must be true/false, got {text!r}")
    if tp is int:
        try:
            return int(text)
        except ValueError:
            raise ValueError(f"{name} must be an integer, got {text!r}") from None
    if tp is float:
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"{name} must be a number, got {text!r}") from None
    if tp is str:
        return text
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text
