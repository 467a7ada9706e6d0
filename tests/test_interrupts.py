"""Interrupts and kills lose nothing (issue 10, section 3): pool workers exit with their parent,
Ctrl-C of a run writes what was computed with status "interrupted", checkpoint/resume is
bit-identical, outputs are written atomically."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

import modes
import modes.checkpoint

ROOT = Path(__file__).resolve().parents[1]


def _default_sigint() -> None:
    """preexec_fn of a child this test interrupts: SIGINT back to its default, so that Python
    installs its KeyboardInterrupt handler even when this process was started with SIGINT
    ignored (a shell's background job, `cmd &`, inherits SIG_IGN; a child keeps it)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_sweep_workers_exit_with_parent(tmp_path: Path) -> None:
    """`modes sweep --workers 2` killed by SIGKILL: both pool workers (and the resource
    tracker) must be gone within 20 s (they poll their parent every 0.5 s)."""
    psutil = pytest.importorskip("psutil")
    spec = tmp_path / "sweep.toml"
    spec.write_text(
        textwrap.dedent(
            """
            name = "kill test"
            M = 16
            t_end = 400.0
            [shape]
            kind = "ellipse"
            axis_ratio = 0.8
            [flow]
            kind = "steady"
            chi = 1.0
            [sweep]
            chi = [1.0, 2.0, 3.0, 4.0]
            """
        )
    )
    cmd = [sys.executable, "-m", "modes.cli", "sweep", str(spec), "--workers", "2",
           "--out", str(tmp_path / "out"), "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 120
        kids: list = []
        while time.monotonic() < deadline:
            kids = parent.children(recursive=True)
            if len(kids) >= 3:  # resource tracker + 2 workers
                break
            time.sleep(0.2)
        assert len(kids) >= 2, f"the sweep did not start its workers: {kids}"
        time.sleep(1.0)  # let the workers reach their first point
        proc.kill()
        proc.wait(timeout=10)
        gone, alive = psutil.wait_procs(kids, timeout=20)
        alive = [k for k in alive if k.is_running() and k.status() != psutil.STATUS_ZOMBIE]
        assert not alive, f"orphans still alive 20 s after the parent was killed: {alive}"
    finally:
        if proc.poll() is None:
            proc.kill()
        for k in kids:  # only the processes this test started
            try:
                k.kill()
            except psutil.NoSuchProcess:
                pass


# --------------------------------------------------------------------------------------------
# Ctrl-C of a modes run, checkpoint and resume
# --------------------------------------------------------------------------------------------
def _bits(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    if np.iscomplexobj(a):
        a = a.view(np.float64)
    return a.view(np.int64)


def _same_bits(r1: modes.Result, r2: modes.Result) -> None:
    for k in ("t", "p", "sigma", "sigma_avg", "chi", "delta", "reversal_times"):
        np.testing.assert_array_equal(_bits(getattr(r1, k)), _bits(getattr(r2, k)), err_msg=k)


class _SigintAt:
    """A custom flow chi(t) = chi that sends this process SIGINT the first time it is asked
    for a time past t_hit: the solver tabulates it chunk by chunk, so the interrupt arrives
    during a known chunk, deterministically."""

    def __init__(self, chi: float, t_hit: float) -> None:
        self.chi, self.t_hit, self.fired = chi, t_hit, False

    def __call__(self, t: float) -> float:
        if t > self.t_hit and not self.fired:
            self.fired = True
            os.kill(os.getpid(), signal.SIGINT)
        return self.chi

    def __repr__(self) -> str:
        return "sigint-flow"  # the same repr for both runs (the checkpoint compares scenes)


def _ctrl_c_scene(t_hit: float) -> modes.Scene:
    # M = 8: 299,593 steps per kernel chunk (modes.driver._CHUNK_VALUES // 7); 4 chunks
    return modes.Scene(params=modes.ModelParams(theta=1e-3), shape=modes.Ellipse(0.8),
                       flow=modes.Custom(func=_SigintAt(1.0, t_hit)), M=8, t_end=100.0,
                       noise=True, name="ctrl-c")  # fmt: skip


def test_ctrl_c_keeps_what_was_computed_and_resume_is_bit_identical(tmp_path: Path) -> None:
    """Noise on (heun, projected): Ctrl-C during the second chunk stops the run at the end of
    that chunk with status 4 and the saves so far, and writes a checkpoint; resuming it gives
    the uninterrupted run bit for bit (int64 patterns of every saved array)."""
    dt, kw = 1e-4, {"save_every": 5000, "seed": 7}
    full = modes.simulate(_ctrl_c_scene(1e9), "heun", dt, **kw)
    assert full.status == 0
    ck = tmp_path / "ck.npz"
    part = modes.simulate(_ctrl_c_scene(40.0), "heun", dt, checkpoint=ck, **kw)
    assert part.status == 4 and part.message.startswith("interrupted")
    assert 40.0 <= part.t[-1] < 100.0 and np.all(np.isfinite(part.p))
    n = part.t.size
    np.testing.assert_array_equal(_bits(part.p), _bits(full.p[:n]))  # what it kept is right
    res = modes.simulate(_ctrl_c_scene(1e9), "heun", dt, resume_from=ck, **kw)
    assert res.status == 0
    _same_bits(res, full)
    # a checkpoint of another run is refused with the settings that differ
    with pytest.raises(ValueError, match=r"save_every = 5000 \(this run: 2500\)"):
        modes.simulate(_ctrl_c_scene(1e9), "heun", dt, resume_from=ck, save_every=2500, seed=7)


def test_periodic_checkpoints_resume_bit_identically(tmp_path: Path) -> None:
    """A checkpoint written every chunk of a deterministic threshold-reversal run (its flow
    state lives in the kernel), copied mid-run, resumes to the same bits."""
    sc = modes.Scene(shape=modes.Ellipse(0.8), flow=modes.ThresholdReversal(5.0, 0.5), M=8,
                     t_end=60.0)  # fmt: skip
    kw = {"save_every": 4000}
    full = modes.simulate(sc, "rk2", 1e-4, **kw)
    ck = tmp_path / "ck.npz"
    copies: list[Path] = []
    orig = modes.checkpoint.write_checkpoint

    def spy(path: Any, *a: Any) -> None:
        orig(path, *a)
        copies.append(tmp_path / f"copy{len(copies)}.npz")
        copies[-1].write_bytes(Path(path).read_bytes())

    mp = pytest.MonkeyPatch()
    mp.setattr(modes.checkpoint, "write_checkpoint", spy)
    try:
        modes.simulate(sc, "rk2", 1e-4, checkpoint=ck, checkpoint_every=1, **kw)
    finally:
        mp.undo()
    assert len(copies) >= 2
    res = modes.simulate(sc, "rk2", 1e-4, resume_from=copies[0], **kw)
    _same_bits(res, full)
    assert len(full.reversal_times) >= 2


def test_resume_refuses_a_file_that_is_not_a_checkpoint(tmp_path: Path) -> None:
    f = tmp_path / "scene.toml"
    f.write_text("M = 8\n")
    sc = modes.Scene(M=8, t_end=1e-3)
    with pytest.raises(ValueError, match="not a modes checkpoint"):
        modes.simulate(sc, "rk2", resume_from=f)
    r = modes.simulate(sc, "rk2")
    r.save(tmp_path / "res")
    with pytest.raises(ValueError, match="not a modes checkpoint"):
        modes.simulate(sc, "rk2", resume_from=tmp_path / "res.npz")


def test_cli_ctrl_c_writes_interrupted_outputs_and_resumes(tmp_path: Path) -> None:
    """`modes run` in a subprocess, SIGINT once its first checkpoint exists: exit 130,
    summary.json says "interrupted" beside complete CSV files; `--resume` then finishes the
    run with the arrays of an uninterrupted run, bit for bit."""
    args = ["run", "--M", "8", "--axis-ratio", "0.8", "--flow", "steady", "--chi", "1",
            "--noise", "--theta", "1e-3", "--method", "heun", "--dt", "2e-4",
            "--t-end", "600", "--save-every", "20000", "--seed", "5"]  # fmt: skip
    out = tmp_path / "int"
    cmd = [sys.executable, "-m", "modes.cli", *args, "--checkpoint-every", "1", "--out"]
    proc = subprocess.Popen([*cmd, str(out)], env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)  # fmt: skip
    try:
        deadline = time.monotonic() + 180
        while not (out / "checkpoint.npz").exists() and time.monotonic() < deadline:
            if proc.poll() is not None:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, (stdout, stderr)
    assert "Traceback" not in stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == 4 and s["status_name"] == "interrupted"
    part = modes.Result.load(out / "result")
    rows = pd.read_csv(out / "modes.csv")
    assert len(rows) == part.t.size * 7  # the CSV is complete for what was computed
    assert part.t[-1] < 600.0
    ck = tmp_path / "ck.npz"
    ck.write_bytes((out / "checkpoint.npz").read_bytes())
    env = _env()
    run = [sys.executable, "-m", "modes.cli", *args]
    p = subprocess.run([*run, "--resume", str(ck), "--out", str(tmp_path / "res")], env=env,
                       capture_output=True, text=True, timeout=300)  # fmt: skip
    assert p.returncode == 0, p.stderr
    p = subprocess.run([*run, "--out", str(tmp_path / "full")], env=env, capture_output=True,
                       text=True, timeout=300)  # fmt: skip
    assert p.returncode == 0, p.stderr
    _same_bits(modes.Result.load(tmp_path / "res" / "result"),
               modes.Result.load(tmp_path / "full" / "result"))  # fmt: skip


def test_outputs_are_written_atomically(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An error (or Ctrl-C) while writing leaves the previous files whole and no summary that
    claims a status for files that are not there; no temporary file is left behind."""
    from modes.cli import write_outputs

    r = modes.simulate(modes.Scene(M=8, t_end=1e-3, shape=modes.Ellipse(0.8)), "rk2")
    out = tmp_path / "o"
    write_outputs(r, out)
    before = (out / "modes.csv").read_bytes()

    def boom(*a: Any, **k: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(pd.DataFrame, "to_csv", boom)
    with pytest.raises(KeyboardInterrupt):
        write_outputs(r, out)
    assert (out / "modes.csv").read_bytes() == before
    assert not (out / "summary.json").exists()  # removed first, written last
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
