"""How fast the command line answers, and what `modes demo` costs cold and warm.

    python benchmarks/bench_cli.py [--repeat 7] [--no-demo] [--out FILE]

Every timing is the wall time of a fresh subprocess (`sys.executable -m modes.cli ...`, what
the `modes` console script runs), with PYTHONPATH set to this checkout:

- `python -c pass` (the interpreter alone: the floor every command pays),
- `modes --help`, `modes --version` (the target: < 0.5 s; the parser imports neither numpy
  nor numba, modes/__init__.py resolves its names lazily),
- `import modes` (lazy) against `import modes; modes.simulate; modes.Result` (the whole
  numerical stack: numpy, numba, scipy, pandas -- what `import modes` cost before),
- `modes demo` with a cold numba cache (NUMBA_CACHE_DIR pointed at a new empty folder, so
  nothing in the checkout is deleted) and then twice warm on that cache, with the phases the
  command prints: kernel compilation (or cache load), the simulation's wall_time_s (kernels
  only), writing outputs and figures.

Medians and minima over --repeat runs; the machine is shared, so compare ratios of one run.
Result: benchmarks/results/bench_cli.json (quoted in README.md, "Command line").
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "bench_cli.json"


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("MODES_T_END_FACTOR", None)
    env.update(extra)
    return env


def _time(args: list[str], env: dict[str, str], cwd: str | None = None) -> tuple[float, str]:
    t0 = time.perf_counter()
    p = subprocess.run(args, env=env, cwd=cwd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{args} failed ({p.returncode}): {p.stderr[-2000:]}")
    return wall, p.stdout + p.stderr


def _stats(xs: list[float]) -> dict[str, float]:
    return {"median_s": statistics.median(xs), "min_s": min(xs), "n": len(xs), "all_s": xs}


def _machine() -> dict[str, object]:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "loadavg_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
    }


def _demo_phases(text: str) -> dict[str, float | None]:
    def grab(pattern: str) -> float | None:
        m = re.search(pattern, text)
        return float(m.group(1)) if m else None

    return {
        "compile_s": grab(r"compiled in ([0-9.]+) s"),
        "cache_load_s": grab(r"loaded from numba's cache in ([0-9.]+) s"),
        "simulation_wall_time_s": grab(r"wall_time_s\s+([0-9.eE+-]+)"),
        "outputs_and_figures_s": grab(r"written in ([0-9.]+) s"),
        "printed_compiling": "compiling kernels (first run only)" in text,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--no-demo", action="store_true", help="skip the cold/warm demo runs")
    ap.add_argument("--out", default=str(OUT), help="the result file (default: %(default)s)")
    a = ap.parse_args(argv)
    py = sys.executable
    env = _env()
    cases = {
        "python -c pass": [py, "-c", "pass"],
        "modes --help": [py, "-m", "modes.cli", "--help"],
        "modes --version": [py, "-m", "modes.cli", "--version"],
        "import modes (lazy)": [py, "-c", "import modes"],
        "import modes + numerical stack": [
            py,
            "-c",
            "import modes; modes.simulate; modes.Result; modes.diagnostics.summarize",
        ],
    }
    out: dict[str, object] = {"machine_before": _machine(), "repeat": a.repeat, "cases": {}}
    for name, args in cases.items():
        _time(args, env)  # one untimed run: the OS file cache, __pycache__ bytecode
        out["cases"][name] = _stats([_time(args, env)[0] for _ in range(a.repeat)])  # type: ignore[index]
        print(f"{name:34s} median {out['cases'][name]['median_s']:.3f} s")  # type: ignore[index]
    c = out["cases"]  # type: ignore[assignment]
    out["ratio_full_import_over_help"] = (
        c["import modes + numerical stack"]["median_s"] / c["modes --help"]["median_s"]  # type: ignore[index]
    )
    if not a.no_demo:
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as work:
            denv = _env(NUMBA_CACHE_DIR=cache)
            runs = []
            for label in ("cold", "warm 1", "warm 2"):
                wall, text = _time([py, "-m", "modes.cli", "demo", "--out", "demo-out"], denv, work)
                size = (Path(work) / "demo-out" / "modes.csv").stat().st_size
                runs.append({"run": label, "total_wall_s": wall, "modes_csv_bytes": size,
                             **_demo_phases(text)})  # fmt: skip
                print(f"modes demo ({label}): {wall:.1f} s total, {runs[-1]}")
            out["demo"] = runs
    out["machine_after"] = _machine()
    out["command"] = (
        "python benchmarks/bench_cli.py"
        + (" --no-demo" if a.no_demo else "")
        + (f" --out {a.out}" if Path(a.out).resolve() != OUT else "")
    )
    dest = Path(a.out)
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(json.dumps(out, indent=1))
    print(f"wrote {dest}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
