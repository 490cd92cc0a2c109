"""Parameter validation, JSON round-trip and CLI overrides."""

import dataclasses
import math

import pytest
from usr_rs.params import TableI
from usr_rs.params.wake import WakeParams


def test_epsilon_table_i():
    # eq. (44): ε = -2(N-1)cp/(N m λ2) = -0.343 m for Table I
    assert TableI().epsilon == pytest.approx(-0.3433, abs=5e-4)


def test_json_round_trip():
    p = TableI(k=0.1, vd_max=0.2, derivatives="lpf")
    assert TableI.from_json(p.to_json()) == p


def test_overrides_are_typed():
    p = TableI().with_overrides(["k=0.2", "n_links=8", "vd_max=none", "derivatives=lpf"])
    assert p.k == 0.2 and p.n_links == 8 and p.vd_max is None and p.derivatives == "lpf"


@pytest.mark.parametrize(
    "bad, name",
    [
        (dict(m=-1.0), "m"),
        (dict(n_links=0), "n_links"),
        (dict(n_links=1), "n_links"),
        (dict(cp=math.nan), "cp"),
        (dict(ct=math.inf), "ct"),
        (dict(derivatives="magic"), "derivatives"),
    ],
)
def test_bad_values_name_the_parameter(bad, name):
    with pytest.raises((ValueError, TypeError), match=rf"^{name} must be"):
        TableI(**bad)


def test_unknown_override_lists_valid_keys():
    with pytest.raises(ValueError, match="unknown parameter 'kk'.*valid:.*k_R"):
        TableI().with_overrides(["kk=1"])


# ---- types are checked whatever the caller passes (probe findings) ------------------------------


def test_probe_findings_are_refused_naming_the_parameter():
    import numpy as np
    from usr_rs.ideal import simulate
    from usr_rs.params import TableII

    with pytest.raises(ValueError, match=r"^K1 must be a finite number > 0, got np.int32\(-3\)"):
        simulate(TableI(K1=np.int32(-3), duration=20))
    with pytest.raises(TypeError, match=r"^m must be a finite number > 0, got 'abc'"):
        TableII(m="abc")
    with pytest.raises(TypeError, match=r"^Vx must be a finite number, got None"):
        TableI(Vx=None)
    with pytest.raises(TypeError, match=r"^duration must be a finite number > 0, got '1.0'"):
        TableI.from_json('{"duration": "1.0"}')
    with pytest.raises(TypeError, match=r"^n_links must be an integer"):
        TableI(n_links=True)
    with pytest.raises(ValueError, match=r"^n_links must be an integer in \[2, 1000\], got an int with 401"):
        TableI(n_links=10**400)
    with pytest.raises(ValueError, match=r"^k must be a finite number > 0, got np.float64\(nan\)"):
        TableI(k=np.float64("nan"))
    with pytest.raises(TypeError, match=r"^k must be .* got a numpy array of shape \(2,\)"):
        TableI(k=np.array([0.1, 0.2]))
    with pytest.raises(TypeError, match=r"^k must be .* got list \[0.1\]"):
        TableI(k=[0.1])


def test_values_are_stored_as_plain_python_types():
    import numpy as np

    p = TableI(
        k=np.float64(0.1), m=np.int64(2), n_links=np.int32(8), vd_max=np.float32(0.25),
        derivatives=np.str_("lpf"), k_cases=np.array([0.05, 0.1]), x0=np.array(-2.0),
    )  # fmt: skip
    assert type(p.k) is float and type(p.m) is float and p.m == 2.0
    assert type(p.n_links) is int and p.n_links == 8
    assert type(p.vd_max) is float and p.vd_max == 0.25
    assert type(p.derivatives) is str and p.k_cases == (0.05, 0.1) and type(p.k_cases[0]) is float
    assert type(p.x0) is float
    assert TableI.from_json(p.to_json()) == p
    # integral floats are integers (JSON written by other tools), other floats are not
    assert TableI(n_links=8.0).n_links == 8 and type(TableI(n_links=8.0).n_links) is int
    with pytest.raises(ValueError, match=r"^n_links must be an integer"):
        TableI(n_links=8.5)
    assert TableI().with_overrides(["n_links=8.0"]).n_links == 8


def test_every_bad_field_gets_its_own_line():
    with pytest.raises(TypeError) as e:
        TableI(m="x", cp=None, n_links=0.5)
    lines = str(e.value).splitlines()
    assert [ln.split()[0] for ln in lines] == ["n_links", "m", "cp"]


