"""``python/usr_rs/_core.pyi`` restates every binding of the extension ``usr_rs._core``: checked here
against the extension at runtime (names, parameter names and kinds, literal defaults) so the two
cannot drift; and the coupled solver's current is the controller's current."""

import ast
import dataclasses
import inspect
import math
from pathlib import Path

import numpy as np
import pytest
import usr_rs
from usr_rs import _core
from usr_rs.current import SinusoidalCurrent
from usr_rs.params.hifi import TableII

STUB = Path(usr_rs.__file__).with_name("_core.pyi")


def _is_typed_dict(node: ast.ClassDef, known: dict[str, list[str]] | None = None) -> bool:
    """A ``TypedDict``, or a class of the stub derived from one (``known``: those found so far)."""
    return any(isinstance(b, ast.Name) and (b.id == "TypedDict" or b.id in (known or {})) for b in node.bases)


def _typed_dicts(tree: ast.Module) -> dict[str, list[str]]:
    """Keys of each ``TypedDict`` of the stub (the keyword sets shared by several signatures), its
    bases' keys first."""
    out: dict[str, list[str]] = {}
    for n in tree.body:
        if isinstance(n, ast.ClassDef) and _is_typed_dict(n, out):
            inherited = [k for b in n.bases if isinstance(b, ast.Name) for k in out.get(b.id, [])]
            out[n.name] = inherited + [a.target.id for a in n.body if isinstance(a, ast.AnnAssign)]
    return out


def _expand(fn: ast.FunctionDef, typed: dict[str, list[str]]) -> ast.FunctionDef:
    """``**kw: Unpack[T]`` as the keyword-only parameters of ``T``, each with a default."""
    kw = fn.args.kwarg
    if kw is None or not (
        isinstance(kw.annotation, ast.Subscript) and ast.unparse(kw.annotation.value) == "Unpack"
    ):
        return fn
    keys = typed[ast.unparse(kw.annotation.slice)]
    fn.args.kwonlyargs += [ast.arg(arg=k) for k in keys]
    fn.args.kw_defaults += [ast.Constant(value=...) for _ in keys]
    fn.args.kwarg = None
    return fn


def _inherited(node: ast.ClassDef, classes: dict[str, ast.ClassDef]) -> list[ast.stmt]:
    """The members of ``node``'s stub bases, theirs included."""
    return [
        m
        for b in node.bases
        if isinstance(b, ast.Name) and b.id in classes
        for m in classes[b.id].body + _inherited(classes[b.id], classes)
    ]


