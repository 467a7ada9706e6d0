"""Per-step cost of ibcheck against the cost of the step's own FFTs (docs/ibcheck.md, "Speed").

A deterministic midpoint step does 2 forward rfft2 (force, 2 components) and 2 inverse
irfft2; a stochastic step adds 2 forward rfft2 of the noise. Each case: a 0.0-flow relaxing
ellipse, timing many steps after a warm-up, and timing the same FFT calls alone in the same
process. Writes benchmarks/results/ib_bench.json.

Command: python benchmarks/ib_bench.py
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from ibcheck.kernel import interpolate, spread
from ibcheck.membrane import membrane_forces
from ibcheck.solve import IBSettings, _Stepper, initial_nodes
from modes.scene import Ellipse, ModelParams, Scene

OUT = Path(__file__).parent / "results"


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
    }


def main() -> None:
    rows = []
    for noise in (False, True):
        for n, N in ((128, 256), (256, 256), (256, 1024), (512, 256)):
            rows.append(case(n, N, noise))
            print(json.dumps(rows[-1]), flush=True)
    meta = {
        "machine": platform.platform(),
        "processor": platform.processor(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "note": "2 shared cores; best of 5 rounds; scipy.fft workers=1",
    }
    (OUT / "ib_bench.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
