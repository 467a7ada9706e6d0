"""Every bicheck scheme's declared order, fitted from measured errors against a fine-dt run of
the same short scene (two modes, one flow reversal inside the run); the error estimate and
the status it sets; the adaptive default; area and length over a run (docs/bicheck.md 4)."""

from __future__ import annotations

import numpy as np
import pytest

import bicheck
import modes
from bicheck.schemes import SCHEMES
from modes.status import Status

T = 0.1


def _scene(t_end: float = T) -> modes.Scene:
    shape = modes.scene.FromArray(values=tuple([0.1, 0.1j] + [0.0] * 6))
    return modes.Scene(shape=shape, flow=modes.Reversal(chi=3.0, t0=0.05), M=9, t_end=t_end)


def _err(a: bicheck.BIResult, b: bicheck.BIResult) -> float:
    return float(np.max(np.hypot(a.X[-1] - b.X[-1], a.Y[-1] - b.Y[-1])))


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_every_scheme_has_its_declared_order(name):
    sc = _scene()
    order = SCHEMES[name].order
    kw = dict(N=32, scheme=name, save_every=10**6, time_tol=1.0)
    ref = bicheck.simulate(sc, dt=T / 640, **kw)
    ns = (20, 40, 80)
    errs = [_err(bicheck.simulate(sc, dt=T / n, **kw), ref) for n in ns]
    fit = np.polyfit(np.log(T / np.array(ns)), np.log(errs), 1)[0]
    assert abs(fit - order) < 0.25, (name, errs, fit)
    assert list(ref.reversal_times) == [0.05]


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_a_coarse_step_is_inaccurate_and_the_suggested_step_meets_the_tolerance(name):
    sc = _scene(0.02)
    tol = 1e-4
    kw = dict(N=24, scheme=name, time_tol=tol, save_every=10**6, mode_rtol=None)
    r = bicheck.simulate(sc, dt=0.02 / 4, **kw)
    assert r.status is Status.INACCURATE and "use dt <=" in r.message, r.message
    sug = float(r.message.split("use dt <= ")[1].split()[0])
    assert sug < 0.02 / 4
    r2 = bicheck.simulate(sc, dt=sug, conservation_tol=1.0, **kw)
    assert r2.info["local_error_max"] <= tol, (r2.info["local_error_max"], r2.message)


def test_the_error_estimate_tracks_the_measured_local_error():
    # one bdf2 step from a well-resolved history: the estimate and the true local error (vs a
    # fine run over the same step) agree within a factor of 3 (docs/bicheck.md 4.3)
    sc = _scene(0.04)
    kw = dict(N=32, save_every=1, time_tol=1.0, conservation_tol=1.0)
    coarse = bicheck.simulate(sc, dt=0.04 / 8, **kw)
    fine = bicheck.simulate(sc, dt=0.04 / 512, **kw)
    est = coarse.info["local_error_max"]
    err = _err(coarse, fine)
    # the global error at the end exceeds any one local error; the estimate's max must not be
    # far below the measured global error divided by the number of steps, nor far above it
    assert err / 8 < 3 * est and est < 3 * err, (est, err)


def test_adaptive_default_meets_its_tolerance_and_conserves_area_and_length():
    sc = _scene()
    r = bicheck.simulate(sc, N=32, save_every=1)
    assert r.status is Status.OK, r.message
    # the area is restored after each step (docs/bicheck.md 4.5); without it, and with the
    # position tolerance alone (mode_rtol=None: coarser steps), the scheme's own drift is
    # larger than conservation_tol here, and the status says so
    loose = bicheck.simulate(sc, N=32, save_every=1, mode_rtol=None)
    raw = bicheck.simulate(sc, N=32, save_every=1, mode_rtol=None, area_correction=False)
    assert loose.status is Status.OK, loose.message
    assert raw.status is Status.INACCURATE and "area drifted" in raw.message
    # the corrections (summed moduli) are of the size of the drift they prevent
    drift, corr = raw.info["area_drift"], loose.info["area_corrected_total"]
    assert 0.5 * drift < corr < 5 * drift, (drift, corr)
    assert r.info["adaptive"] and r.info["local_error_max"] <= r.settings.time_tol
    ref = bicheck.simulate(sc, N=32, dt=T / 1280, save_every=10**6, time_tol=1.0)
    assert _err(r, ref) < 1e-4
    assert r.info["area_drift"] <= 1e-6 and r.info["length_drift"] <= 1e-6
    # the reversal time is a step boundary and a save
    assert 0.05 in list(r.t) and list(r.reversal_times) == [0.05]


def test_the_metric_constraint_keeps_length_and_spacing_the_velocity_form_drifts():
    # docs/bicheck.md 3.3: t*.xi_a = s0 returns the metric each step (a bdf2 step leaves an
    # O(dt^4) error that does not accumulate); Div v = 0 alone lets the O(dt^3) errors add up
    sc = _scene()
    kw = dict(N=32, dt=T / 40, save_every=1, time_tol=1.0, conservation_tol=1.0,
              area_correction=False)  # fmt: skip
    met = bicheck.simulate(sc, **kw)
    vel = bicheck.simulate(sc, constraint="velocity", **kw)
    Lm, Lv = (abs(r.length[-1] / r.length[0] - 1) for r in (met, vel))
    assert Lm < 1e-7 and Lv > 30 * Lm, (Lm, Lv)
    # every node keeps its initial metric: the spacing stays what it was at t = 0
    dm, dv = (abs(r.spacing[-1] - r.spacing[0]) for r in (met, vel))
    assert dm < 1e-7 and dv > 10 * dm, (dm, dv)
