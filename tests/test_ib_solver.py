"""ibcheck.simulate: rest state, bad input, stability stop, storage, exact resume."""

import math

import numpy as np
import pytest

from ibcheck import IBResult, IBSettings, resume, simulate
from ibcheck.solve import initial_nodes
from modes.scene import Custom, Ellipse, ModelParams, Scene, Steady, ThresholdReversal
from modes.status import Status

CIRCLE = Scene(shape=Ellipse(axis_ratio=1.0), t_end=0.02, M=8, name="circle")


def test_balanced_circle_stays_at_rest_to_roundoff() -> None:
    # Regular N-gon, turning angle th = 2 pi / N, edge e: the bending force of the discrete
    # energy (kappa/2) sum th^2 / e is outward kappa th^2 sin(pi/N) / e^2 per node, a spring
    # tension T pulls 2 T sin(pi/N) inward: they cancel at T = kappa th^2 / (2 e^2) (-> 1/2 R^2,
    # the continuum sigma_hat = 1/2 of eq. 2.11 with H = 1/R). Then every force vanishes and
    # the node velocities must be round-off.
    N = 64
    X, Y = initial_nodes(CIRCLE, N, 4.0)
    e = math.hypot(X[1] - X[0], Y[1] - Y[0])
    T = (2 * math.pi / N) ** 2 / (2 * e * e)
    r = simulate(CIRCLE, n=32, N=N, box=4.0, pretension=T, save_every=20)
    assert r.ok
    speed = np.max(np.hypot(r.X - r.X[0], r.Y - r.Y[0])) / r.t[-1]
    assert speed < 1e-9
    assert np.max(np.abs(r.area - math.pi)) < 1e-12


