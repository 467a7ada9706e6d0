"""The IB grid `modes compare` picks for the thesis scene (docs/ibcheck.md 11).

`python benchmarks/compare_grid.py [--tol 0.1 0.2] [--seeds 4]` runs
`ibcheck.plan.plan_comparison_grid` on examples/thesis_quasicircular.toml (the linear model's
m* at t* over the seeds 0..K-1, autogrid's grid for ceil(max m*), the auto scheme rule) and
writes benchmarks/results/compare_grid_thesis.json (machine, date, one row per tolerance).
No IB run: the plan only (about 15 s per tolerance, most of it the midpoint stable-step power
iteration on the chosen grid).

`python benchmarks/compare_grid.py --part cost [--n 64 128] [--steps 12]`: the cost of one ROS2
step in midpoint steps at small grids, by the protocol of docs/ibcheck.md 3b "Cost"
(`benchmarks/ib_semi_implicit.py`'s `cost`: thesis scene, M = 32, N = 2n, box 6, midpoint at
0.5 x and ROS2 at 30 x the explicit limit), written to benchmarks/results/compare_step_cost.json
(the n = 256, 512 rows of 3b stay in ib_semi_implicit_cost.json); repeat an n to get its
fastest step per scheme over the repeats (key min_over_repeats); ibcheck.plan.s
ROS2_STEP_COST quotes both files.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import time
from pathlib import Path

from ibcheck.plan import plan_comparison_grid, ros2_step_cost
from modes.bench import machine_info
from modes.scene import Scene

ROOT = Path(__file__).resolve().parents[1]
RES = ROOT / "benchmarks" / "results"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tol", type=float, nargs="+", default=[0.1, 0.2])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--part", choices=("grid", "cost"), default="grid")
    ap.add_argument("--n", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--steps", type=int, default=12)
    a = ap.parse_args(argv)
    date = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    RES.mkdir(exist_ok=True)
    if a.part == "cost":
        spec = importlib.util.spec_from_file_location(
            "ib_semi_implicit", ROOT / "benchmarks" / "ib_semi_implicit.py"
        )
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        data = mod.cost(a.n, a.steps)
        # the shared machine's timings scatter by 2-10x: per n, the fastest step of each scheme
        # over the repeats (a repeated n in --n), and their ratio
        best: dict[int, dict[str, float]] = {}
        for r in data["rows"]:
            b = best.setdefault(r["n"], {"midpoint": float("inf"), "ros2": float("inf")})
            for k in b:
                b[k] = min(b[k], r[k]["s_per_step"])
        data["min_over_repeats"] = {
            str(n): dict(
                b,
                repeats=sum(r["n"] == n for r in data["rows"]),
                step_cost_ratio=b["ros2"] / b["midpoint"],
            )  # fmt: skip
            for n, b in sorted(best.items())
        }
        data.update(machine=machine_info(), date=date)
        (RES / "compare_step_cost.json").write_text(json.dumps(data, indent=1))
        return
    sc = Scene.from_toml(ROOT / "examples" / "thesis_quasicircular.toml")
    rows = []
    for tol in a.tol:
        t0 = time.perf_counter()
        g = plan_comparison_grid(sc, tol, seeds=tuple(range(a.seeds)))
        row = dict(g.to_dict(), line=g.line(), ros2_step_cost=ros2_step_cost(g.n),
                   plan_wall_s=time.perf_counter() - t0)  # fmt: skip
        print(json.dumps(row), flush=True)
        rows.append(row)
    data = {"scene": sc.name, "M": sc.M, "t_end": sc.t_end, "rows": rows,
            "machine": machine_info(), "date": date}  # fmt: skip
    (RES / "compare_grid_thesis.json").write_text(json.dumps(data, indent=1))


if __name__ == "__main__":
    main()