def test_allowed_range_says_what_the_type_is():
    from usr_rs.params import TableII
    from usr_rs.params.wake import WakeParams
    from usr_rs.scenarios.cylinder import CylinderParams

    def rng(cls, name):
        return {r["name"]: r["range"] for r in cls.describe()}[name]

    assert rng(CylinderParams, "impulsive") == "true or false"
    assert rng(CylinderParams, "snapshot") == "true or false"
    assert rng(WakeParams, "spinup") == "true or false"
    assert rng(TableI, "derivatives") == "a string, one of 'exact', 'lpf'"
    assert rng(TableI, "vd_max") == "None or a finite number > 0"
    assert rng(TableII, "epsilon_pp") == "None or a finite number < 0"
    assert rng(TableI, "k_cases") == "a tuple of 1 to 100 finite numbers > 0"
    assert rng(TableI, "n_links") == "an integer in [2, 1000]"
    assert rng(TableII, "nx") == "an integer in [16, 16384]"
    assert rng(TableI, "m") == "a finite number > 0"


def test_sizes_are_bounded_before_any_computation():
    from usr_rs.params import TableII

    with pytest.raises(ValueError, match=r"^n_links must be an integer in \[2, 1000\]"):
        TableI(n_links=1001)
    with pytest.raises(ValueError, match=r"^n_links must be"):
        TableII(n_links=10**6)
    with pytest.raises(ValueError, match=r"^nx must be an integer in \[16, 16384\]"):
        TableII(nx=32768, ny=16384)
    with pytest.raises(ValueError, match=r"^n_sub must be"):
        TableII(n_sub=10**5)
    with pytest.raises(ValueError, match=r"nx·ny must be <="):
        TableII(nx=16384, ny=16384, ly=2.0)
    with pytest.raises(ValueError, match=r"^k_cases must be a tuple of 1 to 100"):
        TableI(k_cases=())
    with pytest.raises(ValueError, match=r"^k_cases must be a tuple of 1 to 100"):
        TableI(k_cases=(0.1,) * 101)


# ---- run plans ---------------------------------------------------------------------------------


def test_table_i_plans_without_tail_samples_are_refused():
    with pytest.raises(ValueError, match=r"^record_dt must be <= duration = 300 s"):
        TableI(record_dt=400.0)  # the probe: 63 s of computing, then no metrics
    with pytest.raises(ValueError, match=r"^record_dt must be <= the tail window.*tail_window.*duration"):
        TableI(record_dt=150.0)  # one sample in the last 100 s
    with pytest.raises(ValueError, match=r"^record_dt must be <= the tail window"):
        TableI(duration=2.0, record_dt=1.5)  # the window is at most half the run
    with pytest.raises(ValueError, match=r"^duration must be <= 50000 s .*step cap"):
        TableI(duration=1e9)
    assert TableI(record_dt=100.0).record_dt == 100.0
    assert TableI(duration=2.0, dt=0.02, record_dt=0.2).tail_window == 100.0  # clipped to 1 s


def test_simulate_refuses_plans_before_computing():
    import time

    from usr_rs.ideal import simulate

    p = TableI(duration=20.0)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"^record_dt must be <= t_end = 20 s"):
        simulate(p, record_dt=1e9)  # used to plan 2e11 RK4 steps
    with pytest.raises(ValueError, match=r"^t_end must be <= 50000 s"):
        simulate(p, t_end=1e7)
    with pytest.raises(TypeError, match=r"^t_end must be a finite number > 0"):
        simulate(p, t_end="20")
    with pytest.raises(ValueError, match=r"^record_dt must be a finite number > 0"):
        simulate(p, record_dt=float("nan"))
    with pytest.raises(ValueError, match=r"^duration must be the same"):
        simulate([p, p.replace(duration=10.0)])
    assert time.perf_counter() - t0 < 1.0


