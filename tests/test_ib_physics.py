"""Physics of the IB vesicle against the linear mode model (docs/ibcheck.md 6).

Expected numbers come from docs/model.md (lambda = 1), never from ibcheck itself.
Grids are chosen so each check passes honestly; measured errors are quoted next to the
tolerances (from benchmarks/results/ib_relax.csv and the runs of these tests).
"""

import math

import numpy as np
import pytest

from ibcheck import simulate
from ibcheck.convergence import refinement_areas
from modes.scene import Ellipse, ExcessInP2, FromArray, ModelParams, Scene, Steady


def linear_rate(m: int, s0: float) -> float:
    """docs/model.md "Forces and mobility": |m| (m^2 - 3/2 + s0) / (2 (1 + lambda)), lambda = 1."""
    return m * (m * m - 1.5 + s0) / 4.0


def fitted_rate(
    m: int, n: int, N: int, box: float, s0: float = 2.0, decay: float = 0.4, **kw: object
) -> float:
    M = max(m + 2, 6)
    v = np.zeros(M - 1, complex)
    v[m - 2] = 1e-3
    T = decay / linear_rate(m, s0)
    sc = Scene(shape=FromArray(values=tuple(v)), M=M, t_end=T)
    se = 5 if kw.get("scheme", "midpoint") == "midpoint" else 1
    r = simulate(sc, n=n, N=N, box=box, pretension=s0, save_every=se, **kw)
    assert r.ok, r.message
    # springs carry the prescribed tension: sigma_hat measured by eq. (A.12) within 2.5 %
    assert abs(np.mean(r.tension) - s0) < 0.025 * s0
    sel = r.t >= 0.1 * T
    return -np.polyfit(r.t[sel], np.log(np.abs(r.modes[sel, m - 2])), 1)[0]


@pytest.mark.parametrize("m", [3, 4])
def test_relaxation_rate_within_2_percent(m: int) -> None:
    # h = R/32, box 8 R: measured errors -0.96 % (m = 3), -1.75 % (m = 4). For m >= 3 the
    # periodic images do not change the rate (box 8 and 16 agree to 1e-5).
    k = fitted_rate(m, n=256, N=256, box=8.0)
    assert abs(k / linear_rate(m, 2.0) - 1) < 0.02


@pytest.mark.parametrize("scheme", ["ros2", "trap"])
def test_relaxation_rate_semi_implicit(scheme: str) -> None:
    # The same check (m = 3, h = R/32, box 8, tolerance 2 %) with the semi-implicit schemes at
    # their default step (since docs/ibcheck.md 3d the adaptive one, started from 0.15 / the
    # fastest linear rate of 3b), many times the explicit one here: the rate is a property of
    # the spatial discretization, so it must not move by more than the 2 % tolerance.
    k = fitted_rate(3, n=256, N=256, box=8.0, scheme=scheme)
    assert abs(k / linear_rate(3, 2.0) - 1) < 0.02


def test_relaxation_rate_m2_box16() -> None:
    # m = 2 feels the periodic array: err ~ err_h + b (R/L)^2 with b ~ 6 (ib_relax_fit.json),
    # -2.4 % from the box alone at L = 16 R. Measured -3.8 % at h = R/16 over a decay by
    # e^-0.2 (-4.1 % over e^-0.4, ib_relax.csv); tolerance 5 %.
    # The 2 % check (box 32, h = R/32) is the slow test below.
    k = fitted_rate(2, n=256, N=256, box=16.0, decay=0.2)
    assert abs(k / linear_rate(2, 2.0) - 1) < 0.05


@pytest.mark.slow
def test_relaxation_rate_m2_within_2_percent_large_box() -> None:
    k = fitted_rate(2, n=1024, N=256, box=32.0)
    assert abs(k / linear_rate(2, 2.0) - 1) < 0.02


def _dt_stable_of(sc: Scene, **grid: float) -> float:
    g = {"n": 128, "N": 128, "box": 16.0, "stretch_tol": 1e-4, **grid}
    return simulate(sc.replace(t_end=1e-9), **g, dt=1e-9).info["dt_stable"]


