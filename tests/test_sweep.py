"""Parameter sweeps (modes.sweep): spec parsing, the same numbers serially, through a process
pool and through a dask LocalCluster, resume after a real kill, recorded failures."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from modes import sweep
from modes.cli import main
from modes.solvers import SolverResult
from modes.status import Status

ROOT = Path(__file__).resolve().parents[1]

BASE = """
name = "test sweep"
M = 32
t_end = 0.0084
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
t0 = 4.37e-3

[run]
method = "heun"
dt = 1e-6
save_every = 8
"""

TWO_BY_TWO = (
    BASE
    + """
[sweep]
"flow.chi" = [150.0, 287.0]
seeds = [1, 2]
"""
)


def _spec(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _timeless(df: pd.DataFrame) -> pd.DataFrame:
    return df.drop(columns=["wall_time_s", "point_wall_s"]).reset_index(drop=True)


def _count_calls(monkeypatch) -> list:
    """Record every point the sweep computes (serial runs call modes.sweep._run_point here)."""
    calls = []
    real = sweep._run_point

    def counting(point, keep=False):
        calls.append(point)
        return real(point, keep)

    monkeypatch.setattr(sweep, "_run_point", counting)
    return calls


# --------------------------------------------------------------------------------------------
# spec
# --------------------------------------------------------------------------------------------
def test_grid_zip_aliases_and_nested_keys():
    d = {
        "M": 16,
        "t_end": 0.01,
        "flow": {"kind": "threshold", "chi": 50.0},
        "sweep": {"chi": [10.0, 20.0], "flow": {"threshold": [0.3, 0.5, 0.7]}, "seeds": 2},
    }
    pts = sweep.SweepSpec.from_dict(d).points()
    assert len(pts) == 2 * 3 * 2
    # last axis fastest, seeds fastest of all
    assert [p.values for p in pts[:3]] == [
        {"chi": 10.0, "flow.threshold": 0.3, "seed": 0},
        {"chi": 10.0, "flow.threshold": 0.3, "seed": 1},
        {"chi": 10.0, "flow.threshold": 0.5, "seed": 0},
    ]
    assert pts[0].scene["flow"] == {"kind": "threshold", "chi": 10.0, "threshold": 0.3}
    assert pts[0].run["method"] == "rk2" and pts[1].run["seed"] == 1
    assert len({p.key for p in pts}) == len(pts)

    dz = dict(d, sweep={"mode": "zip", "lambda": [0.5, 1.0], "M": [16, 24]})
    pz = sweep.SweepSpec.from_dict(dz).points()
    assert [(p.scene["params"]["lam"], p.scene["M"]) for p in pz] == [(0.5, 16), (1.0, 24)]
    lin = dict(d, sweep={"chi": {"linspace": [0.0, 10.0, 3]}, "dt": {"geomspace": [1e-4, 1e-6, 3]}})
    pl = sweep.SweepSpec.from_dict(lin).points()
    assert sorted({p.values["chi"] for p in pl}) == [0.0, 5.0, 10.0]
    assert sorted({p.run["dt"] for p in pl}) == pytest.approx([1e-6, 1e-5, 1e-4])


def test_keys_are_stable_and_depend_on_everything_that_matters():
    d = {"M": 16, "t_end": 0.01, "sweep": {"chi": [1.0, 2.0], "seed": [3]}}
    k1 = [p.key for p in sweep.SweepSpec.from_dict(d).points()]
    k2 = [p.key for p in sweep.SweepSpec.from_dict(d).points()]
    assert k1 == k2 and len(set(k1)) == 2
    assert all(len(k) == 16 for k in k1)
    other_seed = {"M": 16, "t_end": 0.01, "sweep": {"chi": [1.0, 2.0], "seed": [4]}}
    other_base = {"M": 16, "t_end": 0.02, "sweep": {"chi": [1.0, 2.0], "seed": [3]}}
    for dd in (other_seed, other_base):
        assert not set(k1) & {p.key for p in sweep.SweepSpec.from_dict(dd).points()}
    # the key is the run, not the names: an alias or another scene name gives the same keys
    renamed = {**d, "name": "another name"}
    assert [p.key for p in sweep.SweepSpec.from_dict(renamed).points()] == k1
    alias = {"M": 16, "t_end": 0.01, "sweep": {"flow.chi": [1.0, 2.0], "seed": [3]}}
    assert [p.key for p in sweep.SweepSpec.from_dict(alias).points()] == k1


@pytest.mark.parametrize(
    "sw, match",
    [
        ({"flow.chii": [1.0]}, "no parameter 'chii'"),
        ({"params.lamb": [1.0]}, "no field 'lamb'"),
        ({"shape.delta": [0.1]}, "ellipse"),  # the base shape is an ellipse
        ({"bogus": [1]}, "unknown sweep key"),
        ({"mode": "zip", "chi": [1.0, 2.0], "M": [16]}, "equal length"),
        ({"mode": "cube", "chi": [1.0]}, "grid' or 'zip"),
        ({"chi": 1.0}, "list"),
        ({"chi": [1.0, 1.0]}, "same run"),
        ({"chi": [1.0], "lam": [1.0], "lambda": [2.0]}, "twice"),
        ({"seed": [1], "seeds": [1, 2]}, "either"),
    ],
)
def test_bad_specs_fail_fast(sw, match):
    with pytest.raises(ValueError, match=match):
        sweep.SweepSpec.from_dict({"M": 16, "t_end": 0.01, "sweep": sw}).points()


def test_si_base_and_scene_table(tmp_path):
    text = (ROOT / "examples" / "thesis_quasicircular.toml").read_text()
    p = _spec(tmp_path, text + '\n[sweep]\n"shape.axis_ratio" = [0.8, 0.9]\n')
    pts = sweep.SweepSpec.from_toml(p).points()
    assert pts[0].scene["flow"]["chi"] == pytest.approx(286.97, rel=1e-4)
    assert pts[0].scene["params"]["theta"] == pytest.approx(1.809e-3, rel=1e-3)
    assert pts[1].scene["shape"] == {"kind": "ellipse", "axis_ratio": 0.9}
    nested = {"scene": {"M": 16, "t_end": 0.01}, "sweep": {"M": [16, 20]}}
    assert [q.scene["M"] for q in sweep.SweepSpec.from_dict(nested).points()] == [16, 20]


# --------------------------------------------------------------------------------------------
# same numbers whatever runs them
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def serial_frame(tmp_path_factory):
    spec = _spec(tmp_path_factory.mktemp("serial"), TWO_BY_TWO)
    return sweep.run_sweep(spec, progress=False)


def test_serial_frame_is_tidy(serial_frame):
    df = serial_frame
    assert len(df) == 4 and list(df["point"]) == [0, 1, 2, 3]
    assert list(df["flow.chi"]) == [150.0, 150.0, 287.0, 287.0]
    assert list(df["seed"]) == [1, 2, 1, 2]
    assert (df["status"] == "OK").all() and df["error"].isna().all()
    assert (df["chi"] == df["flow.chi"]).all()
    for c in ("t_star", "m_star_at_t_star", "min_sigma", "delta_drift", "dt_used"):
        assert np.isfinite(df[c]).all(), c
    # the seeds matter (otherwise equality across executors would prove little)
    assert df["m_star_at_t_star"].iloc[0] != df["m_star_at_t_star"].iloc[1]
    assert df.attrs["computed"] == 4 and df.attrs["reused"] == 0


def test_process_pool_gives_the_serial_numbers(serial_frame, tmp_path):
    df = sweep.run_sweep(_spec(tmp_path, TWO_BY_TWO), workers=2, progress=False)
    pd.testing.assert_frame_equal(_timeless(df), _timeless(serial_frame), check_exact=True)


def test_dask_local_cluster_gives_the_serial_numbers(serial_frame, tmp_path):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, dashboard_address=None, silence_logs=40
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        df = sweep.run_sweep(_spec(tmp_path, TWO_BY_TWO), out=tmp_path / "out",
                             scheduler=cluster.scheduler_address, progress=False)  # fmt: skip
        workers_used = len(client.scheduler_info()["workers"])
    assert workers_used == 2
    pd.testing.assert_frame_equal(_timeless(df), _timeless(serial_frame), check_exact=True)
    assert len(sweep.read_points(tmp_path / "out" / "points.jsonl")) == 4


# --------------------------------------------------------------------------------------------
# resume
# --------------------------------------------------------------------------------------------
SLOW = (
    BASE.replace("M = 32", "M = 64").replace("dt = 1e-6", "dt = 2.5e-7")
    + """
