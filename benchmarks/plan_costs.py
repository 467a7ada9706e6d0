"""The per-step costs behind the solvers' plans (`Solver.plan(...).wall_s`), measured.

    python benchmarks/plan_costs.py            # -> benchmarks/results/plan_costs.json

For each solver and a ladder of sizes, a short run is timed (wall clock, after a warm-up run
that compiles the kernels) and its per-step cost set beside the one the plan's cost model
predicts (modes/solvers/linear.py STEP_COST_DET / STEP_COST_NOISE, ibcheck/plan.py
STEP_COST). The file keeps every timing, the ratio measured / predicted (against the
constants in code when it ran) and the load average, and the least-squares fit ("fit") that
those constants are copied from: a change of the fit is copied into the code by hand and the
benchmark run again, so that its ratios show the code's model. Timings on
the shared 2-core box scatter with its load: read the ratios, not the seconds.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import modes  # noqa: E402
from modes.solvers import registry  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "plan_costs.json"


def _scene(M: int, noise: bool) -> modes.Scene:
    return modes.Scene(params=modes.ModelParams(theta=1e-3 if noise else 0.0),
                       shape=modes.Ellipse(axis_ratio=0.9, seed_amplitude=1e-4),
                       flow=modes.Steady(chi=20.0), M=M, t_end=1.0, noise=noise)  # fmt: skip


def linear_rows() -> list[dict]:
    lin = registry.get("linear")
    rows = []
    for noise in (False, True):
        for M in (32, 64, 128, 256, 512):
            sc = _scene(M, noise)
            plan = lin.plan(sc)
            dt = plan.settings["dt"]
            steps = 20000
            run = sc.replace(t_end=steps * dt)
            s = dict(plan.settings, save_every=steps)
            lin.run(run.replace(t_end=10 * dt), s)  # compile / load
            best = np.inf
            for _ in range(3):
                t0 = time.perf_counter()
                r = lin.run(run, s)
                best = min(best, (time.perf_counter() - t0) / steps)
            pred = plan.wall_s / plan.steps
            rows.append({"solver": "linear", "noise": noise, "M": M, "method": r.method,
                         "seconds_per_step": best, "predicted": pred,
                         "ratio_measured_to_predicted": best / pred})  # fmt: skip
            print(rows[-1], flush=True)
    return rows


def ib_rows() -> list[dict]:
    ib = registry.get("ib")
    rows = []
    for noise in (False, True):
        for n in (32, 64, 128, 256, 512):
            for scheme in ("midpoint", "ros2", "trap"):
                if scheme == "ros2" and noise:
                    continue  # noisy runs take trap (docs/choosing.md 3)
                sc = _scene(16, noise)
                settings = {"n": n, "N": max(64, n // 2 * 2), "box": 8.0, "scheme": scheme,
                            "save_every": 10**6}  # fmt: skip
                plan = ib.plan(sc, 0.45, **settings)
                dt = plan.extras["dt"]
                steps = 30 if n >= 256 else 100
                s = dict(plan.settings, dt=dt, t_end=steps * dt)
                ib.run(sc, dict(s, t_end=3 * dt))  # compile / load
                t0 = time.perf_counter()
                r = ib.run(sc, s)
                sec = (time.perf_counter() - t0) / max(r.n_steps or steps, 1)
                pred = plan.wall_s / plan.steps
                rows.append({"solver": "ib", "noise": noise, "n": n, "scheme": scheme,
                             "status": r.status.name, "seconds_per_step": sec,
                             "predicted": pred,
                             "ratio_measured_to_predicted": sec / pred})  # fmt: skip
                print(rows[-1], flush=True)
    return rows


def fit(rows: list[dict]) -> dict:
    """Least squares in the relative error: seconds per step = c0 + c1 x, x = M - 1 for the
    linear model, x = n^2 log2(n) for the IB, per (solver, method or scheme, noise); the
    constants the plans use (modes/solvers/linear.py, ibcheck/plan.py)."""
    out: dict = {}
    for solver, key, size in (("linear", "method", "M"), ("ib", "scheme", "n")):
        for noise in (False, True):
            for name in sorted({r[key] for r in rows if r["solver"] == solver}):
                sel = [r for r in rows if r["solver"] == solver and r["noise"] == noise
                       and r[key] == name]  # fmt: skip
                if len(sel) < 2:
                    continue
                z = np.array([float(r[size]) for r in sel])
                x = z - 1 if solver == "linear" else z * z * np.log2(z)
                y = np.array([r["seconds_per_step"] for r in sel])
                X = np.c_[np.ones_like(x), x] / y[:, None]
                c, *_ = np.linalg.lstsq(X, np.ones_like(y), rcond=None)
                pred = c[0] + c[1] * x
                out[f"{solver}|{name}|{'noise' if noise else 'det'}"] = {
                    "c0": float(c[0]), "c1": float(c[1]),
                    "x": "M - 1" if solver == "linear" else "n^2 log2 n",
                    "max_rel_misfit": float(np.max(np.abs(pred / y - 1)))}  # fmt: skip
    return out


def main() -> None:
    load0 = os.getloadavg()
    t0 = time.time()
    rows = linear_rows() + ib_rows()
    data = {
        "what": "per-step wall time of each solver against its plan's cost model",
        "command": "python benchmarks/plan_costs.py",
        "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(),
                    "python": platform.python_version(), "numpy": np.__version__},
        "load_average_start": load0, "load_average_end": os.getloadavg(),
        "wall_s": time.time() - t0, "rows": rows, "fit": fit(rows),
    }  # fmt: skip
    OUT.write_text(json.dumps(data, indent=1, default=float))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
