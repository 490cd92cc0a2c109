"""Region-of-attraction sampling: classification (with a fake simulator obeying the IdealRun contract)
and a short real run of the batched ideal-case simulator."""

import json
from types import SimpleNamespace

import numpy as np
import pytest
import usr_rs.ideal
from usr_rs.cli import main
from usr_rs.params import TableI
from usr_rs.stability import roa


def fake_simulate(p, *, initial_states, t_end, record_dt, check_start, record):
    B = initial_states["px"].shape[0]
    t = np.arange(0.0, t_end + 1e-9, record_dt)
    decay = np.exp(-t / 2.0)
    ex = initial_states["px"][:, None] * decay
    ey = initial_states["py"][:, None] * decay
    # case i: status by i % 4 -> ok, Vd singular (1), Ψ → 2 (4), g2' singular (3)
    status = np.array([(0, 1, 4, 3)[i % 4] for i in range(B)], dtype=np.int8)
    psi = np.abs(initial_states["eta"])[:, None] * np.ones_like(t) / np.pi * 2.2
    arrays = {
        "ex": ex,
        "ey": ey,
        "Psi": psi,
        "y1": 0.1 * np.ones((B, t.size)),
        "y2": 0.0 * ex,
        "y3": 0.0 * ex,
    }
    reason = [{0: "ok", 1: "Vd", 3: "g2'", 4: "Psi"}[int(s)] for s in status]
    return SimpleNamespace(t=t, status=status, reason=reason, fail_time=np.full(B, np.nan), arrays=arrays)


def test_classification_with_fake_simulator(monkeypatch, tmp_path):
    monkeypatch.setattr(usr_rs.ideal, "simulate", fake_simulate)
    st = roa.sample(TableI(), n=12, duration=30.0, tail=5.0, radius=0.5, backend="serial", chunks=3, seed=1)
    exp = np.array([("converged", "singular", "left", "singular")[i % 4] for i in range(12)])
    assert list(st.outcome) == list(exp)
    assert st.counts() == {"converged": 3, "left": 3, "singular": 6}
    # (33) from t = 0 values: Ψ(0) = 2.2|η|/π; Σy² = 0.01 < 2KR(2 − Ψ0) unless Ψ0 near 2
    assert np.array_equal(st.cond33a, st.psi0 < 2)
    assert np.array_equal(st.cond33b, 0.01 < 2 * (2 - st.psi0))
    out = st.save(tmp_path)
    assert (out / "roa.png").stat().st_size > 1000 and (out / "summary.json").exists()
    assert st.summary()["n"] == 12


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(n=0), "n must"),
        (dict(duration=-1.0), "duration"),
        (dict(tail=1000.0), "tail"),
        (dict(px=(1.0, 0.0)), "px"),
        (dict(chunks=0), "chunks"),
        (dict(backend="mpi"), "backend"),
    ],
)
def test_bad_inputs(kw, match, monkeypatch):
    monkeypatch.setattr(usr_rs.ideal, "simulate", fake_simulate)
    args = dict(n=4, duration=10.0, tail=5.0, backend="serial")
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        roa.sample(TableI(), **args)


def test_real_simulator_short():
    pytest.importorskip("usr_rs.ideal")
    st = roa.sample(
        TableI(), n=4, duration=10.0, tail=2.0, radius=5.0, backend="serial", chunks=1, px=(-3.0, -2.0)
    )
    assert st.outcome.shape == (4,) and set(st.outcome) <= set(roa.OUTCOMES)
    assert np.all(np.isfinite(st.psi0)) and np.all(st.psi0 <= 2)
    assert st.ex.shape == (4, st.t.size)


def test_cli_roa(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(usr_rs.ideal, "simulate", fake_simulate)
    args = [
        "roa",
        "--n",
        "8",
        "--duration",
        "20",
        "--backend",
        "serial",
        "--chunks",
        "2",
        "--out",
        str(tmp_path),
    ]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n"] == 8 and out["chunks"] == 2 and sum(out["counts"].values()) == 8
    assert (tmp_path / "roa.png").exists()
    assert main(["roa", "--n", "0", "--out", str(tmp_path)]) == 2