[sweep]
"flow.chi" = [150.0, 200.0, 250.0, 287.0, 320.0]
seeds = [1, 2]
"""
)


def _complete_lines(path: Path) -> int:
    n = 0
    for line in path.read_text().splitlines():
        try:
            json.loads(line)
            n += 1
        except json.JSONDecodeError:
            pass
    return n


def test_killed_sweep_resumes_with_only_the_missing_points(tmp_path, monkeypatch):
    spec = _spec(tmp_path, SLOW)
    out = tmp_path / "out"
    jsonl = out / "points.jsonl"
    proc = subprocess.Popen(
        [sys.executable, "-m", "modes", "sweep", str(spec), "--out", str(out), "--no-progress"],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < 60:
            if jsonl.exists() and _complete_lines(jsonl) >= 2:
                break
            if proc.poll() is not None:
                break
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the sweep finished before it could be killed"
    k = _complete_lines(jsonl)
    assert 2 <= k < 10

    calls = _count_calls(monkeypatch)
    df = sweep.run_sweep(spec, out=out, progress=False)
    assert len(calls) == 10 - k
    assert df.attrs["computed"] == 10 - k and df.attrs["reused"] == k
    done_before = set(sweep.read_points(jsonl)) - {p.key for p in calls}
    assert len(done_before) == k
    assert len(df) == 10 and (df["status"] == "OK").all()
    # a third run computes nothing
    calls.clear()
    again = sweep.run_sweep(spec, out=out, progress=False)
    assert calls == [] and again.attrs["reused"] == 10
    pd.testing.assert_frame_equal(_timeless(again), _timeless(df), check_exact=True)


def test_max_points_then_rerun(tmp_path, monkeypatch, serial_frame):
    spec = _spec(tmp_path, TWO_BY_TWO)
    out = tmp_path / "out"
    first = sweep.run_sweep(spec, out=out, max_points=3, progress=False)
    assert len(first) == 3 and first.attrs["missing"] == 1
    calls = _count_calls(monkeypatch)
    df = sweep.run_sweep(spec, out=out, progress=False)
    assert [p.index for p in calls] == [3]
    pd.testing.assert_frame_equal(_timeless(df), _timeless(serial_frame), check_exact=True)
    assert (out / "sweep.csv").exists() and json.loads((out / "sweep.json").read_text())


def test_a_line_cut_short_by_a_kill_is_ignored(tmp_path):
    spec = _spec(tmp_path, TWO_BY_TWO)
    out = tmp_path / "out"
    sweep.run_sweep(spec, out=out, max_points=1, progress=False)
    jsonl = out / "points.jsonl"
    with open(jsonl, "a") as fh:
        fh.write('{"key": "abc", "val')  # killed mid-write
    assert len(sweep.read_points(jsonl)) == 1
    df = sweep.run_sweep(spec, out=out, progress=False)
    assert df.attrs["computed"] == 3 and len(sweep.read_points(jsonl)) == 4


# --------------------------------------------------------------------------------------------
# failures
# --------------------------------------------------------------------------------------------
FAILING = (
    BASE
    + """
