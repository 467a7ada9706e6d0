"""Permeable membrane in ibcheck (docs/ibcheck_permeable.md; issue 4, ibcheck half).

Expected numbers come from docs/model.md 6 / docs/permeable.md (the m = 0 law, van 't Hoff's
equilibrium, the permeation mobility psi) or from `modes.simulate` of the same scene, never
from ibcheck itself. Full curves: python benchmarks/ib_permeable.py --scene a|b|d.
"""

from __future__ import annotations

import numpy as np
import pytest

import ibcheck
import modes
from ibcheck.permeation import PERMEATION, chord_frame, permeation_velocity, polygon_area
from ibcheck.schemes import midpoint_step
from ibcheck.setup import make_dynamics
from ibcheck.solve import IBSettings, simulate_permeable
from modes import geometry
from modes.osmosis import ExponentialDecay, VantHoff
from modes.scene import Ellipse, ExcessInP2, ModelParams, Scene, Steady

SMALL = dict(n=32, N=64, box=4.0)  # h = R/8, the grid of ibcheck's own fast tests


def _scene(psi: float, law=None, **kw) -> Scene:  # noqa: ANN001
    params = ModelParams(psi=psi, theta=kw.pop("theta", 0.0))
    return Scene(params=params, shape=kw.pop("shape", Ellipse(axis_ratio=0.8)), osmosis=law, **kw)


@pytest.mark.parametrize("noise", [False, True])
def test_psi_zero_is_the_impermeable_run(noise: bool) -> None:
    # psi = 0 (an osmotic law present, which then acts on nothing): every saved array equal
    # to ibcheck.simulate's, bit for bit, deterministic and with thermal noise.
    sc = _scene(0.0, ExponentialDecay(Pi0=100.0, k=10.0), t_end=0.004, noise=noise,
                theta=0.01 if noise else 0.0, flow=Steady(chi=1.0))  # fmt: skip
    a = ibcheck.simulate(sc, save_every=5, seed=3, **SMALL)
    b = simulate_permeable(sc, save_every=5, seed=3, **SMALL)
    assert a.info["nsteps"] == b.info["nsteps"] > 5
    for k in ("t", "X", "Y", "modes", "area", "tension"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="psi"):
        ModelParams(psi=-1e-3)
    sc = _scene(0.01, VantHoff(c_out=10.0, c_in0=9.0), t_end=1e-3)
    bad = sc.replace(params=ModelParams())
    object.__setattr__(bad.params, "psi", -0.5)  # bypass ModelParams' own check
    with pytest.raises(ValueError, match="psi"):
        simulate_permeable(bad, **SMALL)
    object.__setattr__(bad.params, "psi", float("nan"))
    with pytest.raises(ValueError, match="psi"):
        simulate_permeable(bad, **SMALL)
    with pytest.raises(ValueError, match="permeation"):
        simulate_permeable(sc, permeation="tangential", **SMALL)
    with pytest.raises(ValueError, match="lam"):
        simulate_permeable(sc.replace(params=ModelParams(psi=0.01, lam=2.0)), **SMALL)
    with pytest.raises(ValueError, match="resume_from"):
        simulate_permeable(sc, resume_from="no-such-checkpoint.npz", **SMALL)
    with pytest.raises(ValueError, match="c_out"):
        VantHoff(c_out=-1.0, c_in0=1.0)
    with pytest.raises(ValueError, match="Pi0"):
        ExponentialDecay(Pi0=-1.0, k=1.0)
    with pytest.raises(ValueError, match="osmosis"):
        Scene(osmosis=3.0)  # type: ignore[arg-type]


