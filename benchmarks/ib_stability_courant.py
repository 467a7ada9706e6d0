"""The semi-implicit stability limit of docs/ibcheck.md 3c as a Courant number (issue 20 item 4):
reads benchmarks/results/ib_stability_map_si.json (python benchmarks/ib_stability_map.py
--semi-implicit) and writes, per grid and scheme, C = gamma_dot a dt / h of the largest stable
and of the first unstable step, gamma_dot = chi (1 + lambda) / sqrt(2 pi) the applied strain
rate of the thesis scene (chi = 287, docs/model.md "Applied flow") and a = 1.12 the ellipse's
semi-major axis (axis ratio 0.8, area pi): the distance a node at the tip moves in one step,
in grid spacings. Usage:

    python benchmarks/ib_stability_courant.py

Writes benchmarks/results/ib_stability_courant.json."""

from __future__ import annotations

import json
import math
from pathlib import Path

RES = Path(__file__).parent / "results"


def main() -> None:
    d = json.loads((RES / "ib_stability_map_si.json").read_text())
    chi, lam, a = 287.0, 1.0, 1.0 / math.sqrt(0.8)
    g = chi * (1 + lam) / math.sqrt(2 * math.pi)
    rows = []
    for guard, lines in (("default", d["lines"]), ("move_4h", d["lines_relaxed_move"])):
        for ln in lines:
            dtu = (
                ln["factor_unstable"] * ln["dt_stable_explicit"] if ln["factor_unstable"] else None
            )
            rows.append({"guard": guard, "n": ln["n"], "scheme": ln["scheme"], "h": ln["h"],
                         "dt_max": ln["dt_max"], "dt_first_unstable": dtu,
                         "courant_max": g * a * ln["dt_max"] / ln["h"],
                         "courant_first_unstable": None if dtu is None else g * a * dtu / ln["h"],
                         "factor_max": ln["factor_max"]})  # fmt: skip
            print(json.dumps(rows[-1]))
    out = {"source": "ib_stability_map_si.json", "gamma_dot": g, "a": a, "rows": rows}
    (RES / "ib_stability_courant.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
