"""A semi-implicit scheme's default step meets its own accuracy test (issue 21, item 6).

On main `ibcheck run SCENE --n 32 --N 32 --t-end 1e-3 --scheme trap` (the scene below) exited
4 with "time step too coarse for accuracy: ... use dt <= 5.979e-06" at the default dt
1.754e-5; ros2 on the reversal scene below (chi = 50, b/a = 0.8) ended with status 4 as well.
Now a fixed-step default-step run whose local error estimate exceeds time_tol is run again at
the step the estimate names (docs/ibcheck.md 3b), and the result says so; and since the step
control of docs/ibcheck.md 3d, ros2 and trap without dt are adaptive by default, every accepted
step within time_tol. The tolerance checked is the solver's stated one, on the estimate the
status is judged by.
"""

from __future__ import annotations

import json

from ibcheck import IBSettings, simulate
from modes.scene import Ellipse, Reversal, Scene

SCENE = """
M = 32
t_end = 0.01
[shape]
kind = "ellipse"
axis_ratio = 0.8
[flow]
kind = "reversal"
chi = 287.0
t0 = 0.005
"""


def test_cli_trap_default_step_meets_time_tol(tmp_path, capsys):
    from ibcheck.cli import main

    f = tmp_path / "small.toml"
    f.write_text(SCENE)
    # --delta-tol inf: the chi = 287 reversal at N = 32 with the default springs loses 11 % of
    # its excess length (the rule of tests/test_ib_delta_drift.py); judged here: the time step
    argv = ["run", str(f), "--n", "32", "--N", "32", "--t-end", "1e-3", "--scheme", "trap",
            "--quiet", "--delta-tol", "inf", "--out", str(tmp_path / "r.npz")]  # fmt: skip
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == 0, out  # the adaptive default (docs/ibcheck.md 3d)
    assert out["local_error_max"] <= 1e-4


def test_ros2_default_step_refines_until_the_estimate_meets_time_tol():
    sc = Scene(shape=Ellipse(axis_ratio=0.8), flow=Reversal(chi=50.0, t0=5e-4), M=32, t_end=1e-3)
    # delta_tol=None: its excess length drifts by 10 % with the default springs (the rule of
    # tests/test_ib_delta_drift.py); judged here: the default step's refinement
    r = simulate(sc, IBSettings(n=32, N=32, scheme="ros2", adaptive=False, delta_tol=None))
    tried = r.info["dt_default_refined_from"]
    errs = r.info["local_error_of_refined_from"]
    assert r.status == 0, r.message
    assert r.info["local_error_max"] <= r.info["time_tol"] < min(errs)
    assert all(r.info["dt"] < d for d in tried)
    assert abs(r.settings.dt - r.info["dt"]) < 0.01 * r.info["dt"]  # t_end / ceil(t_end / dt)
