"""Per-step cost of a deterministic run whose undriven modes decay by tens of decades (the
thesis scene, rk2, M = 96), which is where subnormal numbers appear (docs/numerics.md 1).
Usage: python benchmarks/bench_underflow.py  -> benchmarks/results/bench_underflow.json"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

import modes
from modes.bench import machine_info


def main() -> None:
    sc = modes.thesis_scene(noise=False, M=96).replace(t_end=0.02)
    modes.simulate(sc.replace(t_end=1e-4), "rk2", 2e-6)  # compile
    walls = []
    for _ in range(5):
        t0 = time.perf_counter()
        r = modes.simulate(sc, "rk2", 2e-6, save_every=1000)
        walls.append(time.perf_counter() - t0)
    out = {
        "machine": machine_info(),
        "scene": "modes.thesis_scene(noise=False, M=96), t_end = 0.02, rk2, dt = 2e-6",
        "n_steps": r.info["n_steps"],
        "us_per_step_median": 1e6 * float(np.median(walls)) / r.info["n_steps"],
        "smallest_final_abs_p": float(np.abs(r.p[-1]).min()),
    }
    path = Path(__file__).parent / "results" / "bench_underflow.json"
    path.write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
