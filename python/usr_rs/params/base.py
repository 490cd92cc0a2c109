"""Parameter dataclasses: validation, JSON round-trip and ``key=value`` overrides.

Every parameter is a dataclass field whose ``metadata`` carries its unit, its allowed range and a
one-line description::

    m: float = param(1.56, "kg", "link mass", gt=0.0)

Validation happens in ``__post_init__``, by the field's annotated type and its range, whatever the
caller passes (Python, NumPy or JSON values):

- ``float``: ``int``, ``float`` and NumPy real scalars (or 0-d arrays) that are finite and in range;
  stored as a Python ``float``. Not ``bool``, ``str``, ``None``, sequences or arrays with elements.
- ``int``: integral values (``int``, NumPy integers, and integral floats such as ``8.0`` from JSON
  written by other tools); stored as a Python ``int``. Not ``bool``, not ``8.5``.
- ``bool``: ``bool`` or ``numpy.bool_`` only (not 0/1, not ``"true"``).
- ``str`` with ``choices``: a string, one of the choices.
- ``X | None``: ``None`` or a valid ``X``.
- ``tuple[X, ...]`` / ``tuple[X, X]``: a tuple, list or 1-d array whose items are valid ``X`` (the
  field's bounds apply to every item; ``min_len``/``max_len`` bound the length of ``tuple[X, ...]``);
  stored as a tuple of Python scalars.

A value of the wrong type raises ``TypeError``, one out of range ``ValueError``; the message starts
``"<name> must be <allowed range>, got ..."``, one line per bad field (``TypeError`` if any of them
has a wrong type). Stored values are plain
Python objects, so ``from_json(p.to_json()) == p``. Cross-field checks (``validate``) run after.
"""

from __future__ import annotations

import builtins
import dataclasses
import functools
import json
import math
import numbers
import types
import typing
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, TypeVar, get_type_hints

import numpy as np

P = TypeVar("P", bound="Params")

_MISSING = object()

