"""The short IB equipartition run of test_equipartition_high_modes_short_run
(tests/test_ib_thermal.py) over several seeds, and the smaller grid that cannot replace it
(docs/ibcheck.md 6).

Scene Theta = 0.01, Delta = 0.006 in p_2; 1.5 tau; averages over t in [0.5, 1.5]; ratios
<|p_m|^2> / (Theta / E_m) for m = 2..12, E_m = (m^2 - 1)(m^2 - 3/2 + sigma) (continuum,
docs/model.md 5) and E_m^h with m_h = (N / pi) sin(m pi / N) in place of m (the polygon's
discrete symbol), sigma the mean spring tension; block standard errors from 10 blocks.
Grids: "test" n = 32, N = 64, box 4 (the test's); "small" n = 20, N = 32, box 5 (h = R/4,
the coarsest the kernel allows with a box > extent + 8 h), 5 tau.

    python benchmarks/ib_thermal_short.py [--seeds 1,2,3,4,5] [--small]
                                          # writes benchmarks/results/ib_thermal_short.json
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from ibcheck import simulate
from ibcheck.setup import LEGACY  # the settings of its committed results
from modes.scene import ExcessInP2, ModelParams, Scene

OUT = Path(__file__).parent / "results" / "ib_thermal_short.json"
TH, M = 0.01, 12


def run(n: int, N: int, box: float, t_end: float, burn: float, seed: int, M_: int) -> dict:
    sc = Scene(params=ModelParams(theta=TH), shape=ExcessInP2(delta=0.006), noise=True,
               t_end=t_end, M=M_)  # fmt: skip
    t0 = time.perf_counter()
    r = simulate(sc, n=n, N=N, box=box, save_every=10, seed=seed, M=M_, **LEGACY)
    wall = time.perf_counter() - t0
    sel = r.t >= burn
    a2 = np.abs(r.modes[sel]) ** 2
    P = a2.mean(axis=0)
    bm = np.array([b.mean(axis=0) for b in np.array_split(a2, 10)])
    se = bm.std(axis=0, ddof=1) / math.sqrt(10) / P
    s = float(np.mean(r.tension[sel]))
    m = np.arange(2, M_ + 1)
    mh2 = ((N / math.pi) * np.sin(m * math.pi / N)) ** 2
    cont = P / (TH / ((m * m - 1) * (m * m - 1.5 + s)))
    disc = P / (TH / ((mh2 - 1) * (mh2 - 1.5 + s)))
    hi = m >= 6
    return {"n": n, "N": N, "box": box, "t_end": t_end, "burn": burn, "seed": seed,
            "ok": bool(r.ok), "wall_s": wall, "frames": int(sel.sum()), "sigma_spring": s,
            "ratio_continuum": cont.tolist(), "ratio_discrete": disc.tolist(),
            "block_rel_se": se.tolist(),
            "mean_m6_12_continuum": float(cont[hi].mean()) if hi.any() else None,
            "mean_m6_12_discrete": float(disc[hi].mean()) if hi.any() else None}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1,2,3,4,5")
    ap.add_argument("--small", action="store_true", help="also the n = 20, N = 32 grid")
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    out: dict = {"command": "python benchmarks/ib_thermal_short.py --seeds " + a.seeds
                 + (" --small" if a.small else ""), "machine": platform.platform(),
                 "m": list(range(2, M + 1)), "test_grid": []}  # fmt: skip
    for s in seeds:
        row = run(32, 64, 4.0, 1.5, 0.5, s, M)
        out["test_grid"].append(row)
        print(f"seed {s}: sigma {row['sigma_spring']:+.2f}, mean m = 6..12 continuum "
              f"{row['mean_m6_12_continuum']:.3f}, discrete {row['mean_m6_12_discrete']:.3f} "
              f"({row['wall_s']:.1f} s)", flush=True)  # fmt: skip
    d = np.array([r["mean_m6_12_discrete"] for r in out["test_grid"]])
    c = np.array([r["mean_m6_12_continuum"] for r in out["test_grid"]])
    out["over_seeds"] = {"discrete_mean": float(d.mean()),
                         "discrete_std": float(d.std(ddof=1)) if d.size > 1 else None,
                         "continuum_mean": float(c.mean()),
                         "continuum_std": float(c.std(ddof=1)) if c.size > 1 else None}  # fmt: skip
    print(out["over_seeds"])
    if a.small:
        row = run(20, 32, 5.0, 5.0, 0.5, 1, 8)
        out["small_grid"] = row
        print(
            "small grid m = 2..8 continuum",
            np.round(row["ratio_continuum"], 3),
            "discrete",
            np.round(row["ratio_discrete"], 3),
            f"({row['wall_s']:.1f} s)",
        )
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
