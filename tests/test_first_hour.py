"""The first hour of a new user has no traps left (issue 21, items 4 and 5): sizes beyond the
machine are refused from M, n, N, t_end and dt alone, before any set-up or allocation (one
line with a memory and a time estimate, exit 2); nonsense input is refused naming what to
change. Each test says what it did on main before issue 21.

"Before any set-up" is checked, not assumed: the set-up functions (the ellipse's modes, the
initial shape, the IB's initial nodes, the warm-up, the solvers) are replaced by ones that fail
the test if called.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import modes
from modes import cli
from modes.scene import Scene


def _fail(*a: object, **k: object) -> None:
    raise AssertionError("set-up or a run started before the input was refused")


@pytest.fixture
def no_setup(monkeypatch: pytest.MonkeyPatch) -> None:
    import ibcheck.setup
    import modes.geometry
    import modes.solve
    import modes.warmup

    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    monkeypatch.setattr(modes.geometry, "ellipse_modes", _fail)
    monkeypatch.setattr(modes.scene.Scene, "initial_modes", _fail)
    monkeypatch.setattr(modes.solve, "_simulate", _fail)
    monkeypatch.setattr(modes.warmup, "warm_up", _fail)
    monkeypatch.setattr(ibcheck.setup, "checked_initial_nodes", _fail)
    monkeypatch.setattr(ibcheck.setup, "initial_nodes", _fail)


def _one_line(capsys: pytest.CaptureFixture, rc: int, *expected: str) -> str:
    cap = capsys.readouterr()
    lines = [ln for ln in cap.err.splitlines() if ln.strip()]
    assert rc == 2, (rc, cap.err, cap.out[-2000:])
    assert "Traceback" not in cap.err and len(lines) == 1, cap.err
    for e in expected:
        assert e in lines[0], lines[0]
    return lines[0]


SMALL = """
M = 8
t_end = 0.001
[shape]
kind = "ellipse"
axis_ratio = 0.9
[flow]
kind = "steady"
chi = 1.0
"""


# ---- item 4: size limits before any set-up --------------------------------------------------
def test_modes_run_with_a_huge_M_is_refused_before_the_ellipse_set_up(no_setup, tmp_path,
                                                                      capsys):  # fmt: skip
    """`modes run --M 10000000`: on main it hung in the ellipse's set-up (> 90 s, an FFT of
    4e7 points before the memory check). Now: exit 2, one line with GiB and the time."""
    rc = cli.main(["run", "--M", "10000000", "--out", str(tmp_path / "o")])
    line = _one_line(capsys, rc, "M = 10000000", "GiB", "max_memory", "max_hours")
    assert "years" in line  # the time estimate: 1e18 Heun steps of 1e7 modes


def test_modes_api_refuses_a_run_beyond_the_time_limit_before_set_up(no_setup):
    """simulate() checks the same before building anything; a settable limit (max_hours).
    On main: the M = 1e5 etd2 run started its set-up (no time limit existed)."""
    sc = Scene(M=100_000, t_end=10.0)
    with pytest.raises(ValueError, match="max_hours = 0.1 h"):  # 500 s > 0.1 h
        modes.simulate(sc, "etd2", dt=1e-5, max_memory=2.0**42, max_hours=0.1)
    est = modes.solve.preflight(sc, "etd2", 1e-5, max_memory=2.0**42, max_hours=1.0)
    # the estimate is the documented floor: steps x modes x NS_PER_MODE_STEP
    assert math.isclose(est["seconds"], 1e6 * 99_999 * modes.solve.NS_PER_MODE_STEP * 1e-9)


def test_ibcheck_run_with_a_huge_grid_is_refused_before_set_up(no_setup, tmp_path, capsys):
    """`ibcheck run --n 100000 --N 80000`: on main a MemoryError traceback (37 GiB asked).
    Now: exit 2, one line with the memory (from results/ib_size_costs.json's bytes per grid
    point) and the time per step."""
    from ibcheck.cli import main

    f = tmp_path / "small.toml"
    f.write_text(SMALL)
    rc = main(["run", str(f), "--n", "100000", "--N", "80000", "--out", str(tmp_path / "r.npz")])
    _one_line(capsys, rc, "n = 100000", "GiB", "s per step", "max_memory_gib")
    rc = main(["run", str(f), "--n", "4096", "--N", "8192", "--dt", "1e-9",
               "--out", str(tmp_path / "r.npz")])  # fmt: skip
    _one_line(capsys, rc, "1e+06 steps", "max_hours")  # fits in memory, not in time


# ---- item 5: nonsense refused ---------------------------------------------------------------
def _array_scene(tmp_path: Path, values: list[float]) -> str:
    f = tmp_path / "arr.toml"
    f.write_text(f"M = {len(values) + 1}\nt_end = 0.01\n[shape]\nkind = \"array\"\n"
                 f"values = {values}\n[flow]\nkind = \"steady\"\nchi = 1.0\n")  # fmt: skip
    return str(f)


@pytest.mark.parametrize("dt", [None, "1e-7"])
def test_a_shape_outside_the_quasi_circular_model_is_refused(tmp_path, capsys, monkeypatch, dt):
    """p_3 = 0.6 (Delta_0 = 2.88): on main `--dt 1e-7` reported status 0 "success" with
    Delta_0 = 2.88, and without --dt it was refused with a misleading "would store 1e+10
    states". Now `modes run` refuses both, naming the reason: the quadratic Delta 2.88 vs the
    curve's own excess length 2.33 (24 %, above the 20 % of modes.geometry.QUASI_CIRCULAR_TOL).
    (The shape is star-shaped, r/R >= 0.46 throughout: the issue's "non-star-shaped" is the
    model's range, not the curve's; a shape that is not star-shaped is refused below.)"""
    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    f = _array_scene(tmp_path, [0.0, 0.6, 0.0, 0.0, 0.0, 0.0, 0.0])
    rc = cli.main(["run", f, *(["--dt", dt] if dt else []), "--out", str(tmp_path / "o")])
    _one_line(capsys, rc, "outside the quasi-circular model", "2.88", "2.33",
              "--allow-outside-model")  # fmt: skip


def test_the_api_runs_a_shape_outside_the_model_but_says_so(tmp_path):
    """simulate() runs it (the thesis's elongated b/a = 0.4 study is outside the model too,
    docs/studies.md), with a warning, Result.info["outside_model"], the message and the
    summary's warnings saying so. On main: "success" and nothing else."""
    sc = Scene.from_toml(_array_scene(tmp_path, [0.0, 0.6, 0.0, 0.0, 0.0, 0.0, 0.0]))
    with pytest.warns(UserWarning, match="outside the quasi-circular model"):
        r = modes.simulate(sc.replace(t_end=1e-4), "rk2", 1e-7, save_every=100)
    assert "outside the quasi-circular model" in r.message and r.info["outside_model"]
    assert any("outside" in w for w in modes.diagnostics.summary_warnings(r))