def test_quiescent_shrinkage_follows_modes() -> None:
    # Scene (a) of docs/ibcheck_permeable.md 6, shortened: ellipse 0.8 (Delta = 0.06), psi = 0.002,
    # Pi = 100 exp(-10 t), n = 64, N = 128, box 8. Expected: R(t) of modes.simulate (the m = 0 law
    # of docs/model.md 6 with the length-constraint tension, exact mobility). Tolerance 3 % on
    # the shrinkage 1 - R for t >= 0.05 (measured <= 0.6 %): the IB's m = 2 relaxes 14.5 % slower
    # at h = R/8, box 8 (docs/ibcheck.md 6), which shifts the constraint tension (-19 at the
    # start, i.e. 19 % of the driving Pi) by ~2 and the shrinkage rate by ~3 % at most; the
    # springs must first compress to carry that tension (relative strain ~5e-4), so before
    # t ~ 0.01 the IB shrinks up to 7 % faster (not asserted).
    sc = _scene(0.002, ExponentialDecay(Pi0=100.0, k=10.0), t_end=0.15)
    ref = modes.simulate(sc, "rk2", 1e-4, save_every=10)
    r = simulate_permeable(sc, n=64, N=128, box=8.0, save_every=100)
    assert r.ok, r.message
    sel = r.t >= 0.05
    R_ref = np.interp(r.t[sel], ref.t, ref.R)
    rel = (1.0 - r.R[sel]) / (1.0 - R_ref) - 1.0
    assert np.all(np.abs(rel) < 0.03), rel
    assert 1.0 - r.R[-1] > 0.01  # it did shrink (by 1.2 %)
    # the area is the polygon's: R = sqrt(A / pi), and the pressure was recorded
    assert np.allclose(r.R, np.sqrt(r.area / np.pi), rtol=1e-12)
    Pi = np.asarray(r.info["Pi"])
    assert np.allclose(Pi, 100.0 * np.exp(-10.0 * r.t), rtol=1e-12)
    # the m = 0 law of docs/model.md 6 (docs/permeable.md 8, "to check first") with the IB's own
    # tension, sigma_hat = sigma_spring rho^2: dR/dt = psi [rho^-3 (1/2 - sigma_hat) - Pi].
    # Interior points after the spring load-up; measured +1.5 to +2.0 % (O(|p_2|^2) = 4 %
    # corrections to the circle's normal force are not in the law); asserted 5 %.
    dR = np.gradient(r.R, r.t)
    law = 0.002 * (r.R**-3 * (0.5 - r.tension * r.R**2) - Pi)
    inner = slice(2, -1)
    assert np.all(np.abs(dR[inner] / law[inner] - 1.0) < 0.05), dR[inner] / law[inner]


def test_vanthoff_final_area() -> None:
    # van 't Hoff, c_out = 1000, c_in0 = 950: the shrinkage stops at A / A0 = c_in0 / c_out =
    # 0.95 (modes/osmosis.py; docs/permeable.md 3), shifted up by the bending/tension pressure
    # (1/2 - sigma) / c_out ~ 0.3 % once sigma -> -5/2. Asserted within 1 % (measured 0.9541
    # at t = 0.2).
    sc = _scene(0.02, VantHoff(c_out=1000.0, c_in0=950.0), t_end=0.2)
    r = simulate_permeable(sc, save_every=100, **SMALL)
    assert r.ok, r.message
    assert abs(r.area[-1] / np.pi / 0.95 - 1.0) < 0.01
    # Pi: 50 -> the bending/tension pressure rho^-3 (1/2 - sigma) (measured 4.3, sigma = -3.3
    # still relaxing toward -5/2 with the shape)
    assert 0.0 < r.info["Pi"][-1] < 0.2 * 50.0
    assert np.all(np.diff(r.area) < 0.0)


def test_normal_vs_full_permeation() -> None:
    # docs/ibcheck_permeable.md 2. (i) At one state the two differ by psi (F . t) t / ds, a
    # purely tangential velocity (chord frame): the area rates sum_i n_i ds_i . V_i agree to
    # round-off. (ii) The full vector adds the tangential spring stiffness: lam_max ~
    # psi (4 k_s + 16 kappa / ds^3) / ds (zigzag bound) sets dt_stable (within 15 %).
    # (iii) Over a run the areas agree to 1e-3 of the shrinkage while the edge tensions of the
    # full version are more uniform (tangential slip relaxes tension gradients).
    sc = _scene(0.002, ExponentialDecay(Pi0=100.0, k=10.0), t_end=0.05)
    s = IBSettings(**SMALL)
    st, X, Y, _, _ = make_dynamics(sc, s)
    FX, FY = st.forces(X, Y)
    Pi = 100.0
    vn = permeation_velocity(X, Y, FX, FY, 0.002, Pi, False)
    vf = permeation_velocity(X, Y, FX, FY, 0.002, Pi, True)
    nx, ny, ds = chord_frame(X, Y)
    dvn = (vf[0] - vn[0]) * nx + (vf[1] - vn[1]) * ny
    assert np.max(np.abs(dvn)) < 1e-12 * np.max(np.abs(vn[0]))
    assert np.max(np.hypot(vf[0] - vn[0], vf[1] - vn[1])) > 1e-3 * np.max(np.abs(vn[0]))
    rate_n = float(np.sum(ds * (nx * vn[0] + ny * vn[1])))
    rate_f = float(np.sum(ds * (nx * vf[0] + ny * vf[1])))
    assert abs(rate_f - rate_n) < 1e-12 * abs(rate_n)
    assert np.isclose(np.sum(nx * ds), 0.0, atol=1e-12)  # sum of grad A over a closed curve
    eps = 1e-7  # n ds is the gradient of the polygon area
    assert abs((polygon_area(X + eps * nx, Y + eps * ny) - polygon_area(X, Y)) / eps
               - np.sum(ds)) < 1e-5 * np.sum(ds)  # fmt: skip

    runs = {p: simulate_permeable(sc, s, permeation=p, dt=4e-5, save_every=50)
            for p in PERMEATION}  # fmt: skip
    a, b = runs["normal"], runs["full"]
    dsm = float(np.mean(np.hypot(np.diff(X), np.diff(Y))))
    lam = 0.002 * (4.0 * b.info["k_spring"] + 16.0 / dsm**3) / dsm
    assert abs(b.info["dt_stable"] * lam / 2.0 - 1.0) < 0.15
    assert b.info["dt_stable"] < 0.6 * a.info["dt_stable"]
    assert np.max(np.abs(a.area - b.area)) < 1e-3 * (np.pi - a.area[-1])
    std = {}
    for p, r in runs.items():
        e = np.hypot(np.roll(r.X[-1], -1) - r.X[-1], np.roll(r.Y[-1], -1) - r.Y[-1])
        std[p] = float(np.std(r.info["k_spring"] * (e - r.info["dL"])))
    assert std["full"] < 0.7 * std["normal"], std


