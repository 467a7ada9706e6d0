"""Stability maps of the explicit schemes (docs/performance.md). Usage:
    python benchmarks/stability_map.py
Writes benchmarks/results/stability_map.json and .png."""

from __future__ import annotations

import json
from pathlib import Path

from modes.bench import plot_stability_map, stability_map

RES = Path(__file__).parent / "results"


def main() -> None:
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
