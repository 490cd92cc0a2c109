"""Property-based bad-input suite (hypothesis) over the public parameter API and the ideal run plan.

For every field of TableI, TableII, TableIIWeakCurrent, WakeParams, CylinderParams and ToyParams
(and, for the JSON and ``--set`` properties, of each part in ``usr_rs.params.parts`` on its own):

- invalid values (wrong types, NaN/inf, NumPy scalars out of range, huge ints, strings, None, bools,
  lists and arrays for scalars, bad tuple items and lengths) raise ``TypeError`` (wrong type) or
  ``ValueError`` (out of range) whose message starts with the field name;
- valid values (drawn inside the ranges, as Python or NumPy scalars) are accepted, stored as plain
  Python values and round-trip through ``to_json``/``from_json`` unchanged. The per-field check is
  tested on a subclass without the cross-field ``validate``; on the real class a valid value either
  builds a round-tripping instance or is refused by ``validate`` with a ``ValueError``;
- JSON strings for numbers in ``from_json``/``from_dict`` and garbage ``--set`` strings in
  ``with_overrides`` are refused naming the field;
- ``usr_rs.ideal.simulate`` refuses record_dt/t_end plans that cannot finish or record.

The number of cases tried per property is printed at the end of the module (terminal summary).
"""

from __future__ import annotations

import collections
import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from usr_rs.ideal import simulate
from usr_rs.params import TableI, TableII, TableIIWeakCurrent, parts
from usr_rs.params.base import INT_MAX, _class_specs, _Spec
from usr_rs.params.compose import is_composite
from usr_rs.params.ideal import MAX_STEPS
from usr_rs.params.wake import WakeParams
from usr_rs.scenarios.cylinder import CylinderParams
from usr_rs.sweep.toy import ToyParams

#: The parts the classes are composed of, each a parameter class of its own (LinkChain and
#: Refinement, one int each, are drawn through the composed classes).
PARTS = (
    parts.SwimmerGeometry, parts.ModelCoefficients, parts.Gait, parts.HifiGains, parts.CurrentParams,
    parts.Target, parts.Domain, parts.FluidNumerics, parts.CouplingNumerics,
)  # fmt: skip
CLASSES = (TableI, TableII, TableIIWeakCurrent, WakeParams, CylinderParams, ToyParams, *PARTS)

COUNTS: collections.Counter[str] = collections.Counter()


def _hyp(n: int):
    return settings(
        max_examples=n,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    )


@pytest.fixture(scope="module", autouse=True)
def _report_counts(request):
    yield
    lines = [f"  {k}: {v}" for k, v in sorted(COUNTS.items())]
    text = f"test_bad_input: {sum(COUNTS.values())} hypothesis cases tried\n" + "\n".join(lines)
    capman = request.config.pluginmanager.getplugin("capturemanager")
    if capman is not None:
        with capman.global_and_fixture_disabled():
            print("\n" + text)
    else:  # pragma: no cover
        print(text)


def _no_cross(cls):
    """``cls`` without its cross-field ``validate`` (only the per-field checks run), and a composed
    class with parts of that kind."""
    plain = type(f"{cls.__name__}PerField", (cls,), {"validate": lambda self: None})
    if not is_composite(cls):
        return plain
    parts = [(f.name, f.type, dataclasses.field(default=None, metadata={**f.metadata, **_per_field_part(
        f.metadata)})) for f in dataclasses.fields(cls)]  # fmt: skip
    return dataclasses.make_dataclass(plain.__name__, parts, bases=(plain,), frozen=True)


def _per_field_part(meta):
    """A part without its cross-field checks; a derived part falls back to its defaults where the
    unchecked others derive no valid one (a cylinder of 1e300 m puts the wake's target at -inf)."""
    if "derive" not in meta:
        return {"part": _no_cross(meta["part"])}

    def rule(p, derive=meta["derive"], default=meta["part"]):
        try:
            return derive(p)
        except (TypeError, ValueError):
            return default()

    return {"derive": rule}


