"""`modes compare` as a command (issues 17 item 4 and 21): the plan's predicted cost is printed
before any run and a long comparison needs --yes (or a --max-minutes budget) when stdin is not
a terminal; the first Ctrl-C stops the whole command (not one realization), writes what
finished marked INTERRUPTED and keeps every run's checkpoint under --out; `--resume DIR`
continues it to the numbers of an uninterrupted comparison."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from modes.cli import main
from modes.solvers import SolverResult
from modes.status import Status

ROOT = Path(__file__).resolve().parents[1]


def _default_sigint() -> None:
    """preexec_fn of a child this test interrupts: SIGINT back to its default, so that Python
    installs its KeyboardInterrupt handler even when this process was started with SIGINT
    ignored (a shell's background job, `cmd &`, inherits SIG_IGN; a child keeps it)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


NOISY = """name = "tiny noisy reversal"
M = 6
t_end = {t_end}
noise = true
[params]
theta = 1e-3
[shape]
kind = "ellipse"
axis_ratio = 0.9
[flow]
kind = "reversal"
chi = 100.0
t0 = 0.002
"""


def _scene(tmp: Path, t_end: float) -> Path:
    f = tmp / "noisy.toml"
    f.write_text(NOISY.format(t_end=t_end))
    return f


def test_a_long_plan_needs_yes_when_not_on_a_terminal(tmp_path, capsys):
    """n = 512 on the IB: the plan predicts minutes, so without --yes the command stops after
    printing the plan (exit 2, one line naming --yes and --max-minutes) and runs nothing; a
    budget below the prediction refuses likewise, naming --max-minutes."""
    f = _scene(tmp_path, 0.004)
    out = tmp_path / "o"
    args = ["compare", str(f), "--n", "512", "--N", "1024", "--box", "8", "--scheme", "midpoint",
            "--realizations", "2", "--out", str(out)]  # fmt: skip
    assert main(args) == 2
    cap = capsys.readouterr()
    assert "predicted total:" in cap.out and "ib: ~" in cap.out
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "rerun with --yes, or with --max-minutes" in err[0]
    assert not (out / "runs").exists()
    assert main([*args, "--max-minutes", "0.01"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "> --max-minutes 0.01" in err[0]
    assert not (out / "runs").exists()


def _bits(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    return (a.view(np.float64) if np.iscomplexobj(a) else a).view(np.int64)


def _interrupt_in_second_ib_run(proc: subprocess.Popen, limit: float = 240.0) -> str:
    """Read the command's merged output character by character (tqdm redraws with \\r) and
    send SIGINT once the second realization's IB progress bar shows 10 %; the output read."""
    buf, line, marker, t0 = [], [], False, time.monotonic()
    while time.monotonic() - t0 < limit:
        ch = proc.stdout.read(1)
        if not ch:
            break
        buf.append(ch)
        if ch not in "\r\n":
            line.append(ch)
            continue
        text, line = "".join(line), []
        marker = marker or text.startswith("realization 2/2")
        if marker and text.startswith("ibcheck midpoint:"):
            pct = text.split(":", 1)[1].split("%")[0].strip()
            if pct.isdigit() and int(pct) >= 10:
                proc.send_signal(signal.SIGINT)
                break
    return "".join(buf)


def test_ctrl_c_stops_the_whole_comparison_and_resume_completes_it(tmp_path):
    """A noisy comparison of K = 2 realizations (IB n = 32, midpoint) interrupted by SIGINT
    while the second realization's IB run steps (its progress bar at 10 %): exit 130, the first
    realization's outputs written with summary.json status INTERRUPTED, the second's IB
    checkpoint under OUT/runs and no linear run after it. `modes compare --resume OUT` resumes
    that checkpoint and ends OK; the resumed IB run's arrays are those of the same run made
    without interruption (solver "ib" with the plan's settings and seed 4), bit for bit."""
    from modes.scene import Scene
    from modes.solvers import registry

    f = _scene(tmp_path, 0.02)
    common = ["--n", "32", "--N", "64", "--box", "8", "--scheme", "midpoint", "--realizations",
              "2", "--seed", "3", "--yes"]  # fmt: skip
    out = tmp_path / "cut"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "modes", "compare", str(f), *common, "--out",
                             str(out)], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True,
                            preexec_fn=_default_sigint)  # fmt: skip
    try:
        text = _interrupt_in_second_ib_run(proc)
        rest, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    text += rest
    assert proc.returncode == 130, text
    runs = sorted(p.name for p in (out / "runs").iterdir())
    assert "ib_seed4.checkpoint.npz" in runs and "linear_seed4.npz" not in runs, runs
    assert {"ib_seed3.npz", "linear_seed3.npz"} <= set(runs)
    assert SolverResult.load(out / "runs" / "ib_seed4").status is Status.INTERRUPTED
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "INTERRUPTED" and f"--resume {out}" in text
    # resume: the interrupted run continues from its checkpoint, the rest is loaded
    assert main(["compare", "--resume", str(out), "--yes"]) == 0
    assert not (out / "runs" / "ib_seed4.checkpoint.npz").exists()
    done = json.loads((out / "summary.json").read_text())
    assert done["status"] == "OK" and done["realizations"] == 2
    plan = json.loads((out / "info.json").read_text())["plan"]["other"]["settings"]
    direct = registry.get("ib").run(Scene.from_toml(f), plan, seed=4)
    resumed = SolverResult.load(out / "runs" / "ib_seed4")
    assert resumed.status is Status.OK
    for k in ("t", "p", "sigma", "chi", "x", "y"):
        np.testing.assert_array_equal(_bits(getattr(resumed, k)), _bits(getattr(direct, k)),
                                      err_msg=k)  # fmt: skip


def test_resume_refuses_a_different_scene(tmp_path, capsys):
    f = _scene(tmp_path, 0.004)
    out = tmp_path / "o"
    out.mkdir()
    assert main(["compare", "--resume", str(out)]) == 2
    assert "no compare.json there" in capsys.readouterr().err
    (out / "compare.json").write_text(json.dumps({"scene": {"M": 8}, "args": {}}))
    assert main(["compare", str(f), "--resume", str(out)]) == 2
    assert "the scene differs" in capsys.readouterr().err


@pytest.mark.parametrize("bad", [["--seed", "-3"], ["--realizations", "0"]])
def test_bad_numbers_fail_before_any_work(tmp_path, capsys, bad):
    f = _scene(tmp_path, 0.004)
    assert main(["compare", str(f), *bad, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert bad[0] in err and "Traceback" not in err and not (tmp_path / "o").exists()