@pytest.mark.parametrize("scheme", ["midpoint", "ros2"])
def test_inclined_vesicle_turns_toward_axis(scheme: str) -> None:
    # p_2 = |p_2| e^{-2 i theta}, theta = 45 deg: Re p_2 = 0 so sigma_hat = -5/2, E_2 = 0 and
    # dp_2/dt = chi (docs/model.md "Applied flow"): d arg(p_2)/dt = chi / |p_2| (arg p_2 goes
    # from -pi/2 toward 0, i.e. the long axis turns toward x at chi / (2 |p_2|)).
    # Measured +1.0 % at n = 256, N = 128, box 32 (+1.8 % at n = 128, box 16); tolerance 3 %.
    chi = 1.0
    sc = Scene(
        shape=ExcessInP2(delta=0.0587, angle=math.pi / 4), flow=Steady(chi=chi), t_end=0.004, M=8
    )
    # ros2 (docs/ibcheck.md 3b) at 20 x the explicit stable step, same tolerance
    kw = (
        {}
        if scheme == "midpoint"
        else {"scheme": scheme, "dt": 20 * _dt_stable_of(sc, n=256, box=32.0, stretch_tol=None)}
    )
    r = simulate(sc, n=256, N=128, box=32.0, save_every=2 if scheme == "midpoint" else 1, **kw)
    assert r.ok, r.message
    ph = np.unwrap(np.angle(r.modes[:, 0]))
    assert abs(ph[0] + math.pi / 2) < 1e-3
    rate = np.polyfit(r.t, ph, 2)[1]
    assert abs(rate / (chi / abs(r.modes[0, 0])) - 1) < 0.03
    # and the inclination angle of the gyration tensor decreases from 45 deg
    assert r.angle[0] == pytest.approx(math.pi / 4, abs=1e-3) and r.angle[-1] < r.angle[0]


def test_aligned_vesicle_tension_within_3_percent() -> None:
    # as below, at the documented grid n = 256, N = 128, box 32 (h = R/8): measured +1.4 %
    # over t in (0.002, 0.004] and +2.3 % over (0.004, 0.006] (ib_flow.csv); tolerance 3 %.
    chi = 1.0
    sc = Scene(shape=ExcessInP2(delta=0.0587), flow=Steady(chi=chi), t_end=0.006, M=8)
    r = simulate(sc, n=256, N=128, box=32.0, save_every=5, stretch_tol=1e-4)
    assert r.ok
    for a, b in ((0.002, 0.004), (0.004, 0.006)):
        sel = (r.t > a) & (r.t <= b)
        pred = np.mean(2 * chi / np.abs(r.modes[sel, 0]) - 2.5)
        assert abs(np.mean(r.tension[sel]) / pred - 1) < 0.03


@pytest.mark.parametrize("scheme", ["midpoint", "ros2", "trap"])
def test_aligned_vesicle_tension_coarse(scheme: str) -> None:
    # aligned p_2 (Re p_2 > 0): the shape holds and sigma_hat = (1 + lambda) chi / |p_2| - 5/2
    # (docs/model.md "Tension"). Stiff springs (stretch_tol 1e-4) so the length constraint
    # settles fast. Measured at n = 128, box 16, t in (0.002, 0.004]: +4.8 %, t in (0.004, 0.006]:
    # +5.9 %; the m = 2 mobility error of the IB (box images + kernel width) enters directly.
    # Tolerance 8 % here; the 3 % grid is documented in docs/ibcheck.md (benchmarks/ib_flow.py).
    chi = 1.0
    sc = Scene(shape=ExcessInP2(delta=0.0587), flow=Steady(chi=chi), t_end=0.006, M=8)
    # ros2 and trap (docs/ibcheck.md 3b, 3c) at 20 x the explicit stable step: the same
    # tolerances
    kw = {} if scheme == "midpoint" else {"scheme": scheme, "dt": 20 * _dt_stable_of(sc)}
    r = simulate(sc, n=128, N=128, box=16.0, save_every=5 if scheme == "midpoint" else 1,
                 stretch_tol=1e-4, **kw)  # fmt: skip
    assert r.ok, r.message
    sel = r.t > 0.002
    p2 = np.abs(r.modes[sel, 0])
    pred = np.mean(2 * chi / p2 - 2.5)
    assert abs(np.mean(r.tension[sel]) / pred - 1) < 0.08
    assert np.max(np.abs(p2 / abs(r.modes[0, 0]) - 1)) < 0.01  # holds its shape
    # the tension part of the local stretch is ~4.5e-5; node-scale irregularity of the
    # interpolated velocity (h = R/8) adds up to ~1.2e-4 more: measured max 1.6e-4
    assert np.max(r.stretch) < 2e-4


