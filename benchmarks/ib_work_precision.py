"""Work-precision of ibcheck: error in p_m(t) and area drift against cost, one line per grid n
(fixed box 4, N = 2n), points along dt = f * dt_stable (docs/speed_accuracy.md 5). Usage:
    python benchmarks/ib_work_precision.py [--quick]
Writes benchmarks/results/ib_work_precision.json and ib_work_precision.png."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ibcheck.bench import (
    PRETENSION,
    ellipse_scene,
    plot_work_precision,
    pretensioned_scene,
    work_precision,
)

RES = Path(__file__).parent / "results"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="n = 32, 64 against n = 128, short runs")
    a = ap.parse_args(argv)
    RES.mkdir(exist_ok=True)
    kw = dict(ns=(32, 64), n_ref=128) if a.quick else dict(ns=(32, 64, 128), n_ref=256)
    f = 0.2 if a.quick else 1.0
    data = [
        work_precision(ellipse_scene(0.9, t_end=0.05 * f), low_modes=(2, 3, 4), **kw),
        work_precision(
            pretensioned_scene(t_end=0.1 * f), low_modes=(2, 3, 4), pretension=PRETENSION, **kw
        ),  # fmt: skip
    ]
    (RES / "ib_work_precision.json").write_text(json.dumps(data, indent=1))
    plot_work_precision(data, str(RES / "ib_work_precision.png"))
    for d in data:
        print(d["scene"], "reference", d["reference"], "ref_vs_half", d["reference_vs_half"])
        for n, line in d["lines"].items():
            for r in line["rows"]:
                print(n, {k: (f"{v:.3g}" if isinstance(v, float) else v) for k, v in r.items()})


if __name__ == "__main__":
    main()
