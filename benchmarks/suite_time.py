"""How long the default test suite takes, for the README (issue 21).

    python benchmarks/suite_time.py                       # runs `python -m pytest --durations=40`
    python benchmarks/suite_time.py --from-log LOG [--load-samples FILE] [--note TEXT]

Either runs the README's test command (with --durations=40, PYTHONPATH = this checkout) and
samples the 1-minute load average every 20 s while it runs, or reads such a run's log (and a
file of load samples, one number per line) that was made by hand. Writes
benchmarks/results/suite_time.json: wall time, the pytest summary line (passed, failed,
deselected), the load samples and the 40 slowest tests.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "suite_time.json"


def parse(log: str) -> dict:
    summary = re.findall(r"^(?:=+ )?(\d+ (?:passed|failed).*) in ([0-9.]+)s", log, re.M)
    slow = re.findall(r"^([0-9.]+)s (call|setup|teardown)\s+(\S+)", log, re.M)
    counts = {k: int(v) for v, k in re.findall(r"(\d+) (passed|failed|deselected|skipped)",
                                               summary[-1][0])} if summary else {}  # fmt: skip
    return {"pytest_summary": summary[-1][0] if summary else None,
            "pytest_seconds": float(summary[-1][1]) if summary else None, "counts": counts,
            "slowest": [{"s": float(s), "when": w, "test": t} for s, w, t in slow]}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--from-log")
    ap.add_argument("--load-samples")
    ap.add_argument("--note", default="")
    a = ap.parse_args(argv)
    loads: list[float] = []
    if a.from_log:
        log = Path(a.from_log).read_text()
        if a.load_samples:
            loads = [float(x) for x in Path(a.load_samples).read_text().split()]
        how = f"python benchmarks/suite_time.py --from-log {a.from_log}"
    else:
        done = threading.Event()

        def sample() -> None:
            while not done.wait(20.0):
                loads.append(os.getloadavg()[0])

        loads.append(os.getloadavg()[0])
        threading.Thread(target=sample, daemon=True).start()
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider",
                            "--durations=40"], cwd=ROOT, env=env, capture_output=True,
                           text=True, check=False)  # fmt: skip
        done.set()
        log = p.stdout + p.stderr + f"\n{time.perf_counter() - t0:.1f} s wall\n"
        how = "python benchmarks/suite_time.py"
    wall = re.findall(r"^([0-9.]+) s wall", log, re.M)
    out = {"command": how, "note": a.note, "wall_s": float(wall[-1]) if wall else None,
           **parse(log), "loadavg_1min_samples": loads,
           "loadavg_1min_mean": sum(loads) / len(loads) if loads else None,
           "machine": {"cpu": platform.processor() or platform.machine(),
                       "cores": os.cpu_count(), "python": platform.python_version()}}  # fmt: skip
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: v for k, v in out.items() if k != "slowest"}, indent=1))


if __name__ == "__main__":
    main()
