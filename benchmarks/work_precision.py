"""Work-precision charts of every registered scheme (docs/performance.md). Usage:
    python benchmarks/work_precision.py [--quick]
Writes benchmarks/results/work_precision.json and work_precision.png."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from modes.bench import plot_work_precision, work_precision_deterministic, work_precision_stochastic

RES = Path(__file__).parent / "results"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer levels and paths")
    a = ap.parse_args(argv)
    RES.mkdir(exist_ok=True)
    det = work_precision_deterministic(n_levels=4 if a.quick else 6, repeat=1 if a.quick else 3)
    sto = work_precision_stochastic(n_levels=3 if a.quick else 5, n_paths=2 if a.quick else 8,
                                    repeat=1 if a.quick else 3)  # fmt: skip
    (RES / "work_precision.json").write_text(json.dumps({"deterministic": det,
                                                         "stochastic": sto}, indent=1))  # fmt: skip
    plot_work_precision(det, sto, str(RES / "work_precision.png"))
    for name, rows in det["schemes"].items():
        for r in rows:
            print("det", name, r)
    for key in ("strong", "weak"):
        for name, rows in sto[key].items():
            for r in rows:
                print(key, name, r)


if __name__ == "__main__":
    main()
