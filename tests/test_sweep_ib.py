"""IB ensembles on the sweep engine (issue 9 section 5; docs/sweeps.md 7): `solver = "ibcheck"`
with an [ibcheck] table. Serially, through a process pool and through a dask LocalCluster the
table and the stored results' arrays are the same (bit for bit); the table's t* and m* agree with
a formula written here (thesis eq. 3.2) on the stored arrays; a killed IB sweep resumes with
only the missing points; bad input fails with one line (CLI, exit 2) or a ValueError (API).

Sizes: n = 20, N = 40, box 4, t_end = 0.002 (about 650 explicit steps), about 1 s per point."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import ibcheck
from ibcheck.solver import from_ib_result
from modes import sweep
from modes.cli import main
from modes.scene import Scene
from modes.solvers import SolverResult

ROOT = Path(__file__).resolve().parents[1]

SCENE = """
name = "ib sweep test"
M = 16
t_end = 0.002
noise = true

[params]
lam = 1.0
theta = 1.8e-3

[shape]
kind = "ellipse"
axis_ratio = 0.8

[flow]
kind = "reversal"
chi = 287.0
t0 = 0.001
"""

IB = (
    'solver = "ibcheck"\n'
    + SCENE
    + """
[ibcheck]
n = 20
N = 40
box = 4.0
save_every = 4

