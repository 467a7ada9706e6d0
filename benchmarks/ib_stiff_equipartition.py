"""Equipartition of the stiff (node-scale) modes by scheme and step (docs/ibcheck.md 3c): the
thermal scene of benchmarks/ib_si_thermal.py (Theta = 0.01, Delta = 0.006 in p_2, n = 32,
N = 64, box 4), run to t_end with the explicit midpoint rule at 0.5 x its stable step and the
semi-implicit schemes at F x; the rms stretch of one spring about its frame mean against
equipartition of one spring, sqrt(kT / k_s) / dL (thesis eq. A.7), and the mean stretch (the
springs' mean tension / (k_s dL)). Usage:

    python benchmarks/ib_stiff_equipartition.py [--t-end 4]

Writes benchmarks/results/ib_stiff_equipartition.json."""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from ib_si_thermal import THETA, thermal_case

import ibcheck
from ibcheck.setup import LEGACY  # the settings of its committed results
from modes.bench import machine_info

RES = Path(__file__).parent / "results"
RUNS = (("midpoint", 0.5), ("trap", 10.0), ("ros2", 10.0), ("trap", 30.0), ("ros2", 30.0))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-end", type=float, default=4.0)
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args(argv)
    th = THETA
    sc, base = thermal_case(a.t_end, a.seed)
    r0 = ibcheck.simulate(sc.replace(t_end=1e-9), **base, dt=1e-9)
    dts, k_s, dL = r0.info["dt_stable"], r0.info["k_spring"], r0.info["dL"]
    theory = math.sqrt(th / k_s) / dL
    rows = []
    for scheme, f in RUNS:
        t0 = time.perf_counter()
        r = ibcheck.simulate(sc, **base, **LEGACY, scheme=scheme, dt=f * dts,
                             save_every=max(1, int(round(0.01 / (f * dts)))))  # fmt: skip
        sel = r.t >= 0.5
        X, Y = r.X[sel], r.Y[sel]
        s = np.hypot(np.roll(X, -1, 1) - X, np.roll(Y, -1, 1) - Y) / dL - 1.0
        dev = s - s.mean(axis=1, keepdims=True)
        per_frame = np.sqrt(np.mean(dev**2, axis=1))
        rms = float(np.sqrt(np.mean(dev**2)))
        row = {"scheme": scheme, "factor": f, "dt": r.info["dt"], "status": r.status,
               "message": r.message, "rms_stretch": rms, "rms_stretch_over_theory": rms / theory,
               "rms_stretch_stderr_over_theory": float(per_frame.std(ddof=1)
                                                       / math.sqrt(per_frame.size) / theory),
               "mean_stretch": float(s.mean()), "mean_spring_tension": float(k_s * dL * s.mean()),
               "frames": int(sel.sum()), "wall_s": time.perf_counter() - t0}  # fmt: skip
        print(json.dumps(row), flush=True)
        rows.append(row)
    out = {"theta": th, "t_end": a.t_end, "seed": a.seed, "n": 32, "N": 64, "box": 4.0,
           "dt_stable_explicit": dts, "k_spring": k_s, "dL": dL, "rms_stretch_theory": theory,
           "rows": rows, "machine": machine_info()}  # fmt: skip
    RES.mkdir(exist_ok=True)
    (RES / "ib_stiff_equipartition.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
