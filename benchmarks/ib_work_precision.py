"""Work-precision of ibcheck (docs/speed_accuracy.md 5). Usage:
    python benchmarks/ib_work_precision.py [--quick] [--part wp|autogrid|all]
wp: error in p_m(t) (m = 2, 3, 4) and area drift against CPU time, one line per grid n (box 4,
N = 2n), points along dt = f * dt_stable, f = 0.9, 0.5, 0.25, 0.125, against n = 256; for the
relaxing ellipse 0.9 (t_end 0.05) and the pre-tensioned circle (t_end 0.1). About 4 min.
autogrid: the grid of ibcheck.autogrid.plan_grid and one step coarser, measured relaxation rate
against the linear rate (pre-tensioned circle), and the plans for two ellipses. About 1.5 min.
Writes benchmarks/results/ib_work_precision.json (keys work_precision, autogrid,
autogrid_plans; a part run keeps the other keys) and ib_work_precision.png."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from ibcheck.autogrid import plan_grid
from ibcheck.bench import (
    PRETENSION,
    autogrid_check,
    ellipse_scene,
    machine_info,
    plot_work_precision,
    pretensioned_scene,
    work_precision,
)

RES = Path(__file__).parent / "results"
OUT = RES / "ib_work_precision.json"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="n = 32, 64 against n = 128, short runs")
    ap.add_argument("--part", choices=("wp", "autogrid", "all"), default="all")
    a = ap.parse_args(argv)
    RES.mkdir(exist_ok=True)
    data = json.loads(OUT.read_text()) if OUT.exists() else {}
    if isinstance(data, list):  # the first format held the work-precision list only
        data = {"work_precision": data}
    if a.part in ("wp", "all"):
        kw = dict(ns=(32, 64), n_ref=128) if a.quick else dict(ns=(32, 64, 128), n_ref=256)
        f = 0.2 if a.quick else 1.0
        data["work_precision"] = [
            work_precision(ellipse_scene(0.9, t_end=0.05 * f), low_modes=(2, 3, 4), **kw),
            work_precision(
                pretensioned_scene(t_end=0.1 * f), low_modes=(2, 3, 4), pretension=PRETENSION, **kw
            ),  # fmt: skip
        ]
        for d in data["work_precision"]:
            print(d["scene"], "reference", d["reference"], "ref_vs_half", d["reference_vs_half"])
            for n, line in d["lines"].items():
                for r in line["rows"]:
                    print(n, {k: (f"{v:.3g}" if isinstance(v, float) else v)
                              for k, v in r.items()})  # fmt: skip
    if a.part in ("autogrid", "all"):
        cases = ((3, 0.1),) if a.quick else ((3, 0.1), (3, 0.02), (2, 0.05))
        data["autogrid"] = autogrid_check(cases)
        plans = []
        for ratio in (0.9, 0.8):
            for tol in (0.1, 0.05, 0.02):
                c0 = time.process_time()
                g = plan_grid(ellipse_scene(ratio), tol)
                plans.append({"scene": f"ellipse {ratio}", "tol": tol, **g.to_dict(),
                              "plan_cpu_s": time.process_time() - c0})  # fmt: skip
        data["autogrid_plans"] = plans
        data["autogrid_machine"] = machine_info()
        for row in data["autogrid"]:
            print("autogrid", row["m"], row["tol"], row["chosen"], row["coarser"])
        for p in plans:
            print("plan", p["scene"], p["tol"], p["n"], p["N"], f"{p['box']:.3g}", p["m_top"])
    OUT.write_text(json.dumps(data, indent=1))
    if "work_precision" in data:
        plot_work_precision(data["work_precision"], str(RES / "ib_work_precision.png"))


if __name__ == "__main__":
    main()
