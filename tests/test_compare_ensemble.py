"""`modes compare` with a chosen grid and the right statistics (issue 9, section 4; docs/ibcheck.md
11): the IB solver's plan takes its grid from ibcheck.autogrid for the linear model's m*
(printed and stored in summary.json's plan), a
deterministic scene is compared run vs run, a noisy one by ensemble statistics over K
realizations with distinct seeds (never the difference of two single noisy runs), and bad
options are one line and exit status 2. Tiny scenes (M = 6, t_end <= 8e-3, coarse grids): these
test the wiring; whether autogrid's grid meets its tolerance is tests/test_ib_autogrid.py's."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from modes.cli import main
from modes.scene import Scene

SCENE = """name = "tiny reversal"
M = 6
t_end = 0.008
noise = {noise}
[params]
theta = {theta}
[shape]
kind = "ellipse"
axis_ratio = 0.9
seed_amplitude = {amp}
[flow]
kind = "reversal"
chi = 100.0
t0 = 0.002
"""


def _scene_file(tmp: Path, noise: bool) -> Path:
    # deterministic: a seed of 1e-3 grows after the reversal (|p_2| dips, t* is meaningful);
    # noisy: Theta = 1e-3 seeds the wrinkles instead
    text = SCENE.format(noise=str(noise).lower(), theta=1e-3 if noise else 0.0,
                        amp=0.0 if noise else 1e-3)  # fmt: skip
    p = tmp / ("noisy.toml" if noise else "det.toml")
    p.write_text(text)
    return p


def test_autogrid_choice_is_printed_stored_and_autogrids(tmp_path, capsys):
    """Deterministic scene, no --n/--N/--box, --rate-tol 0.4: the printed grid line and
    summary.json's grid are autogrid.grid_for_mode's for ceil(max m*) of the linear run, m*
    recomputed here from a modes run (eq. 3.2 written out), N raised to 4 M = 24 at least; the
    predicted error is predicted_rate_error's on that grid and within the tolerance; the scheme
    follows the stated rule; the comparison says it is deterministic and gives a per-mode
    relative difference (m = 2..6), the max of modes.csv's rel_diff."""
    from ibcheck import autogrid
    from ibcheck.plan import ros2_step_cost
    from modes.solve import simulate, suggest_dt

    f = _scene_file(tmp_path, noise=False)
    out = tmp_path / "out"
    rc = main(["compare", str(f), "--solver", "ib", "--tolerance", "0.4", "--no-refine-dt",
               "--out", str(out)])  # fmt: skip
    text = capsys.readouterr().out
    # 1: the coarse ROS2 step's accuracy status (--no-refine-dt keeps it), or the excess
    # length's drift with the default springs (69 % on this coarse grid: the rule of
    # tests/test_ib_delta_drift.py)
    assert rc in (0, 1)
    assert rc == 0 or any(
        f"warning: ib status INACCURATE: {w}" in text
        for w in ("time step too coarse", "excess length drifted")
    )
    # m* of the linear run at t*, computed here: sum m |p_m|^2 / sum |p_m|^2 at min |p_2| after t0
    sc = Scene.from_toml(f)
    r = simulate(sc, "rk4", suggest_dt(sc, "rk4"))
    after = np.nonzero(r.t >= 0.002)[0]
    i = after[np.argmin(np.abs(r.p[after, 0]))]
    a2 = np.abs(r.p[i]) ** 2
    m = np.arange(2, sc.M + 1)
    keep = m <= m[a2 > 1e-10].max()  # modes.diagnostics' floor 1e-5 on |p_m|
    m_star = float(np.sum(m[keep] * a2[keep]) / np.sum(a2[keep]))
    m_res = math.ceil(m_star)
    n, N, box, h = autogrid.grid_for_mode(sc, m_res, 0.4)
    N = max(N, 24)
    summ = json.loads((out / "summary.json").read_text())
    g = summ["plan"]["other"]["extras"]["grid"]
    assert summ["plan"]["other"]["solver"] == "ib" and summ["solvers"] == ["linear", "ib"]
    assert g["source"] == "autogrid" and g["m_resolve"] == m_res
    assert g["m_star_linear"][0] == pytest.approx(m_star, rel=1e-9)
    assert (g["n"], g["N"]) == (n, N) and g["box"] == pytest.approx(box, rel=1e-12)
    err = autogrid.predicted_rate_error(m_res, box / n, box)
    assert g["predicted_error"] == pytest.approx(err, rel=1e-12) and err <= 0.4
    ratio = g["dt_ros2"] / g["dt_midpoint"]
    semi = "trap" if sc.noise else "ros2"  # noisy scenes: trap (docs/ibcheck.md 3c)
    assert g["scheme"] == (semi if ratio >= ros2_step_cost(n) else "midpoint")
    line = [ln for ln in text.splitlines() if ln.strip().startswith("IB grid (autogrid")]
    assert len(line) == 1, text
    assert f"n = {n}, N = {N}, box = {box:.4g} R" in line[0]
    assert f"scheme {g['scheme']}" in line[0] and f"{err:.3g}" in line[0]
    # deterministic: run vs run, a per-mode relative difference
    assert summ["comparison"] == "deterministic" and summ["realizations"] == 1
    rd = summ["modes"]["max_rel_diff"]
    df = pd.read_csv(out / "modes.csv")
    assert np.allclose(rd, df.groupby("m")["rel_diff"].max().to_numpy())
    assert len(rd) == 5 and "max relative difference per mode" in text
    assert "deterministic scene: one run per solver, compared run vs run" in text