def test_the_quasi_circular_check_against_an_independent_arclength():
    """The check's curve excess length (a polygon of the inverse FFT) against the length
    integral L = int sqrt(r^2 + r'^2) dphi and area int r^2 / 2 dphi of r = 1 + p(phi),
    evaluated here term by term; the thesis ellipse and b/a = 0.6 pass, p_3 = 0.6 does not."""
    from modes.geometry import QUASI_CIRCULAR_TOL, p0_from_area, quasi_circular_error

    phi = np.linspace(0.0, 2 * np.pi, 8192, endpoint=False)
    for p, inside in ((modes.Ellipse(axis_ratio=0.8).modes(64, modes.ModelParams()), True),
                      (modes.Ellipse(axis_ratio=0.6).modes(64, modes.ModelParams()), True),
                      (np.array([0, 0.6, 0, 0, 0, 0, 0], complex), False)):  # fmt: skip
        m = np.arange(2, p.size + 2)
        e = np.exp(1j * np.outer(phi, m))
        r = 1 + (float(p0_from_area(p)) + 2 * np.real(e @ p)) / math.sqrt(2 * math.pi)
        dr = 2 * np.real(e @ (1j * m * p)) / math.sqrt(2 * math.pi)
        L = np.mean(np.sqrt(r * r + dr * dr)) * 2 * np.pi
        R = math.sqrt(np.mean(r * r) * np.pi / np.pi)  # area pi R^2 = (1/2) int r^2 dphi
        r_min, d_quad, d_curve = quasi_circular_error(p)
        # the polygon's chord error, ~ (2 pi / n)^2 L / 24 = 6e-7 at n = 4096: 1e-5 of Delta
        assert math.isclose(d_curve, L / R - 2 * np.pi, rel_tol=1e-4), (d_curve, L / R - 2 * np.pi)
        assert r_min > 0
        assert (abs(d_quad - d_curve) < QUASI_CIRCULAR_TOL * d_curve) is inside


