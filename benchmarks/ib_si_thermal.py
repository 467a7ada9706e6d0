"""Equipartition of the semi-implicit ROS2 scheme at large steps (docs/ibcheck.md 3b): the
thermal scene of tests/test_ib_thermal.py::test_equipartition_m3_to_8 (Theta = 0.01, Delta =
0.006 in p_2, n = 32, N = 64, box 4, M = 12) run with scheme="ros2" at F x the explicit stable
step; <|p_m|^2> against Theta / E_m(sigma_bar) (docs/model.md 5), sigma_bar from the mean field
of the measured band (as in that test) and from the measured spring tension. Usage:

    python benchmarks/ib_si_thermal.py [--t-end 40] [--factors 10 30] [--scheme ros2|trap]

Writes benchmarks/results/ib_si_thermal.json (ros2) or ib_si_thermal_<scheme>.json."""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

import ibcheck
from ibcheck.setup import LEGACY  # the settings of its committed results
from modes.bench import machine_info
from modes.scene import ExcessInP2, ModelParams, Scene

RES = Path(__file__).parent / "results"


THETA, M_THERMAL = 0.01, 12


def thermal_case(t_end: float, seed: int) -> tuple[Scene, dict]:
    """The thermal scene of tests/test_ib_thermal.py::test_equipartition_m3_to_8 (Theta = 0.01,
    Delta = 0.006 in p_2, M = 12) and its grid (n = 32, N = 64, box 4), shared with
    benchmarks/ib_stiff_equipartition.py."""
    sc = Scene(params=ModelParams(theta=THETA), shape=ExcessInP2(delta=0.006), noise=True,
               t_end=t_end, M=M_THERMAL)  # fmt: skip
    return sc, dict(n=32, N=64, box=4.0, seed=seed, M=M_THERMAL)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-end", type=float, default=40.0)
    ap.add_argument("--factors", type=float, nargs="+", default=[10.0, 30.0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--scheme", default="ros2", help="ros2 or trap (semi-implicit schemes)")
    a = ap.parse_args(argv)
    th, M = THETA, M_THERMAL
    sc, base = thermal_case(a.t_end, a.seed)
    dts = ibcheck.simulate(sc.replace(t_end=1e-9), **base, dt=1e-9).info["dt_stable"]
    m = np.arange(2, M + 1)
    rows = []
    for f in a.factors:
        dt = f * dts
        t0 = time.perf_counter()
        r = ibcheck.simulate(sc, **base, **LEGACY, scheme=a.scheme, dt=dt,
                             save_every=max(1, int(round(0.02 / dt))))  # fmt: skip
        sel = r.t >= 2.0
        P = np.mean(np.abs(r.modes[sel]) ** 2, axis=0)
        s = float(np.mean(r.tension[sel]))
        dband = float(np.sum((m * m - 1) * P))
        sbar = brentq(lambda x, d=dband: float(np.sum(th / (m * m - 1.5 + x)) - d), -2.49, 1e4)
        ratio_bar = P / (th / ((m * m - 1) * (m * m - 1.5 + sbar)))
        # standard error of <|p_m|^2> by batch means (20 batches, longer than the m >= 3
        # correlation times for t_end >= 40)
        A = np.abs(r.modes[sel]) ** 2
        nb = 20
        bm = np.array([b.mean(axis=0) for b in np.array_split(A, nb)])
        se = bm.std(axis=0, ddof=1) / math.sqrt(nb)
        ratio_s = P / (th / ((m * m - 1) * (m * m - 1.5 + s)))
        row = {"factor": f, "dt": r.info["dt"], "dt_stable_explicit": dts, "status": r.status,
               "message": r.message, "sigma_bar": sbar, "sigma_springs": s,
               "ratio_m3_8_mean_field": ratio_bar[1:7].tolist(),
               "ratio_m3_8_spring_tension": ratio_s[1:7].tolist(),
               "ratio_m3_8_stderr": (se / P * ratio_bar)[1:7].tolist(), "batches": nb,
               "max_dev_m3_8_mean_field": float(np.max(np.abs(ratio_bar[1:7] - 1))),
               "samples": int(sel.sum()), "wall_s": time.perf_counter() - t0}  # fmt: skip
        print(json.dumps(row), flush=True)
        rows.append(row)
    RES.mkdir(exist_ok=True)
    out = {"t_end": a.t_end, "seed": a.seed, "scheme": a.scheme, "rows": rows,
           "machine": machine_info()}  # fmt: skip
    name = "ib_si_thermal.json" if a.scheme == "ros2" else f"ib_si_thermal_{a.scheme}.json"
    (RES / name).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
