"""Every fenced ```python and ```bash block of README.md runs as written.

What runs, exactly (each block in a fresh temporary folder that holds a link to examples/, with
PYTHONPATH = this checkout and `modes`, `ibcheck`, `python` on PATH as shims for
`sys.executable -m modes.cli`, `-m ibcheck.cli` and `sys.executable`):

- the two install lines: their `python3 -m venv .venv`, `. .venv/bin/activate` and
  `pip install ...` parts are skipped (this test runs in an environment where the package is
  importable already; a fresh install needs the network). The rest runs: `modes demo --out
  modes-out` as written, and `python -m pytest` in a cheap form, `python -m pytest
  --collect-only -q` in the checkout (the suite, test extras included, imports and collects;
  running it here would run this test again);
- the python block, as written, with `sys.executable`;
- the first bash block of commands, as written, with MODES_T_END_FACTOR=0.7 (modes/cli.py: every
  scene's t_end x 0.7, which keeps the thesis scene's reversal at 4.37e-3 and t* near 5.1e-3 of
  its 8.37e-3 tau); it must exit 0;
- the block of minute-long commands (compare, bench, ibcheck) only with `-m slow`.
"""

from __future__ import annotations

import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SKIPPED = ("python3 -m venv", ". .venv/bin/activate", "pip install")


def blocks() -> list[tuple[str, str]]:
    return re.findall(r"^```(python|bash)\n(.*?)^```", README.read_text(), re.S | re.M)


def _shims(tmp: Path) -> dict[str, str]:
    bin_ = tmp / "bin"
    bin_.mkdir()
    for name, target in (("modes", "-m modes.cli"), ("ibcheck", "-m ibcheck.cli"),
                         ("python", ""), ("python3", "")):  # fmt: skip
        f = bin_ / name
        f.write_text(f'#!/bin/sh\nexec "{sys.executable}" {target} "$@"\n')
        f.chmod(f.stat().st_mode | stat.S_IEXEC)
    env = dict(os.environ)
    env["PATH"] = f"{bin_}{os.pathsep}{env['PATH']}"
    env["PYTHONPATH"] = str(ROOT)
    env["MODES_T_END_FACTOR"] = "0.7"
    env["MPLBACKEND"] = "Agg"
    return env


def _workdir(tmp: Path) -> Path:
    work = tmp / "work"
    work.mkdir()
    (work / "examples").symlink_to(ROOT / "examples")
    return work


def _run(cmd: list[str], cwd: Path, env: dict[str, str], timeout: float = 900) -> str:
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout,
                       check=False)  # fmt: skip
    assert p.returncode == 0, f"{cmd} exited {p.returncode}\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p.stdout + p.stderr


def test_readme_has_the_blocks():
    kinds = [k for k, _ in blocks()]
    assert kinds.count("python") >= 1 and kinds.count("bash") >= 4


def _install_parts(line: str) -> tuple[list[str], list[str]]:
    parts = [p.strip() for p in line.split("&&")]
    skipped = [p for p in parts if p.startswith(SKIPPED)]
    return skipped, [p for p in parts if not p.startswith(SKIPPED)]


def test_install_lines(tmp_path):
    install = [b for k, b in blocks() if k == "bash" and "python3 -m venv" in b]
    assert len(install) == 2
    env = _shims(tmp_path)
    work = _workdir(tmp_path)
    skipped, rest = _install_parts(install[0].strip())
    assert len(skipped) == 3 and rest == ["modes demo --out modes-out"], rest
    out = _run(["bash", "-e", "-c", rest[0]], work, env)
    assert (work / "modes-out" / "summary.json").exists() and "status 0" in out
    skipped, rest = _install_parts(install[1].strip())
    assert len(skipped) == 3 and rest == ["python -m pytest"], rest
    out = _run(["bash", "-e", "-c", "python -m pytest --collect-only -q -p no:cacheprovider"],
               ROOT, env)  # fmt: skip
    counts = [int(n) for n in re.findall(r"^tests/test_\w+\.py: (\d+)$", out, re.M)]
    assert len(counts) >= 20 and sum(counts) >= 200 and "rror" not in out, out[-1000:]


def test_python_block(tmp_path):
    (code,) = [b for k, b in blocks() if k == "python"]
    env = _shims(tmp_path)
    work = _workdir(tmp_path)
    (work / "snippet.py").write_text(code)
    out = _run([sys.executable, "snippet.py"], work, env)
    assert "<modes.Result" in out and "array(" not in out.split("Summary(")[0]


def _command_blocks() -> list[str]:
    return [b for k, b in blocks() if k == "bash" and "python3 -m venv" not in b]


def test_command_block(tmp_path):
    fast = _command_blocks()[0]
    env = _shims(tmp_path)
    work = _workdir(tmp_path)
    out = _run(["bash", "-e", "-o", "pipefail", "-c", fast], work, env)
    assert "MODES_T_END_FACTOR=0.7" in out
    assert (work / "sweep-out" / "sweep_m_star_at_t_star.png").exists()
    assert (work / "demo-out" / "summary.json").exists()


@pytest.mark.slow
def test_slow_command_block(tmp_path):
    slow = _command_blocks()[1]
    env = _shims(tmp_path)
    work = _workdir(tmp_path)
    _run(["bash", "-e", "-o", "pipefail", "-c", slow], work, env, timeout=3600)