def test_area_converges_in_time_order_two() -> None:
    # |A(dt) - A(dt/2)| over four halvings (dt exactly halved); order from the measured
    # differences: measured 1.58, 2.10, 2.09. Accept the last two in [1.8, 2.3].
    sc = Scene(shape=Ellipse(axis_ratio=0.8), t_end=0.01, M=8)
    A, ok = refinement_areas(sc, levels=5, n0=31, n=32, N=64, box=4.0)
    assert ok.all()
    d = np.abs(np.diff(A[0]))
    order = np.log2(d[:-1] / d[1:])
    assert np.all((order[1:] > 1.8) & (order[1:] < 2.3)), order


def test_small_excess_ellipse_relaxes_and_conserves() -> None:
    # axis ratio 0.95 (Delta ~ 3.1e-3): no flow. The shape relaxes toward the equilibrium of
    # its excess length, nearly circular: p_2 holds the excess, p_4 decays, and the tension goes
    # to the mode-model value for a p_2-only shape, sigma_hat = -Gamma_2 / A_2 = -5/2
    # (docs/model.md "Tension"). Springs must be stiff against Delta: a strain eps changes
    # Delta by 2 pi eps, so stretch_tol = 2e-5 here (with 1e-3, p_2 loses 6 % by t = 0.1).
    # Measured: p_2 -0.3 %, p_4 0.613e-3 -> 0.53e-3, sigma -2.47, area +2e-7, length -4e-6.
    sc = Scene(shape=Ellipse(axis_ratio=0.95), t_end=0.05, M=8)
    r = simulate(sc, n=32, N=64, box=4.0, save_every=200, stretch_tol=2e-5)
    assert r.ok
    p = np.abs(r.modes)
    assert p[-1, 2] < 0.9 * p[0, 2] and np.all(np.diff(p[:, 2]) < 0)  # p_4 decays
    assert abs(p[-1, 0] / p[0, 0] - 1) < 0.01  # p_2 keeps the excess length
    assert abs(r.tension[-1] / -2.5 - 1) < 0.03
    assert abs(r.area[-1] / r.area[0] - 1) < 1e-5
    assert abs(r.length[-1] / r.length[0] - 1) < 1e-4


def test_large_excess_ellipse_becomes_biconcave() -> None:
    # axis ratio 0.4 (Delta = 0.994, thesis Fig. 3.1 / A.1): the relaxed shape is biconcave,
    # its half-width on the short axis drops below its maximum half-width. Measured at
    # t = 0.38: 0.5785 vs 0.5823 (0.7 %), at t = 2: 0.5705 vs 0.5837 (2.3 %); at t = 0 the
    # ellipse is widest on its axis.
    sc = Scene(shape=Ellipse(axis_ratio=0.4), t_end=0.6, M=16)
    r = simulate(sc, n=64, N=128, box=8.0, save_every=500)
    assert r.ok

    def widths(k: int) -> tuple[float, float]:
        X, Y = r.X[k] - r.cx[k], r.Y[k] - r.cy[k]
        return np.max(np.abs(Y[np.abs(X) < 0.1])), np.max(np.abs(Y))

    w0, wmax = widths(0)
    assert w0 == pytest.approx(wmax, rel=1e-6)
    w0, wmax = widths(len(r.t) - 1)
    assert w0 < 0.995 * wmax
    assert abs(r.area[-1] / r.area[0] - 1) < 2e-5


