"""Memory and time of an ibcheck step per grid point: the constants of the size check that
`ibcheck.setup.check_size` applies before any set-up (issue 21).

    python benchmarks/ib_size_costs.py   # ~1 min; results/ib_size_costs.json

For each scheme (midpoint, ros2, trap), deterministic and thermal, n = 128, 256, 512 (N = n,
box 8): the peak traced memory (tracemalloc: numpy's allocations) of `simulate` running 4 steps
after a warm-up run, per grid point n^2, and the wall time per step per n^2 log2(n^2).
"""

from __future__ import annotations

import json
import os
import platform
import time
import tracemalloc
from pathlib import Path

import numpy as np

from ibcheck import IBSettings, simulate
from modes.scene import Ellipse, ModelParams, Scene, Steady

OUT = Path(__file__).resolve().parent / "results" / "ib_size_costs.json"


def main() -> None:
    rows = []
    load = [os.getloadavg()[0]]
    for noise in (False, True):
        for scheme in ("midpoint", "ros2", "trap"):
            for n in (128, 256, 512):
                sc = Scene(params=ModelParams(theta=0.01 if noise else 0.0),
                           shape=Ellipse(axis_ratio=0.9), flow=Steady(chi=1.0), M=8, t_end=1.0,
                           noise=noise)  # fmt: skip
                s = IBSettings(n=n, N=n, box=8.0, scheme=scheme)
                simulate(sc, s, t_end=1e-7, dt=1e-8)  # compile and warm
                tracemalloc.start()
                t0 = time.perf_counter()
                r = simulate(sc, s, t_end=4e-7, dt=1e-7)
                wall = time.perf_counter() - t0
                peak = tracemalloc.get_traced_memory()[1]
                tracemalloc.stop()
                per = wall / 4 / (n * n * np.log2(n * n))
                rows.append({"noise": noise, "scheme": scheme, "n": n, "status": int(r.status),
                             "peak_bytes_per_point": peak / n**2,
                             "s_per_step_per_n2log2n2": float(per)})  # fmt: skip
                print(rows[-1])
    load.append(os.getloadavg()[0])
    out = {"command": "python benchmarks/ib_size_costs.py", "rows": rows,
           "max_peak_bytes_per_point": {
               "deterministic": max(r["peak_bytes_per_point"] for r in rows if not r["noise"]),
               "thermal": max(r["peak_bytes_per_point"] for r in rows if r["noise"])},
           "min_s_per_step_per_n2log2n2": min(r["s_per_step_per_n2log2n2"] for r in rows),
           "machine": {"cpu": platform.processor() or platform.machine(),
                       "python": platform.python_version(), "loadavg_1min": load}}  # fmt: skip
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