NO_CROSS = {cls: _no_cross(cls) for cls in CLASSES}


#: Classes whose every field is drawn (TableIIWeakCurrent only changes TableII's defaults).
FIELD_CLASSES = (TableI, TableII, WakeParams, CylinderParams, ToyParams)


def _cases():
    out = []
    for cls in FIELD_CLASSES:
        for f, _ in _class_specs(cls):
            out.append(pytest.param(cls, f.name, id=f"{cls.__name__}.{f.name}"))
    return out


def _field(cls, name):
    for f, spec in _class_specs(cls):
        if f.name == name:
            return f, spec
    raise KeyError(name)


# ---- bounds ---------------------------------------------------------------------------------------


def _lo_hi(m):
    lo = m.get("gt") if m.get("gt") is not None else m.get("ge")
    hi = m.get("lt") if m.get("lt") is not None else m.get("le")
    return lo, hi


def _in_bounds(v, m) -> bool:
    return not (
        (m.get("gt") is not None and not v > m["gt"])
        or (m.get("ge") is not None and not v >= m["ge"])
        or (m.get("lt") is not None and not v < m["lt"])
        or (m.get("le") is not None and not v <= m["le"])
    )


# ---- valid values ---------------------------------------------------------------------------------


def _valid_float(m):
    lo, hi = _lo_hi(m)
    base = st.floats(
        min_value=lo,
        max_value=hi,
        exclude_min=m.get("gt") is not None,
        exclude_max=m.get("lt") is not None,
        allow_nan=False,
        allow_infinity=False,
    )
    typed = st.one_of(
        base,
        base.map(np.float64),
        base.map(lambda v: np.array(v)),  # 0-d arrays are scalars
        base.filter(lambda v: abs(v) < 2**53 and float(v).is_integer()).map(int),
        base.filter(lambda v: abs(v) < 2**31 and float(v).is_integer()).map(lambda v: np.int32(int(v))),
        base.filter(lambda v: abs(v) < 3e38).map(np.float32),
    )
    # float32 rounding may leave an open interval: those draws are not valid inputs
    return typed.filter(lambda v: math.isfinite(float(v)) and _in_bounds(float(v), m))


def _valid_int(m):
    lo, hi = _lo_hi(m)
    lo = -INT_MAX if lo is None else (math.floor(lo) + 1 if m.get("gt") is not None else math.ceil(lo))
    hi = INT_MAX if hi is None else (math.ceil(hi) - 1 if m.get("lt") is not None else math.floor(hi))
    base = st.integers(min_value=lo, max_value=hi)
    return st.one_of(
        base,
        base.map(np.int64),
        base.filter(lambda v: abs(v) < 2**53).map(float),  # integral floats (JSON from other tools)
        base.filter(lambda v: abs(v) < 2**53).map(np.float64),
    )


def _valid(spec: _Spec, m):
    kind = spec.kind
    if kind is tuple:
        item = _valid(dataclasses.replace(spec.item, optional=False), m)
        if spec.length is not None:
            lo = hi = spec.length
        else:
            lo, hi = m.get("min_len") or 0, min(m.get("max_len") or 5, 5)
        seq = st.lists(item, min_size=lo, max_size=hi)
        s = st.one_of(seq.map(tuple), seq)
    elif m.get("choices"):
        s = st.sampled_from(m["choices"])
        s = st.one_of(s, s.map(np.str_)) if all(isinstance(c, str) for c in m["choices"]) else s
    elif kind is bool:
        s = st.one_of(st.booleans(), st.booleans().map(np.bool_))
    elif kind is int:
        s = _valid_int(m)
    elif kind is float:
        s = _valid_float(m)
    elif kind is str:
        s = st.text(max_size=10)
    else:
        s = st.nothing()
    return st.one_of(st.none(), s) if spec.optional else s


