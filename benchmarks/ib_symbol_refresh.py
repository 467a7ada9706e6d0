"""How far the mobility symbol of ROS2 / trap drifts from the shape it was measured on, against
the refresh criterion h max |kappa - kappa_ref| (issue 20 item 4; docs/ibcheck.md 3b). The
thesis quasi-circular scene (deterministic, M = 32, chi = 287 reversed at t0), n = 64,
N = 128, box 6, ROS2 at 8 x 3.4e-6; at ~16 saved shapes the symbol is measured anew
(`measure_mobility_symbol`) and compared with the one of the initial shape: the largest
relative difference of its normal and tangential diagonals over k (all k, and k >= 2: k = 0
is the area mode with ~0 normal mobility, k = 1 the translations), next to the criterion.
Usage:

    python benchmarks/ib_symbol_refresh.py

Writes benchmarks/results/ib_symbol_refresh.json."""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np

import ibcheck
import modes
from ibcheck.implicit import curvature_change, measure_mobility_symbol, node_curvature
from ibcheck.setup import make_dynamics
from modes.bench import machine_info

RES = Path(__file__).parent / "results"


def main() -> None:
    sc = modes.thesis_scene(noise=False, M=32)
    s = ibcheck.IBSettings(n=64, N=128, box=6.0, scheme="ros2", save_every=20,
                           scheme_options={"accuracy_bound": math.inf})  # fmt: skip
    t0 = time.perf_counter()
    r = ibcheck.simulate(sc, s, dt=8 * 3.4e-6)
    dyn, X0, Y0, _, _ = make_dynamics(sc, s)
    m0 = measure_mobility_symbol(X0, Y0, dyn.mobility)
    k0 = node_curvature(X0, Y0)
    rows = []
    for i in range(0, len(r.t), max(1, len(r.t) // 16)):
        X, Y = r.X[i], r.Y[i]
        m = measure_mobility_symbol(X, Y, dyn.mobility)
        rel = np.abs(m0.mu / m.mu - 1)
        err = rel.max(axis=1)
        err2 = rel[:, 2:].max(axis=1)  # without k = 0 (area, ~0 normal mobility) and k = 1
        rows.append({"t": float(r.t[i]), "criterion": curvature_change(X, Y, k0, dyn.h),
                     "max_rel_diff_mu_nn": float(err[0]), "max_rel_diff_mu_tt": float(err[1]),
                     "max_rel_diff_mu_nn_k2": float(err2[0]),
                     "max_rel_diff_mu_tt_k2": float(err2[1]),
                     "k_of_max_tt_k2": int(2 + np.argmax(rel[1, 2:])),
                     "tension": float(r.tension[i])})  # fmt: skip
        print(json.dumps(rows[-1]), flush=True)
    out = {"scene": "modes.thesis_scene(noise=False, M=32)", "n": 64, "N": 128, "box": 6.0,
           "dt": r.info["dt"], "t0_reversal": 4.37e-3, "status": r.status, "rows": rows,
           "wall_s": time.perf_counter() - t0, "machine": machine_info(),
           "loadavg": os.getloadavg()}  # fmt: skip
    RES.mkdir(exist_ok=True)
    (RES / "ib_symbol_refresh.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