def test_noisy_compare_is_an_ensemble_with_distinct_seeds(tmp_path, capsys):
    """Noisy scene, the user's grid (n = 32, N = 64, box 8: far too coarse for m*, so the
    predicted rate error and a warning are printed), --realizations 2 --seed 5: seeds 5, 6,
    stored; the realizations differ; modes.csv holds ensemble means, spreads (ddof 1) and z =
    (mean_IB - mean_modes) / sqrt((s_IB^2 + s_modes^2) / K), and the gap of the means
    max_t |mean_IB - mean_modes| / max_t mean_modes, all recomputed here from ensemble.npz; no
    per-mode relative difference of single runs anywhere (summary.json, modes.csv, output)."""
    f = _scene_file(tmp_path, noise=True)
    out = tmp_path / "out"
    rc = main(["compare", str(f), "--n", "32", "--N", "64", "--box", "8", "--realizations", "2",
               "--seed", "5", "--tolerance", "0.1", "--out", str(out)])  # fmt: skip
    text = capsys.readouterr().out
    assert rc in (0, 1)
    summ = json.loads((out / "summary.json").read_text())
    assert summ["comparison"] == "ensemble" and summ["realizations"] == 2
    g = summ["plan"]["other"]["extras"]["grid"]
    assert summ["seeds"] == [5, 6] and g["seeds"] == [5, 6]
    assert g["source"] == "user" and (g["n"], g["N"], g["box"]) == (32, 64, 8.0)
    assert g["predicted_error"] > 0.1 and not g["within_tol"]
    assert re.search(r"warning: ib: predicted error \S+ exceeds its tolerance 0.1", text)
    assert "ensemble comparison, 2 realizations per solver" in text
    assert "seeds [5, 6]" in text
    assert "rel_diff" not in json.dumps(summ) and "relative difference" not in text
    e = np.load(out / "ensemble.npz")
    assert list(e["seeds"]) == [5, 6]
    A, B = e["abs_ref"], e["abs_other"]
    assert list(e["solvers"]) == ["linear", "ib"]
    assert A.shape[0] == B.shape[0] == 2
    assert not np.allclose(B[0], B[1]) and not np.allclose(A[0], A[1])  # distinct noise
    df = pd.read_csv(out / "modes.csv")
    assert "rel_diff" not in df.columns
    nt, nm = A.shape[1:]
    mean_m, mean_i = (A[0] + A[1]) / 2, (B[0] + B[1]) / 2
    sd_m, sd_i = np.abs(A[0] - A[1]) / np.sqrt(2), np.abs(B[0] - B[1]) / np.sqrt(2)  # ddof 1, K 2
    with np.errstate(divide="ignore", invalid="ignore"):  # t = 0: both spreads vanish
        z = (mean_i - mean_m) / np.sqrt((sd_m**2 + sd_i**2) / 2)
    for col, ref in (("mean_ref", mean_m), ("std_ref", sd_m), ("mean_other", mean_i),
                     ("std_other", sd_i), ("z", z)):  # fmt: skip
        got = df[col].to_numpy().reshape(nt, nm)
        ok = np.isfinite(ref)
        assert np.allclose(got[ok], ref[ok], rtol=1e-9, atol=1e-300), col
    zmax = np.nanmax(np.abs(z[e["t"] > 0]), axis=0)
    assert np.allclose(summ["modes"]["max_abs_z"], zmax)
    gap = np.max(np.abs(mean_i - mean_m), axis=0) / np.max(mean_m, axis=0)
    assert np.allclose(summ["modes"]["max_mean_gap"], gap)