def test_a_shape_that_is_not_star_shaped_is_refused(tmp_path):
    """|p_2| = 1.5: r/R = 1 + p(phi) goes negative (no curve). On main it ran."""
    sc = Scene.from_toml(_array_scene(tmp_path, [1.5, 0.0, 0.0]))
    with pytest.raises(ValueError, match="not star-shaped"):
        modes.simulate(sc, "rk2", 1e-5)


def test_an_empty_scene_file_is_refused(tmp_path, capsys, no_setup):
    """On main an empty file ran the default scene (the thesis's) under its name."""
    f = tmp_path / "empty.toml"
    f.write_text("# nothing here\n")
    rc = cli.main(["run", str(f), "--out", str(tmp_path / "o")])
    _one_line(capsys, rc, "is empty")


def test_t_end_before_the_reversal_is_refused(tmp_path, capsys, no_setup):
    """The demo scene reverses at t0 = 4.37e-3; `--t-end 1e-3` on main ran and reported
    t* = None without a warning."""
    rc = cli.main(["run", "--t-end", "1e-3", "--out", str(tmp_path / "o")])
    _one_line(capsys, rc, "before the flow's reversal", "t0 = 0.004367")


def test_negative_seed_is_refused_first_and_named(tmp_path, capsys, no_setup):
    """On main `--seed -3` failed after the warm-up (numpy's SeedSequence) and did not name
    --seed."""
    rc = cli.main(["run", "--seed", "-3", "--out", str(tmp_path / "o")])
    _one_line(capsys, rc, "--seed must be an integer >= 0")


def test_compare_n_zero_is_refused(tmp_path, capsys, no_setup, monkeypatch):
    """`modes compare --n 0`: on main `int(n or 64)` ran it on n = 64."""
    import ibcheck.plan
    import modes.compare

    monkeypatch.setattr(modes.compare, "run_pair", _fail)
    monkeypatch.setattr(ibcheck.plan, "linear_m_star", _fail)
    rc = cli.main(["compare", "--n", "0", "--N", "128", "--out", str(tmp_path / "o")])
    _one_line(capsys, rc, "--n must be > 0")
    monkeypatch.setattr(ibcheck.plan, "linear_m_star", lambda *a, **k: ([20.0], [1e-3]))
    with pytest.raises(ValueError, match="n must be > 0"):  # the API under the CLI
        ibcheck.plan.plan_comparison_grid(Scene(M=8, t_end=1e-3), 0.1, n=0, N=128, box=8.0)


def test_table31_h_factor_nan_names_h_factor(capsys):
    """On main the error named dt ("dt must be a finite number > 0, got nan")."""
    rc = cli.main(["table31", "--h-factor", "nan"])
    _one_line(capsys, rc, "--h-factor")


def test_sizes_that_fit_still_run():
    """The limits refuse nothing a user runs: the thesis scene at its default step."""
    est = modes.solve.preflight(modes.thesis_scene(), "heun", None)
    assert est["memory_bytes"] < 2**30 and est["seconds"] < 60
    assert np.isfinite(est["n_steps"])
