"""Parameter sets composed of parts: a scenario's parameters *hold* their parts.

A composed class is a frozen dataclass whose fields are parts, each a small parameter class of its
own (:mod:`usr_rs.params.parts`)::

    @dataclass(frozen=True)
    class TableII(Composite):
        chain: LinkChain = part(LinkChain)
        numerics: FluidNumerics = part(FluidNumerics, threshold=1e-8)
        ...

``p.numerics`` is the :class:`~usr_rs.params.parts.FluidNumerics` of ``p``, what a function that
builds a solver takes. The flat view stays the user's interface: ``TableII(ky=0.2)``, ``p.ky``,
``p.replace(ky=0.2)``, ``--set ky=0.2``, ``to_dict``/``from_dict`` and the saved ``params.json``
all name the parts' fields (which are unique across the parts), in the order of the parts.

- :func:`part` declares a part with other defaults (a value, or :class:`Changed` to restate the
  description or the unit, or to narrow the range) for the composed class only;
- :func:`derived` declares a part computed from the others (e.g. the wake's target from the
  station geometry): its fields are read like the others and written to ``to_dict``, and a value
  given for one of them must be ``None`` or the derived value (old files), never another.

The checks of a part run when it is built (its fields, then its ``validate``); the composed class's
``validate`` holds the checks that read several parts. Every bad field of every part is reported,
one line each, before any cross-part check.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, get_type_hints

from usr_rs.params.base import Params, _Bad, _coerce, _Spec, _spec


@dataclass(frozen=True)
class Changed:
    """Another default for a part's field in one composed class, with other metadata (any keyword of
    :func:`~usr_rs.params.base.param`: ``doc``, ``unit``, ``gt``, ...)."""

    default: Any
    meta: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __init__(self, default: Any, **meta: Any):
        object.__setattr__(self, "default", default)
        object.__setattr__(self, "meta", meta)


def part(cls: type[Params], **defaults: Any) -> Any:
    """A part field of type ``cls``; ``defaults`` change the defaults (and, with :class:`Changed`,
    the metadata) of some of its fields for the composed class."""
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(defaults) - names)
    if unknown:
        raise TypeError(f"part({cls.__name__}): unknown field(s) {', '.join(unknown)}")
    values = {k: v.default if isinstance(v, Changed) else v for k, v in defaults.items()}
    meta = {k: dict(v.meta) for k, v in defaults.items() if isinstance(v, Changed)}
    return field(
        default_factory=lambda: cls(**values), metadata={"part": cls, "defaults": values, "meta": meta}
    )


def derived(cls: type[Params], rule: Callable[[Any], Params], **docs: str) -> Any:
    """A part of type ``cls`` derived by ``rule(composed)`` from the other parts; ``docs`` describe
    its fields (what to set instead)."""
    return field(default=None, metadata={"part": cls, "derive": rule, "defaults": {}, "meta": {
        k: {"doc": v} for k, v in docs.items()}})  # fmt: skip


@dataclass(frozen=True)
class FlatField:
    """One flat parameter of a composed class: the part holding it and its field as the composed
    class declares it (merged metadata, the composed class's default, the resolved type)."""

    name: str
    part: str
    field: dataclasses.Field
    spec: _Spec
    narrowed: bool  # the composed class narrows the part's range
    derived: bool


@dataclass(frozen=True)
class Schema:
    """The parts of a composed class, in order, and its flat parameters."""

    parts: dict[str, dataclasses.Field]
    flat: dict[str, FlatField]
    renamed: dict[str, str]

    @property
    def settable(self) -> tuple[FlatField, ...]:
        return tuple(f for f in self.flat.values() if not f.derived)


_RANGE_KEYS = ("gt", "ge", "lt", "le", "choices", "integer", "min_len", "max_len")


@functools.cache
def schema(cls: type) -> Schema:
    """The :class:`Schema` of the composed class ``cls`` (``TypeError`` for a flat name in two parts)."""
    parts: dict[str, dataclasses.Field] = {}
    flat: dict[str, FlatField] = {}
    renamed: dict[str, str] = dict(vars(cls).get("renamed", {}))
    for pf in dataclasses.fields(cls):
        pcls = pf.metadata.get("part")
        if pcls is None:
            raise TypeError(f"{cls.__name__}.{pf.name}: every field of a composed class is a part()")
        parts[pf.name] = pf
        renamed.update(pcls.renamed)
        hints = get_type_hints(pcls)
        for f in dataclasses.fields(pcls):
            if f.name in flat:
                raise TypeError(
                    f"{cls.__name__}: parameter {f.name!r} is in parts {flat[f.name].part!r} and {pf.name!r}"
                )
            changes = pf.metadata["meta"].get(f.name, {})
            meta = {**f.metadata, **changes}
            if f.name in pf.metadata["defaults"]:
                default = pf.metadata["defaults"][f.name]
            elif f.default is not dataclasses.MISSING:
                default = f.default
            else:
                default = f.default_factory()  # type: ignore[misc]
            ff = field(default=default, metadata=meta)
            ff.name, ff.type = f.name, hints.get(f.name, Any)
            narrowed = any(k in changes for k in _RANGE_KEYS)
            spec = _spec(ff.type, default)
            flat[f.name] = FlatField(f.name, pf.name, ff, spec, narrowed, "derive" in pf.metadata)
    return Schema(parts, flat, renamed)


def _problem(e: Exception) -> _Bad:
    return e if isinstance(e, _Bad) else _Bad(type(e) if isinstance(e, TypeError) else ValueError, str(e))


@dataclass(frozen=True, init=False)
class Composite(Params):
    """Base of the composed parameter classes (module docstring). Construct with flat names
    (``TableII(ky=0.2, nx=256)``), with parts (``TableII(numerics=FluidNumerics(...))``) or both;
    :meth:`replace` makes a changed copy the same way."""

    renamed: ClassVar[Mapping[str, str]] = {}

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        cls.__init__ = Composite.__init__  # type: ignore[method-assign]  # @dataclass keeps an own __init__

    def __init__(self, **values: Any) -> None:
        sch = schema(type(self))
        given_parts = {k: values.pop(k) for k in list(values) if k in sch.parts}
        unknown = sorted(set(values) - set(sch.flat))
        if unknown:
            raise TypeError(
                f"unknown parameter(s) {', '.join(unknown)} for {type(self).__name__}; "
                f"valid: {', '.join(sorted(f.name for f in sch.settable))}"
            )
        by_part: dict[str, dict[str, Any]] = {}
        for k, v in values.items():
            by_part.setdefault(sch.flat[k].part, {})[k] = v
        problems: list[_Bad] = []
        for name, pf in sch.parts.items():
            if "derive" not in pf.metadata:
                obj = self._build_part(sch, name, pf, given_parts.get(name), by_part.get(name, {}), problems)
                object.__setattr__(self, name, obj)
        if problems:  # TypeError if any field has a wrong type, else ValueError
            exc = TypeError if any(p.exc is TypeError for p in problems) else ValueError
            raise exc("\n".join(p.msg for p in problems))
        self.validate()
        for name, pf in sch.parts.items():
            if "derive" in pf.metadata:
                obj = pf.metadata["derive"](self)
                for k, v in by_part.get(name, {}).items():
                    if v is not None and v != getattr(obj, k):
                        raise ValueError(
                            f"{k} must stay None: it is {pf.metadata['meta'][k]['doc']}, got {v!r}"
                        )
                object.__setattr__(self, name, obj)

    @staticmethod
    def _build_part(sch: Schema, name: str, pf: dataclasses.Field, obj: Any, given: dict[str, Any],
                    problems: list[_Bad]) -> Any:  # fmt: skip
        """The part ``name`` from the instance ``obj`` (or the composed class's defaults) and the
        flat values ``given``; every problem is appended to ``problems``."""
        pcls = pf.metadata["part"]
        if obj is not None and not isinstance(obj, pcls):
            problems.append(_Bad(TypeError, f"{name} must be a {pcls.__name__}, got {type(obj).__name__}"))
            return None
        for k in [k for k in given if sch.flat[k].narrowed]:
            ff = sch.flat[k]
            try:
                given[k] = _coerce(k, given[k], ff.spec, ff.field.metadata, ff.spec)
            except _Bad as e:
                problems.append(e)
                del given[k]
        try:
            if obj is None:
                obj = pcls(**{**pf.metadata["defaults"], **given})
            elif given:
                obj = obj.replace(**given)
        except (TypeError, ValueError) as e:
            problems.append(_problem(e))
            return None
        for ff in sch.flat.values():  # a part given whole meets the narrower ranges too
            if ff.part == name and ff.narrowed and ff.name not in given:
                try:
                    _coerce(ff.name, getattr(obj, ff.name), ff.spec, ff.field.metadata, ff.spec)
                except _Bad as e:
                    problems.append(e)
        return obj

    # ---- the flat view -----------------------------------------------------------------------
    def __getattr__(self, name: str) -> Any:
        """A flat parameter (or a property or method of a part) read from the part that holds it."""
        if name.startswith("_"):
            raise AttributeError(name)
        owner = _owners(type(self)).get(name)
        if owner is None:
            raise AttributeError(
                f"{type(self).__name__} has no parameter {name!r}; parameters: "
                f"{', '.join(schema(type(self)).flat)}"
            )
        try:
            return getattr(self.__dict__[owner], name)
        except KeyError:
            raise AttributeError(name) from None

    def parts(self) -> dict[str, Params]:
        """The parts, by name, in order."""
        return {k: getattr(self, k) for k in schema(type(self)).parts}

    @classmethod
    def part_names(cls) -> tuple[str, ...]:
        """The names of the parts, in order (derived ones included)."""
        return tuple(schema(cls).parts)

    @classmethod
    def flat_fields(cls) -> tuple[dataclasses.Field, ...]:
        return tuple(f.field for f in schema(cls).settable)

    @classmethod
    def derived_fields(cls) -> tuple[dataclasses.Field, ...]:
        return tuple(f.field for f in schema(cls).flat.values() if f.derived)

    @classmethod
    def _ordered_fields(cls) -> tuple[dataclasses.Field, ...]:
        return tuple(f.field for f in schema(cls).flat.values())

    @classmethod
    def renamed_fields(cls) -> Mapping[str, str]:
        return schema(cls).renamed

    @classmethod
    def _unknown(cls, keys: Any) -> ValueError | None:
        return super()._unknown(set(keys) - set(schema(cls).parts))  # a part is replaced whole

    @classmethod
    def field_types(cls) -> dict[str, Any]:
        return {k: f.field.type for k, f in schema(cls).flat.items()}

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary of all parameters, flat, derived ones included."""
        out: dict[str, Any] = {}
        for p in self.parts().values():
            out.update(p.to_dict())
        return out

    def _with(self, changes: dict[str, Any]) -> Any:
        own = {k: v for k, v in self.parts().items() if "derive" not in schema(type(self)).parts[k].metadata}
        return type(self)(**{**own, **changes})


@functools.cache
def _owners(cls: type) -> dict[str, str]:
    """Public attribute name -> the part holding it: the flat fields, then the parts' own
    properties and methods (the first part defining a name wins)."""
    sch = schema(cls)
    out = {k: f.part for k, f in sch.flat.items()}
    for name, pf in sch.parts.items():
        for klass in pf.metadata["part"].__mro__:
            if klass in (Params, object) or not issubclass(klass, Params):
                continue
            for attr in vars(klass):
                if not attr.startswith("_") and attr not in out and not hasattr(Composite, attr):
                    out[attr] = name
    shadowed = sorted(set(out) & set(sch.parts))
    if shadowed:
        raise TypeError(
            f"{cls.__name__}: part name(s) {', '.join(shadowed)} hide a parameter or method of a part"
        )
    return out


def is_composite(cls: type) -> bool:
    return isinstance(cls, type) and issubclass(cls, Composite)