def test_unbalanced_circle_spurious_flow_is_small() -> None:
    # sigma = 0: the outward bending force is balanced by a pressure jump only up to the
    # kernel/grid discretization; measured spurious speed 2.4e-5 (N = 64, n = 32, box 4),
    # bound 1e-4; modes stay below 1e-5 (their measured size is 6e-7 at t = 0.05).
    r = simulate(CIRCLE, n=32, N=64, box=4.0, save_every=20)
    assert r.ok
    speed = np.max(np.hypot(r.X - r.X[0], r.Y - r.Y[0])) / r.t[-1]
    assert speed < 1e-4
    assert np.max(np.abs(r.modes)) < 1e-5


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"N": 8}, "N"),
        ({"n": 32, "box": 10.0}, "n"),
        ({"box": 2.2, "n": 32}, "box"),
        ({"dt": float("nan")}, "dt"),
        ({"box": float("inf")}, "box"),
        ({"N": 16, "n": 64, "box": 4.0}, "N"),
        ({"dt": -1e-4}, "dt"),
    ],
)
def test_bad_input_raises_naming_argument(kw: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        simulate(CIRCLE, **kw)


def test_viscosity_ratio_must_be_one() -> None:
    sc = CIRCLE.replace(params=ModelParams(lam=2.0))
    with pytest.raises(ValueError, match="lam"):
        simulate(sc, n=32, N=64, box=4.0)


def test_unstable_step_stops_with_message() -> None:
    sc = Scene(shape=Ellipse(axis_ratio=0.9), t_end=0.02, M=8)
    good = simulate(sc, n=32, N=64, box=4.0, save_every=10)
    dt_est = good.info["dt_stable"]
    bad = simulate(sc, n=32, N=64, box=4.0, dt=3 * dt_est, save_every=10)
    assert bad.status is Status.UNSTABLE
    assert "stable dt" in bad.message and f"{dt_est:.4g}" in bad.message
    assert np.all(np.isfinite(bad.X)) and np.all(np.isfinite(bad.area))
    assert good.ok and good.info["dt"] <= 0.5 * dt_est * (1 + 1e-12)


def test_save_load_roundtrip(tmp_path) -> None:
    sc = Scene(shape=Ellipse(axis_ratio=0.9), flow=Steady(chi=1.0), t_end=0.005, M=8)
    r = simulate(sc, n=32, N=64, box=4.0, save_every=5)
    p = tmp_path / "run.npz"
    r.save(str(p))
    q = IBResult.load(str(p))
    assert np.array_equal(q.X, r.X) and np.array_equal(q.modes, r.modes)
    assert q.scene == sc and q.settings == r.settings and q.status == r.status
    df = q.to_frame()
    assert list(df["t"]) == list(r.t) and "tension" in df
    dm = q.to_frame("modes")
    assert len(dm) == r.modes.size


def test_checkpoint_resume_is_exact_with_noise(tmp_path) -> None:
    sc = Scene(
        params=ModelParams(theta=0.01),
        shape=Ellipse(axis_ratio=0.9),
        flow=Steady(chi=0.5),
        noise=True,
        t_end=0.004,
        M=8,
    )
    ck = tmp_path / "ck.npz"
    s = IBSettings(n=32, N=64, box=4.0, save_every=3, seed=7, dt=1e-4)
    full = simulate(sc, s)
    s2 = IBSettings(**{**s.__dict__, "checkpoint_every": 17, "checkpoint_path": str(ck)})
    simulate(sc, s2)
    again = simulate(sc, s2, resume_from=str(ck))
    assert np.array_equal(again.X, full.X) and np.array_equal(again.t, full.t)
    assert np.array_equal(resume(str(ck)).Y, full.Y)


def test_ctrl_c_writes_checkpoint_and_resume_matches(tmp_path) -> None:
    calls = {"n": 0}

    def chi(t: float) -> float:
        calls["n"] += 1
        if calls["n"] == 41:
            raise KeyboardInterrupt
        return 1.0

    sc = Scene(shape=Ellipse(axis_ratio=0.9), flow=Custom(func=chi), t_end=0.005, M=8)
    ck = tmp_path / "int.npz"
    s = IBSettings(n=32, N=64, box=4.0, save_every=4, dt=1e-4, checkpoint_path=str(ck))
    r = simulate(sc, s)
    assert r.status is Status.INTERRUPTED and ck.exists()
    rest = simulate(sc, s, resume_from=str(ck))
    calls["n"] = -(10**9)  # never interrupt again
    full = simulate(sc, s)
    # the verdict of the resumed run is the uninterrupted one's (here INACCURATE: this
    # reversal's excess length drifts by 14 % with the default springs, the rule of
    # tests/test_ib_delta_drift.py, measured on the frames restored from the checkpoint)
    assert rest.status == full.status and rest.message == full.message
    assert rest.info["delta_drift"] == full.info["delta_drift"]
    assert np.array_equal(rest.X, full.X)


def test_threshold_reversal_on_measured_shape() -> None:
    # aligned p_2 in a strong flow: |p_2| first falls (reversed at t_first = 0) through the
    # threshold, then grows again in the reversed flow and triggers a second reversal.
    sc = Scene(
        shape=Ellipse(axis_ratio=0.8),
        flow=ThresholdReversal(chi=20.0, threshold=0.6, relative=True, t_first=0.0),
        t_end=0.06,
        M=8,
    )
    # delta_tol=None: the default springs lose 24 % of Delta over the two reversals (the rule
    # of tests/test_ib_delta_drift.py); judged here: where the reversals happen
    r = simulate(sc, n=32, N=64, box=4.0, save_every=5, delta_tol=None)
    assert r.ok
    thr = 0.6 * math.sqrt((r.length[0] / r.R[0] - 2 * math.pi) / 3)
    sign = np.sign(r.chi)
    assert sign[0] == -1
    flips = np.nonzero(np.diff(sign))[0]
    assert len(flips) >= 1
    p2 = np.abs(r.modes[:, 0])
    i = flips[0] + 1
    assert p2[i] >= thr * 0.97 and np.min(p2[:i]) < thr


def test_initial_nodes_carry_the_scene_modes() -> None:
    # docs/model.md "Shape": an ellipse of axis ratio 0.8 has |p_2| = 0.1390, |p_4| = 0.0116,
    # Delta = L/R - 2 pi = 0.0588 (exact). The IB nodes (equal arclength, area pi) measured by
    # ibcheck.extract must give the same numbers: one normalization for both solvers.
    from ibcheck import extract

    sc = Scene(shape=Ellipse(axis_ratio=0.8), M=8)
    X, Y = initial_nodes(sc, 256, 8.0)
    info = extract.measure(X, Y, 8, 0.02, 1.0)
    assert abs(info.modes[0]) == pytest.approx(0.1390, abs=2e-4)
    assert abs(info.modes[2]) == pytest.approx(0.0116, abs=2e-4)
    assert abs(info.modes[1]) < 1e-12 and info.R == pytest.approx(1.0, abs=1e-12)
    assert extract.excess_length(info.length, info.R) == pytest.approx(0.0588, abs=3e-4)
    assert info.centroid == pytest.approx((4.0, 4.0), abs=1e-12)