#: Integers without an explicit upper bound must still fit a 64-bit signed integer (Rust side).
INT_MAX = 2**63 - 1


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
    min_len: int | None = None,
    max_len: int | None = None,
) -> Any:
    """A dataclass field with unit, description and an allowed range.

    ``gt``/``ge``/``lt``/``le`` are strict/non-strict bounds (of every item for tuple fields);
    ``choices`` restricts to a set; ``integer`` demands an integral value (implied by an ``int``
    annotation); ``min_len``/``max_len`` bound the length of a variable-length tuple. ``None`` is
    allowed when the annotation includes ``None`` (or the default is ``None``).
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
        "min_len": min_len,
        "max_len": max_len,
    }
    if isinstance(default, (list, dict, tuple)):
        return field(default_factory=lambda d=default: _copy(d), metadata=meta)
    return field(default=default, metadata=meta)


def override(owner: type, name: str, default: Any, **changes: Any) -> Any:
    """The field ``name`` of the parameter class ``owner`` with another default, for a class that
    inherits it: unit, description and range are ``owner``'s unless ``changes`` (any keyword of
    :func:`param`: ``doc``, ``unit``, ``gt``, ...) replace them, so that they are declared once::

        dt_max: float = override(FluidNumerics, "dt_max", 0.02, doc="largest time step")

    The annotation is restated (it may widen the type, e.g. to ``float | None``)."""
    meta = dict(owner.__dataclass_fields__[name].metadata)
    unknown = sorted(set(changes) - set(meta))
    if unknown:
        raise TypeError(f"override({owner.__name__}, {name!r}): unknown metadata {', '.join(unknown)}")
    meta.update(changes)
    return param(default, meta.pop("unit"), meta.pop("doc"), **meta)


def _copy(x: Any) -> Any:
    return json.loads(json.dumps(x)) if isinstance(x, (list, dict)) else x


# ---- the annotated type of a field ---------------------------------------------------------------


@dataclass(frozen=True)
class _Spec:
    """What a field accepts: ``kind`` is float, int, bool, str, tuple or None (anything)."""

    kind: Any
    optional: bool = False
    item: _Spec | None = None  # tuples: the item spec
    length: int | None = None  # fixed-length tuples


def _spec(tp: Any, default: Any = dataclasses.MISSING) -> _Spec:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        rest = [a for a in args if a is not type(None)]
        inner = _spec(rest[0]) if len(rest) == 1 else _Spec(None)
        return dataclasses.replace(inner, optional=type(None) in args or default is None)
    optional = default is None
    if origin is tuple or tp is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return _Spec(tuple, optional, _spec(args[0]))
        if args and Ellipsis not in args and len(set(args)) == 1:
            return _Spec(tuple, optional, _spec(args[0]), len(args))
        return _Spec(tuple, optional, _Spec(None), len(args) or None)
    if tp in (float, int, bool, str):
        return _Spec(tp, optional)
    return _Spec(None, optional)


def _field_type(f: dataclasses.Field) -> Any:
    """The annotation of a field outside its class (string annotations of builtin types)."""
    tp = f.type
    if isinstance(tp, str):
        try:
            tp = eval(tp, {"__builtins__": builtins})  # noqa: S307 - annotations of our own classes
        except Exception:
            return Any
    return tp


@functools.cache
def _class_specs(cls: type) -> tuple[tuple[dataclasses.Field, _Spec], ...]:
    """(field, what it accepts) of every settable parameter of ``cls``, flat (composed classes too)."""
    hints = cls.field_types()
    return tuple((f, _spec(hints.get(f.name, Any), f.default)) for f in cls.flat_fields())


# ---- allowed ranges ------------------------------------------------------------------------------


def _bounds(m: Mapping[str, Any]) -> str:
    lo = hi = None
    if m.get("gt") is not None:
        lo = f"({m['gt']:g}"
    elif m.get("ge") is not None:
        lo = f"[{m['ge']:g}"
    if m.get("lt") is not None:
        hi = f"{m['lt']:g})"
    elif m.get("le") is not None:
        hi = f"{m['le']:g}]"
    if lo and hi:
        return f" in {lo}, {hi}"
    if lo:
        return f" {'>' if lo[0] == '(' else '>='} {lo[1:]}"
    if hi:
        return f" {'<' if hi[-1] == ')' else '<='} {hi[:-1]}"
    return ""


def _describe(spec: _Spec, m: Mapping[str, Any], plural: bool = False) -> str:
    kind = spec.kind
    if m.get("choices"):
        opts = ", ".join(repr(c) for c in m["choices"])
        text = f"strings, each one of {opts}" if plural else f"a string, one of {opts}"
    elif kind is bool:
        text = "true or false"
    elif kind is str:
        text = "strings" if plural else "a string"
    elif kind is int or (kind is float and m.get("integer")):
        text = ("integers" if plural else "an integer") + _bounds(m)
    elif kind is float:
        text = ("finite numbers" if plural else "a finite number") + _bounds(m)
    elif kind is tuple:
        item = spec.item or _Spec(None)
        if spec.length is not None:
            count = f"{spec.length} "
        else:
            lo, hi = m.get("min_len"), m.get("max_len")
            count = f"{lo} to {hi} " if lo is not None and hi is not None else (
                f"at least {lo} " if lo is not None else (f"at most {hi} " if hi is not None else "")
            )  # fmt: skip
        inner = _describe(item, m, plural=True) if item.kind is not None else "items"
        text = f"a tuple of {count}{inner}"
    else:
        text = "values" if plural else "a value"
    if spec.optional and not plural:
        text = "None or " + text
    return text


def allowed_range(f: dataclasses.Field, tp: Any = None) -> str:
    """Human-readable allowed values of a field, e.g. ``'a finite number > 0'``, ``'true or false'``,
    ``"a string, one of 'exact', 'lpf'"``, ``'None or a finite number > 0'``, ``'a tuple of ...'``.

    ``tp`` is the field's resolved annotation (default: evaluated from ``f.type``)."""
    return _describe(_spec(_field_type(f) if tp is None else tp, f.default), f.metadata)


