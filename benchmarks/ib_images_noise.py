"""The m = 2 relaxation with thermal noise and the FDT-consistent image correction (issue 20
item 2; docs/ibcheck.md 10.8). A pre-tensioned circle (s0 = 2) with p_2 = 5e-3 along the box
axes relaxes at box 6 (n = 96, N = 128, h = R/16) with Theta = 1e-7, trap at 10 x the explicit
stable step, K realizations per images mode ("corrected": NoisyImageCorrection; "periodic":
the periodic array); the rate is fitted to log Re p_2 of each realization on t in [0.1 T, T],
T = 0.5 / rate_theory, and averaged (standard error over the realizations), against the
deterministic free-space run of the same grid and scheme (images="free", the Hockney
reference of 10.3) and the linear theory |m| (m^2 - 3/2 + s0) / 4 = 2.25 (docs/model.md 3).
The noise moves Re p_2 by ~sqrt(Theta / E_2) = 8.6e-5 per realization (2-3 % of p_2 at T).
(p_2 must stay small: its excess length 3 |p_2|^2 compresses the springs and lowers the
tension, and with it the rate; at p_2 = 0.05 the measured rate was 0.44, not 2.25.)
Usage:

    python benchmarks/ib_images_noise.py [--realizations 16] [--theta 1e-7]

Writes benchmarks/results/ib_images_noise.json."""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from ibcheck import simulate
from modes.bench import machine_info
from modes.scene import FromArray, ModelParams, Scene

RES = Path(__file__).parent / "results"
S0, N_GRID, N_NODES, BOX, FACTOR, P2_0 = 2.0, 96, 128, 6.0, 10.0, 5e-3


def scene(theta: float, T: float) -> Scene:
    v = np.zeros(4, complex)
    v[0] = P2_0
    noise = theta > 0
    return Scene(params=ModelParams(theta=theta if noise else 0.01), shape=FromArray(
        values=tuple(v)), M=5, t_end=T, noise=noise, name="relax m=2")  # fmt: skip


def run(theta: float, images: str, seed: int, T: float, dt: float) -> dict:
    t0 = time.perf_counter()
    r = simulate(scene(theta, T), n=N_GRID, N=N_NODES, box=BOX, pretension=S0, save_every=5,
                 images=images, scheme="trap", dt=dt, seed=seed)  # fmt: skip
    sel = r.t >= 0.1 * T
    k = -np.polyfit(r.t[sel], np.log(r.modes[sel, 0].real), 1)[0]
    return {"images": images, "theta": theta, "seed": seed, "rate": float(k),
            "status": int(r.status), "message": r.message, "steps": int(r.info["steps_done"]),
            "p2_t": r.modes[:, 0].real.tolist(), "t": r.t.tolist(),
            "wall_s": time.perf_counter() - t0}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--realizations", type=int, default=16)
    ap.add_argument("--theta", type=float, default=1e-7)
    ap.add_argument("--periodic-realizations", type=int, default=4)
    a = ap.parse_args(argv)
    pred = 2 * (4 - 1.5 + S0) / 4.0
    T = 0.5 / pred
    probe = simulate(scene(0.0, 1e-9), n=N_GRID, N=N_NODES, box=BOX, pretension=S0, dt=1e-9)
    dt = FACTOR * probe.info["dt_stable"]
    load0 = os.getloadavg()
    free = run(0.0, "free", 0, T, dt)
    det_corr = run(0.0, "corrected", 0, T, dt)
    print(json.dumps({k: free[k] for k in ("images", "rate")}), flush=True)
    rows = []
    for images, K in (("corrected", a.realizations), ("periodic", a.periodic_realizations)):
        for s in range(K):
            row = run(a.theta, images, 100 + s, T, dt)
            print(json.dumps({k: row[k] for k in ("images", "seed", "rate", "status")}),
                  flush=True)  # fmt: skip
            rows.append(row)
    summary = {}
    for images in ("corrected", "periodic"):
        k = np.array([r["rate"] for r in rows if r["images"] == images])
        summary[images] = {"realizations": int(k.size), "mean_rate": float(k.mean()),
                           "stderr": float(k.std(ddof=1) / math.sqrt(k.size)),
                           "rel_to_free": float(k.mean() / free["rate"] - 1),
                           "rel_to_free_stderr": float(k.std(ddof=1) / math.sqrt(k.size)
                                                       / free["rate"]),
                           "rel_to_theory": float(k.mean() / pred - 1)}  # fmt: skip
        print(images, json.dumps(summary[images]), flush=True)
    out = {"n": N_GRID, "N": N_NODES, "box": BOX, "s0": S0, "p2_0": P2_0, "theta": a.theta,
           "scheme": "trap", "dt": dt, "dt_over_explicit": FACTOR, "T": T, "theory_rate": pred,
           "free_deterministic": free, "corrected_deterministic": det_corr, "summary": summary,
           "runs": rows, "machine": machine_info(), "loadavg_before": load0,
           "loadavg_after": os.getloadavg()}  # fmt: skip
    RES.mkdir(exist_ok=True)
    (RES / "ib_images_noise.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
