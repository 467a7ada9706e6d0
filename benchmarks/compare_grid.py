"""The IB grid `modes compare` picks for the thesis scene (docs/ibcheck.md 11).

`python benchmarks/compare_grid.py [--tol 0.1 0.2] [--seeds 4]` runs
`ibcheck.compare.plan_comparison_grid` on examples/thesis_quasicircular.toml (the linear model's
m* at t* over the seeds 0..K-1, autogrid's grid for ceil(max m*), the auto scheme rule) and
writes benchmarks/results/compare_grid_thesis.json (machine, date, one row per tolerance).
No IB run: the plan only (about 15 s per tolerance, most of it the midpoint stable-step power
iteration on the chosen grid).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from ibcheck.compare import plan_comparison_grid, ros2_step_cost
from modes.bench import machine_info
from modes.scene import Scene

ROOT = Path(__file__).resolve().parents[1]
RES = ROOT / "benchmarks" / "results"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tol", type=float, nargs="+", default=[0.1, 0.2])
    ap.add_argument("--seeds", type=int, default=4)
    a = ap.parse_args(argv)
    sc = Scene.from_toml(ROOT / "examples" / "thesis_quasicircular.toml")
    rows = []
    for tol in a.tol:
        t0 = time.perf_counter()
        g = plan_comparison_grid(sc, tol, seeds=tuple(range(a.seeds)))
        row = dict(g.to_dict(), line=g.line(), ros2_step_cost=ros2_step_cost(g.n),
                   plan_wall_s=time.perf_counter() - t0)  # fmt: skip
        print(json.dumps(row), flush=True)
        rows.append(row)
    date = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    data = {"scene": sc.name, "M": sc.M, "t_end": sc.t_end, "rows": rows,
            "machine": machine_info(), "date": date}  # fmt: skip
    RES.mkdir(exist_ok=True)
    (RES / "compare_grid_thesis.json").write_text(json.dumps(data, indent=1))


if __name__ == "__main__":
    main()
