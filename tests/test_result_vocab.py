"""One vocabulary for modes.Result and ibcheck.IBResult (p, sigma, wall_time_s, n_steps, with
ibcheck's older names kept), short reprs, Result.summary() == summary.json, py.typed shipped."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import modes
from ibcheck.result import IBResult
from modes import cli

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def res():
    sc = modes.Scene(shape=modes.Ellipse(axis_ratio=0.8), flow=modes.Reversal(chi=50.0, t0=0.002),
                     M=12, t_end=0.004, name="vocab")  # fmt: skip
    return modes.simulate(sc, "rk2", 1e-5, save_every=10)


def test_modes_result_names(res):
    assert res.n_steps == round(0.004 / 1e-5) == 400
    assert res.wall_time_s == res.info["wall_time_s"] > 0
    assert res.p.shape == (len(res.t), 11) and res.sigma.shape == res.t.shape


def test_short_reprs(res):
    r = repr(res)
    assert r.startswith("<modes.Result 'vocab': status OK") and len(r) < 250 and "array" not in r
    ens = modes.simulate_ensemble(
        modes.Scene(params=modes.ModelParams(theta=1e-3), M=6, t_end=1e-3, noise=True), 3,
        "heun", 1e-5, seed=1)  # fmt: skip
    assert repr(ens).startswith("<modes.Ensemble") and "3 realizations" in repr(ens)
    assert len(repr(ens)) < 250


def _ib(info: dict) -> IBResult:
    n, N, M = 3, 8, 5
    z = np.zeros(n)
    return IBResult(t=np.arange(n) * 0.1, X=np.ones((n, N)), Y=np.ones((n, N)),
                    modes=np.full((n, M - 1), 0.1 + 0.2j), area=z, length=z, R=z, cx=z, cy=z,
                    tension=np.array([1.0, 2.0, 3.0]), stretch=z, angle=z, chi=z, status=0,
                    message="ok", scene=None, settings=None, info=info)  # fmt: skip


def test_ibresult_answers_to_both_vocabularies():
    ib = _ib({"wall_time": 1.5, "nsteps": 40, "steps_done": 40})
    assert ib.p is ib.modes and ib.sigma is ib.tension
    assert ib.wall_time_s == 1.5 and ib.n_steps == 40
    assert ib.info["wall_time"] == 1.5 and ib.info["nsteps"] == 40  # old names kept
    r = repr(ib)
    assert r.startswith("<ibcheck.IBResult no scene: status OK") and "array" not in r
    assert "N = 8 nodes" in r and len(r) < 250


def test_same_names_on_both(res):
    ib = _ib({"wall_time": 1.0, "nsteps": 4})
    for name in ("t", "m", "p", "sigma", "chi", "status", "message", "wall_time_s", "n_steps"):
        assert hasattr(res, name) and hasattr(ib, name), name


def test_summary_is_what_summary_json_holds(tmp_path, monkeypatch):
    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    out = tmp_path / "run"
    assert cli.main(["run", "--M", "16", "--no-noise", "--t-end", "0.006", "--out", str(out)]) == 0
    saved = json.loads((out / "summary.json").read_text())
    loaded = modes.Result.load(out / "result")
    # summary.json = the diagnostics of Result.summary() + the status name and the warnings
    # the CLI adds (modes/cli.py write_outputs; and the threshold rule/unit for such flows)
    extra = {k: saved.pop(k) for k in ("status_name", "warnings")}
    assert "threshold_rule" not in saved  # a reversal scene: no threshold reading
    assert loaded.summary().to_dict() == saved
    assert extra["status_name"] == "ok" and isinstance(extra["warnings"], list)
    for k in ("t_star", "m_star_at_t_star", "min_sigma", "delta_drift", "wall_time_s"):
        assert k in saved


def test_py_typed_is_shipped(tmp_path):
    """setuptools' build_py, run on a copy of the package (as a wheel build would), puts
    py.typed into both packages (pyproject.toml package-data)."""
    import shutil

    src = tmp_path / "src"
    src.mkdir()
    for name in ("modes", "ibcheck"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    p = subprocess.run([sys.executable, "-c", "import setuptools; setuptools.setup()", "-q",
                        "build_py", "--build-lib", str(tmp_path / "lib")], cwd=src,
                       capture_output=True, text=True, check=False)  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    assert (tmp_path / "lib" / "modes" / "py.typed").exists()
    assert (tmp_path / "lib" / "ibcheck" / "py.typed").exists()
    assert (tmp_path / "lib" / "modes" / "scene.py").exists()