[sweep]
seeds = [1, 2]
"""
)


def _spec(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _timeless(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=["wall_time_s", "point_wall_s"]).reset_index(drop=True)


def _bits(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    if np.iscomplexobj(a):
        a = a.view(np.float64)
    return a.view(np.int64)


def _same_stored(out1: Path, out2: Path, keys: list[str]) -> None:
    """The stored result of each point (KEY.npz, KEY.json): every array bit-identical, and the
    metadata identical but for the wall times."""
    for k in keys:
        with (
            np.load(out1 / "results" / f"{k}.npz") as a,
            np.load(out2 / "results" / f"{k}.npz") as b,
        ):
            assert sorted(a.files) == sorted(b.files)
            for name in a.files:
                np.testing.assert_array_equal(_bits(a[name]), _bits(b[name]), err_msg=name)
        ma, mb = (json.loads((o / "results" / f"{k}.json").read_text()) for o in (out1, out2))
        for m in (ma, mb):
            m.pop("wall_time_s")
            m["extras"].pop("wall_time")
        assert ma == mb


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    d = tmp_path_factory.mktemp("ib_serial")
    out = d / "out"
    df = sweep.run_sweep(_spec(d, IB), out=out, progress=False)
    return df, out


# --------------------------------------------------------------------------------------------
# spec
# --------------------------------------------------------------------------------------------
def test_ib_points_carry_the_ib_settings_and_the_point_seed():
    d = tomllib.loads(IB)
    spec = sweep.SweepSpec.from_dict(d)
    assert spec.solver == "ibcheck" and spec.save_results is True  # IB results kept by default
    pts = spec.points()
    assert [p.run["seed"] for p in pts] == [1, 2] and {p.solver for p in pts} == {"ibcheck"}
    r = pts[0].run
    assert r["solver"] == "ib" and (r["n"], r["N"], r["box"], r["save_every"]) == (
        20,
        40,
        4.0,
        4,
    )
    assert r["scheme"] == "midpoint" and r["dt"] is None  # IBSettings' defaults filled in
    assert "checkpoint_path" not in r and "method" not in r
    # the same scene as a modes sweep never has the same key
    modes_keys = {
        p.key
        for p in sweep.SweepSpec.from_dict(
            tomllib.loads(SCENE + "[sweep]\nseeds = [1, 2]\n")
        ).points()
    }
    assert not modes_keys & {p.key for p in pts}
    # an axis of an IB setting
    grid = dict(d, sweep={"ibcheck.n": [20, 24], "chi": [100.0]})
    g = sweep.SweepSpec.from_dict(grid).points()
    assert [p.run["n"] for p in g] == [20, 24] and g[0].scene["flow"]["chi"] == 100.0
    assert spec.label() == "ibcheck.simulate (midpoint, n = 20, N = 40, box = 4, default dt)"


# --------------------------------------------------------------------------------------------
# the same table and the same stored arrays whatever runs the points
# --------------------------------------------------------------------------------------------
def test_serial_ib_table(serial):
    df, out = serial
    assert list(df["solver"]) == ["ibcheck", "ibcheck"] and list(df["seed"]) == [1, 2]
    assert (df["status"] == "OK").all() and df["error"].isna().all()
    assert list(df["method"]) == ["midpoint", "midpoint"]
    assert list(df["t_reversal"]) == [0.001, 0.001]
    # the seeds matter, so equality across executors says something
    assert df["m_star_at_t_star"].iloc[0] != df["m_star_at_t_star"].iloc[1]
    for _, row in df.iterrows():
        ib = SolverResult.load(out / row["result_file"])
        assert ib.solver == "ib" and ib.seed == row["seed"] and ib.settings["n"] == 20
        # t*, m* and min sigma from the stored arrays, written here (thesis section 3.2.1,
        # eq. 3.2: m* = sum m |p_m|^2 / sum |p_m|^2 over m <= N0, N0 the largest m with
        # |p_m| > 1e-5), not by modes.diagnostics
        after = np.nonzero(ib.t >= 0.001)[0]
        j = after[np.argmin(np.abs(ib.p[after, 0]))]
        a = np.abs(ib.p[j])
        m = np.arange(2, a.size + 2)
        n0 = m[a > 1e-5].max()
        keep = m <= n0
        m_star = np.sum(m[keep] * a[keep] ** 2) / np.sum(a[keep] ** 2)
        assert row["t_star"] == ib.t[j]
        assert row["m_star_at_t_star"] == pytest.approx(m_star, rel=1e-12)
        assert row["min_sigma"] == np.min(ib.sigma)
        assert row["dt_used"] == ib.dt
        assert 4 < m_star < 8, m_star  # the dominant mode of this tiny grid, not a trivial 2
    # the point's run is exactly ibcheck.simulate of its scene, settings and seed
    sc = Scene.from_dict(tomllib.loads(SCENE))
    direct = from_ib_result(ibcheck.simulate(sc, n=20, N=40, box=4.0, save_every=4, seed=2))
    stored = SolverResult.load(out / df["result_file"].iloc[1])
    for k in ("t", "x", "y", "p", "sigma", "chi", "delta"):
        np.testing.assert_array_equal(_bits(getattr(direct, k)), _bits(getattr(stored, k)))


def test_dask_local_cluster_gives_the_serial_ib_table(serial, tmp_path):
    distributed = pytest.importorskip("distributed")
    df0, out0 = serial
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
            silence_logs=40,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):  # fmt: skip
        out = tmp_path / "out"
        df = sweep.run_sweep(_spec(tmp_path, IB), out=out, scheduler=cluster.scheduler_address,
                             progress=False)  # fmt: skip
        workers_used = len(client.scheduler_info()["workers"])
    assert workers_used == 2
    pd.testing.assert_frame_equal(_timeless(df), _timeless(df0), check_exact=True)
    _same_stored(out0, out, list(df0["key"]))


def test_process_pool_gives_the_serial_ib_table(serial, tmp_path):
    df0, out0 = serial
    out = tmp_path / "out"
    df = sweep.run_sweep(_spec(tmp_path, IB), out=out, workers=2, progress=False)
    pd.testing.assert_frame_equal(_timeless(df), _timeless(df0), check_exact=True)
    _same_stored(out0, out, list(df0["key"]))


# --------------------------------------------------------------------------------------------
# resume after a real kill
# --------------------------------------------------------------------------------------------
FOUR = IB.replace("seeds = [1, 2]", "seeds = [1, 2, 3, 4]")


def _complete_lines(path: Path) -> int:
    n = 0
    for line in path.read_text().splitlines():
        try:
            json.loads(line)
            n += 1
        except json.JSONDecodeError:
            pass
    return n


def test_killed_ib_sweep_resumes_with_only_the_missing_points(tmp_path, monkeypatch):
    spec = _spec(tmp_path, FOUR)
    out = tmp_path / "out"
    jsonl = out / "points.jsonl"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "modes", "sweep", str(spec), "--out", str(out), "--no-progress",
         "--plot", "none"],
        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < 60:
            if jsonl.exists() and _complete_lines(jsonl) >= 1:
                break
            if proc.poll() is not None:
                break
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the sweep finished before it could be killed"
    k = _complete_lines(jsonl)
    assert 1 <= k < 4

    calls = []
    real = sweep._run_point

    def counting(point, keep=False):
        calls.append(point)
        return real(point, keep)

    monkeypatch.setattr(sweep, "_run_point", counting)
    df = sweep.run_sweep(spec, out=out, progress=False)
    assert len(calls) == 4 - k and {p.solver for p in calls} == {"ibcheck"}
    assert df.attrs["computed"] == 4 - k and df.attrs["reused"] == k
    assert len(df) == 4 and (df["status"] == "OK").all() and list(df["seed"]) == [1, 2, 3, 4]
    assert all((out / f).exists() for f in df["result_file"])
    calls.clear()
    again = sweep.run_sweep(spec, out=out, progress=False)
    assert calls == [] and again.attrs["reused"] == 4
    pd.testing.assert_frame_equal(_timeless(again), _timeless(df), check_exact=True)


def test_ctrl_c_leaves_the_running_ib_point_unrecorded(tmp_path, monkeypatch):
    """Ctrl-C inside the IB stepping loop of the second point (a KeyboardInterrupt raised by
    its 50th step, caught by ibcheck's loop, which writes its checkpoint and returns status 2):
    the sweep stops with KeyboardInterrupt, points.jsonl keeps only the first point, nothing is
    left in the current folder, and the rerun computes the second point."""
    import ibcheck.solve

    out = tmp_path / "out"
    spec = _spec(tmp_path, IB)
    sweep.run_sweep(spec, out=out, max_points=1, progress=False)
    real = ibcheck.solve.make_scheme

    def interrupted_scheme(*args, **kw):
        scheme = real(*args, **kw)
        step, calls = scheme.step, [0]

        def step_then_ctrl_c(*a, **k):
            calls[0] += 1
            if calls[0] == 50:
                raise KeyboardInterrupt
            return step(*a, **k)

        scheme.step = step_then_ctrl_c
        return scheme

    monkeypatch.setattr(ibcheck.solve, "make_scheme", interrupted_scheme)
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    with pytest.raises(KeyboardInterrupt, match="interrupted at step 49"):
        sweep.run_sweep(spec, out=out, progress=False)
    assert _complete_lines(out / "points.jsonl") == 1
    assert not list(work.iterdir())
    monkeypatch.setattr(ibcheck.solve, "make_scheme", real)
    df = sweep.run_sweep(spec, out=out, progress=False)
    assert df.attrs["computed"] == 1 and (df["status"] == "OK").all()


def test_the_plugin_table_and_the_one_way_arrow():
    """Every solver name a sweep accepts resolves to a registered Solver (an alias to the
    solver it names); a modes sweep does not import ibcheck at all (a solver is loaded only
    when a spec asks for it)."""
    from modes.solvers import Solver, registry

    for name in sweep.solver_names():
        solver = sweep.get_solver(name)
        assert isinstance(solver, Solver) and solver.name == registry.canonical(name)
    code = (
        "import sys; from modes import sweep; "
        "sweep.run_sweep({'M': 8, 't_end': 0.01, 'sweep': {'chi': [1.0]}}, progress=False); "
        "assert not [m for m in sys.modules if m.split('.')[0] == 'ibcheck'], 'ibcheck loaded'"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "text, match",
    [
        (IB.replace("n = 20", "nn = 20"), r"unknown ib settings ['nn']; known: ['n', 'N', "),
        (IB.replace('solver = "ibcheck"', 'solver = "ibchek"'),
         "unknown solver 'ibchek'; choose from ['modes', "),  # then every registered name
        (IB.replace('solver = "ibcheck"', ""), "an [ibcheck] table needs solver = 'ibcheck'"),
        (IB.replace("n = 20", "n = 3"), "n (grid points per side) must be >= 8, got 3"),
        (IB + '[run]\nmethod = "heun"\n', "[run] keys ['method'] are settings of solver 'modes'"),
        (IB.replace("seeds = [1, 2]", "dt = [1e-6]"), "sweep key 'dt' is a setting of solver"),
        (IB.replace("seeds = [1, 2]", '"ibcheck.nn" = [16]'), "[ibcheck] has no setting 'nn'"),
        (IB.replace("seeds = [1, 2]", '"flow.chii" = [1.0]'), "no parameter 'chii'"),
    ],
)  # fmt: skip
def test_bad_ib_specs_fail_fast(tmp_path, capsys, text, match):
    with pytest.raises(ValueError, match=re.escape(match)):
        sweep.SweepSpec.from_toml(_spec(tmp_path, text))
    assert main(["sweep", str(_spec(tmp_path, text)), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("modes: error: ") and match in err
    assert "Traceback" not in err and not (tmp_path / "o" / "points.jsonl").exists()


def test_a_bad_ib_value_on_an_axis_fails_only_its_point(tmp_path):
    text = IB.replace("seeds = [1, 2]", '"ibcheck.box" = [4.0, 3.0]')
    df = sweep.run_sweep(_spec(tmp_path, text), progress=False)
    assert df["status"].iloc[0] == "OK" and pd.isna(df["status"].iloc[1])
    assert pd.isna(df["error"].iloc[0])
    assert df["error"].iloc[1].startswith("ValueError: box = 3.0 must exceed the vesicle extent")


def test_the_docs_ib_sweep_example_is_valid():
    """The SWEEP.toml of docs/sweeps.md section 7 parses, every key of it is valid (the spec
    fails fast otherwise) and it has the points the text says."""
    text = (ROOT / "docs" / "sweeps.md").read_text()
    sec = text[text.index("## 7.") :]
    block = re.search(r"```toml\n(.*?)```", sec, re.S).group(1)
    spec = sweep.SweepSpec.from_dict(tomllib.loads(block))
    pts = spec.points()
    assert spec.solver == "ibcheck" and len(pts) == 3 * 8
    assert {p.run["n"] for p in pts} == {32} and {p.run["seed"] for p in pts} == set(range(8))