@pytest.mark.parametrize("permeation", PERMEATION)
def test_permeation_noise_increment(permeation: str) -> None:
    # Fluctuation-dissipation of the permeation alone (fluid=False; docs/ibcheck_permeable.md
    # 3): the node noise sqrt(2 kT psi / ds_i) dW_i n_i gives each mode the increment variance
    # E|dp_m|^2 = 2 psi Theta dt (the permeable mobility psi of docs/model.md 6, beta_m -> psi);
    # modes_from_curve is spectral in the node index, so its transfer of node displacements is
    # 1 for m <= N/2 - 2 (the linear-in-phi interpolation it replaced multiplied the power by
    # sinc^4(m pi / N)). One step from a circle, noisy minus
    # deterministic, 3000 samples: each mode's mean has a 1.8 % sampling sd, the pooled m = 2..12
    # mean 0.6 %; asserted pooled within 3 %, each within 10 % (measured with 6000 samples:
    # pooled 0.992 (normal) and 0.995 (full) +- 0.004, per mode 0.971-1.028; with the old
    # extraction and sinc^4, 1.000). The tangential part of "full" does not move p_m at first
    # order.
    th, psi, M = 0.01, 1.0, 12  # N = 64 nodes (SMALL)
    sc = _scene(psi, VantHoff(c_out=1000.0, c_in0=1000.0), shape=Ellipse(axis_ratio=1.0),
                theta=th, noise=True, M=M)  # fmt: skip
    s = IBSettings(**SMALL)
    st, X, Y, _, _ = make_dynamics(sc, s, permeation, fluid=False)
    det = make_dynamics(sc.replace(noise=False), s, permeation, fluid=False)[0]
    dt = 0.05 * st.stable_dt(X, Y)[0]
    rng = np.random.default_rng(2)
    p_det = geometry.modes_from_curve(*midpoint_step(det, X, Y, 0.0, dt, lambda t: 0.0, rng), M)[0]
    acc = np.zeros(M - 1)
    n = 3000
    for _ in range(n):
        Xn, Yn = midpoint_step(st, X, Y, 0.0, dt, lambda t: 0.0, rng)
        acc += np.abs(geometry.modes_from_curve(Xn, Yn, M)[0] - p_det) ** 2
    ratio = acc / n / (2.0 * psi * th * dt)
    assert abs(ratio.mean() - 1.0) < 0.03, ratio
    assert np.all(np.abs(ratio - 1.0) < 0.10), ratio


@pytest.mark.slow
def test_equipartition_fluid_and_permeation() -> None:
    # <|p_m|^2> = Theta / E_m(sigma), E_m = (m^2 - 1)(m^2 - 3/2 + sigma) (docs/model.md), sigma
    # the mean spring tension, with fluid + normal permeation (psi = 0.1: 37 % of the m = 2
    # mobility, 83 % of m = 12's) and both noises; van 't Hoff c_out = c_in0 = 1000 pins the area.
    # Without the permeation noise the ratios would be beta_m / (beta_m + psi) = 0.48 (m = 3) to
    # 0.17 (m = 12). Measured (benchmarks/ib_permeable.py --scene fdt, 6 tau, ~3 min): 0.97-1.06
    # for m = 3..12 (block stderr 9 % at m = 3 down to 1-2 %), sigma = 0.72.
    th, M = 0.01, 12
    sc = Scene(params=ModelParams(theta=th, psi=0.1), shape=ExcessInP2(delta=0.006), noise=True,
               t_end=6.0, M=M, osmosis=VantHoff(c_out=1000.0, c_in0=1000.0))  # fmt: skip
    r = simulate_permeable(sc, save_every=20, seed=1, M=M, **SMALL)
    sel = r.t >= 0.5
    P = np.mean(np.abs(r.modes[sel]) ** 2, axis=0)
    s = float(np.mean(r.tension[sel]))
    m = np.arange(2, M + 1)
    ratio = P / (th / ((m * m - 1) * (m * m - 1.5 + s)))
    assert np.all(np.abs(ratio[1:] - 1.0) < 0.15), ratio  # m = 3..12
    assert abs(np.mean(ratio[1:]) - 1.0) < 0.05, ratio