def test_table_ii_plans_that_produce_nothing_are_refused():
    from usr_rs.params import TableII

    with pytest.raises(ValueError, match=r"^control_dt must be <= duration/2"):
        TableII(duration=0.015)
    with pytest.raises(ValueError, match=r"^dt_max must be <= control_dt"):
        TableII(dt_max=0.02)
    with pytest.raises(ValueError, match=r"^duration must be <= 10000 s .*step cap"):
        TableII(duration=1e5)
    with pytest.raises(ValueError, match=r"^animation_every must be in \[control_dt, duration\]"):
        TableII(animation_every=0.001)
    with pytest.raises(ValueError, match=r"^animation_every must be in \[control_dt, duration\]"):
        TableII(animation_every=200.0)
    with pytest.raises(ValueError, match=r"^Vm, a, Re must give a finite viscosity"):
        TableII(Vm=1e-300, a=1e-30)
    assert TableII(duration=0.02).duration == 0.02  # two control periods: the shortest useful run


def test_wake_plans_that_produce_nothing_are_refused():
    from usr_rs.params.wake import WakeParams

    with pytest.raises(ValueError, match=r"^duration must be >= 3 control periods"):
        WakeParams(duration=0.02)
    with pytest.raises(ValueError, match=r"^fluid_duration must be <= .*step cap"):
        WakeParams(fluid_dt_max=1e-6)
    with pytest.raises(ValueError, match=r"^workers must be"):
        WakeParams(workers=1000)


def test_checkpoint_every_defaults_and_old_json_still_loads():
    from usr_rs.params import TableII, TableIIWeakCurrent
    from usr_rs.params.wake import WakeParams

    assert TableII().checkpoint_every == 5.0
    assert TableII(checkpoint_every=None).checkpoint_every is None
    with pytest.raises(ValueError, match=r"^checkpoint_every must be"):
        TableII(checkpoint_every=0.0)
    for cls in (TableII, TableIIWeakCurrent, WakeParams):
        d = cls().to_dict()
        del d["checkpoint_every"]  # written before the field existed
        assert cls.from_dict(d) == cls()
        assert cls.from_json(cls().to_json()) == cls()
    assert (
        "checkpoint_every" not in WakeParams().hifi().to_dict() or WakeParams().hifi().checkpoint_every == 5.0
    )


def test_overrides_name_the_parameter_on_garbage():
    with pytest.raises(ValueError, match=r"^vd_max must be None or a finite number > 0, got 'abc'"):
        TableI().with_overrides(["vd_max=abc"])
    with pytest.raises(ValueError, match=r"^n_links must be an integer in \[2, 1000\], got '8.5'"):
        TableI().with_overrides(["n_links=8.5"])
    with pytest.raises(ValueError, match=r"^k must be a finite number > 0, got inf"):
        TableI().with_overrides(["k=1e999"])
    with pytest.raises(TypeError, match="list of 'key=value' strings"):
        TableI().with_overrides("k=0.2")


def test_cylinder_grid_and_step_plans_are_refused_before_allocation():
    from usr_rs.scenarios.cylinder import CylinderParams
    from usr_rs.scenarios.viv import VivParams

    for cls in (CylinderParams, VivParams):  # one check, FluidNumerics.check_body_flow
        with pytest.raises(ValueError, match=r"length·d_over_h × width·d_over_h = .*\(16384 per axis"):
            cls(length=1e6)
        with pytest.raises(ValueError, match=r"1e7 steps of at most min\(dt_max, lcfl·d/u\) = 0.0028 s"):
            cls(duration=1e9, window_start=1.0)
    assert CylinderParams().grid == (640, 160)
    assert VivParams().grid == (512, 256)


# ---- parameters from parts (usr_rs.params.parts) --------------------------------------------------


def _composed():
    from usr_rs.params import TableII, TableIIWeakCurrent
    from usr_rs.params.wake import WakeParams
    from usr_rs.scenarios.cylinder import CylinderParams
    from usr_rs.scenarios.viv import VivParams, VivResponseParams

    return (TableI, TableII, TableIIWeakCurrent, WakeParams, CylinderParams, VivParams, VivResponseParams)


def test_fluid_numerics_mirror_vpm_core_params_field_for_field():
    import re
    from pathlib import Path

    from usr_rs.fluid import solver_numerics
    from usr_rs.params.parts import FluidNumerics

    src = (Path(__file__).parents[1] / "crates/vpm_core/src/params.rs").read_text()
    body = re.search(r"pub struct Params \{(.*?)\n\}", src, re.S).group(1)
    rust = re.findall(r"pub (\w+):", body)
    names = [f.name for f in dataclasses.fields(FluidNumerics)]
    # ν is derived by each scenario, the boundary is not a user parameter
    assert names == [n for n in rust if n not in ("nu", "boundary")]
    # the defaults are vpm_core::Params::DEFAULT, which the FluidSolver wrapper fills in
    given = solver_numerics(64, 64)
    for f in dataclasses.fields(FluidNumerics):
        assert getattr(FluidNumerics(), f.name) == given[f.name], f.name


