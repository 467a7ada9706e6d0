"""Stability map of ibcheck: the largest stable dt (bisection on short runs, status 0 vs 1)
against h, k_spring and the node spacing, over the solver's estimate info["dt_stable"]
(docs/speed_accuracy.md 5, docs/ibcheck.md 3). Usage:
    python benchmarks/ib_stability_map.py [--quick]
Writes benchmarks/results/ib_stability_map.json and ib_stability_map.png.

The semi-implicit panel (docs/ibcheck.md 3c, "Stability map of the semi-implicit schemes"):
    python benchmarks/ib_stability_map.py --semi-implicit [--quick]
the largest stable dt / the explicit estimate of ros2 and trap on a short thesis scene through
its reversal, n = 64, 128, 256, 512 (--quick: 64, 128; --n to choose), N = 2 n, box 6; writes
benchmarks/results/ib_stability_map_si.json (ib_stability_map_si_quick.json) and .png."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from ibcheck.bench import (
    plot_semi_implicit_stability,
    plot_stability_map,
    semi_implicit_stability,
    stability_map,
)

RES = Path(__file__).parent / "results"
RELAXED_MOVE = 4.0  # h: the support of the 4-point kernel (docs/ibcheck.md 2)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="three points per panel, 300 steps")
    ap.add_argument("--semi-implicit", action="store_true", help="the ros2 / trap panel")
    ap.add_argument("--n", type=int, nargs="+", default=None, help="grids of --semi-implicit")
    a = ap.parse_args(argv)
    RES.mkdir(exist_ok=True)
    if a.semi_implicit:
        semi(a)
        return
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


def semi(a: argparse.Namespace) -> None:
    ns = tuple(a.n) if a.n else ((64, 128) if a.quick else (64, 128, 256, 512))
    name = "ib_stability_map_si" + ("_quick" if a.quick else "")
    keys = ("n", "scheme", "factor", "status", "steps_before", "steps_after", "steps_done",
            "tension_at_reversal", "tension_min_after", "stage_iterations", "guard",
            "wall_s")  # fmt: skip

    def log(row: dict) -> None:
        print(json.dumps({k: row.get(k) for k in keys}), flush=True)

    w0 = time.perf_counter()
    data: dict = {}
    for n in ns:  # one grid at a time, the file rewritten after each (a partial run is kept)
        part = semi_implicit_stability(ns=(n,), log=log)
        if data:
            data["lines"] += part["lines"]
            data.update(load_avg_end=part["load_avg_end"], machine=part["machine"])
        else:
            data = part
            data.update(relaxed_max_step_move=RELAXED_MOVE, lines_relaxed_move=[])
        # the same ladder with the node-move guard relaxed to RELAXED_MOVE h (the stretch and
        # non-finite guards kept), from the default guard's first unstable factor on: is the
        # stop a blow-up of the scheme or the guard against moving a node > h / 2 per step?
        for ln in part["lines"]:
            hi = ln["factor_unstable"]
            if hi is None:
                continue
            rel = semi_implicit_stability(
                ns=(n,), schemes=(ln["scheme"],), log=log, max_step_move=RELAXED_MOVE,
                factors=(hi, *(f for f in data["factors"] if f > hi)),
                known_stable=ln["factor_max"],
            )  # fmt: skip
            data["lines_relaxed_move"] += rel["lines"]
            data.update(load_avg_end=rel["load_avg_end"])
        data["ns_done"] = sorted({ln["n"] for ln in data["lines"]})
        data["wall_s"] = time.perf_counter() - w0
        data["command"] = (
            "python benchmarks/ib_stability_map.py --semi-implicit"
            + (" --quick" if a.quick else "")
            + (" --n " + " ".join(map(str, a.n)) if a.n else "")
        )
        (RES / f"{name}.json").write_text(json.dumps(data, indent=1))
        plot_semi_implicit_stability(data, str(RES / f"{name}.png"))
    for key in ("lines", "lines_relaxed_move"):
        for ln in data[key]:
            print(key, ln["scheme"], f"n={ln['n']} dt_stable={ln['dt_stable_explicit']:.4g}",
                  f"largest stable factor={ln['factor_max']} first unstable="
                  f"{ln['factor_unstable']} runs={len(ln['runs'])}",
                  f"wall={ln['wall_s']:.1f}s")  # fmt: skip


if __name__ == "__main__":
    main()
