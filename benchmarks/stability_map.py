"""Stability maps of the explicit schemes (docs/speed_accuracy.md). Usage:
    python benchmarks/stability_map.py            # measure; writes the .json and the .png
    python benchmarks/stability_map.py --replot   # redraw the .png from the committed .json
Writes benchmarks/results/stability_map.json and .png."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from modes.bench import plot_stability_map, stability_map

RES = Path(__file__).parent / "results"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--replot", action="store_true",
                    help="redraw stability_map.png from the committed .json")  # fmt: skip
    args = ap.parse_args(argv)
    if args.replot:
        data = json.loads((RES / "stability_map.json").read_text())
        plot_stability_map(data, str(RES / "stability_map.png"))
        print(f"redrew {RES / 'stability_map.png'} from stability_map.json")
        return
    RES.mkdir(exist_ok=True)
    data = stability_map()
    (RES / "stability_map.json").write_text(json.dumps(data, indent=1))
    plot_stability_map(data, str(RES / "stability_map.png"))
    for key in ("vs_M", "vs_sigma"):
        for r in data[key]:
            print(key, r["M"], r["sigma"], *(f"{n}={r[n] / r[n + '_pred']:.4f}" for n in
                                             ("euler", "rk2", "rk4")),
                  r["etd2_stable_at_100x"], r["expou_stable_at_100x"])  # fmt: skip


if __name__ == "__main__":
    main()
