"""Time convergence, area loss and the stable-step constant (docs/ibcheck.md 3, 6).

1. Area at t = 0.01 of a relaxing ellipse (axis ratio 0.8), n = 32, N = 64, box 4, dt exactly
   halved 5 times (dt0 = t_end / 31); deterministic, and stochastic (Theta = 0.01, same noise
   refined: each half-step increment is the sum of the finer ones), 4 seeds. Table like the
   thesis's Table A.1: |A_dt - A_dt/2| / A and order log2 of successive ratios (rms over seeds).
2. Area loss per unit time of the 4-point IB on the relaxing ellipse (axis ratio 0.8, t in
   [0, 0.5]) at two grids: (n, N, box) = (64, 128, 8) and (128, 256, 8).
3. Stable-step constant: bisection for the largest dt_safety f (dt = f * dt_stable) that runs
   1500 steps without tripping the instability check, for three grids. RK2 theory: f = 1.
Writes benchmarks/results/ib_convergence.json.

Command: python benchmarks/ib_convergence.py
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ibcheck import simulate
from ibcheck.convergence import refinement_areas
from modes.scene import Ellipse, ModelParams, Scene

OUT = Path(__file__).parent / "results"


def time_convergence() -> dict:
    out = {}
    for noise in (False, True):
        sc = Scene(
            params=ModelParams(theta=0.01),
            shape=Ellipse(axis_ratio=0.8),
            t_end=0.01,
            M=8,
            noise=noise,
        )
        seeds = (0, 1, 2, 3) if noise else (0,)
        A, _ = refinement_areas(sc, seeds, levels=6, n=32, N=64, box=4.0)
        d = np.sqrt(np.mean(np.diff(A, axis=1) ** 2, axis=0)) / math.pi
        out["stochastic" if noise else "deterministic"] = {
            "dt": [sc.t_end / (31 * 2**k) for k in range(1, 6)],
            "dA_rel": d.tolist(),
            "order": np.log2(d[:-1] / d[1:]).tolist(),
            "seeds": len(seeds),
        }
        print(json.dumps(out), flush=True)
    return out


def area_loss() -> list[dict]:
    rows = []
    sc = Scene(shape=Ellipse(axis_ratio=0.8), t_end=0.5, M=8)
    for n, N, box in ((64, 128, 8.0), (128, 256, 8.0)):
        r = simulate(sc, n=n, N=N, box=box, save_every=50)
        slope = np.polyfit(r.t, r.area, 1)[0]
        rows.append(
            {
                "n": n,
                "N": N,
                "box": box,
                "h": box / n,
                "dA_dt_rel": slope / r.area[0],
                "max_rel_dev": float(np.max(np.abs(r.area / r.area[0] - 1))),
                "length_rel_change": float(r.length[-1] / r.length[0] - 1),
                "status": r.status,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    return rows


def stable_constant() -> list[dict]:
    rows = []
    sc = Scene(shape=Ellipse(axis_ratio=0.8), t_end=1.0, M=8)
    for n, N, box in ((32, 64, 4.0), (64, 128, 8.0), (128, 256, 8.0)):
        base = simulate(sc, n=n, N=N, box=box, t_end=1e-6, dt=1e-6)
        est = base.info["dt_stable"]
        lo, hi = 0.5, 3.0
        for _ in range(7):
            f = 0.5 * (lo + hi)
            r = simulate(sc, n=n, N=N, box=box, dt=f * est, t_end=1500 * f * est, save_every=10**6)
            lo, hi = (f, hi) if r.ok else (lo, f)
        rows.append(
            {
                "n": n,
                "N": N,
                "box": box,
                "dt_stable_estimate": est,
                "dt_formula": base.info["dt_formula"],
                "k_spring": base.info["k_spring"],
                "critical_factor_low": lo,
                "critical_factor_high": hi,
                "formula_ratio": base.info["dt_formula"] / est,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    return rows


def main() -> None:
    res = {"time": time_convergence(), "area_loss": area_loss(), "stable_dt": stable_constant()}
    (OUT / "ib_convergence.json").write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
