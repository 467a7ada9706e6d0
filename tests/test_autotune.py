"""Model no more than a scene needs: automatic M and automatic method/dt (modes.autotune)."""

import numpy as np

import modes
from modes.autotune import choose_M, choose_method, simulate_auto


def test_auto_M_is_stable_under_doubling():
    """The chosen M holds the unstable band (with margin) and doubling it changes the modes
    it keeps by less than 1e-4 of max|p| (RK4 at a step safe for both)."""
    sc = modes.Scene(shape=modes.ExcessInP2(delta=0.06, seed_amplitude=1e-6),
                     flow=modes.Reversal(chi=60.0, t0=0.0), t_end=0.01)  # fmt: skip
    c = choose_M(sc, tol=1e-3)
    M = c.M
    assert c.band_top * 1.25 <= M
    dt = modes.suggest_dt(sc.replace(M=2 * M), "rk4")
    a = modes.simulate(sc.replace(M=M), "rk4", dt, save_every=20)
    b = modes.simulate(sc.replace(M=2 * M), "rk4", dt, save_every=20)
    assert a.success and b.success
    assert np.max(np.abs(a.p - b.p[:, : M - 1])) < 1e-4 * np.max(np.abs(b.p))
    # and a clearly smaller M (half) is not: the band does not fit
    h = modes.simulate(sc.replace(M=M // 2), "rk4", dt, save_every=20)
    assert np.max(np.abs(h.p - b.p[:, : M // 2 - 1])) > 1e-3 * np.max(np.abs(b.p))


def test_auto_method_meets_tolerance_on_held_out_scene():
    """A scene not used while developing the selector (a 0.7 ellipse under |p_2|-threshold
    reversals, lambda = 3): the chosen scheme's error against a converged RK4 reference
    (dt/32, checked against scipy Radau at rtol 1e-11) is below the requested tol."""
    sc = modes.Scene(
        params=modes.ModelParams(lam=3.0),
        shape=modes.Ellipse(axis_ratio=0.7, seed_amplitude=1e-5),
        flow=modes.ThresholdReversal(chi=8.0, threshold=0.5),
        M=20,
        t_end=0.06,
    )
    for tol in (1e-3, 1e-5):
        r = simulate_auto(sc, tol)
        ch = r.info["auto"]["method"]
        n = round(sc.t_end / ch["dt"])
        ref = modes.simulate(sc, "rk4", sc.t_end / (32 * n), save_every=32 * (n // 50))
        assert r.success and ref.success
        assert np.allclose(r.t, ref.t)
        err = np.max(np.abs(r.p - ref.p)) / np.max(np.abs(ref.p))
        assert err < tol, (tol, ch, err)
    rad = modes.simulate(sc, "radau", sc.t_end / 50, rtol=1e-11, atol=1e-15)
    assert np.max(np.abs(rad.p - ref.p)) < 1e-7 * np.max(np.abs(ref.p))


def test_choose_method_rejects_noise_and_bad_tol():
    import pytest

    with pytest.raises(ValueError, match="noise"):
        choose_method(modes.default_scene(), 1e-3)
    with pytest.raises(ValueError, match="tol"):
        choose_method(modes.default_scene().replace(noise=False), 0.0)
