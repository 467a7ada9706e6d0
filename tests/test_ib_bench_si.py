"""The helpers of the semi-implicit stability map (ibcheck.bench.semi_implicit_stability,
docs/ibcheck.md 3c): the short scene's reversal and end fall on step boundaries with the
tension build-up and the negative-tension phase covered, and the status 1 message of the
stepping loop is read back (a format change would otherwise turn every stop into "unknown")."""

from __future__ import annotations

import math

from ibcheck import simulate
from ibcheck.bench import SI_T_BUILD, SI_T_PAST, _si_short_scene, _which_guard
from modes.scene import Ellipse, Reversal, Scene, thesis_scene
from modes.status import Status


def test_short_scene_steps() -> None:
    sc = thesis_scene(noise=False, M=32)
    for dt, k in ((1e-6, 30), (1e-4, 30), (3e-5, 5)):
        short, kb, ka = _si_short_scene(sc, dt, k)
        assert kb == max(k, math.ceil(SI_T_BUILD / dt - 1e-9))
        assert ka == max(k, math.ceil(SI_T_PAST / dt - 1e-9))
        assert kb * dt >= SI_T_BUILD - 1e-15 and ka * dt >= SI_T_PAST - 1e-15
        assert short.flow.t0 == kb * dt and short.flow.chi == sc.flow.chi
        assert math.isclose(short.t_end, (kb + ka) * dt, rel_tol=1e-12)


def test_status_one_message_is_classified() -> None:
    # the explicit midpoint rule at 40 x its stable step stops at once (dt lam_max = 80 > 2):
    # the message must parse, with the move or the stretch above its stated limit
    sc = Scene(shape=Ellipse(axis_ratio=0.8), flow=Reversal(chi=20.0, t0=0.002), t_end=0.004, M=8)
    kw = dict(n=32, N=64, box=4.0)
    dts = simulate(sc.replace(t_end=1e-9), **kw, dt=1e-9).info["dt_stable"]
    bad = simulate(sc, **kw, dt=40 * dts, save_every=10)
    assert bad.status is Status.UNSTABLE
    g = _which_guard(bad.message)
    assert g["guard"] in ("move", "stretch"), (g, bad.message)
    assert g["move"] > g["move_limit"] or g["stretch"] >= g["stretch_guard"]
    assert _which_guard("ok")["guard"] == "unknown"