@pytest.mark.parametrize(
    ("args", "word"),
    [
        (["--realizations", "0"], "--realizations"),
        (["--tolerance", "-0.1"], "--tolerance"),
        (["--rate-tol", "-0.1"], "--tolerance"),  # the older name of --tolerance
        (["--tolerance", "0.6"], "tolerance of solver 'ib'"),
        (["--realizations", "1"], "--realizations"),  # a noisy scene needs two for a spread
        (["--solver", "nosuch"], "unknown solver 'nosuch'"),
        (["--solver", "ib", "--against", "ib"], "the same solver"),
        (["--setting", "nn=3"], "unknown ib settings ['nn']"),
    ],
)
def test_bad_options_are_one_line_exit_2(tmp_path, capsys, args, word):
    f = _scene_file(tmp_path, noise=True)
    rc = main(["compare", str(f), *args, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and word in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_ensemble_figures_mean_and_spread_side_by_side(tmp_path):
    """The API (modes.compare.compare) on the noisy scene, K = 2, n = 32: the figures
    of an ensemble are the mean +- spread of the linear model next to the IB's (two panels, one
    band per shown mode in each) and the z score in place of the relative difference; legends
    hide no plotted point (as tests/test_compare.py checks for a single pair)."""
    from modes.compare import EnsembleComparison, compare, make_figures

    sc = Scene.from_toml(_scene_file(tmp_path, noise=True))
    e = compare(sc, "ib", n=32, N=64, box=8.0, realizations=2, seed=3, scheme="midpoint")
    assert isinstance(e, EnsembleComparison) and e.seeds == (3, 4)
    assert "2 realizations (seeds [3, 4])" in repr(e) and len(repr(e)) < 200
    assert [c.other.seed for c in e.runs] == [3, 4] and [c.ref.seed for c in e.runs] == [3, 4]
    assert [c.other.settings["scheme"] for c in e.runs] == ["midpoint", "midpoint"]
    figs = make_figures(e)
    assert "compare_zscore.png" in figs and "compare_reldiff.png" not in figs
    ax_l, ax_r = figs["compare_modes.png"].axes[:2]
    assert "linear" in ax_l.get_title() and "ib" in ax_r.get_title()
    assert len(ax_l.collections) == len(ax_r.collections) >= 3  # one +-std band per mode
    for name, fig in figs.items():
        fig.canvas.draw()
        for ax in fig.axes:
            leg = ax.get_legend()
            if leg is None:
                continue
            box = leg.get_window_extent()
            for ln in ax.get_lines():
                xy = ln.get_transform().transform(ln.get_xydata())
                inside = ((xy[:, 0] > box.x0) & (xy[:, 0] < box.x1) & (xy[:, 1] > box.y0)
                          & (xy[:, 1] < box.y1))  # fmt: skip
                assert not inside.any(), (name, ln.get_label())
    import matplotlib.pyplot as plt

    plt.close("all")


def test_without_a_t_star_the_grid_is_plan_grids():
    """A steady flow has no reversal, so no t* and no m*: the grid is
    ibcheck.autogrid.plan_grid's for the tolerance at the scene's M (the modes carrying the
    excess length), N
    raised to 4 M, and the line says there is no t*. (Plan only, no IB run.)"""
    from ibcheck import autogrid
    from ibcheck.plan import plan_comparison_grid
    from modes.scene import Ellipse, Steady

    sc = Scene(shape=Ellipse(axis_ratio=0.9), flow=Steady(chi=5.0), M=6, t_end=0.02)
    g = plan_comparison_grid(sc, 0.3, scheme="midpoint")
    plan = autogrid.plan_grid(sc, 0.3, pilot_M=sc.M)
    assert g.source == "autogrid.plan_grid" and math.isnan(g.m_star_linear[0])
    assert (g.n, g.N, g.box) == (plan.n, max(plan.N, 24), plan.box)
    assert g.m_resolve == plan.m_top and g.scheme == "midpoint"
    assert "no t* in the linear run" in g.line()


def test_deterministic_inaccurate_run_is_rerun_at_the_step_it_names():
    """A deterministic ROS2 comparison at a given coarse step (dt = 2.4e-5: the local error
    estimate through the flow reversal above time_tol) ends INACCURATE and is rerun once at
    the step that status message names ("use dt <= X", the solver's words, through the IB
    solver's `refined`): the kept run's dt is <= X (t_end / nsteps rounds it down) and within
    10 % of it, and its status is OK; the first run's message is kept in info, the rerun said.
    n = 32, t_end = 1e-3."""
    from modes.compare import plan_pair, run_pair
    from modes.scene import Ellipse, Reversal
    from modes.status import Status

    sc = Scene(shape=Ellipse(axis_ratio=0.9, seed_amplitude=1e-3),
               flow=Reversal(chi=100.0, t0=5e-4), M=6, t_end=1e-3)  # fmt: skip
    said = []
    # delta_tol None: this chi = 100 reversal of the 0.9 ellipse loses 46 % of its excess length
    # with the default springs (the rule of tests/test_ib_delta_drift.py); judged: the time step
    plan = plan_pair(sc, "ib", settings={"n": 32, "N": 64, "box": 8.0, "scheme": "ros2",
                                         "dt": 2.4e-5, "delta_tol": None})  # fmt: skip
    c = run_pair(plan, log=said.append)
    first = c.info["other_first_message"]
    assert "time step too coarse" in first
    assert sum("rerun at dt" in m for m in said) == 1
    named = float(re.search(r"use dt <= ([0-9.eE+-]+)", first).group(1))
    dt = c.other.dt
    assert 0.9 * named <= dt <= named * (1 + 1e-3)  # the message rounds X to 4 digits
    assert c.other.status is Status.OK and dt < 2.4e-5


def test_the_ib_default_step_meets_its_tolerance_so_compare_need_not_rerun():
    """At its default step the IB solver meets its time tolerance itself: ros2 without dt runs
    the step control of docs/ibcheck.md 3d (every accepted step's error estimate <= time_tol,
    the reversal hit exactly) and saves on the plan's time grid save_dt, so the comparison is
    aligned exactly and its own rerun (kept for a given dt, or a fixed step whose estimate
    stopped falling) is not made. n = 32, t_end = 1e-3."""
    from modes.compare import plan_pair, run_pair
    from modes.scene import Ellipse, Reversal
    from modes.status import Status

    sc = Scene(shape=Ellipse(axis_ratio=0.9, seed_amplitude=1e-3),
               flow=Reversal(chi=100.0, t0=5e-4), M=6, t_end=1e-3)  # fmt: skip
    said = []
    # delta_tol None: this reversal loses 46 % of Delta with the default springs (the rule of
    # tests/test_ib_delta_drift.py); judged here: the time step
    plan = plan_pair(sc, "ib", settings={"n": 32, "N": 64, "box": 8.0, "scheme": "ros2",
                                         "delta_tol": None})  # fmt: skip
    c = run_pair(plan, log=said.append)
    ex = c.other.extras
    assert c.other.status is Status.OK and not any("rerun at dt" in m for m in said)
    assert "other_first_message" not in c.info and ex["adaptive"]
    assert ex["local_error_max"] <= ex["time_tol"]
    k = c.other.t / plan.other.settings["save_dt"]
    assert np.allclose(k, np.round(k), atol=1e-9)  # saves on the plan's time grid
    assert c.info["alignment"] == "exact"
