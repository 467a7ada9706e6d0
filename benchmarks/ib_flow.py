"""Applied extensional flow on a quasi-circular vesicle (docs/ibcheck.md, "Applied flow").

Delta = 0.0587 all in p_2 (|p_2| = 0.1399), chi = 1 (gamma_dot = 2 chi / sqrt(2 pi)).
(i) aligned (angle 0): mean spring tension (A.12) over t in (0.002, 0.004] and (0.004, 0.006]
    against (1 + lambda) chi / |p_2| - 5/2 with the measured |p_2| (docs/model.md "Tension");
    springs stiff (stretch_tol 1e-4) so the length constraint settles in ~1e-3 tau.
(ii) inclined at 45 deg: d arg(p_2)/dt at t = 0 (quadratic fit over t < 0.004) against
    chi / |p_2| (docs/model.md "Applied flow").
Writes benchmarks/results/ib_flow.csv.

Command: python benchmarks/ib_flow.py
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ibcheck import simulate
from modes.scene import ExcessInP2, Scene, Steady

OUT = Path(__file__).parent / "results"


def main() -> None:
    chi = 1.0
    rows = []
    for n, N, box in ((128, 128, 16.0), (256, 256, 16.0), (256, 128, 32.0), (512, 256, 32.0)):
        sc = Scene(shape=ExcessInP2(delta=0.0587), flow=Steady(chi=chi), t_end=0.006, M=8)
        r = simulate(sc, n=n, N=N, box=box, save_every=5, stretch_tol=1e-4)
        row = {"n": n, "N": N, "box": box, "h": box / n, "status_aligned": r.status}
        for a, b in ((0.002, 0.004), (0.004, 0.006)):
            sel = (r.t > a) & (r.t <= b)
            pred = float(np.mean(2 * chi / np.abs(r.modes[sel, 0]) - 2.5))
            row[f"tension_{a}_{b}"] = float(np.mean(r.tension[sel]))
            row[f"pred_{a}_{b}"] = pred
            row[f"rel_err_{a}_{b}"] = row[f"tension_{a}_{b}"] / pred - 1
        sc = Scene(
            shape=ExcessInP2(delta=0.0587, angle=math.pi / 4),
            flow=Steady(chi=chi),
            t_end=0.004,
            M=8,
        )
        r = simulate(sc, n=n, N=N, box=box, save_every=2)
        ph = np.unwrap(np.angle(r.modes[:, 0]))
        rate = float(np.polyfit(r.t, ph, 2)[1])
        row.update(
            turn_rate=rate,
            turn_pred=chi / abs(r.modes[0, 0]),
            turn_rel_err=rate / (chi / abs(r.modes[0, 0])) - 1,
            status_inclined=r.status,
        )
        rows.append(row)
        print(json.dumps(row), flush=True)
        pd.DataFrame(rows).to_csv(OUT / "ib_flow.csv", index=False)


if __name__ == "__main__":
    main()
