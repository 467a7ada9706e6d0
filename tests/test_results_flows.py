"""Results (save/load, frames, seeds), flow protocols, scipy cross-check, bad input."""

import math

import numpy as np
import pytest

import modes
from modes.result import Result


def _small(noise=False, **kw):
    base = dict(shape=modes.ExcessInP2(delta=0.06, seed_amplitude=1e-4),
                flow=modes.Reversal(chi=5.0, t0=0.01), M=12, t_end=0.05, noise=noise,
                params=modes.ModelParams(theta=1e-3 if noise else 0.0))  # fmt: skip
    base.update(kw)
    return modes.Scene(**base)


def test_save_load_identical(tmp_path):
    """The .npz loads with allow_pickle=False (no object arrays), each stored array equals the
    result's bit for bit (int64 patterns, so NaN or -0.0 would count), and Result.load gives
    the same arrays, scene and settings back."""
    r = modes.simulate(_small(noise=True), "heun", 2e-5, save_every=10, seed=3)
    r.save(tmp_path / "run")
    keys = ("t", "m", "p", "sigma", "sigma_avg", "chi", "delta", "reversal_times")
    with np.load(tmp_path / "run.npz", allow_pickle=False) as z:
        assert sorted(z.files) == sorted(keys)
        for k in keys:
            a, b = np.asarray(getattr(r, k)), z[k]
            assert a.dtype == b.dtype and a.shape == b.shape, k
            assert b.dtype != object, k
            assert a.tobytes() == b.tobytes(), k
    q = Result.load(tmp_path / "run.npz")
    for k in keys:
        assert getattr(r, k).tobytes() == getattr(q, k).tobytes(), k
    assert q.scene == r.scene and q.method == r.method and q.seed == 3
    assert q.status == r.status and q.dt == r.dt and q.drift_tol == r.drift_tol


def test_to_frame_tidy():
    r = modes.simulate(_small(), "rk2", 2e-5, save_every=100)
    df = r.to_frame()
    assert list(df.columns) == ["t", "m", "re", "im", "abs"]
    assert len(df) == len(r.t) * (r.scene.M - 1)
    row = df[(df.m == 4)].iloc[-1]
    assert row.re == r.mode(4)[-1].real and row.im == r.mode(4)[-1].imag


def test_same_seed_same_numbers_and_independent_streams():
    sc = _small(noise=True)
    a = modes.simulate(sc, "heun", 2e-5, seed=11)
    b = modes.simulate(sc, "heun", 2e-5, seed=11)
    c = modes.simulate(sc, "heun", 2e-5, seed=12)
    assert np.array_equal(a.p, b.p) and not np.array_equal(a.p, c.p)
    e3 = modes.simulate_ensemble(sc, 3, "heun", 2e-5, seed=5)
    e5 = modes.simulate_ensemble(sc, 5, "heun", 2e-5, seed=5)
    assert np.array_equal(e3.p, e5.p[:3])  # realization i does not depend on n
    assert not np.array_equal(e5.p[0], e5.p[1])


def test_threshold_reversals_recorded_and_consistent():
    """Rule "rearm": reversal each time |p_2| rises through C_h after having fallen below it."""
    delta = 0.06
    flow = modes.ThresholdReversal(
        chi=10.0, threshold=0.6, relative=True, t_first=0.0, rule="rearm"
    )  # the rule this test spells out
    sc = modes.Scene(shape=modes.ExcessInP2(delta=delta, seed_amplitude=1e-3), flow=flow,
                     M=16, t_end=0.3)  # fmt: skip
    r = modes.simulate(sc, "rk4", 5e-6, save_every=1)
    assert r.success
    C = 0.6 * math.sqrt(delta / 3)
    rev = r.reversal_times
    assert rev[0] == 0.0 and len(rev) >= 3
    a2 = np.abs(r.mode(2))
    for tr in rev[1:]:
        i = int(np.searchsorted(r.t, tr))  # the step in which the crossing was located
        assert r.t[i - 1] < tr <= r.t[i]
        # crossed upward in that step (at its end the reversed flow has just begun to act)
        assert a2[i - 1] < C and a2[i] > C * (1 - 1e-3)
        seg = a2[(r.t > rev[0]) & (r.t < tr)]
        assert seg.min() < C  # it had fallen below since the previous reversal
    # the applied flow changes sign exactly at the recorded times
    flips = np.nonzero(np.sign(r.chi[1:]) != np.sign(r.chi[:-1]))[0] + 1
    assert np.array_equal(flips, np.searchsorted(r.t, rev[1:]))


def test_threshold_absolute_equals_relative():
    delta = 0.06
    rel = modes.ThresholdReversal(chi=10.0, threshold=0.6, relative=True)
    ab = modes.ThresholdReversal(chi=10.0, threshold=0.6 * math.sqrt(delta / 3), relative=False)
    sc = modes.Scene(shape=modes.ExcessInP2(delta=delta, seed_amplitude=1e-3), flow=rel,
                     M=10, t_end=0.1)  # fmt: skip
    a = modes.simulate(sc, "rk2", 5e-6, save_every=50)
    b = modes.simulate(sc.replace(flow=ab), "rk2", 5e-6, save_every=50)
    assert np.allclose(a.reversal_times, b.reversal_times)


