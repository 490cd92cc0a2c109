"""Import direction: sweep (the grid runner) and the trajectory helpers sit below the physics; the
stability tools and the scenarios use them, never the other way round."""

import subprocess
import sys

PHYSICS = ("usr_rs.stability", "usr_rs.ideal", "usr_rs.model", "usr_rs.controllers")


LIST = "; import sys; print(' '.join(m for m in sys.modules if m.startswith('usr_rs')))"


def _modules_after(code: str) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + LIST],
        capture_output=True,
        text=True,
        check=True,
    )
    return out.stdout.split()


def test_sweep_backends_metrics_load_no_physics():
    # default_metrics runs in every sweep worker: computing it must not pull stability/ideal in
    code = (
        "import numpy as np, usr_rs.sweep, usr_rs.sweep.backends as b; "
        "t = np.linspace(0, 10, 101); "
        "m = b.default_metrics({'t': t, 'ex': np.exp(-t), 'ey': 0 * t}, None, (5.0,)); "
        "assert m['status'] == 'ok' and abs(m['ub_ex_5s'] - np.exp(-5.0)) < 1e-12"
    )
    mods = _modules_after(code)
    assert not [m for m in mods if m.startswith(PHYSICS)], mods


def test_trajectory_helpers_import_nothing_of_the_package_above():
    mods = _modules_after("import usr_rs.trajectory")
    assert not [m for m in mods if m.startswith(PHYSICS + ("usr_rs.sweep",))], mods
