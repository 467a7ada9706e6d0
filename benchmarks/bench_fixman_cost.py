"""Per-step cost of the default noisy heun (with the Fixman drift, generic stage loop) against
fixman=False (the fused kernel path), docs/performance.md and docs/stochastic.md 1.

The runs of benchmarks/bench_stochastic.py (its scene: Theta = 1.81e-3, Delta = 0.0587, no
flow, the length constraint, projected; dt = 1/4 of the explicit limit; one save), xi given
(so no drawing is timed), the two settings interleaved `--reps` times per M, this thread's CPU
time per step, medians and the median of the paired ratios.

    python benchmarks/bench_fixman_cost.py [--Ms 16,32,64,128,256] [--reps 5]
                                            # writes benchmarks/results/bench_fixman_cost.json
"""

from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path

import numpy as np

from modes.status import Status

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("bench_stochastic", HERE / "bench_stochastic.py")
assert _spec is not None and _spec.loader is not None
bs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bs)  # its scene, step and clock (and `modes` from this tree)
modes, Clock, bench_scene, machine, step_for = (bs.modes, bs.Clock, bs.bench_scene, bs.machine,
                                                bs.step_for)  # fmt: skip
OUT = HERE / "results" / "bench_fixman_cost.json"


def per_step(M: int, fixman: bool, xi: np.ndarray) -> float:
    dt, n = step_for(M)
    sc = bench_scene(M, t_end=n * dt)
    with Clock() as c:
        r = modes.simulate(sc, "heun", dt, save_every=n, xi=xi, progress=False, fixman=fixman)
    if r.status is not Status.OK or r.info["fixman"] is not fixman:
        raise RuntimeError(f"M={M} fixman={fixman}: {r.message}")
    return c.cpu / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--Ms", default="16,32,64,128,256")
    ap.add_argument("--reps", type=int, default=5)
    a = ap.parse_args()
    Ms = [int(x) for x in a.Ms.split(",")]
    out = {"command": f"python benchmarks/bench_fixman_cost.py --Ms {a.Ms} --reps {a.reps}",
           "machine": machine(), "clock": "thread CPU time (time.thread_time)",
           "per_M": {}}  # fmt: skip
    for M in Ms:
        dt, n = step_for(M)
        xi = np.random.default_rng(M).standard_normal((n, M - 1, 2))
        for fx in (False, True):  # compile / warm the two specializations
            modes.simulate(bench_scene(M, 50 * dt), "heun", dt, seed=0, progress=False, fixman=fx)
        off, on = [], []
        for _ in range(a.reps):
            off.append(per_step(M, False, xi))
            on.append(per_step(M, True, xi))
        ratio = float(np.median(np.array(on) / np.array(off)))
        out["per_M"][str(M)] = {"steps": n, "dt": dt, "plain_s_per_step": float(np.median(off)),
                                "fixman_s_per_step": float(np.median(on)),
                                "median_paired_ratio": ratio}  # fmt: skip
        print(f"M={M:4d}: plain {np.median(off) * 1e9:7.0f} ns/step, with the Fixman drift "
              f"{np.median(on) * 1e9:7.0f} ns/step, ratio {ratio:.2f}", flush=True)  # fmt: skip
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