def _normalised(value, spec: _Spec):
    """What the parameter set must store for a valid ``value``."""
    if value is None:
        return None
    if spec.kind is tuple:
        return tuple(_normalised(v, spec.item) for v in value)
    if spec.kind is bool:
        return bool(value)
    if spec.kind is int:
        return int(value)
    if spec.kind is float:
        return float(value)
    if spec.kind is str:
        return str(value)
    return value


# ---- invalid values, each tagged with the exception it must raise ----------------------------------

HUGE = st.sampled_from([10**400, -(10**400), 10**5000, 2**1024, -(2**1024)])


def _wrong_type_scalar(spec: _Spec):
    """Values of a wrong type for a scalar field (TypeError)."""
    s = [
        st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=3),
        st.just(np.array([1.0, 2.0])),
        st.just(np.zeros((2, 2))),
        st.just({"value": 1.0}),
        st.complex_numbers(allow_nan=False, allow_infinity=False, min_magnitude=1e-3),
        st.just(b"1.0"),
        st.just(object()),
    ]
    if spec.kind is not str:
        s += [st.text(max_size=8), st.floats(allow_nan=False).map(repr)]  # numbers as strings ("1.0")
    if spec.kind in (float, int):
        s += [st.booleans(), st.booleans().map(np.bool_), st.just(np.array(True))]
    if spec.kind is bool:
        s += [
            st.integers(-2, 2),
            st.integers(0, 1).map(np.int64),
            st.floats(allow_nan=False),
            st.sampled_from(["true", "false", "1", "0", "yes"]),
        ]
    if spec.kind is str:
        s += [st.integers(), st.floats(), st.booleans()]
    if not spec.optional:
        s.append(st.none())
    return st.one_of(*s).map(lambda v: (v, TypeError))


def _out_of_range_float(m):
    lo, hi = _lo_hi(m)
    s = [
        st.sampled_from([math.nan, math.inf, -math.inf]),
        st.sampled_from([np.float64("nan"), np.float32("inf"), np.float64("-inf")]),
        HUGE,
    ]
    if lo is not None:
        s += _outside(m, st.floats(max_value=lo, allow_nan=False, allow_infinity=False), 2**31, np.int32)
    if hi is not None:
        s += _outside(m, st.floats(min_value=hi, allow_nan=False, allow_infinity=False), 2**62, np.int64)
    return st.one_of(*s)


def _outside(m, floats, int_bound, int_type):
    """Out-of-bounds values of ``m`` drawn from ``floats``: as floats, np.float64 and (the whole
    ones below ``int_bound`` in magnitude) as ``int_type``."""
    out = floats.filter(lambda v: not _in_bounds(v, m))
    whole = out.filter(lambda v: abs(v) < int_bound and v.is_integer()).map(lambda v: int_type(int(v)))
    return [out, out.map(np.float64), whole]


def _out_of_range_int(m):
    lo, hi = _lo_hi(m)
    s = [
        st.floats(allow_nan=False, allow_infinity=False).filter(lambda v: not v.is_integer()),
        st.sampled_from([math.nan, math.inf, np.float64("nan"), 2.5, np.float64(7.5)]),
        st.sampled_from([10**400, -(10**400), 10**5000, INT_MAX + 1]),
    ]
    if lo is not None:
        below = st.integers(min_value=-(2**900), max_value=math.ceil(lo)).filter(
            lambda v: not _in_bounds(v, m)
        )
        s += [below, below.map(float), below.filter(lambda v: v > -(2**62)).map(np.int64)]
    if hi is not None:
        above = st.integers(min_value=math.floor(hi), max_value=2**900).filter(lambda v: not _in_bounds(v, m))
        s += [above, above.map(float), above.filter(lambda v: v < 2**62).map(np.int64)]
    return st.one_of(*s)


def _invalid_scalar(spec: _Spec, m):
    s = [_wrong_type_scalar(spec)]
    if m.get("choices"):
        s.append(st.text(max_size=8).filter(lambda v: v not in m["choices"]).map(lambda v: (v, ValueError)))
    elif spec.kind is float:
        s.append(_out_of_range_float(m).map(lambda v: (v, ValueError)))
    elif spec.kind is int:
        s.append(_out_of_range_int(m).map(lambda v: (v, ValueError)))
    return st.one_of(*s)


