"""Wall time of the README's block of longer commands (compare, bench, ibcheck), each run as
written in a fresh folder, so the README can say how long they take (issue 21).

    python benchmarks/bench_readme_commands.py   # results/bench_readme_commands.json

The block is read from README.md (the ```bash block after "These take"), each line run by
`bash -e -c` with `modes`/`ibcheck` on PATH as `sys.executable -m modes.cli` / `-m ibcheck.cli`
and PYTHONPATH = this checkout (as tests/test_readme.py does, but without
MODES_T_END_FACTOR: the full scenes). Records the 1-minute load average before and after each.
"""

from __future__ import annotations

import json
import os
import platform
import re
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "bench_readme_commands.json"


def commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"^```bash\n(.*?)^```", text, re.S | re.M)
    slow = [b for b in blocks if "modes compare" in b and "modes bench" in b]
    assert len(slow) == 1, "the README's block of longer commands"
    return [ln.strip() for ln in slow[0].splitlines() if ln.strip()]


def main() -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        (t / "bin").mkdir()
        for name, target in (("modes", "-m modes.cli"), ("ibcheck", "-m ibcheck.cli")):
            f = t / "bin" / name
            f.write_text(f'#!/bin/sh\nexec "{sys.executable}" {target} "$@"\n')
            f.chmod(f.stat().st_mode | stat.S_IEXEC)
        env = {k: v for k, v in os.environ.items() if k != "MODES_T_END_FACTOR"}
        env.update(PATH=f"{t / 'bin'}{os.pathsep}{env['PATH']}", PYTHONPATH=str(ROOT),
                   MPLBACKEND="Agg")  # fmt: skip
        for i, cmd in enumerate(commands()):
            work = t / f"w{i}"
            work.mkdir()
            (work / "examples").symlink_to(ROOT / "examples")
            load0 = os.getloadavg()[0]
            t0 = time.perf_counter()
            p = subprocess.run(["bash", "-e", "-c", cmd], cwd=work, env=env, capture_output=True,
                               text=True, check=False)  # fmt: skip
            wall = time.perf_counter() - t0
            tail = (p.stdout + p.stderr).strip().splitlines()[-3:]
            load = [load0, os.getloadavg()[0]]
            rows.append({"command": cmd, "wall_s": round(wall, 2), "exit": p.returncode,
                         "loadavg_1min": load, "last_lines": tail})  # fmt: skip
            print(f"{wall:7.1f} s  exit {p.returncode}  {cmd}")
    out = {"command": "python benchmarks/bench_readme_commands.py", "rows": rows,
           "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                       "python": platform.python_version()}}  # fmt: skip
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
