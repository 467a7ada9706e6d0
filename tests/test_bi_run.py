"""bicheck runs: every flow protocol of modes.flows (steady, reversal, threshold reversals by
the shared ThresholdRule located inside the step, periodic, callable), save/load, to_frame,
checkpoint/resume and Ctrl-C bit-identical (arrays compared as bit patterns), the refusals
(one line naming the argument, from the API and the CLI), the CLI (docs/bicheck.md 5-7)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import bicheck
import modes
from bicheck.result import ARRAYS
from modes.status import Status

ROOT = Path(__file__).resolve().parents[1]
SHAPE = modes.scene.FromArray(values=tuple([0.1, 0.05j] + [0.0] * 6))


def _scene(flow, t_end=0.06, **kw) -> modes.Scene:  # noqa: ANN001
    return modes.Scene(shape=SHAPE, flow=flow, M=9, t_end=t_end, **kw)


def _same(a: bicheck.BIResult, b: bicheck.BIResult) -> None:
    for k in ARRAYS:
        x, y = np.asarray(getattr(a, k)), np.asarray(getattr(b, k))
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), k


def test_steady_and_custom_constant_flow_are_bit_identical():
    a = bicheck.simulate(_scene(modes.Steady(chi=2.0)), N=32)
    b = bicheck.simulate(_scene(modes.flows.Custom(func=lambda t: 2.0)), N=32)
    _same(a, b)
    assert a.status is Status.OK and np.all(a.chi == 2.0) and a.reversal_times.size == 0


def test_reversal_and_square_periodic_flows_end_steps_on_their_reversals():
    r = bicheck.simulate(_scene(modes.Reversal(chi=2.0, t0=0.0213)), N=32, save_every=1)
    assert list(r.reversal_times) == [0.0213] and 0.0213 in list(r.t)
    # chi of a save is the flow of the step that ended there (modes.solvers' convention)
    assert r.chi[r.t <= 0.0213].min() == 2.0 and r.chi[r.t > 0.0213].max() == -2.0
    per = modes.flows.Periodic(chi=2.0, period=0.02)
    r = bicheck.simulate(_scene(per), N=32, save_every=1)
    assert np.allclose(r.reversal_times, [0.01, 0.02, 0.03, 0.04, 0.05], rtol=0, atol=1e-15)
    sine = bicheck.simulate(_scene(modes.flows.Periodic(chi=2.0, period=0.02, waveform="sine")),
                            N=32)  # fmt: skip
    assert sine.status is Status.OK and sine.reversal_times.size == 0


def test_threshold_reversals_use_the_scenes_rule_and_are_located_inside_the_step():
    flow = modes.ThresholdReversal(chi=20.0, threshold=0.7, t_first=0.005, rule="rearm")
    sc = _scene(flow, t_end=0.08)
    r = bicheck.simulate(sc, N=32, save_every=1, store_sigma=True)
    assert r.status is Status.OK, r.message
    rule = flow.reference_rule(float(modes.geometry.excess_length(sc.initial_modes())))
    assert r.info["threshold_p2"] == rule.threshold
    assert len(r.reversal_times) >= 2 and r.reversal_times[0] == 0.005
    # each threshold reversal is a saved step whose |p_2| is the threshold (crossing located
    # by linear interpolation in the step, then the step redone to it): within the
    # interpolation error, far below the change of |p_2| over a step
    for tr in r.reversal_times[1:]:
        k = int(np.argmin(np.abs(r.t - tr)))
        assert r.t[k] == tr
        assert abs(abs(r.p[k, 0]) - rule.threshold) < 1e-3 * rule.threshold
        assert r.chi[k + 1] == -r.chi[k]
    assert r.sigma_field.shape == r.X.shape


def test_save_load_roundtrip_and_frames(tmp_path):
    r = bicheck.simulate(_scene(modes.Reversal(chi=2.0, t0=0.02)), N=32, save_every=3)
    path = str(tmp_path / "r.npz")
    r.save(path)
    q = bicheck.BIResult.load(path)
    _same(r, q)
    assert q.status is r.status and q.message == r.message and q.settings == r.settings
    assert q.scene == r.scene and q.info == r.info
    f = r.to_frame()
    assert len(f) == len(r.t) and {"t", "sigma", "area", "angle", "p2_abs"} <= set(f.columns)
    g = r.to_frame("modes")
    assert len(g) == r.p.size and set(g["m"]) == set(range(2, 10))
    with np.load(path, allow_pickle=False) as z:  # no pickle anywhere
        assert "meta_json" in z.files


def test_checkpoint_resume_is_bit_identical(tmp_path):
    sc = _scene(modes.ThresholdReversal(chi=20.0, threshold=0.7, t_first=0.005, rule="rearm"),
                t_end=0.05)  # fmt: skip
    full = bicheck.simulate(sc, N=32, save_every=2)
    ck = str(tmp_path / "ck.npz")
    part = bicheck.simulate(sc, N=32, save_every=2, checkpoint_path=ck, checkpoint_every=25,
                            max_steps=40)  # fmt: skip
    assert part.status is Status.FAILED  # stopped by max_steps; the checkpoint is at step 25
    res = bicheck.resume(ck, max_steps=1_000_000)
    _same(full, res)
    assert res.status is full.status and res.info["n_steps"] == full.info["n_steps"]


def test_ctrl_c_gives_interrupted_with_a_checkpoint_that_resumes(tmp_path, monkeypatch):
    sc = _scene(modes.Reversal(chi=2.0, t0=0.02), t_end=0.04)
    full = bicheck.simulate(sc, N=32, scheme="euler", dt=5e-4, save_every=4)
    from bicheck import system

    real = system.StepSystem.solve
    calls = {"n": 0}

    def flaky(self, *a, **k):  # noqa: ANN001, ANN002, ANN003, ANN202
        calls["n"] += 1
        if calls["n"] == 30:
            raise KeyboardInterrupt
        return real(self, *a, **k)

    monkeypatch.setattr(system.StepSystem, "solve", flaky)
    ck = str(tmp_path / "int.npz")
    r = bicheck.simulate(sc, N=32, scheme="euler", dt=5e-4, save_every=4, interrupt_path=ck)
    assert r.status is Status.INTERRUPTED and ck in r.message and os.path.exists(ck)
    monkeypatch.setattr(system.StepSystem, "solve", real)
    _same(full, bicheck.resume(ck))


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: (_scene(modes.Steady()).replace(**{"params.lam": 0.0}), {}), "params.lam"),
        (lambda: (_scene(modes.Steady()), {"N": 16}), "N = 16 is too small for M = 9"),
        (lambda: (_scene(modes.Steady()).replace(M=40), {"N": 64}), "N >= 2 \\(M \\+ 2\\)"),
        (lambda: (_scene(modes.Steady(chi=100.0)), {"N": 32, "dt": 0.01}), "accuracy bound"),
        (lambda: (modes.Scene(params=modes.ModelParams(theta=1e-3), noise=True, M=9), {}),
         "no thermal noise in bicheck; set noise = false"),
        (lambda: (modes.Scene(shape=modes.scene.FromArray(values=(0.2, 2.0)), M=3), {}),
         "shape: r\\(phi\\)"),
        (lambda: (modes.Scene(shape=modes.scene.FromArray(values=(0.2, 0.9)), M=3), {}),
         "shape: the initial curve is not star-shaped"),
    ],
)  # fmt: skip
def test_bad_input_is_refused_in_one_line_naming_the_argument(make, match):
    sc, kw = make()
    with pytest.raises(ValueError, match=match) as e:
        bicheck.simulate(sc, **kw)
    assert "\n" not in str(e.value)


def test_settings_refuse_bad_values_naming_them():
    for kw, name in (({"N": 33}, "N"), ({"scheme": "rk4"}, "scheme"), ({"dt": -1.0}, "dt"),
                     ({"dt": math.nan}, "dt"), ({"time_tol": 0.0}, "time_tol"),
                     ({"constraint": "x"}, "constraint")):  # fmt: skip
        with pytest.raises(ValueError, match=name):
            bicheck.BISettings(**kw)


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "bicheck.cli", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, check=False)  # fmt: skip


def test_cli_help_imports_nothing_heavy_and_a_run_writes_its_result(tmp_path):
    code = ("import sys, contextlib, io\nimport bicheck.cli as c\n"
            "for argv in (['--help'], ['run', '--help']):\n"
            "    with contextlib.redirect_stdout(io.StringIO()):\n"
            "        try:\n            c.main(argv)\n        except SystemExit:\n            pass\n"
            "print(sorted(m for m in ('numpy', 'numba', 'scipy', 'pandas', 'matplotlib') "
            "if m in sys.modules))\n")  # fmt: skip
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=tmp_path)  # fmt: skip
    assert p.returncode == 0 and p.stdout.strip() == "[]", (p.stdout, p.stderr)
    toml = tmp_path / "s.toml"
    toml.write_text('M = 9\nt_end = 0.01\n[shape]\nkind = "ellipse"\naxis_ratio = 0.9\n'
                    '[flow]\nkind = "reversal"\nchi = 2.0\nt0 = 0.005\n')  # fmt: skip
    p = _cli("run", str(toml), "--out", str(tmp_path / "o.npz"), "--N", "32", "--quiet",
             cwd=tmp_path)  # fmt: skip
    assert p.returncode == 0, p.stderr
    r = bicheck.BIResult.load(str(tmp_path / "o.npz"))
    assert r.status is Status.OK and list(r.reversal_times) == [0.005]


def test_cli_refusals_are_one_line_with_exit_status_2(tmp_path, capsys):
    from bicheck import cli

    toml = tmp_path / "s.toml"
    toml.write_text("M = 9\nt_end = 0.01\n[params]\nlam = 0.0\n")
    for args, match in (((str(toml),), "params.lam"), ((str(tmp_path / "none.toml"),),
                        "does not exist"), ((str(toml), "--dt", "nan"), "--dt"),
                        ((str(toml), "--N", "8"), "N")):  # fmt: skip
        code = cli.main(["run", *args, "--out", str(tmp_path / "o.npz")])
        err = capsys.readouterr().err
        assert code == 2, (args, err)
        assert err.count("\n") == 1 and match in err, err