def _invalid(spec: _Spec, m):
    if spec.kind is not tuple:
        return _invalid_scalar(spec, m)
    item_spec = dataclasses.replace(spec.item, optional=False)
    good = _valid(item_spec, m)
    s = [
        st.sampled_from(["0.1,0.2", "(1, 2)", 1.0, 3, {"a": 1}, np.float64(0.1), b"ab"]).map(
            lambda v: (v, TypeError)
        ),
    ]
    if not spec.optional:
        s.append(st.just((None, TypeError)))
    # a bad item among good ones (the item's own exception)
    n = spec.length or max(m.get("min_len") or 1, 1)

    @st.composite
    def bad_item(draw):
        items = draw(st.lists(good, min_size=n, max_size=n))
        value, exc = draw(_invalid_scalar(item_spec, m))
        i = draw(st.integers(0, n - 1))
        items[i] = value
        return tuple(items), exc

    s.append(bad_item())
    # wrong lengths
    if spec.length is not None:
        lengths = st.integers(0, 6).filter(lambda k: k != spec.length)
    else:
        bad_len = [0] if (m.get("min_len") or 0) > 0 else []
        if m.get("max_len") is not None:
            bad_len.append(m["max_len"] + 1)
        lengths = st.sampled_from(bad_len) if bad_len else st.nothing()
    s.append(
        lengths.flatmap(lambda k: st.lists(good, min_size=k, max_size=k)).map(
            lambda v: (tuple(v), ValueError)
        )
    )
    return st.one_of(*s)


def _names_field(msg: str, name: str) -> bool:
    return msg.startswith(f"{name} must be") or msg.startswith(f"{name}[")


# ---- per-field properties -------------------------------------------------------------------------


@pytest.mark.parametrize(("cls", "name"), _cases())
@_hyp(12)
@given(data=st.data())
def test_invalid_value_is_refused_naming_the_field(cls, name, data):
    f, spec = _field(cls, name)
    value, exc = data.draw(_invalid(spec, f.metadata), label="value")
    COUNTS["invalid field values"] += 1
    for target in (cls, NO_CROSS[cls]):
        with pytest.raises((TypeError, ValueError)) as e:
            target(**{name: value})
        assert _names_field(str(e.value), name), str(e.value)
        assert e.type is exc, (value, e.type, str(e.value))


@pytest.mark.parametrize(("cls", "name"), _cases())
@_hyp(8)
@given(data=st.data())
def test_valid_value_is_accepted_normalised_and_round_trips(cls, name, data):
    f, spec = _field(cls, name)
    value = data.draw(_valid(spec, f.metadata), label="value")
    COUNTS["valid field values"] += 1
    per_field = NO_CROSS[cls]
    p = per_field(**{name: value})
    stored = getattr(p, name)
    expected = _normalised(value, spec)
    assert stored == expected and type(stored) is type(expected), (value, stored)
    assert per_field.from_json(p.to_json()) == p
    assert per_field.from_dict(json.loads(p.to_json())) == p
    try:
        q = cls(**{name: value})
    except ValueError as e:  # cross-field (validate): a ValueError, never a TypeError
        COUNTS["valid field values refused by validate()"] += 1
        assert str(e)
        return
    COUNTS["valid field values accepted by the real class"] += 1
    assert cls.from_json(q.to_json()) == q
    assert getattr(q, name) == expected


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
@_hyp(40)
@given(data=st.data())
def test_json_strings_for_numbers_are_refused(cls, data):
    numeric = [f.name for f, s in _class_specs(cls) if s.kind in (float, int, bool)]
    name = data.draw(st.sampled_from(numeric), label="name")
    text = data.draw(
        st.one_of(st.floats().map(repr), st.integers().map(str), st.sampled_from(["true", "1", "NaN", ""])),
        label="text",
    )
    COUNTS["JSON strings for numbers"] += 1
    doc = json.dumps({name: text})
    with pytest.raises(TypeError) as e:
        cls.from_json(doc)
    assert _names_field(str(e.value), name)
    with pytest.raises(TypeError):
        cls.from_dict({name: text})


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
@_hyp(30)
@given(data=st.data())
def test_bad_json_documents_are_refused(cls, data):
    doc = data.draw(
        st.one_of(
            st.sampled_from(["[1, 2]", "1", '"x"', "null", "{", "", '{"a": }', "true", "[]"]),
            st.text(max_size=12).filter(lambda t: not t.strip().startswith("{")),
        ),
        label="doc",
    )
    COUNTS["bad JSON documents"] += 1
    with pytest.raises((TypeError, ValueError)):
        cls.from_json(doc)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
