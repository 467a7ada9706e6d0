"""Status 0 only within the stated tolerance (issue 10, section 1): every run measures the
relative drift of its conserved length against drift_tol (default 1 %), a run that exceeds it
says so (status 3, the drift and a step that meets it), and the defaults meet it."""

from __future__ import annotations

import json

import numpy as np
import pytest

import modes
from modes.diagnostics import summarize
from modes.scene import ExcessInP2, ModelParams, Scene
from modes.solve import DRIFT_TOL, suggest_dt
from modes.status import Status

# the scene: all of Delta in p_2 plus a random seed in every mode, steady chi = 5
ETD_SCENE = Scene(shape=ExcessInP2(0.0587, seed_amplitude=0.06), flow=modes.Steady(5.0),
                  M=32, t_end=2.0, name="etd2 drift")  # fmt: skip
# the noisy scene: M = 24, Theta = 1e-3, Delta = 0.06, T = 20
HEUN_SCENE = Scene(params=ModelParams(theta=1e-3), shape=ExcessInP2(0.06), M=24, t_end=20.0,
                   noise=True, name="heun drift")  # fmt: skip


def test_coarse_etd2_reports_drift_and_a_step_that_meets_it() -> None:
    """etd2 at the former default step dt = 1e-3: Delta 0.0587 -> 0.103 was status 0."""
    r = modes.simulate(ETD_SCENE, "etd2", 1e-3, save_every=50)
    assert r.delta_drift > 0.2  # the drift is real (Delta grows by ~ 43 %)
    assert r.status == Status.INACCURATE and not r.success
    assert "drifted by" in r.message and "tolerance 1 %" in r.message and "dt <=" in r.message
    dt_ok = r.info["dt_to_meet_drift_tol"]
    r2 = modes.simulate(ETD_SCENE, "etd2", dt_ok, save_every=500)
    assert r2.status == 0 and r2.delta_drift <= DRIFT_TOL, (r2.delta_drift, dt_ok)


def test_default_etd2_meets_drift_tolerance() -> None:
    """With no dt, etd2 takes the accuracy-based default and meets the 1 % tolerance; |p_2| at
    t_end agrees with an rk4 run at a quarter of the explicit limit to 0.5 % (it was 0.185 vs
    0.1399 at the old default)."""
    r = modes.simulate(ETD_SCENE, "etd2", save_every=500)
    assert r.status == 0, r.message
    assert r.delta_drift < DRIFT_TOL
    ref = modes.simulate(ETD_SCENE, "rk4", 0.5 * suggest_dt(ETD_SCENE, "rk4"), save_every=1000)
    assert ref.status == 0 and ref.delta_drift < 1e-3
    assert abs(abs(r.p[-1, 0]) - abs(ref.p[-1, 0])) < 5e-3 * abs(ref.p[-1, 0])


def test_default_dt_of_exponential_schemes_does_not_follow_t_end() -> None:
    a = suggest_dt(ETD_SCENE, "etd2")
    b = suggest_dt(ETD_SCENE.replace(t_end=20.0), "etd2")
    assert a == b  # an accuracy criterion, not t_end / 200


def test_unprojected_heun_drift_is_reported_and_the_default_projects() -> None:
    """Stochastic heun without projection at dt = 2e-4 nearly triples Delta by T = 20 (the
    blow-up guard fires only at 4x): status 3 naming project=True. The default projects and
    holds Delta to round-off."""
    bad = modes.simulate(HEUN_SCENE, "heun", 2e-4, save_every=1000, seed=3, project=False)
    assert bad.delta_drift > 0.1
    assert bad.status == Status.INACCURATE and "project=True" in bad.message
    good = modes.simulate(HEUN_SCENE, "heun", 2e-4, save_every=1000, seed=3)
    assert good.info["project"] is True
    assert good.status == 0 and good.delta_drift < 1e-10


def test_drift_tol_is_settable_and_reported() -> None:
    r = modes.simulate(ETD_SCENE, "etd2", 1e-3, save_every=50, drift_tol=0.5)
    assert r.status == 0 and r.drift_tol == 0.5
    s = summarize(r).to_dict()
    assert s["drift_tol"] == 0.5 and s["delta_drift"] == pytest.approx(r.delta_drift)
    r = modes.simulate(ETD_SCENE.replace(t_end=0.01), "rk2", save_every=10)
    assert r.drift_tol == DRIFT_TOL
    fixed = Scene(params=ModelParams(tension=1.0), shape=ExcessInP2(0.05), M=8, t_end=0.1)
    r = modes.simulate(fixed, "rk2")
    assert r.status == 0 and r.info["drift_checked"] is False  # no conserved length


def test_cli_writes_drift_status_to_summary(tmp_path) -> None:
    from modes.cli import main

    f = tmp_path / "s.toml"
    f.write_text(json.dumps({}).replace("{}", ""))
    f.write_text(
        'name = "drift cli"\nM = 32\nt_end = 2.0\n[shape]\nkind = "p2"\ndelta = 0.0587\n'
        'seed_amplitude = 0.06\n[flow]\nkind = "steady"\nchi = 5.0\n'
    )
    out = tmp_path / "out"
    rc = main(["run", str(f), "--method", "etd2", "--dt", "1e-3", "--save-every", "100",
               "--out", str(out)])  # fmt: skip
    assert rc == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == Status.INACCURATE and s["status_name"] == "inaccurate"
    assert s["drift_tol"] == 0.01 and s["delta_drift"] > 0.2


def test_summary_reports_the_effective_temperature() -> None:
    sc = Scene(params=ModelParams(theta=1e-3), shape=ExcessInP2(0.05), M=8, t_end=0.01)
    r = modes.simulate(sc, "rk2")
    s = summarize(r)
    assert s.theta == 0.0 and s.theta_scene == 1e-3  # noise off: no temperature
    rn = modes.simulate(sc.replace(noise=True), "heun", 1e-4, seed=1)
    assert summarize(rn).theta == 1e-3


def test_series_chi_is_the_value_at_the_saved_time() -> None:
    """A reversal at t0 = 0.005 on a save: chi at t0 is -chi (the value from t0 on), while
    the step that ended at t0 ran with +chi (column chi_step)."""
    sc = Scene(shape=ExcessInP2(0.05), flow=modes.Reversal(2.0, t0=0.005), M=8, t_end=0.01)
    r = modes.simulate(sc, "rk2", 1e-4, save_every=10)
    f = r.series_frame()
    i = int(np.argmin(np.abs(f["t"].to_numpy() - 0.005)))
    assert f["t"][i] == pytest.approx(0.005)
    assert f["chi"][i] == -2.0 and f["chi_step"][i] == 2.0
    assert f["chi"][i - 1] == 2.0 and f["chi"][i + 1] == -2.0
    # holding chi forward from each saved time reproduces the protocol without delay
    for t, c in zip(f["t"], f["chi"], strict=True):
        assert c == sc.flow.chi_at(t)