def test_shared_fields_are_declared_once_in_their_part():
    from usr_rs.params.compose import schema

    for cls in _composed():
        sch = schema(cls)
        for name, ff in sch.flat.items():
            pf = dataclasses.fields(sch.parts[ff.part].metadata["part"])
            own = {f.name: f for f in pf}[name]
            # a composed class restates only default, unit or doc of its part's field
            keep = ("gt", "ge", "lt", "le", "choices", "integer", "min_len", "max_len")
            # the wake needs a current toward -x; the mounted cylinder a longer, wider domain
            narrowed = {"WakeParams": ("Vx",), "VivParams": ("length", "width")}
            if name not in narrowed.get(cls.__name__, narrowed.get(cls.__base__.__name__, ())):
                assert {k: ff.field.metadata[k] for k in keep} == {k: own.metadata[k] for k in keep}, (
                    cls,
                    name,
                )
    from usr_rs.params.parts import CurrentParams

    for bad in (dict(Vx=0.1), dict(stream=CurrentParams(Vx=0.1))):  # flat or as a part
        with pytest.raises(ValueError, match=r"^Vx must be a finite number < 0, got 0.1"):
            WakeParams(**bad)


def test_parameters_hold_their_parts_and_read_flat():
    from usr_rs.params import TableII
    from usr_rs.params.hifi import PatchBox
    from usr_rs.params.parts import CurrentParams, FluidNumerics, LinkChain, SwimmerGeometry

    p = TableII(ky=0.3, precision="f32")
    assert not issubclass(TableII, (SwimmerGeometry, FluidNumerics))
    assert isinstance(p.numerics, FluidNumerics) and isinstance(p.chain, LinkChain)
    assert p.numerics.precision == p.precision == "f32" and p.gains.ky == p.ky == 0.3
    assert isinstance(p.stream, CurrentParams) and p.current() == p.stream.current()
    # flat names in the order of the parts, each in exactly one part
    flat = [n for part in p.parts().values() for n in part.to_dict()]
    assert list(p.to_dict()) == flat and len(set(flat)) == len(flat)
    # built from parts, flat names or both; replace likewise
    q = TableII(numerics=FluidNumerics(threshold=1e-8, rho_f=997.0, precision="f32"), ky=0.3)
    assert q == p and p.replace(ky=0.2).gains.ky == 0.2 and p.replace(ky=0.2).numerics is p.numerics
    assert TableII().replace(patch=PatchBox(patch_x0=0.2)).patch_x0 == 0.2
    with pytest.raises(AttributeError, match="TableII has no parameter 'kyy'"):
        _ = p.kyy
    with pytest.raises(TypeError, match=r"unknown parameter\(s\) kyy for TableII"):
        TableII(kyy=1.0)
    with pytest.raises(TypeError, match="numerics must be a FluidNumerics"):
        TableII(numerics=LinkChain())


def test_the_cylinder_scenarios_hold_the_same_cylinder_parts_and_read_flat():
    from usr_rs.params.parts import FluidNumerics
    from usr_rs.scenarios.cylinder import CylinderDomain, CylinderParams, CylinderStream
    from usr_rs.scenarios.viv import VivParams

    v, c = VivParams(u_red=6.0, d_over_h=16), CylinderParams()
    assert not issubclass(VivParams, FluidNumerics) and isinstance(v.numerics, FluidNumerics)
    assert isinstance(v.stream, CylinderStream) and isinstance(c.stream, CylinderStream)
    assert isinstance(v.run, CylinderDomain) and isinstance(c.flow, CylinderDomain)
    assert (v.re, c.re, v.length, c.length, v.dt_max, c.dt_max) == (150.0, 100.0, 16.0, 20.0, 0.0028, 0.0028)
    assert v.grid == (256, 128) and v.nu == v.u * v.d / v.re and v.h == v.d / 16
    # the flat view: --set, JSON and a flat dictionary (a saved params.json) give the same table
    assert VivParams().with_overrides(["u_red=6", "d_over_h=16"]) == v == VivParams.from_json(v.to_json())
    assert VivParams.from_dict(dict(v.to_dict())) == v
    with pytest.raises(ValueError, match="length must be a finite number > 4"):
        VivParams(length=3.5)
    with pytest.raises(ValueError, match="x_cyl must be < length - 2"):
        VivParams(x_cyl=15.0)


