"""Per-step cost of ibcheck against the cost of the step's own FFTs (docs/ibcheck.md, "Speed")
and against the yardstick of one numpy.fft.fft2 + ifft2 pair of a complex n x n array
(docs/performance.md, "IB step").

"rows": today's `_Stepper.step`. A deterministic midpoint step does 2 forward rfft2 (force, 2
components) and 2 inverse irfft2; a stochastic step adds 2 forward rfft2 of the noise. Each
case: a 0.0-flow relaxing ellipse, timing many steps after a warm-up, and timing the same FFT
calls alone and the yardstick in the same process.
"primitives": `ibcheck.bench.primitive_costs` at n = 128, 256, 512 (N = 2 n, the thesis
ellipse at box 6) with scipy.fft on 1 and 2 workers: per-piece median ratios to the yardstick
timed around each piece, the fused `PeriodicStokes.velocity` and `thermal_increments`
against today's pieces, step estimates 2 (forces + velocity) [+ increments] and the step
assembled from the new pieces; "two_worker_speedup": 1-worker over 2-worker time, same run.
Writes benchmarks/results/ib_bench.json.

Command: python benchmarks/ib_bench.py  (about 3 minutes on 2 shared cores)
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from ibcheck.bench import primitive_costs
from ibcheck.kernel import interpolate, spread
from ibcheck.membrane import membrane_forces
from ibcheck.solve import IBSettings, _Stepper, initial_nodes
from modes.bench import machine_info
from modes.scene import Ellipse, ModelParams, Scene

OUT = Path(__file__).parent / "results"
LOAD0 = os.getloadavg()


def best_of(fn, reps: int, rounds: int = 5) -> float:  # noqa: ANN001
    ts = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        ts.append((time.perf_counter() - t0) / reps)
    return min(ts)


def case(n: int, N: int, noise: bool) -> dict:
    sc = Scene(params=ModelParams(theta=0.01), shape=Ellipse(axis_ratio=0.8), noise=noise, M=8)
    s = IBSettings(n=n, N=N, box=8.0)
    X, Y = initial_nodes(sc, N, s.box)
    ds = float(np.mean(np.hypot(np.roll(X, -1) - X, np.roll(Y, -1) - Y)))
    st = _Stepper(sc, s, ds, 1e5)
    rng = np.random.default_rng(0)
    dt = 1e-6
    reps = max(5, int(2e6 / n**2))
    step = best_of(lambda: st.step(X, Y, 0.0, dt, lambda t: 0.0, rng), reps)
    f = np.zeros((2, n, n))
    fh = st.fluid.fft(f)
    nf = 4 if noise else 2
    fft = best_of(lambda: [st.fluid.fft(f) for _ in range(nf)], reps)
    ifft = best_of(lambda: [st.fluid.ifft(fh) for _ in range(2)], reps)
    FX, FY = membrane_forces(X, Y, ds, 1e5, 1.0, True)
    t_forces = best_of(lambda: membrane_forces(X, Y, ds, 1e5, 1.0, True), reps)
    t_spread = best_of(lambda: spread(X, Y, FX, FY, n, s.h), reps)
    u = np.zeros((2, n, n))
    t_interp = best_of(lambda: interpolate(u, X, Y, s.h), reps)
    t_G = best_of(lambda: st.fluid.apply_G(fh), reps)
    t_rng = best_of(lambda: rng.standard_normal((2, 2, n, n)), reps) if noise else 0.0
    c = rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))
    yard = best_of(lambda: np.fft.ifft2(np.fft.fft2(c)), reps)
    ffts = fft + ifft
    return {
        "n": n,
        "N": N,
        "noise": noise,
        "step_s": step,
        "fft_s": ffts,
        "ratio_step_to_fft": step / ffts,
        "forces_s": t_forces,
        "spread_s": t_spread,
        "interp_s": t_interp,
        "symbol_multiply_s": t_G,
        "rng_normals_s": t_rng,
        "yardstick_s": yard,
        "ratio_step_to_yardstick": step / yard,
    }


def main() -> None:
    rows = []
    for noise in (False, True):
        for n, N in ((128, 256), (256, 256), (256, 1024), (512, 256)):
            rows.append(case(n, N, noise))
            print(json.dumps(rows[-1]), flush=True)
    prims = []
    for n in (128, 256, 512):
        for workers in (1, 2):
            prims.append(primitive_costs(n, 2 * n, workers))
            p = prims[-1]
            print(n, workers, json.dumps(p["step_estimate_pairs"]), p["step_estimate_pairs_cpu"],
                  {k: round(p["pairs"][k], 3) for k in ("velocity_new", "noise_new",
                   "step_new_deterministic", "step_new_stochastic")}, flush=True)  # fmt: skip
    speedup = {}
    for n in (128, 256, 512):
        one, two = (next(p for p in prims if p["n"] == n and p["workers"] == w) for w in (1, 2))
        speedup[str(n)] = {
            k: one["best_s"][k] / two["best_s"][k]
            for k in ("rfft2_2c", "irfft2_2c", "velocity_old", "velocity_new")
        }
    meta = {
        "machine": platform.platform(),
        "processor": platform.processor(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "note": "2 shared cores; best of 5 rounds; scipy.fft workers=1 (rows); primitives: "
        "median over 9 rounds of the ratio to the yardstick timed just before and after",
        "load_average_start": LOAD0,
        "load_average_end": os.getloadavg(),
        **{f"info_{k}": v for k, v in machine_info().items()},
    }
    out = {"meta": meta, "rows": rows, "primitives": prims, "two_worker_speedup": speedup}
    (OUT / "ib_bench.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
