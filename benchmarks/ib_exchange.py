"""Excess-length exchange between two modes of an inextensible circle (docs/ibcheck.md 6).

p_2 = p_3 = 0.03 (Delta = 3|p_2|^2 + 8|p_3|^2 = 9.9e-3), no flow, no noise, springs stiff
against Delta (stretch_tol 2e-5: a strain eps moves Delta by 2 pi eps). Mode model
(docs/model.md "Forces and mobility", "Tension", lambda = 1): d|p_m|/dt = -(A_m s + G_m)|p_m|,
A_m = m/4, G_m = m (m^2 - 3/2)/4, with s(t) from the length constraint
s = -sum (m^2-1) G_m |p_m|^2 / sum (m^2-1) A_m |p_m|^2, integrated with scipy (independent of
ibcheck and of the modes package). The IB run's |p_2|, |p_3| and spring tension (A.12) are
compared along the way. Writes benchmarks/results/ib_exchange_n{n}_N{N}_L{box}.csv (time
series) and .json.

Command: python benchmarks/ib_exchange.py [--n 64 --N 128 --box 8 --t-end 0.3]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from ibcheck import simulate
from modes.scene import FromArray, Scene

OUT = Path(__file__).parent / "results"


def mode_model(p0: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m = np.arange(2, 2 + p0.size)
    A, G, w = m / 4.0, m * (m * m - 1.5) / 4.0, m * m - 1.0

    def sigma(a: np.ndarray) -> float:
        return -np.sum(w * G * a * a) / np.sum(w * A * a * a)

    def rhs(_t: float, a: np.ndarray) -> np.ndarray:
        return -(A * sigma(a) + G) * a

    sol = solve_ivp(rhs, (0, t[-1]), p0, t_eval=t, rtol=1e-10, atol=1e-14)
    a = sol.y.T
    return a, np.array([sigma(x) for x in a])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--N", type=int, default=128)
    ap.add_argument("--box", type=float, default=8.0)
    ap.add_argument("--t-end", type=float, default=0.3)
    args = ap.parse_args()
    v = np.zeros(5, complex)
    v[0] = v[1] = 0.03
    sc = Scene(shape=FromArray(values=tuple(v)), M=6, t_end=args.t_end, name="exchange")
    r = simulate(sc, n=args.n, N=args.N, box=args.box, stretch_tol=2e-5, save_every=500)
    a_ib = np.abs(r.modes[:, :2])
    a_mm, s_mm = mode_model(a_ib[0], r.t)
    df = pd.DataFrame(
        {
            "t": r.t,
            "p2_ib": a_ib[:, 0],
            "p3_ib": a_ib[:, 1],
            "p2_model": a_mm[:, 0],
            "p3_model": a_mm[:, 1],
            "sigma_ib": r.tension,
            "sigma_model": s_mm,
            "delta_ib": r.length / r.R - 2 * np.pi,
        }
    )
    tag = f"ib_exchange_n{args.n}_N{args.N}_L{args.box:g}"
    df.to_csv(OUT / f"{tag}.csv", index=False)
    late = r.t > 0.02
    summary = {
        "grid": [args.n, args.N, args.box],
        "status": r.status,
        "dt": r.info["dt"],
        "wall_s": r.info["wall_time"],
        "max_rel_dev_p2": float(np.max(np.abs(a_ib[:, 0] / a_mm[:, 0] - 1))),
        "max_rel_dev_p3": float(np.max(np.abs(a_ib[:, 1] / a_mm[:, 1] - 1))),
        "sigma_ib_mean_late": float(np.mean(r.tension[late])),
        "sigma_model_mean_late": float(np.mean(s_mm[late])),
        "p2_end": [float(a_ib[-1, 0]), float(a_mm[-1, 0])],
        "p3_end": [float(a_ib[-1, 1]), float(a_mm[-1, 1])],
    }
    (OUT / f"{tag}.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