def _stub() -> dict[str, ast.AST]:
    """The stub's public names; a class's methods include those of its private stub bases and
    theirs (the surface both fluid solvers share), a ``**kw: Unpack[T]`` is expanded to ``T``'s keywords."""
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    typed = _typed_dicts(tree)
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    out: dict[str, ast.AST] = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and (node.name.startswith("_") or node.name in typed):
            continue
        if isinstance(node, ast.ClassDef):
            inherited = _inherited(node, classes)
            node.body = [
                _expand(m, typed) if isinstance(m, ast.FunctionDef) else m for m in node.body + inherited
            ]
            out[node.name] = node
        elif isinstance(node, ast.FunctionDef):
            out[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = node
    return out


def _public(names) -> set[str]:
    return {n for n in names if not n.startswith("_")}


def _runtime_members(cls: type) -> set[str]:
    return _public(vars(cls))


def _stub_members(cls: ast.ClassDef) -> set[str]:
    return _public(n.name for n in cls.body if isinstance(n, ast.FunctionDef))


_KIND = {
    "posonly": inspect.Parameter.POSITIONAL_ONLY,
    "args": inspect.Parameter.POSITIONAL_OR_KEYWORD,
    "kwonly": inspect.Parameter.KEYWORD_ONLY,
}


def _stub_params(fn: ast.FunctionDef, *, method: bool) -> list[tuple[str, object, object]]:
    """(name, kind, default) of each parameter; default ``inspect.Parameter.empty`` when none and
    ``...`` when the stub leaves it open."""
    a = fn.args
    pos = [*a.posonlyargs, *a.args]
    pos_defaults = [inspect.Parameter.empty] * (len(pos) - len(a.defaults)) + list(a.defaults)
    out = []
    for i, (arg, d) in enumerate(zip(pos, pos_defaults, strict=True)):
        kind = _KIND["posonly"] if i < len(a.posonlyargs) else _KIND["args"]
        out.append((arg.arg, kind, d))
    for arg, d in zip(a.kwonlyargs, a.kw_defaults, strict=True):
        out.append((arg.arg, _KIND["kwonly"], inspect.Parameter.empty if d is None else d))
    if method:
        assert out and out[0][0] == "self", f"{fn.name}: first parameter must be self"
        out = out[1:]
    return out


def _literal(node):
    if node is inspect.Parameter.empty:
        return node
    try:
        return ast.literal_eval(node)
    except ValueError:
        return ...


def _runtime_params(sig: str) -> list[tuple[str, object, object]]:
    """Parse pyo3's ``__text_signature__`` (``$self``/``$type`` dropped)."""
    sig = sig.replace("$self, ", "").replace("$self", "").replace("$type, ", "")
    fn = ast.parse(f"def f{sig}: ...").body[0]
    return _stub_params(fn, method=False)


def _compare(where: str, stub: list, runtime: list) -> None:
    assert [(n, k) for n, k, _ in stub] == [(n, k) for n, k, _ in runtime], (
        f"{where}: parameters differ\n stub    {[(n, str(k)) for n, k, _ in stub]}\n"
        f" runtime {[(n, str(k)) for n, k, _ in runtime]}"
    )
    for (name, _, ds), (_, _, dr) in zip(stub, runtime, strict=True):
        vs, vr = _literal(ds), _literal(dr)
        assert (vs is inspect.Parameter.empty) == (vr is inspect.Parameter.empty), (
            f"{where}({name}): a default in one of stub and extension only"
        )
        if vs is ... or vr is ...:
            continue  # pyo3 prints '...' for a default it cannot show
        if isinstance(vr, float) or isinstance(vs, float):
            assert vs == vr or (vs != vs and vr != vr), f"{where}({name}): default {vs!r} vs {vr!r}"
        else:
            assert vs == vr, f"{where}({name}): default {vs!r} vs {vr!r}"


def test_every_name_of_the_extension_is_in_the_stub_and_vice_versa():
    stub = _stub()
    runtime = _public(dir(_core)) | {"__version__"}
    assert set(stub) == runtime, (
        f"only in the extension: {sorted(runtime - set(stub))}, "
        f"only in the stub: {sorted(set(stub) - runtime)}"
    )
    for name, node in stub.items():
        obj = getattr(_core, name)
        if isinstance(node, ast.ClassDef):
            assert isinstance(obj, type), name
            rt, st = _runtime_members(obj), _stub_members(node)
            assert rt == st, f"{name}: only in the extension {sorted(rt - st)}, in the stub {sorted(st - rt)}"
        elif isinstance(node, ast.FunctionDef):
            assert callable(obj) and not isinstance(obj, type), name


def test_properties_and_methods_are_declared_as_what_they_are():
    for name, node in _stub().items():
        if not isinstance(node, ast.ClassDef):
            continue
        cls = getattr(_core, name)
        for fn in (n for n in node.body if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")):
            is_prop = any(isinstance(d, ast.Name) and d.id == "property" for d in fn.decorator_list)
            if fn.name not in vars(cls):
                continue  # a name in one side only is the first test's failure
            rt_prop = inspect.isdatadescriptor(vars(cls)[fn.name])
            where = "stub" if is_prop else "extension"
            assert is_prop == rt_prop, f"{name}.{fn.name}: a property in the {where} only"


def test_parameter_names_kinds_and_defaults_match():
    checked = 0
    for name, node in _stub().items():
        obj = getattr(_core, name)
        if isinstance(node, ast.FunctionDef):
            _compare(name, _stub_params(node, method=False), _runtime_params(obj.__text_signature__))
            checked += 1
        elif isinstance(node, ast.ClassDef):
            for fn in (n for n in node.body if isinstance(n, ast.FunctionDef)):
                if fn.name == "__init__":
                    sig = obj.__text_signature__  # pyo3 puts the #[new] signature on the class
                elif fn.name.startswith("_") or fn.name not in vars(obj):
                    continue  # a name in one side only is the first test's failure
                elif inspect.isdatadescriptor(vars(obj)[fn.name]):
                    continue
                else:
                    sig = vars(obj)[fn.name].__text_signature__
                assert sig is not None, f"{name}.{fn.name} has no __text_signature__"
                _compare(f"{name}.{fn.name}", _stub_params(fn, method=True), _runtime_params(sig))
                checked += 1
    assert checked > 50


def test_the_numerics_defaults_and_ranges_are_read_from_the_crates():
    """The pyo3 constructors, the typed wrappers and the parameter parts take every fluid numerics
    default and range from ``_core.defaults()`` / ``_core.limits()`` (vpm_core owns them); CoupledSim
    takes a FluidSolver and restates none of them."""
    from usr_rs.fluid import FluidSolver, solver_numerics
    from usr_rs.params.parts import FluidNumerics

    d, lim = _core.defaults(), _core.limits()
    assert solver_numerics(64, 32) == d
    assert FluidNumerics().solver_numerics() == d
    typed = _typed_dicts(ast.parse(STUB.read_text(encoding="utf-8")))
    assert typed["Numerics"] == list(d)
    wrapper = inspect.signature(FluidSolver.__init__).parameters
    assert not set(d) & set(wrapper) and wrapper["numerics"].kind is inspect.Parameter.VAR_KEYWORD
    spec = {f.name: f.metadata for f in dataclasses.fields(FluidNumerics)}
    for name in ("lcfl", "threshold", "eps_factor", "surface_offset"):
        lo = [spec[name][k] for k in ("ge", "gt") if spec[name].get(k) is not None]
        hi = [spec[name][k] for k in ("le", "lt") if spec[name].get(k) is not None]
        assert (lo[0], hi[0]) == lim[name], name
    # the extension shows its numerics defaults as '...': they are expressions of Params::DEFAULT
    sig = {n: d_ for n, _, d_ in _runtime_params(_core.FluidSolver.__text_signature__)}
    assert all(_literal(sig[k]) is ... for k in d)
    assert not set(d) & {n for n, _, _ in _runtime_params(_core.CoupledSim.__text_signature__)}


def test_the_fluid_free_stream_is_the_controllers_current():
    """build_sim gives the fluid the current the controller models: U∞(t) = (Vx, Vy(t)) of
    SinusoidalCurrent(Vx, vy_amp, vy_freq) for the TableII defaults, to the bit (both sides compute
    -A·sin(ωt) with the platform's sin)."""
    from usr_rs.hifi.run import build_sim

    # the TableII current; a coarse grid (one level), only the current is looked at
    p = TableII(nx=64, ny=32, patch_ratio=0)
    sim = build_sim(p)
    cur = SinusoidalCurrent(p.Vx, p.vy_amp, p.vy_freq)
    quarter = math.pi / p.vy_freq / 2
    for t in (0.0, 0.37, 1.0, 2.5, quarter, 15.7, 62.8, 100.0):
        ux, uy = sim.free_stream(t)
        assert ux == cur.Vx == p.Vx, t
        assert uy == float(cur.vy(t)[0]), t
    assert sim.free_stream(quarter)[1] == pytest.approx(-p.vy_amp, rel=1e-15)


def test_every_rust_class_has_its_typed_python_wrapper():
    """FluidSolver, PatchedSolver and SnakeMBS wrap the core by composition (they add Python-side
    conveniences: callable free streams, coordinates, named tuples, the patch in metres); CoupledSim
    by subclassing, so the stub is its
    only statement of the core's API. build_sim returns the wrapper."""
    import inspect

    from usr_rs.coupled import CoupledSim
    from usr_rs.fluid import FluidSolver
    from usr_rs.hifi.run import build_sim
    from usr_rs.mbs import SnakeMBS

    core_classes = {n for n, v in vars(_core).items() if inspect.isclass(v) and not issubclass(v, Exception)}
    assert core_classes == {
        "FluidSolver",
        "PatchedSolver",
        "SnakeMBS",
        "CoupledSim",
        "SpringMount",
        "SpringSim",
    }
    assert issubclass(CoupledSim, _core.CoupledSim)
    from usr_rs.spring import SpringMount, SpringSim

    assert issubclass(SpringMount, _core.SpringMount) and issubclass(SpringSim, _core.SpringSim)
    sim = build_sim(TableII(nx=64, ny=32, patch_ratio=0))
    assert type(sim) is CoupledSim and repr(sim).startswith("CoupledSim(64x32")
    assert isinstance(FluidSolver(64, 32, 2.0, 1.0, 1e-3)._core, _core.FluidSolver)
    assert isinstance(SnakeMBS(3, 0.03, 0.006, 0.01, 1000.0)._core, _core.SnakeMBS)
    from usr_rs.patched import PatchedSolver

    ps = PatchedSolver(64, 32, 2.0, 1.0, 1e-3, patch=(0.5, 1.5, 0.25, 0.75), ratio=2)
    assert isinstance(ps._core, _core.PatchedSolver)


def test_coupled_sim_takes_its_parts_and_they_are_moved_in():
    """CoupledSim(fluid, snake, ...) is fsi::CoupledSim::new: the fluid's bodies come first, the links
    follow; the parts are owned by the CoupledSim afterwards and say so when used."""
    fluid = _core.FluidSolver(64, 32, 1.0, 0.5, 1e-4)
    k = fluid.add_circle(0.8, 0.25, 0.03)
    snake = _core.SnakeMBS(3, 0.03125, 0.00625, 0.01, 1000.0)
    snake.set_state((0.4, 0.25), np.zeros(3), (0.0, 0.0), np.zeros(3))
    sim = _core.CoupledSim(fluid, snake, vx=0.05, n_sub=2)
    assert k == 0 and sim.body_force(0).shape == (3,) and sim.link_poses().shape == (3, 3)
    for used in (lambda: fluid.t, lambda: fluid.step(), lambda: snake.n_links, lambda: snake.link_poses()):
        with pytest.raises(ValueError, match="was given to a CoupledSim"):
            used()
    with pytest.raises(ValueError, match="was given to a CoupledSim"):
        _core.CoupledSim(fluid, _core.SnakeMBS(3, 0.03125, 0.00625, 0.01, 1000.0))