def test_the_wake_target_is_derived_from_the_station():
    import json

    p = WakeParams()
    t = p.target
    assert (t.xd, t.yd, t.x0, t.y0, t.eta0_deg) == (
        p.x_station + p.epsilon,
        p.y_cyl,
        p.x_station - p.start_dx,
        p.y_cyl + p.start_dy,
        0.0,
    )
    assert p.hifi().target == t and WakeParams(distance_D=3.0).xd == pytest.approx(t.xd + p.D)
    # files written when the target was stored as None, and files with the derived values, load
    old = {**p.to_dict(), "xd": None, "yd": None, "x0": None, "y0": None}
    assert WakeParams.from_dict(old) == p == WakeParams.from_json(p.to_json())
    assert json.loads(p.to_json())["xd"] == t.xd
    for bad in (["xd=0.5"], ["eta0_deg=10"]):
        with pytest.raises(ValueError, match="must stay None: it is derived"):
            p.with_overrides(bad)
    assert {r["name"]: r["range"] for r in WakeParams.describe()}["x0"] == "derived"


def test_parts_validate_on_their_own_and_in_the_composed_classes():
    from usr_rs.params import TableII
    from usr_rs.params.parts import Domain, LinkChain, ModelCoefficients, check_model_epsilon
    from usr_rs.scenarios.cylinder import CylinderParams

    with pytest.raises(ValueError, match="^grid cells must be square"):
        Domain(nx=100)
    with pytest.raises(ValueError, match="^n_links, cp, m, lambda2 must give a finite"):
        check_model_epsilon(LinkChain(), ModelCoefficients(m=1e-200, lambda2=1e-200))
    with pytest.raises(ValueError, match="^n_links, cp, m, lambda2 must give a finite"):
        TableI(m=1e-200, lambda2=1e-200)
    with pytest.raises(ValueError, match="^grid cells must be square"):
        TableII(ny=100)
    with pytest.raises(ValueError, match=r"^taper_cells must be <= min\(nx, ny\)/4 = 64"):
        TableII(taper_cells=65)
    assert TableII(taper_cells=64).taper_cells == 64
    with pytest.raises(ValueError, match=r"^taper_cells must be <= min\(nx, ny\)/4 = 40"):
        CylinderParams(taper_cells=41)


def test_override_restates_only_what_changes():
    from usr_rs.params.base import override
    from usr_rs.params.parts import FluidNumerics

    f = override(FluidNumerics, "dt_max", 0.5, doc="other")
    assert f.default == 0.5 and f.metadata["doc"] == "other" and f.metadata["unit"] == "s"
    assert f.metadata["gt"] == 0.0
    with pytest.raises(TypeError, match="unknown metadata"):
        override(FluidNumerics, "dt_max", 0.5, docs="typo")


def test_renamed_hifi_gains_are_accepted_under_their_former_names_with_a_warning():
    """TableII's K_theta and lpf_omega are K1 and filter_omega (the names TableI uses for the same
    gains); saved params.json files, checkpoints and --set strings with the former names still load."""
    from usr_rs.params import TableII

    with pytest.warns(DeprecationWarning, match="'K_theta' was renamed 'K1'"):
        p = TableII.from_dict({"K_theta": 7.0, "lpf_omega": 12.0})
    assert (p.K1, p.filter_omega) == (7.0, 12.0)
    with pytest.warns(DeprecationWarning, match="lpf_omega"):
        assert TableII().with_overrides(["lpf_omega=9"]).filter_omega == 9.0
    with pytest.warns(DeprecationWarning):
        assert TableII().replace(K_theta=3.0).K1 == 3.0
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match="not both"):
        TableII.from_dict({"K_theta": 7.0, "K1": 7.0})
    assert "K_theta" not in TableII().to_dict() and "K1" in TableII().to_dict()
    # the public list --set reads: every renamed name maps onto a current parameter
    renamed = TableII.renamed_fields()
    assert set(renamed) == {"K_theta", "lpf_omega"} and set(renamed.values()) <= set(TableII().to_dict())
    from usr_rs.cli import check_sets

    with pytest.raises(ValueError, match="given twice"):
        check_sets(TableII, ["K_theta=1", "K1=2"])
