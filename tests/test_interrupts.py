"""Interrupts and kills lose nothing (issue 10, section 3): pool workers exit with their parent,
Ctrl-C of a run writes what was computed with status "interrupted", checkpoint/resume is
bit-identical, outputs are written atomically."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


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
