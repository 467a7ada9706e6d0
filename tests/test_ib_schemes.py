"""ibcheck's time-stepping schemes (docs/ibcheck.md 3, 3b): one parametrized order test over the
registry, the semi-implicit schemes' stability gain where the explicit one blows up, agreement
of the two at the same dt, the accuracy status, and bad input.

Expected values come from theory (the declared order; a stable step bounded by the explicit
estimate) or from the other scheme run at the same or a finer step, never from stored numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ibcheck import SCHEMES, IBSettings, simulate
from modes.scene import Ellipse, Reversal, Scene, Steady
from modes.status import Status

# delta_tol=None: these tests judge the time stepping on the chi = 20 reversal (and
# relaxations) of a coarse grid with the default springs, whose excess length drifts by
# 0.13-0.29 (> the default delta_tol 0.1; the rule has its own test,
# tests/test_ib_delta_drift.py): the status asserted here is the time-step rule's alone
SMALL = dict(n=32, N=64, box=4.0, delta_tol=None)


def _flow_scene(t_end: float = 0.002, flow=None) -> Scene:  # noqa: ANN001
    return Scene(shape=Ellipse(axis_ratio=0.8), flow=flow or Steady(chi=20.0), t_end=t_end, M=8)


def _dt_stable(sc: Scene) -> float:
    return simulate(sc.replace(t_end=1e-9), **SMALL, dt=1e-9).info["dt_stable"]


def test_every_scheme_declares_its_order() -> None:
    for name, cls in SCHEMES.items():
        assert cls.info.name == name and cls.info.order >= 1 and cls.info.stochastic


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_deterministic_order(scheme: str) -> None:
    # Self-convergence on a smooth transient (the ellipse deforming toward its steady state in
    # chi = 20, springs carrying sigma ~ 290): errors of the end node positions and of |p_2|(t)
    # (max over 8 common save times; the area changes only by the kernel's leak, ~1e-10, and
    # is pre-asymptotic here: benchmarks/ib_semi_implicit.py quotes its order) at dt0 / 2^k,
    # k = 0..2, against dt0 / 16 of the same scheme; the fitted slope must be the declared order
    # within 0.3. dt0 = 0.4 of the explicit stable
    # step, so the same steps serve both schemes.
    sc = _flow_scene(0.0016)
    dts = _dt_stable(sc)
    n0 = 8 * math.ceil(sc.t_end / (0.4 * dts) / 8)
    runs = {}
    for k in (0, 1, 2, 4):
        nst = n0 * 2**k
        runs[k] = simulate(sc, **SMALL, scheme=scheme, dt=sc.t_end / nst, save_every=nst // 8)
        assert runs[k].ok, runs[k].message
    ref = runs[4]
    dts_k = [sc.t_end / (n0 * 2**k) for k in (0, 1, 2)]
    ea = [np.max(np.abs(runs[k].X[-1] - ref.X[-1])) for k in (0, 1, 2)]
    ep = [np.max(np.abs(np.abs(runs[k].modes[:, 0]) - np.abs(ref.modes[:, 0]))) for k in (0, 1, 2)]
    order = SCHEMES[scheme].info.order
    for e in (ea, ep):
        slope = np.polyfit(np.log(dts_k), np.log(e), 1)[0]
        assert abs(slope - order) < 0.3, (scheme, e, slope)


@pytest.mark.parametrize("scheme,tol", [("ros2", 0.05), ("trap", 0.02)])
def test_semi_implicit_is_stable_where_explicit_blows_up(scheme: str, tol: float) -> None:
    # The explicit midpoint rule (stable only for dt lam_max <= 2) at 2.5 x and at 40 x its
    # estimated stable step stops (status 1, message naming the estimate, finite arrays); the
    # semi-implicit schemes at 40 x run through a flow reversal with status 0, the spring
    # tension going from > 0 (+290) to < 0 (about -290: the compressed phase, which A = C H_+
    # leaves explicit), and end within tol of |p_2| of the explicit run at 0.4 x (measured:
    # ros2 3.9 %, its time error at 40 x; trap 0.26 %, docs/ibcheck.md 3b, 3c). The benchmark
    # of the same question at n = 64..512: benchmarks/ib_stability_map.py --semi-implicit.
    sc = _flow_scene(0.004, Reversal(chi=20.0, t0=0.002))
    dts = _dt_stable(sc)
    for f in (2.5, 40.0):
        bad = simulate(sc, **SMALL, dt=f * dts, save_every=10)
        assert bad.status is Status.UNSTABLE and "stable dt" in bad.message
        assert np.all(np.isfinite(bad.X))
    ref = simulate(sc, **SMALL, dt=0.4 * dts, save_every=100)
    si = simulate(sc, **SMALL, scheme=scheme, dt=40 * dts, save_every=1, time_tol=1.0)
    assert ref.ok and si.ok, (ref.message, si.message)
    assert si.info["steps_done"] == si.info["nsteps"]
    before = si.tension[si.t < 0.002 - 1e-12]
    after = si.tension[si.t > 0.002 + 1e-12]
    assert before[-1] > 0 and np.min(after) < 0, (before, after)
    a, b = abs(si.modes[-1, 0]), abs(ref.modes[-1, 0])
    assert abs(a / b - 1) < tol, (a, b)


def test_both_schemes_converge_to_the_same_solution() -> None:
    # At the same dt (0.4 x the explicit limit, through a flow reversal) the two schemes differ
    # by what ROS2's own time error explains: its Richardson estimate (4/3)|x_dt - x_dt/2|,
    # within a factor 2 (a wrong ROS2 limit would leave a difference no refinement explains).
    # The explicit scheme's own error is ~40 x smaller at this dt (measured 1.4e-7 vs
    # ROS2's 5.9e-6 in node positions): docs/ibcheck.md 3b, the W-method's error constant.
    sc = _flow_scene(0.002, Reversal(chi=20.0, t0=0.001))
    dts = _dt_stable(sc)
    n = 4 * math.ceil(sc.t_end / (0.4 * dts) / 4)
    m1 = simulate(sc, **SMALL, dt=sc.t_end / n, save_every=n // 4)
    r1 = simulate(sc, **SMALL, scheme="ros2", dt=sc.t_end / n, save_every=n // 4)
    r2 = simulate(sc, **SMALL, scheme="ros2", dt=sc.t_end / (2 * n), save_every=n // 2)
    own = (4.0 / 3.0) * np.max(np.abs(r1.X - r2.X))
    diff = np.max(np.abs(r1.X - m1.X))
    assert 0.5 * own < diff < 2.0 * own, (diff, own)


def test_accuracy_status_names_a_step_that_meets_it() -> None:
    # A deterministic ROS2 run whose local error estimate exceeds time_tol ends with status 4
    # and a message naming a dt; rerun at that dt it meets the tolerance (status 0).
    sc = _flow_scene(0.002)
    dts = _dt_stable(sc)
    tol = 1e-5
    r = simulate(sc, **SMALL, scheme="ros2", dt=20 * dts, time_tol=tol)
    assert r.status is Status.INACCURATE and "use dt <=" in r.message, r.message
    assert r.info["local_error_max"] > tol
    dt_new = float(r.message.split("use dt <=")[1].split()[0])
    again = simulate(sc, **SMALL, scheme="ros2", dt=dt_new, time_tol=tol)
    assert again.ok, again.message


def test_bad_scheme_input() -> None:
    sc = _flow_scene()
    with pytest.raises(ValueError, match="scheme must be one of"):
        IBSettings(scheme="rk4")
    with pytest.raises(ValueError, match="gamma"):
        simulate(sc, **SMALL, scheme="ros2", scheme_options={"gamma": 0.1})
    with pytest.raises(ValueError, match="scheme_options"):
        simulate(sc, **SMALL, scheme="midpoint", scheme_options={"gamma": 2.0})
    with pytest.raises(ValueError, match="scheme_options: trap takes"):
        simulate(sc, **SMALL, scheme="trap", scheme_options={"gamma": 2.0})
    with pytest.raises(ValueError, match="time_tol"):
        IBSettings(time_tol=-1.0)


@pytest.mark.parametrize("rule", ["rearm", "re"])
def test_ib_threshold_rule_is_the_reference_rule(rule: str) -> None:
    # ibcheck decides threshold reversals with modes.flows.ThresholdRule on the measured p_2:
    # replaying that rule on the saved complex p_2 (every step saved) and the saved chi must
    # give the same flips (the chi recorded at each save is the sign after that step's update).
    from modes.flows import ThresholdReversal

    fl = ThresholdReversal(chi=80.0, threshold=0.03, unit="p2", t_first=0.0005, rule=rule)
    sc = Scene(shape=Ellipse(axis_ratio=0.8), flow=fl, t_end=0.0065, M=8)
    r = simulate(sc, **SMALL, save_every=1)
    assert r.ok, r.message
    rule_obj = fl.reference_rule(r.info["delta0"])
    state, flip, prev = rule_obj.start(fl.t_first), 1.0, None
    for k in range(1, len(r.t)):
        if r.t[k] < fl.t_first:
            continue
        p2 = complex(r.modes[k, 0])
        rev, state = rule_obj.update(state, r.t[k], p2, p2 if prev is None else prev)
        prev = p2
        flip = -flip if rev else flip
        assert np.sign(r.chi[k]) == np.sign(flip * fl.chi_at(r.t[k])), k
    assert np.sum(np.diff(np.sign(r.chi)) != 0) >= 2  # the rule did reverse the flow


def test_trap_keeps_the_stiff_modes_equipartition_at_10x() -> None:
    # Thermal scene (Theta = 0.01, n = 32, N = 64, box 4): the rms stretch of one spring about
    # its frame mean, a node-scale (stiff) quantity, against equipartition of one spring,
    # sqrt(kT / k_s) / dL (thesis eq. A.7; docs/ibcheck.md 3c). At 10 x the explicit stable step
    # the linearly implicit trapezoid ("trap", Crank-Nicolson stationary covariance) keeps it
    # within 7 % (measured 3 % low at t_end = 4, the explicit midpoint 1 % low:
    # benchmarks/results/ib_stiff_equipartition.json); ROS2's
    # L-stable damping suppresses it (measured 25 % low), which this test also asserts (> 12 %
    # low), so the check can tell the two apart. Samples: 64 springs x ~100 frames after
    # t = 0.5 (node-scale modes decorrelate within a few steps); the frame-to-frame scatter
    # of the estimate is < 1 %.
    from modes.scene import ExcessInP2, ModelParams

    th = 0.01
    sc = Scene(params=ModelParams(theta=th), shape=ExcessInP2(delta=0.006), noise=True,
               t_end=1.5, M=12)  # fmt: skip
    base = dict(n=32, N=64, box=4.0, seed=3, M=12)
    r0 = simulate(sc.replace(t_end=1e-9), **base, dt=1e-9)
    dts, k_s, dL = r0.info["dt_stable"], r0.info["k_spring"], r0.info["dL"]
    theory = math.sqrt(th / k_s) / dL
    rms = {}
    for scheme in ("trap", "ros2"):
        r = simulate(sc, **base, scheme=scheme, dt=10 * dts, save_every=2)
        # a thermal ros2 run this far beyond the explicit step says it is inaccurate
        assert r.status is (Status.OK if scheme == "trap" else Status.INACCURATE), r.message
        sel = r.t >= 0.5
        X, Y = r.X[sel], r.Y[sel]
        s = np.hypot(np.roll(X, -1, 1) - X, np.roll(Y, -1, 1) - Y) / dL - 1.0
        rms[scheme] = float(np.sqrt(np.mean((s - s.mean(axis=1, keepdims=True)) ** 2)))
    assert abs(rms["trap"] / theory - 1.0) < 0.07, (rms, theory)
    assert rms["ros2"] / theory < 0.88, (rms, theory)


@pytest.mark.parametrize("scheme", ["ros2", "trap"])
def test_semi_implicit_dt_above_its_accuracy_bound_is_refused(scheme: str) -> None:
    # A deterministic run's dt above 1 / (the fastest linear rate of its recorded modes,
    # computed here from the linear rates of docs/model.md 3 written out) is refused before
    # the run with a message naming dt and the admissible range; accuracy_bound = inf lifts it.
    sc = _flow_scene(0.002)
    r0 = simulate(sc.replace(t_end=1e-9), **SMALL, dt=1e-9)
    ts = r0.info["tension_scale"]
    m = np.arange(2, min(sc.M, SMALL["N"] // 4) + 1)
    # beta_m E_m(sigma) = |m| (m^2 - 3/2 + sigma) / (2 (1 + lambda)), lambda = 1 (docs/model.md 3,
    # thesis eq. 3.27-3.29), at sigma = +-tension_scale
    rate = max(abs(mm * (mm * mm - 1.5 + sg) / 4.0) for mm in m for sg in (ts, -ts))
    with pytest.raises(ValueError, match=r"accuracy bound: it needs 0 < dt <= ") as e:
        simulate(sc, **SMALL, scheme=scheme, dt=10.0 / rate)
    bound = float(str(e.value).split("dt <= ")[1].split()[0])
    assert abs(bound * rate - 1.0) < 1e-3, (bound, 1.0 / rate)  # message rounds to 4 digits
    r = simulate(sc.replace(t_end=2.0 * bound), **SMALL, scheme=scheme, dt=0.99 * bound)
    assert r.status in (Status.OK, Status.INACCURATE), r.message
    r = simulate(sc.replace(t_end=4.0 * bound), **SMALL, scheme=scheme, dt=2.0 * bound,
                 scheme_options={"accuracy_bound": math.inf}, time_tol=1.0)  # fmt: skip
    assert r.status in (Status.OK, Status.INACCURATE), r.message


def test_mobility_symbol_refresh_criterion() -> None:
    """docs/ibcheck.md 3b: the symbol is measured anew when h max_i |kappa_i - kappa_ref,i|
    exceeds refresh_tol, kappa_i the turning angle at node i over its mean edge length
    (written here with arccos of the edge directions). The criterion is zero for a translated
    and rotated copy (the local-frame symbol does not see them), equals the expected value for
    a circle of radius 1 rescaled to 0.8 (h (1/0.8 - 1) times the polygon's exact
    2 sin(pi/N)/(ds) factor, written here), and a deformed shape past refresh_tol gets the
    symbol of that shape (the same numbers as measuring it there), whose diagonals differ
    from the stale one by more than 10 % somewhere in k (a stretched shape: the thesis
    scene's measured differences grow from 5 % at a criterion of 0.022 to 35 % at 0.057,
    benchmarks/ib_symbol_refresh.py)."""
    import math

    from ibcheck.implicit import curvature_change, measure_mobility_symbol, node_curvature
    from ibcheck.schemes import make_scheme
    from ibcheck.setup import make_dynamics
    from modes.scene import Ellipse, Scene

    sc = Scene(shape=Ellipse(axis_ratio=0.95), t_end=1e-3)
    s = IBSettings(n=32, N=64, box=4.0, scheme="ros2")
    dyn, X, Y, _, _ = make_dynamics(sc, s)
    N = X.size

    def kappa(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        ex, ey = np.roll(X, -1) - X, np.roll(Y, -1) - Y
        le = np.hypot(ex, ey)
        px, py = np.roll(ex, 1), np.roll(ey, 1)
        cr = px * ey - py * ex
        c = np.clip((px * ex + py * ey) / (le * np.roll(le, 1)), -1, 1)
        return np.sign(cr) * np.arccos(c) / (0.5 * (le + np.roll(le, 1)))

    assert np.allclose(node_curvature(X, Y), kappa(X, Y), rtol=1e-10, atol=1e-10)
    k0 = node_curvature(X, Y)
    a = 0.7
    c, sn = math.cos(a), math.sin(a)
    Xr, Yr = 0.3 + c * X - sn * Y, -0.2 + sn * X + c * Y
    assert curvature_change(Xr, Yr, k0, dyn.h) < 1e-12
    th = 2 * np.pi * np.arange(N) / N
    Cx, Cy = np.cos(th), np.sin(th)
    kc = node_curvature(Cx, Cy)
    ds = 2 * math.sin(math.pi / N)
    expect = dyn.h * (2 * math.pi / N) / ds * (1 / 0.8 - 1)
    assert abs(curvature_change(0.8 * Cx, 0.8 * Cy, kc, dyn.h) - expect) < 1e-12
    # a deformed shape: the 0.95 ellipse stretched to 0.7
    Xd = 2.0 + (X - 2.0) * 1.15
    Yd = 2.0 + (Y - 2.0) * 0.87
    sch = make_scheme("ros2", dyn, X, Y, refresh_tol=0.02)
    stale = sch.solver.mob.mu.copy()
    d = curvature_change(Xd, Yd, k0, dyn.h)
    assert d > 0.02
    assert sch.maybe_refresh(Xd, Yd) and sch.refreshes == 1
    fresh = measure_mobility_symbol(Xd, Yd, dyn.mobility)
    assert np.array_equal(sch.solver.mob.c, fresh.c)
    assert np.max(np.abs(stale / fresh.mu - 1)) > 0.10
    assert not sch.maybe_refresh(Xd, Yd)  # measured there: the criterion is 0 again
    assert make_scheme("ros2", dyn, X, Y).refresh_tol is None  # default: as before
