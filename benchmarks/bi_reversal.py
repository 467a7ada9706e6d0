"""bicheck on the thesis's single reversal (issue 18 items 2, 3, 5; docs/bicheck.md 8): the
seeded deterministic quasi-circular (0.8) and elongated (0.4) vesicles at the default settings
(bdf2, adaptive, time_tol 1e-6, mode_rtol 1e-4, area restored) for a list of N: t'*, m*, min
sigma (their convergence in N), area and length drift (and the area the corrections
restored), steps and wall time; plus one run per case without the area correction (the
scheme's own drift).
Usage:

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bi_reversal.py [--N ...]
        [--cases quasi elong]
    ... bi_reversal.py --cases quasi --N 160 --tols 1e-3 1e-4 1e-5 --time-tols 1e-6 1e-8

writes benchmarks/results/bi_reversal.json (bi_reversal_tol.json with --tols)."""

from __future__ import annotations

import argparse
import time

import numpy as np
from _bi_common import machine, reversal_numbers, reversal_scene, tprime, write

import bicheck
from modes import diagnostics as D

TP_AT = {"quasi": (1.1, 1.2, 1.3), "elong": (1.5, 2.0, 2.5)}


def one(case: str, N: int, **kw) -> dict:  # noqa: ANN003
    sc = reversal_scene(case)
    t0 = time.perf_counter()
    r = bicheck.simulate(sc, N=N, save_dt=sc.t_end / 1500, **kw)
    wall = time.perf_counter() - t0
    i = r.info
    out = {"case": case, "N": N, **kw, "status": r.status.name, "message": r.message,
           "wall_s": wall, "n_steps": i["n_steps"], "n_rejected": i["n_rejected"],
           "n_solves": i["n_solves"], "area_drift": i["area_drift"],
           "length_drift": i["length_drift"], "area_corrected_total": i["area_corrected_total"],
           "spacing_max": i["spacing_max"], "local_error_max": i["local_error_max"]}  # fmt: skip
    out.update(reversal_numbers(case, r.t, r.p, r.sigma, sc.flow.t0))
    # |p_2| and m* at fixed t' (robust where the minimum of |p_2| is flat), and the series
    # behind every number (thinned to 300 saves)
    tp = np.asarray(tprime(case, r.t))
    for q in TP_AT[case]:
        k = int(np.argmin(np.abs(tp - q)))
        out[f"p2_at_{q:g}"] = float(abs(r.p[k, 0]))
        out[f"mstar_at_{q:g}"] = float(D.dominant_mode(r.p[k]))
    step = max(1, len(r.t) // 300)
    out["series"] = {"tp": tp[::step].tolist(), "p2": np.abs(r.p[::step, 0]).tolist(),
                     "mstar": np.atleast_1d(D.dominant_mode(r.p[::step])).tolist(),
                     "sigma": r.sigma[::step].tolist()}  # fmt: skip
    print({k: v for k, v in out.items() if k != "series"}, flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--N", type=int, nargs="+", default=None,
                    help="default: 160 192 256 (quasi), 96 128 160 (elong)")  # fmt: skip
    ap.add_argument("--cases", nargs="+", default=["quasi", "elong"])
    ap.add_argument("--tols", type=float, nargs="+", default=None,
                    help="instead: a mode_rtol study at each N (bi_reversal_tol.json)")  # fmt: skip
    ap.add_argument("--time-tols", type=float, nargs="+", default=[],
                    help="with --tols: also runs without mode_rtol at these time_tol")  # fmt: skip
    a = ap.parse_args()
    m0 = machine()
    Ns = {"quasi": [160, 192, 256], "elong": [96, 128, 160]}
    if a.N:
        Ns = {c: a.N for c in Ns}
    if a.tols:
        runs = [one(case, N, mode_rtol=tol) for case in a.cases for N in Ns[case]
                for tol in a.tols]  # fmt: skip
        runs += [one(case, N, mode_rtol=None, time_tol=tt) for case in a.cases
                 for N in Ns[case] for tt in a.time_tols]  # fmt: skip
        write("bi_reversal_tol", {"machine_start": m0, "machine_end": machine(), "runs": runs})
        return
    runs = []
    for case in a.cases:
        for N in Ns[case]:
            runs.append(one(case, N))
        runs.append(one(case, min(Ns[case]), area_correction=False))
    note = (
        "bicheck defaults: bdf2, adaptive, time_tol 1e-6, mode_rtol 1e-4, area_correction "
        "on; seed_amplitude 1e-6 in modes 2..M (M = 70 quasi-circular, 40 elongated)"
    )
    write("bi_reversal", {"machine_start": m0, "machine_end": machine(), "runs": runs,
                          "settings": note})  # fmt: skip


if __name__ == "__main__":
    main()