def test_stochastic_same_noise_refinement_converges() -> None:
    # Same Brownian path at every dt (each half-step increment is the sum of 2^k finer ones).
    # The pathwise area differences must shrink: measured rms over 4 seeds (benchmarks/
    # ib_convergence.py) 8.3e-6, 4.1e-6, 2.0e-6 (orders 1.03, 1.05), then ~0.25 at smaller dt
    # (strong order 1/2 of the midpoint rule for this non-commutative multiplicative noise; the
    # thesis's order 2, Table A.1, is not reproduced). The rms over 4 seeds is itself noisy,
    # so the check is on two refinements together: d(dt/4, dt/8) < d(dt, dt/2) / 2 (measured
    # ratio 4.2). With inconsistent increments the differences do not shrink at all.
    sc = Scene(
        params=ModelParams(theta=0.01), shape=Ellipse(axis_ratio=0.8), t_end=0.01, M=8, noise=True
    )
    A, ok = refinement_areas(sc, (0, 1, 2, 3), levels=4, finest=5, n=32, N=64, box=4.0)
    assert ok.all()
    d = np.sqrt(np.mean(np.diff(A, axis=1) ** 2, axis=0))
    assert d[2] < 0.5 * d[0], d


def constraint_tension(p: np.ndarray) -> np.ndarray:
    """docs/model.md "Tension" without flow: sigma_hat = -sum (m^2-1) Gamma_m |p_m|^2 /
    sum (m^2-1) A_m |p_m|^2, A_m = m/4, Gamma_m = m (m^2 - 3/2)/4 (lambda = 1)."""
    m = np.arange(2, p.shape[-1] + 2)
    w, A, G = m * m - 1.0, m / 4.0, m * (m * m - 1.5) / 4.0
    a2 = np.abs(p) ** 2
    return -np.sum(w * G * a2, axis=-1) / np.sum(w * A * a2, axis=-1)


@pytest.mark.parametrize("scheme", ["midpoint", "ros2", "trap"])
def test_two_modes_exchange_excess_length(scheme: str) -> None:
    # p_2 = p_3 = 0.03 on a circle, no flow: the length constraint makes sigma_hat negative
    # (-6.5 at t = 0), p_3 decays and hands its excess length to p_2, which grows. The spring
    # tension must follow the constraint value of the measured modes; measured at
    # n = 64, N = 128, box 8: within 1 % for t > 0.02 (ib_exchange_n64_N128_L8.json: mean
    # -5.532 vs -5.527 over t in (0.02, 0.3]). Tolerance 3 %. The modes exchange at the IB's own
    # (10-15 % slower at h = R/8) rates, see docs/ibcheck.md.
    v = np.zeros(5, complex)
    v[0] = v[1] = 0.03
    sc = Scene(shape=FromArray(values=tuple(v)), M=6, t_end=0.04)
    # the semi-implicit schemes at dt = 2e-4, 25 x the explicit stable step (8.1e-6): their
    # default step here (0.15 / the fastest linear rate of m <= 6, 258 x) is refused by the
    # runs themselves (ros2: the stretch guard at step 1 with these stiff springs; trap:
    # status 4, naming dt <= 2.4e-4), so the check is made at a step they accept
    se, dt = (500, None) if scheme == "midpoint" else (10, 2e-4)
    r = simulate(sc, n=64, N=128, box=8.0, stretch_tol=2e-5, save_every=se, scheme=scheme,
                 dt=dt)  # fmt: skip
    assert r.ok, r.message
    a = np.abs(r.modes)
    assert a[-1, 0] > a[0, 0] * 1.02 and a[-1, 1] < a[0, 1] * 0.98
    sel = r.t > 0.02
    s_model = constraint_tension(r.modes[sel, :2])
    assert np.max(np.abs(r.tension[sel] / s_model - 1)) < 0.03
    d = r.length / r.R - 2 * np.pi
    assert abs(d[-1] / d[0] - 1) < 0.01  # the excess length is kept
