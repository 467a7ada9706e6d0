"""Step-size control of ibcheck runs (docs/ibcheck.md 3d): accept/reject on the schemes'
embedded error estimate, the status of a run held at dt_min, known reversals hit by the step
sequence, threshold reversals located inside the step, reversal_times stored, bit-identical
checkpoint/resume, and noisy runs on one Brownian path (ibcheck/brownian.py).

Expected values come from theory (the tolerance the run states, the chord crossing of the
rule's amplitude computed here from the saved nodes), from the same solver at a much finer
fixed step (the reference of an accuracy claim), or from the uninterrupted run of the same
code (checkpoints), never from stored numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ibcheck import IBResult, IBSettings, simulate
from modes import geometry
from modes.flows import ThresholdReversal
from modes.scene import Custom, Ellipse, ModelParams, Reversal, Scene
from modes.status import Status

# delta_tol=None: these tests judge the time stepping on the chi = 20 reversal (and
# relaxations) of a coarse grid with the default springs, whose excess length drifts by
# 0.13-0.29 (> the default delta_tol 0.1; the rule has its own test,
# tests/test_ib_delta_drift.py): the status asserted here is the time-step rule's alone
SMALL = dict(n=32, N=64, box=4.0, delta_tol=None)


def _reversal_scene(t_end: float = 0.004) -> Scene:
    return Scene(shape=Ellipse(axis_ratio=0.8), flow=Reversal(chi=20.0, t0=0.002),
                 t_end=t_end, M=8)  # fmt: skip


def test_adaptive_run_meets_its_tolerance_where_the_fixed_default_does_not() -> None:
    # Through a flow reversal at n = 32 the fixed default ros2 step (0.15 / the fastest linear
    # rate) is flagged INACCURATE (its error estimate after the jump is above time_tol); the
    # adaptive run (the default for ros2 with dt=None) rejects and shrinks steps there, ends OK
    # with every accepted step's estimate <= time_tol, lands a step end exactly on the
    # reversal time, and its |p_2|(t_end) is closer to the explicit midpoint rule at 0.4 x its
    # stable step (a converged reference, docs/ibcheck.md 3b: its time error is ~40 x below
    # ros2's) than the fixed default's.
    sc = _reversal_scene()
    # the fixed default dt, given as dt (without dt a fixed-step run refines its default
    # itself since issue 21, docs/ibcheck.md 3b; here the default as the adaptive run starts it)
    refined = simulate(sc, **SMALL, scheme="ros2", adaptive=False, save_every=1000)
    dt0 = refined.info["dt_default_refined_from"][0]
    fixed = simulate(sc, **SMALL, scheme="ros2", adaptive=False, dt=dt0, save_every=1000)
    assert fixed.status is Status.INACCURATE, fixed.message
    ad = simulate(sc, **SMALL, scheme="ros2", save_every=1000)
    i = ad.info
    assert ad.status is Status.OK and i["adaptive"], ad.message
    assert i["local_error_max"] <= i["time_tol"]
    assert i["rejected_error"] > 0 and i["steps_accepted"] == len(i["dt_history"])
    assert 0.002 in i["t_history"] and i["t_history"][-1] == sc.t_end
    assert np.array_equal(ad.reversal_times, [0.002])
    assert i["dt_used_max"] <= i["dt_max"] * (1 + 1e-12)
    dts = simulate(sc.replace(t_end=1e-9), **SMALL, dt=1e-9).info["dt_stable"]
    nref = math.ceil(sc.t_end / (0.4 * dts))
    ref = simulate(sc, **SMALL, dt=sc.t_end / nref, save_every=10**6)
    assert ref.ok, ref.message

    def p2err(r: IBResult) -> float:
        return abs(abs(r.modes[-1, 0]) - abs(ref.modes[-1, 0]))

    assert p2err(ad) < 0.5 * p2err(fixed), (p2err(ad), p2err(fixed))


def test_held_at_dt_min_is_inaccurate_and_names_the_step_it_needs() -> None:
    # A dt_min above what the reversal needs: the steps there are taken at dt_min above
    # time_tol, the run is INACCURATE and its message names the step; with dt_min at that
    # step the run meets the tolerance.
    sc = _reversal_scene()
    r = simulate(sc, **SMALL, scheme="ros2", dt_min=1e-4, save_every=1000)
    assert r.status is Status.INACCURATE and r.info["steps_at_dt_min"] > 0, r.message
    assert "would need dt <=" in r.message and "dt_min" in r.message
    need = float(r.message.split("would need dt <=")[1].split()[0].rstrip(":"))
    assert need < 1e-4
    again = simulate(sc, **SMALL, scheme="ros2", dt_min=need, save_every=1000)
    assert again.ok, again.message
    assert again.info["dt_used_min"] >= need * (1 - 1e-12)


def _amplitude(rule: str, X: np.ndarray, Y: np.ndarray) -> float:
    p2 = complex(geometry.modes_from_curve(X, Y, 3)[0][0])
    return abs(p2.real) if rule == "re" else abs(p2)


@pytest.mark.parametrize("rule", ["re"])
def test_threshold_reversals_are_located_inside_the_step(rule: str) -> None:
    # Every threshold reversal of an adaptive run happens at most reversal_tol after the
    # crossing of the rule's amplitude (|Re p_2| for "re", measured here from the saved nodes)
    # through the threshold, located on the chord over the step that ends at the flip; the
    # fixed-step run flips at the end of the crossing step, up to a whole step later (here
    # more than 100 x reversal_tol at least once). The flips follow the reference rule
    # (modes.flows.ThresholdRule) replayed on the saved p_2.
    fl = ThresholdReversal(chi=80.0, threshold=0.03, unit="p2", t_first=0.0005, rule=rule)
    sc = Scene(shape=Ellipse(axis_ratio=0.8), flow=fl, t_end=0.0065, M=8)
    r = simulate(sc, **SMALL, scheme="ros2", save_every=1)
    assert r.ok, r.message
    C = fl.absolute_threshold(r.info["delta0"])
    tol = r.info["reversal_tol"]
    flips = [t for t in r.reversal_times if t > fl.t_first]
    assert len(flips) >= 3 and r.reversal_times[0] == fl.t_first
    assert r.info["rejected_location"] > 0

    def lags(res: IBResult) -> list[float]:
        out = []
        for tf in [t for t in res.reversal_times if t > fl.t_first]:
            k = int(np.nonzero(res.t == tf)[0][0])
            a0 = _amplitude(rule, res.X[k - 1], res.Y[k - 1])
            a1 = _amplitude(rule, res.X[k], res.Y[k])
            assert a0 < C <= a1, (tf, a0, a1, C)
            tc = res.t[k - 1] + (C - a0) / (a1 - a0) * (res.t[k] - res.t[k - 1])
            out.append(tf - tc)
        return out

    lag = lags(r)
    assert all(0.0 <= x <= tol * (1 + 1e-9) for x in lag), (lag, tol)
    fixed = simulate(sc, **SMALL, scheme="ros2", adaptive=False, save_every=1, time_tol=1.0)
    assert max(lags(fixed)) > 100 * tol
    # the reference rule replayed on the saved p_2 flips at the same saves
    rule_obj = fl.reference_rule(r.info["delta0"])
    state, prev, replay = rule_obj.start(fl.t_first), None, []
    for k in range(1, len(r.t)):
        if r.t[k] < fl.t_first:
            continue
        p2 = complex(geometry.modes_from_curve(r.X[k], r.Y[k], 3)[0][0])
        rev, state = rule_obj.update(state, r.t[k], p2, p2 if prev is None else prev)
        prev = p2
        if rev:
            replay.append(r.t[k])
    assert np.array_equal(replay, flips)


def test_reversal_times_are_saved_and_old_files_load(tmp_path) -> None:  # noqa: ANN001
    sc = _reversal_scene(0.0025)
    r = simulate(sc, **SMALL, scheme="ros2", save_every=1000)
    p = tmp_path / "r.npz"
    r.save(str(p))
    q = IBResult.load(str(p))
    assert np.array_equal(q.reversal_times, [0.002]) and q.info["dt_history"]
    # a file written before the field existed (no reversal_times array) still loads
    with np.load(str(p), allow_pickle=False) as z:
        old = {k: z[k] for k in z.files if k != "reversal_times"}
    o = tmp_path / "old.npz"
    np.savez(str(o), **old)
    assert IBResult.load(str(o)).reversal_times.size == 0


def _interrupting(at: int):  # noqa: ANN202
    calls = {"n": 0, "at": at}

    def chi(t: float) -> float:
        calls["n"] += 1
        if calls["n"] == calls["at"]:
            raise KeyboardInterrupt
        return 5.0 if t < 0.002 else -5.0

    return chi, calls


FIELDS = ("t", "X", "Y", "modes", "area", "tension", "chi", "reversal_times")


@pytest.mark.parametrize("noise,at", [(False, 16), (False, 21), (True, 18), (True, 21), (True, 30)])
def test_adaptive_ctrl_c_resumes_bit_identically(tmp_path, noise: bool, at: int) -> None:  # noqa: ANN001
    # Ctrl-C at different points (the flow function is called at both stages of every attempt
    # and at every save; measured on the development machine: calls 16 (deterministic) and 18
    # (noisy) are saves, 21 the first stage of a rejected attempt in both, 30 (noisy) the
    # second stage of a rejected attempt right after the flow jump) and the resumed run gives
    # the uninterrupted one's arrays, step sequence and counts bit for bit; noisy: the trap
    # scheme on the virtual Brownian tree.
    chi, calls = _interrupting(at)
    sc = Scene(params=ModelParams(theta=0.01 if noise else 0.0), shape=Ellipse(axis_ratio=0.9),
               flow=Custom(func=chi), noise=noise, t_end=0.003, M=8)  # fmt: skip
    ck = tmp_path / "int.npz"
    # time_tol 1e-4: the Custom flow's jump inside a step (not a known reversal) needs a step
    # below dt_min at the adaptive default 1e-6 (an INACCURATE run, also resumable, but this
    # test wants an OK one)
    s = IBSettings(**SMALL, save_every=4, seed=3, scheme="trap" if noise else "ros2",
                   checkpoint_path=str(ck), time_tol=1e-4)  # fmt: skip
    r = simulate(sc, s)
    assert r.status is Status.INTERRUPTED and ck.exists(), r.message
    calls["at"] = -1
    rest = simulate(sc, s, resume_from=str(ck))
    full = simulate(sc, s)
    assert full.ok and full.info["adaptive"], full.message
    assert rest.status == full.status and rest.message == full.message
    for k in FIELDS:
        assert np.array_equal(getattr(rest, k), getattr(full, k)), k
    for k in ("dt_history", "t_history", "steps_rejected", "steps_accepted"):
        assert rest.info[k] == full.info[k], k
    # periodic checkpoints (the last one before the end), resumed
    s2 = IBSettings(**{**s.__dict__, "checkpoint_every": 7})
    simulate(sc, s2)
    again = simulate(sc, s2, resume_from=str(ck))
    for k in FIELDS:
        assert np.array_equal(getattr(again, k), getattr(full, k)), k


def test_noisy_adaptive_runs_stay_on_one_brownian_path() -> None:
    # A noisy adaptive run draws its noise from the virtual Brownian tree of its seed: the
    # same seed gives the same run bit for bit; a 5 x tighter time_tol (other steps, other
    # rejections, the same path) moves the end nodes by < 2 % of what another seed moves
    # them (measured 0.27 %, 319 vs 1035 steps); the fixed-step runs at dt and dt/2 with the
    # plain Generator (another stream of normals, not a path) differ by > 10 x that.
    sc = Scene(params=ModelParams(theta=0.01), shape=Ellipse(axis_ratio=0.9),
               flow=Reversal(chi=5.0, t0=0.01), noise=True, t_end=0.02, M=8)  # fmt: skip
    base = dict(**SMALL, M=8, scheme="trap", save_every=1000)
    a = simulate(sc, **base, seed=3)
    assert a.ok and a.info["noise_path"] == "virtual Brownian tree", a.message
    a2 = simulate(sc, **base, seed=3)
    tight = simulate(sc, **base, seed=3, time_tol=2e-5)
    b = simulate(sc, **base, seed=4)
    assert tight.ok and b.ok
    assert tight.info["steps_accepted"] > 2 * a.info["steps_accepted"]
    for k in ("X", "Y", "modes", "tension"):
        assert np.array_equal(getattr(a, k), getattr(a2, k)), k

    def d(r: IBResult, q: IBResult) -> float:
        return float(np.max(np.hypot(r.X[-1] - q.X[-1], r.Y[-1] - q.Y[-1])))

    assert d(a, tight) < 0.02 * d(a, b), (d(a, tight), d(a, b))
    dt = a.info["dt"]
    f1 = simulate(sc, **base, seed=3, dt=dt, adaptive=False)
    f2 = simulate(sc, **base, seed=3, dt=dt / 2, adaptive=False)
    assert d(f1, f2) > 10 * d(a, tight), (d(f1, f2), d(a, tight))


def test_adaptive_midpoint_is_capped_by_its_stable_step_and_refuses_noise() -> None:
    sc = _reversal_scene(0.003)
    r = simulate(sc, **SMALL, adaptive=True, save_every=1000)
    assert r.ok and r.info["adaptive"], r.message
    assert r.info["dt_used_max"] <= 0.5 * r.info["dt_stable_min"] * (1 + 1e-12)
    assert 0.002 in r.info["t_history"]
    noisy = sc.replace(params=ModelParams(theta=0.01), noise=True)
    with pytest.raises(ValueError, match="semi-implicit"):
        simulate(noisy, **SMALL, adaptive=True)


@pytest.mark.parametrize(
    "kw,name",
    [({"adaptive": 1}, "adaptive"), ({"dt_min": 1e-3, "dt_max": 1e-4}, "dt_min"),
     ({"dt_min": -1.0}, "dt_min"), ({"reversal_tol": 0.0}, "reversal_tol"),
     ({"controller_options": {"gain": 1.0}}, "controller_options"),
     ({"controller_options": {"safety": 2.0}}, "safety"),
     ({"controller_options": {"factor_min": 1.5}}, "factor_min")],
)  # fmt: skip
def test_bad_step_control_settings(kw: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        IBSettings(**kw)