# ---- checking and normalising one value ----------------------------------------------------------


def _show(value: Any) -> str:
    """A short description of a rejected value (type and bounded repr)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        return f"an int with {len(str(abs(value))) if value.bit_length() < 14000 else 'over 4000'} digits"
    if isinstance(value, np.ndarray):
        return f"a numpy array of shape {value.shape} and dtype {value.dtype}"
    try:
        r = repr(value)
    except Exception:
        r = object.__repr__(value)
    if len(r) > 80:
        r = r[:77] + "..."
    return r


def _typed(value: Any) -> str:
    """``_show`` with the type's name when the repr does not give it."""
    r = _show(value)
    plain = (float, int, str, bool, type(None), np.ndarray)
    if type(value) in plain or type(value).__name__ in r:
        return r
    return f"{type(value).__name__} {r}"


class _Bad(Exception):
    def __init__(self, exc: type[Exception], msg: str):
        super().__init__(msg)
        self.exc, self.msg = exc, msg


def _scalar(value: Any) -> Any:
    """0-d NumPy arrays as their scalar; everything else unchanged."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value[()]
    return value


def _in_bounds(v: float, m: Mapping[str, Any]) -> bool:
    return not (
        (m.get("gt") is not None and not v > m["gt"])
        or (m.get("ge") is not None and not v >= m["ge"])
        or (m.get("lt") is not None and not v < m["lt"])
        or (m.get("le") is not None and not v <= m["le"])
    )


def _coerce(name: str, value: Any, spec: _Spec, m: Mapping[str, Any], top: _Spec) -> Any:
    """The normalised value, or :class:`_Bad` naming ``name`` and the allowed range of ``top``."""

    def bad(exc: type[Exception]) -> _Bad:
        return _Bad(exc, f"{name} must be {_describe(top, m)}, got {_typed(value)}")

    if value is None:
        if spec.optional:
            return None
        raise bad(TypeError)
    if spec.kind is tuple:
        if isinstance(value, np.ndarray) and value.ndim == 1:
            items = list(value)
        elif isinstance(value, (tuple, list)):
            items = list(value)
        else:
            raise bad(TypeError)
        n = len(items)
        if spec.length is not None and n != spec.length:
            raise bad(ValueError)
        if (m.get("min_len") is not None and n < m["min_len"]) or (
            m.get("max_len") is not None and n > m["max_len"]
        ):
            raise bad(ValueError)
        item = spec.item or _Spec(None)
        return tuple(_coerce(f"{name}[{i}]", v, item, m, top=item) for i, v in enumerate(items))
    value = _scalar(value)
    kind = spec.kind
    if kind is bool:
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        raise bad(TypeError)
    if kind is str:
        if not isinstance(value, str):
            raise bad(TypeError)
        value = str(value)
        if m.get("choices") and value not in m["choices"]:
            raise bad(ValueError)
        return value
    if kind in (float, int):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            raise bad(TypeError)
        if kind is int or m.get("integer"):
            if isinstance(value, numbers.Integral):
                v: Any = int(value)
            else:
                try:
                    fv = float(value)
                except (OverflowError, ValueError):
                    raise bad(ValueError) from None
                if not fv.is_integer():
                    raise bad(ValueError)
                v = int(fv)
            if abs(v) > INT_MAX or not _in_bounds(v, m):
                raise bad(ValueError)
            return v if kind is int else float(v)
        try:
            v = float(value)
        except (OverflowError, ValueError):
            raise bad(ValueError) from None
        if not math.isfinite(v) or not _in_bounds(v, m):
            raise bad(ValueError)
        return v
    # unconstrained annotation: the old numeric check for plain numbers, anything else as given
    if m.get("choices") and value not in m["choices"]:
        raise bad(ValueError)
    return value


@dataclass(frozen=True)
class Params:
    """Base class of all parameter sets. Subclasses are frozen dataclasses built with :func:`param`.

    ``renamed`` maps former field names to current ones: :meth:`from_dict` (saved ``params.json``,
    checkpoints), :meth:`replace` and :meth:`with_overrides` (``--set``) accept a former name with a
    ``DeprecationWarning``."""

    renamed: ClassVar[Mapping[str, str]] = {}

    def __post_init__(self) -> None:
        problems: list[_Bad] = []
        for f, spec in _class_specs(type(self)):
            try:
                v = _coerce(f.name, getattr(self, f.name), spec, f.metadata, spec)
            except _Bad as e:
                problems.append(e)
                continue
            object.__setattr__(self, f.name, v)
        if problems:  # TypeError if any field has a wrong type, else ValueError
            exc = TypeError if any(p.exc is TypeError for p in problems) else ValueError
            raise exc("\n".join(p.msg for p in problems))
        self.validate()

    def validate(self) -> None:
        """Cross-field checks; subclasses override. Raise ``ValueError`` naming the parameters."""

    # ---- the flat view (composed classes, usr_rs.params.compose, give their parts' fields) ----
    @classmethod
    def flat_fields(cls) -> tuple[dataclasses.Field, ...]:
        """The settable parameters, in order: what ``--set``, :meth:`replace` and JSON name."""
        return fields(cls)

    @classmethod
    def derived_fields(cls) -> tuple[dataclasses.Field, ...]:
        """Parameters derived from the others: read and written to JSON, never set."""
        return ()

    @classmethod
    def _ordered_fields(cls) -> tuple[dataclasses.Field, ...]:
        """Settable and derived parameters, in order."""
        return cls.flat_fields()

    @classmethod
    def renamed_fields(cls) -> Mapping[str, str]:
        """Every name this class accepts for another, ``old -> current`` (:attr:`renamed`; for a
        composed class its parts' too): :meth:`from_dict` and ``--set`` take the old name with a
        ``DeprecationWarning``."""
        return cls.renamed

    @classmethod
    def field_types(cls) -> dict[str, Any]:
        """Parameter name -> its annotated type (what ``--set`` parses the value as)."""
        return get_type_hints(cls)

    def _with(self: P, changes: dict[str, Any]) -> P:
        return dataclasses.replace(self, **changes)

    @classmethod
    def _names(cls) -> set[str]:
        return {f.name for f in cls.flat_fields()}

    @classmethod
    def _unknown(cls, keys: Any) -> ValueError | None:
        """The error for names in ``keys`` that are neither settable nor derived (None if all are)."""
        known = cls._names() | {f.name for f in cls.derived_fields()}
        unknown = sorted(repr(k) if not isinstance(k, str) else k for k in set(keys) - known)
        if not unknown:
            return None
        valid = ", ".join(sorted(cls._names()))
        return ValueError(f"unknown parameter(s) {', '.join(unknown)} for {cls.__name__}; valid: {valid}")

    # ---- round trips -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary of all parameters."""
        return {f.name: _copy(getattr(self, f.name)) for f in fields(self)}

    def to_json(self, indent: int = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    @classmethod
    def from_dict(cls: type[P], data: Mapping[str, Any]) -> P:
        """Build from a dictionary; unknown keys raise ``ValueError`` listing the valid ones.

        Values are taken as they are (a JSON string ``"1.0"`` for a number is a ``TypeError``);
        lists are accepted for tuple fields."""
        if not isinstance(data, Mapping):
            raise TypeError(
                f"{cls.__name__} parameters must be a mapping of names to values, got {type(data).__name__}"
            )
        data = cls._current_names(data)
        bad = cls._unknown(data)
        if bad is not None:
            raise bad
        return cls(**dict(data))

    @classmethod
    def _current_names(cls, data: Mapping[Any, Any]) -> dict[Any, Any]:
        """``data`` with former field names (:attr:`renamed`) replaced by the current ones."""
        out: dict[Any, Any] = {}
        for k, v in data.items():
            new = cls.renamed_fields().get(k, k) if isinstance(k, str) else k
            if new != k:
                warnings.warn(
                    f"{cls.__name__}: parameter {k!r} was renamed {new!r}; use {new!r}",
                    DeprecationWarning,
                    stacklevel=3,
                )
                if new in data:
                    raise ValueError(f"{cls.__name__}: give {new!r} or its former name {k!r}, not both")
            out[new] = v
        return out

    @classmethod
    def from_json(cls: type[P], text: str | bytes) -> P:
        return cls.from_dict(json.loads(text))

    def replace(self: P, **changes: Any) -> P:
        """A copy with some parameters changed (validated), e.g. for sweeps."""
        changes = self._current_names(changes)
        bad = self._unknown(changes)
        if bad is not None:
            raise bad
        return self._with(changes)

    def with_overrides(self: P, assignments: list[str] | tuple[str, ...]) -> P:
        """Apply CLI-style ``key=value`` strings, parsed by the field's type."""
        if isinstance(assignments, (str, bytes)) or not isinstance(assignments, (list, tuple)):
            raise TypeError(f"--set expects a list of 'key=value' strings, got {type(assignments).__name__}")
        hints = self.field_types()
        byname = {f.name: f for f in (*self.flat_fields(), *self.derived_fields())}
        changes: dict[str, Any] = {}
        for a in assignments:
            if not isinstance(a, str):
                raise TypeError(f"--set expects key=value strings, got {_typed(a)}")
            if "=" not in a:
                raise ValueError(f"--set expects key=value, got {a!r}")
            key, text = (s.strip() for s in a.split("=", 1))
            key = next(iter(self._current_names({key: None})))
            if key not in byname:
                valid = ", ".join(sorted(self._names()))
                raise ValueError(f"unknown parameter {key!r} for {type(self).__name__}; valid: {valid}")
            try:
                changes[key] = parse_value(text, hints[key], key)
            except ValueError:
                f = byname[key]
                raise ValueError(f"{key} must be {allowed_range(f, hints[key])}, got {_show(text)}") from None
        return self.replace(**changes)

    @classmethod
    def describe(cls) -> list[dict[str, Any]]:
        """One row per parameter, in order: name, default, unit, allowed range, description (a derived
        parameter's range is ``"derived"``, its default the value derived from the defaults)."""
        hints = cls.field_types()
        derived = {f.name for f in cls.derived_fields()}
        rows = []
        for f in cls._ordered_fields():
            if f.name in derived:
                default, rng = getattr(cls(), f.name), "derived"
            else:
                default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
                rng = allowed_range(f, hints.get(f.name))
            rows.append({"name": f.name, "default": default, "unit": f.metadata.get("unit", ""), "range": rng,
                         "doc": f.metadata.get("doc", "")})  # fmt: skip
        return rows


def _is_tuple_type(tp: Any) -> bool:
    origin = typing.get_origin(tp)
    if origin is tuple:
        return True
    if origin in (typing.Union, types.UnionType):
        return any(_is_tuple_type(a) for a in typing.get_args(tp))
    return False


def parse_value(text: str, tp: Any, name: str) -> Any:
    """Parse a CLI string into the annotated type of parameter ``name`` (``ValueError`` if it
    cannot be parsed; the range is checked when the parameters are built)."""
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
            pass
        try:  # "1e3", "8.0": integral floats are integers
            v = float(text)
        except ValueError:
            v = math.nan
        if math.isfinite(v) and v.is_integer():
            return int(v)
        raise ValueError(f"{name} must be an integer, got {_show(text)}")
    if tp is float:
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"{name} must be a number, got {_show(text)}") from None
    if tp is str:
        return text
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text
