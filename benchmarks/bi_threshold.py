"""Cost of an elongated threshold-reversal run (issue 18 item 5, second half; docs/bicheck.md
8.4): the thesis's elongated vesicle (0.4, S = 4 1/s, seeded 1e-6 in modes 2..40), first
reversal at t' = 1, then reversed by the scene's ThresholdRule (rule "re", threshold 0.5 of
sqrt(Delta/3), modes.flows defaults) to t' = 30, at the default settings. Usage:

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bi_threshold.py [--N 96] [--tp-end 30]

writes benchmarks/results/bi_threshold.json (with the reversal times and the |p_2|, sigma
series)."""

from __future__ import annotations

import argparse
import time

import numpy as np
from _bi_common import CASES, machine, reversal_scene, tprime, write

import bicheck
import modes


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, default=96)
    ap.add_argument("--tp-end", type=float, default=30.0)
    a = ap.parse_args()
    c = CASES["elong"]()
    base = reversal_scene("elong", tp_end=a.tp_end)
    flow = modes.ThresholdReversal(chi=c.si.chi, t_first=c.t0)
    sc = base.replace(flow=flow, name=f"elong threshold (re, 0.5) to t' = {a.tp_end:g}")
    m0 = machine()
    t0 = time.perf_counter()
    r = bicheck.simulate(sc, N=a.N, save_dt=sc.t_end / 3000)
    wall = time.perf_counter() - t0
    i = r.info
    step = max(1, len(r.t) // 600)
    out = {"N": a.N, "tp_end": a.tp_end, "status": r.status.name, "message": r.message,
           "wall_s": wall, "n_steps": i["n_steps"], "n_rejected": i["n_rejected"],
           "n_solves": i["n_solves"], "n_reversals": int(len(r.reversal_times)),
           "reversal_tp": np.asarray(tprime("elong", r.reversal_times)).tolist(),
           "threshold_p2": i["threshold_p2"], "area_drift": i["area_drift"],
           "length_drift": i["length_drift"], "area_corrected_total": i["area_corrected_total"],
           "series": {"tp": np.asarray(tprime("elong", r.t[::step])).tolist(),
                      "p2": np.abs(r.p[::step, 0]).tolist(), "sigma": r.sigma[::step].tolist()},
           "machine_start": m0, "machine_end": machine()}  # fmt: skip
    print({k: v for k, v in out.items() if k not in ("series", "machine_start", "machine_end")})
    write("bi_threshold", out)


if __name__ == "__main__":
    main()
