"""Thermal checks of the stochastic IB (docs/ibcheck.md, "Equipartition" and "Filament").

1. Equipartition: a fluctuating quasi-circle (Theta = 0.01, initial excess Delta = 0.006 in
   p_2), n = 32, N = 64, box 4 (statics do not depend on the box). <|p_m|^2> over
   t in [2, t_end] against Theta / E_m(sigma), E_m = (m^2 - 1)(m^2 - 3/2 + sigma), with sigma
   (a) the mean-field sigma_bar solving <Delta> = sum_{m=2}^{N/2-1} Theta / (m^2 - 3/2 + sigma)
   with the measured <Delta> = <L/R> - 2 pi, and (b) the measured mean spring tension (A.12).
   (c) the mean field restricted to the measured band m = 2..12 (Delta_band from the measured
   <|p_m|^2>). Standard errors from 10 blocks.
2. Odijk filament: N_s = 20 springs, L0 = 2, lambda_L = 2e4, Theta = 0.2, forces F at the ends;
   <L> - L_hook against -L0 c Theta / sqrt(F) for c = 1/4 and 1/2, and the exact equipartition
   sum of the discrete chain (small angles): (ds / 2) tr(Theta K^{-1}); dt = 5e-5 (dt = 1e-4
   changes it by < 2 %), and the same sum with the springs' extensibility and the entropic
   stretch kT / (lambda_L dL) per spring ("discrete_chain_full").
Writes benchmarks/results/ib_thermal.json.

Command: python benchmarks/ib_thermal.py [--t-eq 40] [--t-fil 10]   (~12 min on 2 cores)
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from ibcheck import simulate
from ibcheck.filament import simulate_filament
from ibcheck.setup import LEGACY  # the settings of its committed results
from modes.scene import ExcessInP2, ModelParams, Scene

OUT = Path(__file__).parent / "results"


def blocks(x: np.ndarray, nb: int = 10) -> tuple[float, float]:
    b = np.array([c.mean(axis=0) for c in np.array_split(x, nb)])
    return b.mean(axis=0), b.std(axis=0, ddof=1) / math.sqrt(nb)


def equipartition(t_end: float, seed: int = 1) -> dict:
    th, N, M = 0.01, 64, 12
    sc = Scene(
        params=ModelParams(theta=th), shape=ExcessInP2(delta=0.006), noise=True, t_end=t_end, M=M
    )
    t0 = time.perf_counter()
    r = simulate(sc, n=32, N=N, box=4.0, save_every=20, seed=seed, M=M, **LEGACY)
    sel = r.t >= 2.0
    P, dP = blocks(np.abs(r.modes[sel]) ** 2)
    delta = float(np.mean(r.length[sel] / r.R[sel] - 2 * math.pi))
    mm = np.arange(2, N // 2)

    def resid(s: float) -> float:
        return float(np.sum(th / (mm * mm - 1.5 + s)) - delta)

    sbar = brentq(resid, -2.5 + 1e-6, 1e4)
    sten = float(np.mean(r.tension[sel]))
    m = np.arange(2, M + 1)
    # (c) the mean field restricted to the measured band m = 2..M: Delta_band =
    # sum (m^2 - 1) <|p_m|^2> = sum_{m=2}^{M} Theta / (m^2 - 3/2 + sigma)
    dband = float(np.sum((m * m - 1) * P))
    sband = brentq(lambda s: float(np.sum(th / (m * m - 1.5 + s)) - dband), -2.5 + 1e-6, 1e4)
    out = {
        "theta": th,
        "n": 32,
        "N": N,
        "box": 4.0,
        "t_end": t_end,
        "dt": r.info["dt"],
        "status": r.status,
        "wall_s": time.perf_counter() - t0,
        "delta_measured": delta,
        "sigma_bar_meanfield": sbar,
        "sigma_springs": sten,
        "delta_band": dband,
        "sigma_bar_band": sband,
        "rms_stretch": float(np.sqrt(np.mean((r.stretch[sel]) ** 2))),
        "m": m.tolist(),
        "p2_mean": P.tolist(),
        "p2_stderr": dP.tolist(),
    }
    for key, s in (("meanfield", sbar), ("springs", sten), ("band", sband)):
        pred = th / ((m * m - 1) * (m * m - 1.5 + s))
        out[f"ratio_{key}"] = (P / pred).tolist()
        out[f"ratio_{key}_stderr"] = (dP / pred).tolist()
    return out


def filament(t_end: float) -> list[dict]:
    rows = []
    Ns, L0, th, k_s = 20, 2.0, 0.2, 2e4
    ds = L0 / Ns
    for F in (10.0, 25.0, 50.0, 100.0):
        t0 = time.perf_counter()
        r = simulate_filament(
            Ns=Ns, L0=L0, F=F, k_spring=k_s, theta=th, n=32, box=4.0, dt=5e-5, t_end=t_end
        )
        K = np.zeros((Ns, Ns))
        for i in range(Ns - 1):
            K[i, i] += 1 / ds
            K[i + 1, i + 1] += 1 / ds
            K[i, i + 1] -= 1 / ds
            K[i + 1, i] -= 1 / ds
        K += F * ds * np.eye(Ns)
        discrete = 0.5 * ds * th * np.trace(np.linalg.inv(K))
        # extensible springs (docs/ibcheck.md 6): segment length l = dL + F cos(phi) / k adds
        # (F/k) <phi^2> per segment to the deficit, and the polar Jacobian l dl dphi of each
        # segment lengthens it by kT / (k dL) on average (entropic stretch, absent in 2.15)
        full = discrete * (1 + 2 * F / (k_s * ds)) - Ns * th / (k_s * ds)
        sel = r.t >= r.t_burn
        mean, err = blocks(r.L[sel])
        rows.append(
            {
                "F": F,
                "deficit_measured": r.L_hook - float(mean),
                "deficit_stderr": float(err),
                "odijk_c_quarter": r.odijk_deficit(0.25),
                "odijk_c_half": r.odijk_deficit(0.5),
                "discrete_chain": discrete,
                "discrete_chain_full": full,
                "c_measured": r.measured_c(),
                "wall_s": time.perf_counter() - t0,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-eq", type=float, default=40.0)
    ap.add_argument("--t-fil", type=float, default=10.0)
    args = ap.parse_args()
    res = {"filament": filament(args.t_fil)}
    (OUT / "ib_thermal.json").write_text(json.dumps(res, indent=1))
    res["equipartition"] = equipartition(args.t_eq)
    print(json.dumps(res["equipartition"], indent=1))
    (OUT / "ib_thermal.json").write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
