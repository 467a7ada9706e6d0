"""Stability map of ibcheck: the largest stable dt (bisection on short runs, status 0 vs 1)
against h, k_spring and the node spacing, over the solver's estimate info["dt_stable"]
(docs/speed_accuracy.md 5, docs/ibcheck.md 3). Usage:
    python benchmarks/ib_stability_map.py [--quick]
Writes benchmarks/results/ib_stability_map.json and ib_stability_map.png."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ibcheck.bench import plot_stability_map, stability_map

RES = Path(__file__).parent / "results"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="three points per panel, 300 steps")
    a = ap.parse_args(argv)
    RES.mkdir(exist_ok=True)
    if a.quick:
        data = stability_map(ns=(32, 64), k_factors=(0.1, 1.0), Ns=(64, 256), steps=300, iters=5)
    else:
        data = stability_map()
    (RES / "ib_stability_map.json").write_text(json.dumps(data, indent=1))
    plot_stability_map(data, str(RES / "ib_stability_map.png"))
    for key in ("vs_h", "vs_k", "vs_N", "vs_N_soft"):
        for r in data[key]:
            print(key, f"n={r['n']} N={r['N']} h={r['h']:.4g} k={r['k_spring']:.3g}",
                  f"est={r['dt_stable']:.4g} meas={r['dt_max']:.4g} ratio={r['ratio']:.3f}",
                  f"formula_ratio={r['ratio_formula']:.1f} runs={r['runs']}")  # fmt: skip


if __name__ == "__main__":
    main()