def test_custom_callable_matches_reversal():
    sc = _small()
    t0, chi = 0.01, 5.0
    a = modes.simulate(sc, "rk4", 1e-5, save_every=10)
    b = modes.simulate(sc.replace(flow=modes.Custom(func=lambda t: chi if t < t0 else -chi)),
                       "rk4", 1e-5, save_every=10)  # fmt: skip
    assert np.max(np.abs(a.p - b.p)) < 1e-14
    assert np.array_equal(a.chi, b.chi)


def test_periodic_square_reversal_times():
    sc = _small(flow=modes.Periodic(chi=5.0, period=0.02), t_end=0.05)
    r = modes.simulate(sc, "rk2", 1e-5, save_every=1)
    assert np.allclose(r.reversal_times, [0.01, 0.02, 0.03, 0.04])


@pytest.mark.parametrize(
    "flow", [modes.Reversal(chi=5.0, t0=0.01), modes.ThresholdReversal(chi=10.0, threshold=0.6)]
)
def test_numba_rk4_agrees_with_scipy_radau(flow):
    """The kernel (RK4, dt = 2e-6) and scipy's Radau (rtol 1e-10) on the same scene."""
    sc = modes.Scene(shape=modes.ExcessInP2(delta=0.06, seed_amplitude=1e-3), flow=flow, M=10,
                     t_end=0.04)  # fmt: skip
    a = modes.simulate(sc, "rk4", 2e-6, save_every=500)
    b = modes.simulate(sc, "radau", 2e-6, save_every=500, rtol=1e-10, atol=1e-14)
    assert a.success and b.success
    assert np.allclose(a.t, b.t)
    assert np.max(np.abs(a.p - b.p)) < 1e-6 * np.max(np.abs(a.p))
    assert np.allclose(a.reversal_times, b.reversal_times, atol=1e-5)


@pytest.mark.parametrize(
    "make,word",
    [
        (lambda: modes.SIParameters(kappa=0), "kappa"),
        (lambda: modes.SIParameters(eta_out=-1), "eta_out"),
        (lambda: modes.ModelParams(lam=-0.1), "lam"),
        (lambda: modes.ExcessInP2(delta=0), "delta"),
        (lambda: modes.Scene(M=2), "M"),
        (lambda: modes.Scene(t_end=0), "t_end"),
        (lambda: modes.FromArray(values=(0.1, float("nan"))), "NaN"),
        (lambda: modes.ThresholdReversal(chi=1, threshold=0), "threshold"),
        (lambda: modes.simulate(modes.Scene(), "rk2", dt=0), "dt"),
        (lambda: modes.simulate(modes.Scene(), "nope", dt=1e-3), "method"),
        (
            lambda: modes.simulate(
                modes.Scene(M=3, shape=modes.FromArray(values=(0, 0))), "rk2", 1e-3
            ),
            "Delta",
        ),
        (
            lambda: modes.simulate(
                modes.Scene(noise=True, params=modes.ModelParams(theta=1e-3)), "rk2", 1e-3
            ),
            "deterministic",
        ),
    ],
)
def test_bad_input_names_the_argument(make, word):
    with pytest.raises(ValueError, match=word):
        make()


def test_si_conversion_round_trip():
    si = modes.SIParameters()
    assert abs(si.tau - 1e-3 * si.radius**3 / 1e-19) < 1e-12 * si.tau
    back = modes.SIParameters.from_model(si.chi, si.lam, si.theta, radius=si.radius)
    assert math.isclose(back.strain_rate, si.strain_rate, rel_tol=1e-12)
    assert math.isclose(back.temperature, si.temperature, rel_tol=1e-12)


def test_scene_toml_round_trip(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("""
name = "toml scene"
M = 16
t_end = 0.02
[params]
lam = 2.0
[shape]
kind = "ellipse"
axis_ratio = 0.7
[flow]
kind = "threshold"
chi = 4.0
threshold = 0.5
""")
    sc = modes.Scene.from_toml(str(p))
    assert sc.M == 16 and sc.params.lam == 2.0 and isinstance(sc.flow, modes.ThresholdReversal)
    assert modes.Scene.from_dict(sc.to_dict()) == sc
    q = tmp_path / "si.toml"
    q.write_text("""
M = 16
t_end_seconds = 0.3
[si]
strain_rate = 4.0
[shape]
kind = "ellipse"
[flow]
kind = "reversal"
t0_seconds = 0.25
""")
    s2 = modes.Scene.from_toml(str(q))
    si = modes.SIParameters()
    assert math.isclose(s2.flow.chi, si.chi) and math.isclose(s2.flow.t0, 0.25 / si.tau)