[sweep]
mode = "zip"
method = ["heun", "em", "nosuch", "heun"]
dt = [1e-6, 1e-4, 1e-6, 1e-6]
"shape.axis_ratio" = [0.8, 0.8, 0.8, 1.5]
"""
)


def test_a_failing_point_is_recorded_and_the_rest_completes(tmp_path, monkeypatch):
    spec = _spec(tmp_path, FAILING)
    out = tmp_path / "out"
    df = sweep.run_sweep(spec, out=out, progress=False)
    assert list(df["status"][:2]) == ["OK", "UNSTABLE"] and df["status"][2:].isna().all()
    # an explicit scheme past its stability limit is a result, with its message
    assert pd.isna(df["error"].iloc[1]) and "numerical instability" in df["message"].iloc[1]
    assert df["error"].iloc[2].startswith("ValueError: unknown method 'nosuch'")
    assert df["error"].iloc[3].startswith("ValueError: axis_ratio must be in (0, 1]")
    assert np.isfinite(df["m_star_at_t_star"].iloc[0]) and pd.isna(df["min_sigma"].iloc[2])
    recs = sweep.read_points(out / "points.jsonl")
    assert len(recs) == 4
    assert sum(r["error"] is not None for r in recs.values()) == 2
    assert all("Traceback" in r["traceback"] for r in recs.values() if r["error"])
    assert df.attrs["failed"] == 2
    # recorded errors are results too: a rerun skips them unless asked to retry
    calls = _count_calls(monkeypatch)
    sweep.run_sweep(spec, out=out, progress=False)
    assert calls == []
    sweep.run_sweep(spec, out=out, progress=False, retry_failed=True)
    assert sorted(p.index for p in calls) == [2, 3]
    assert main(["sweep", str(spec), "--out", str(out), "--no-progress"]) == 1


def test_cli_sweep_and_saved_results(tmp_path, serial_frame):
    spec = _spec(tmp_path, TWO_BY_TWO)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--no-progress", "--save-results"]) == 0
    df = pd.read_csv(out / "sweep.csv")
    assert len(df) == 4 and list(df["seed"]) == [1, 2, 1, 2]
    np.testing.assert_array_equal(df["min_sigma"], serial_frame["min_sigma"])
    r = SolverResult.load(out / df["result_file"].iloc[2])
    assert r.seed == 1 and r.scene.flow.chi == 287.0 and r.status is Status.OK
    assert r.solver == "linear"
    assert float(np.min(r.sigma)) == serial_frame["min_sigma"].iloc[2]