@_hyp(30)
@given(data=st.data())
def test_nan_and_unknown_keys_in_json_are_refused(cls, data):
    floats = [f.name for f, s in _class_specs(cls) if s.kind is float]
    name = data.draw(st.sampled_from(floats), label="name")
    lit = data.draw(st.sampled_from(["NaN", "Infinity", "-Infinity", "1e999"]), label="literal")
    COUNTS["NaN/inf JSON literals"] += 1
    with pytest.raises(ValueError) as e:
        cls.from_json(f'{{"{name}": {lit}}}')
    assert _names_field(str(e.value), name)
    names = {f.name for f in (*cls.flat_fields(), *cls.derived_fields())} | set(cls.__dataclass_fields__)
    key = data.draw(st.text(min_size=1, max_size=8).filter(lambda k: k not in names))
    with pytest.raises(ValueError, match="unknown parameter"):
        cls.from_dict({key: 1.0})


GARBAGE = st.one_of(
    st.text(max_size=12),
    st.sampled_from(
        ["nan", "inf", "-inf", "1e999", "-1e999", "", "()", "(,)", "None", "null", "true", "0x10", "1_0",
         "١٢", "9" * 5000, "1e400", "[1,2", "1,2,3", "  ", "=", "1=2", "-0", "+1", "1e-400"]
    ),
)  # fmt: skip


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
@_hyp(60)
@given(data=st.data())
def test_garbage_overrides_are_refused_naming_the_field(cls, data):
    name = data.draw(st.sampled_from([f.name for f, _ in _class_specs(cls)]), label="name")
    text = data.draw(GARBAGE, label="text")
    COUNTS["--set garbage strings"] += 1
    per_field = NO_CROSS[cls]()
    try:
        p = per_field.with_overrides([f"{name}={text}"])
    except (TypeError, ValueError) as e:
        assert _names_field(str(e), name), str(e)
    else:
        # accepted: the value is normalised and round-trips; the real class accepts it or refuses it
        # in validate() with a ValueError
        assert type(per_field).from_json(p.to_json()) == p
        try:
            cls().with_overrides([f"{name}={text}"])
        except ValueError:
            pass


@_hyp(60)
@given(
    a=st.one_of(
        st.text(max_size=10).filter(lambda s: "=" not in s),
        st.sampled_from(["=1", " = 2", "==", "kk=1", "K1 1"]),
    )
)
def test_malformed_assignments_are_refused(a):
    COUNTS["malformed --set assignments"] += 1
    with pytest.raises(ValueError):
        TableI().with_overrides([a])


@pytest.mark.parametrize("bad", ["k=0.2", None, 3, ("k=0.2", None), (b"k=0.2",)])
def test_assignments_must_be_a_list_of_strings(bad):
    with pytest.raises(TypeError):
        TableI().with_overrides(bad if isinstance(bad, (tuple, str)) or bad is None else [bad])


# ---- run plans ------------------------------------------------------------------------------------

FAST = TableI(dt=0.02, record_dt=0.02, duration=1.0, tail_window=0.5)


