"""Where explicit methods fail: detected and reported with the predicted stable step."""

import numpy as np
import pytest

import modes


def _linear_scene(M=16, s0=5.0, t_end=1.0):
    p0 = np.full(M - 1, 1e-3 + 0j)
    return modes.Scene(params=modes.ModelParams(tension=s0),
                       shape=modes.FromArray(values=tuple(p0)), M=M, t_end=t_end)  # fmt: skip


def _kmax(M, s0, lam=1.0):
    return M * (M * M - 1.5 + s0) / (2 * (1 + lam))  # largest rate, docs/model.md 7


@pytest.mark.parametrize("method,bound", [("euler", 2.0), ("rk2", 2.0), ("rk4", 2.785293563)])
def test_explicit_limit_on_linear_part(method, bound):
    """Bisection on runs of the fixed-tension linear problem: the largest stable dt equals
    bound / max rate within 2 %."""
    M, s0 = 16, 5.0
    sc = _linear_scene(M, s0, t_end=1.0)
    pred = bound / _kmax(M, s0)

    def stable(dt):
        r = modes.simulate(sc.replace(t_end=600 * dt), method, dt, save_every=600)
        return r.success

    lo, hi = 0.5 * pred, 2.0 * pred
    assert stable(lo) and not stable(hi)
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    assert abs(lo / pred - 1) < 0.02, (lo, pred)


@pytest.mark.parametrize("method", ["euler", "rk2"])
def test_blow_up_reported_not_nan(method):
    sc = modes.default_scene().replace(noise=False, M=48)
    limit = modes.stable_dt(sc, method, 4100.0)
    r = modes.simulate(sc, method, 3 * limit)
    assert r.status == 1
    assert "predicted stable step" in r.message
    assert np.all(np.isfinite(r.p)) and np.all(np.isfinite(r.sigma))
    pred = r.info["predicted_stable_dt"]
    assert 0.3 * limit < pred < 3 * limit  # it names a dt of the right size
    ok = modes.simulate(sc, method, 0.5 * pred, save_every=50)
    assert ok.success, ok.message


def test_exponential_scheme_stable_and_accurate_at_100x():
    """ETD2 at 100x the explicit Euler limit (M = 64, a tilted 0.8 ellipse aligning in a
    steady flow) against an RK4 reference on a 200x finer grid: relative error < 1 %, and
    explicit Euler fails at that step. (Where the tension itself changes on a time scale
    shorter than dt -- e.g. a strong reversal -- the frozen-tension step is inaccurate;
    docs/performance.md.)"""
    sc = modes.Scene(shape=modes.Ellipse(axis_ratio=0.8, angle=0.4, seed_amplitude=1e-6),
                     flow=modes.Steady(chi=5.0), M=64, t_end=0.5)  # fmt: skip
    sig_hi = 2 * 5.0 / 0.139 - 2.5  # steady tension, the largest of the run
    lim = modes.stable_dt(sc, "euler", sig_hi)
    n = round(sc.t_end / (100 * lim))
    ref = modes.simulate(sc, "rk4", sc.t_end / (200 * n), save_every=200)
    assert ref.success
    for project in (False, True):
        r = modes.simulate(sc, "etd2", sc.t_end / n, project=project)
        assert r.success
        assert np.max(np.abs(r.p - ref.p)) < 0.01 * np.max(np.abs(ref.p))
    eu = modes.simulate(sc, "euler", sc.t_end / n)
    assert eu.status == 1
