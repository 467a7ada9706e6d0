"""Relaxation rates of a pre-tensioned circle, one small mode (docs/ibcheck.md, "Relaxation").

Linear theory (docs/model.md "Forces and mobility", lambda = 1, sigma_hat = s0 fixed):
    rate_m = |m| (m^2 - 3/2 + s0) / 4   (per tau).
The IB rate is fitted to log|p_m(t)| for t in [0.1 T, T], T = 0.4 / rate_m, amplitude 1e-3.
For each m, grid h = L_C/n and box L_C/R, writes benchmarks/results/ib_relax.csv.
The observed order in h (box 8) and the m = 2 box coefficient go to ib_relax_fit.json.

Commands: python benchmarks/ib_relax.py            (all m, n <= 512; about 5 min on 2 cores)
          python benchmarks/ib_relax.py --m2       (m = 2 at n = 512 box 16, n = 1024 box 32)
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ibcheck import simulate
from modes.scene import FromArray, Scene

OUT = Path(__file__).parent / "results"


def theory_rate(m: int, s0: float) -> float:
    """docs/model.md "Forces and mobility": |m|(m^2 - 3/2 + s0) / (2 (1 + lambda)), lambda = 1."""
    return m * (m * m - 1.5 + s0) / 4.0


def measure_rate(m: int, n: int, N: int, box: float, s0: float = 2.0, amp: float = 1e-3) -> dict:
    M = max(m + 2, 6)
    v = np.zeros(M - 1, complex)
    v[m - 2] = amp
    pred = theory_rate(m, s0)
    T = 0.4 / pred
    sc = Scene(shape=FromArray(values=tuple(v)), M=M, t_end=T, name=f"relax m={m}")
    t0 = time.perf_counter()
    r = simulate(sc, n=n, N=N, box=box, pretension=s0, save_every=5)
    a = np.abs(r.modes[:, m - 2])
    sel = r.t >= 0.1 * T
    k = -np.polyfit(r.t[sel], np.log(a[sel]), 1)[0]
    return {
        "m": m,
        "n": n,
        "N": N,
        "box": box,
        "h": box / n,
        "s0": s0,
        "tension_measured": float(np.mean(r.tension[sel])),
        "rate_ib": k,
        "rate_theory": pred,
        "rel_err": k / pred - 1.0,
        "dt": r.info["dt"],
        "steps": r.info["steps_done"],
        "wall_s": time.perf_counter() - t0,
        "status": r.status,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="coarse grids only")
    ap.add_argument("--m2", action="store_true", help="only the m = 2 box study (n up to 1024)")
    ap.add_argument("--refit", action="store_true", help="only redo the fit from ib_relax.csv")
    args = ap.parse_args()
    if args.refit:
        fit_table(pd.read_csv(OUT / "ib_relax.csv"))
        return
    grids = [(64, 128, 8.0), (128, 128, 16.0), (128, 256, 8.0), (256, 256, 16.0)]
    if not args.quick:
        grids += [(256, 256, 8.0), (512, 256, 32.0)]
    ms = range(2, 9)
    name = "ib_relax"
    if args.m2:
        grids = [(512, 256, 16.0), (1024, 256, 32.0)]
        ms = [2]
        name = "ib_relax_m2"
    rows = []
    for n, N, box in grids:
        for m in ms:
            row = measure_rate(m, n, N, box)
            rows.append(row)
            print(json.dumps(row), flush=True)
            pd.DataFrame(rows).to_csv(OUT / f"{name}.csv", index=False)
    if args.m2:
        return
    fit_table(pd.DataFrame(rows))


def fit_table(df: pd.DataFrame) -> None:
    # observed order in h at fixed box 8 (m >= 3 show no box effect: square-lattice sums of
    # their image fields vanish below angular order 8) and the m = 2 box coefficient b in
    # err = err_h + b (R / L)^2 from boxes 8 and 16 at h = 0.125
    fit = {}
    for m, g in df.groupby("m"):
        g8 = g[g.box == 8.0].sort_values("h", ascending=False)
        e = g8["rel_err"].to_numpy()
        orders = np.log2(e[:-1] / e[1:]).tolist()
        a = g[(g.h == 0.125) & (g.box == 8.0)]["rel_err"].iloc[0]
        b = g[(g.h == 0.125) & (g.box == 16.0)]["rel_err"].iloc[0]
        fit[int(m)] = {
            "h": g8["h"].tolist(),
            "err_box8": e.tolist(),
            "order_h": orders,
            "box_coeff_b": (a - b) / (1 / 64 - 1 / 256),
        }
    (OUT / "ib_relax_fit.json").write_text(json.dumps(fit, indent=1))
    print(json.dumps(fit, indent=1))


if __name__ == "__main__":
    main()