@_hyp(40)
@given(
    t_end=st.floats(0.05, 50.0),
    factor=st.floats(1.0 + 1e-6, 1e12),
)
def test_simulate_refuses_record_dt_beyond_t_end(t_end, factor):
    COUNTS["simulate: record_dt > t_end"] += 1
    with pytest.raises(ValueError, match=r"record_dt must be <= t_end"):
        simulate(FAST, t_end=t_end, record_dt=t_end * factor * (1 + 1e-8))


@_hyp(30)
@given(t_end=st.floats(FAST.dt * MAX_STEPS * 1.001, 1e300))
def test_simulate_refuses_plans_above_the_step_cap(t_end):
    COUNTS["simulate: t_end above the step cap"] += 1
    with pytest.raises(ValueError, match=r"^t_end must be <=.*step cap"):
        simulate(FAST, t_end=t_end, record_dt=t_end / 10)


@_hyp(40)
@given(
    which=st.sampled_from(["t_end", "record_dt"]),
    bad=st.one_of(
        st.sampled_from([math.nan, math.inf, -1.0, 0.0, -0.0, 10**5000, np.float64("nan")]),
        st.sampled_from(["1.0", None, True, np.bool_(False), [0.1], np.array([0.1, 0.2]), 1j]),
    ),
)
def test_simulate_refuses_bad_plan_values_naming_them(which, bad):
    assume(not (which == "t_end" and bad is None) and not (which == "record_dt" and bad is None))
    COUNTS["simulate: bad t_end/record_dt values"] += 1
    kw = {"t_end": 0.5, "record_dt": 0.1, which: bad}
    with pytest.raises((TypeError, ValueError), match=rf"^{which} must be"):
        simulate(FAST, **kw)


@_hyp(6)
@given(t_end=st.floats(0.05, 0.3), k=st.integers(1, 8))
def test_simulate_accepts_finite_plans_and_records_the_end(t_end, k):
    record_dt = min(k * FAST.dt, t_end)
    COUNTS["simulate: valid small plans"] += 1
    run = simulate(FAST, t_end=t_end, record_dt=record_dt, record=("ex",))
    assert run.t.size >= 2 and run.t[-1] == pytest.approx(t_end)


@_hyp(60)
@given(
    duration=st.floats(1e-3, 1e4),
    record_steps=st.integers(1, 10**6),
    tail_window=st.floats(1e-3, 1e4),
)
def test_table_i_plans_have_two_tail_samples_or_are_refused(duration, record_steps, tail_window):
    dt = 0.01
    COUNTS["TableI duration/record_dt/tail_window plans"] += 1
    try:
        p = TableI(dt=dt, record_dt=record_steps * dt, duration=duration, tail_window=tail_window)
    except ValueError as e:
        assert any(n in str(e) for n in ("record_dt", "duration")), str(e)
        return
    # what scenarios/paper_ideal.case_metrics takes: samples at multiples of ~record_dt up to duration
    window = min(p.tail_window, 0.5 * p.duration)
    assert p.record_dt <= window * (1 + 1e-9) and p.duration / p.dt <= MAX_STEPS


@_hyp(60)
@given(
    duration=st.floats(1e-3, 1e5),
    control_dt=st.floats(1e-4, 1e3),
    dt_max=st.floats(1e-5, 1.0),
    animation_every=st.one_of(st.none(), st.floats(1e-4, 1e4)),
)
def test_table_ii_plans_produce_samples_or_are_refused(duration, control_dt, dt_max, animation_every):
    COUNTS["TableII duration/control_dt/dt_max plans"] += 1
    kw = dict(duration=duration, control_dt=control_dt, dt_max=dt_max, animation_every=animation_every)
    try:
        p = TableII(**kw)
    except ValueError as e:
        assert any(n in str(e) for n in kw), str(e)
        return
    assert round(p.duration / p.control_dt) >= 2 and p.dt_max <= p.control_dt * (1 + 1e-9)
