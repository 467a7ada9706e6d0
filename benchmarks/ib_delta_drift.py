"""The excess-length drift of deterministic IB runs (the rule of docs/ibcheck.md 3, "Status":
max over saved frames of |Delta(t) - Delta_0| / max(Delta_0, 1e-3), INACCURATE above
IBSettings.delta_tol, default 0.1).

Two parts, written to benchmarks/results/ib_delta_drift.json:
- "scenes": the small deterministic scenes of the IB tests (relaxations, the chi = 20 and
  chi = 287 reversals of a coarse grid), run here with the default springs (stretch_tol 1e-3):
  the drift each gives, from which the default delta_tol was chosen;
- "committed": the IB runs of benchmarks/results/bi_three/ (made before the rule), their drift
  recomputed from the saved tension series: the springs' length is L = N (dL + sigma / k_s)
  exactly (thesis eq. A.12), so at the conserved area (R = 1) Delta(t) - Delta_0 =
  N (sigma(t) - sigma_0) / k_s (docs/ibcheck.md 2 caveat (a), docs/bicheck.md 10); Delta_0 is
  the common state's exact excess (results/ib_sigma_offset.json, exact_excess_of_state). The
  polygon's Delta_0 (the run's denominator) is larger by the N-gon's 1e-5..2e-4, not
  recorded in these files; the verdict the current code would give is listed.

Usage: OPENBLAS_NUM_THREADS=1 nice -n 5 python benchmarks/ib_delta_drift.py
"""

from __future__ import annotations

import csv
import json
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from ibcheck import simulate  # noqa: E402
from modes.bench import machine_info  # noqa: E402
from modes.flows import ThresholdReversal  # noqa: E402
from modes.scene import Ellipse, ExcessInP2, Reversal, Scene, Steady  # noqa: E402

RES = ROOT / "benchmarks" / "results"
TOL = 0.1


def scenes() -> list[dict]:
    small = dict(n=32, N=64, box=4.0)
    runs = [
        ("relax ellipse 0.95, t = 0.05", Scene(shape=Ellipse(axis_ratio=0.95), t_end=0.05, M=8),
         small),
        ("relax ellipse 0.95, t = 0.4", Scene(shape=Ellipse(axis_ratio=0.95), t_end=0.4, M=8),
         small),
        ("relax ellipse 0.8, t = 0.01", Scene(shape=Ellipse(axis_ratio=0.8), t_end=0.01, M=8),
         small),
        ("steady chi = 1, Delta 0.0587, t = 0.006",
         Scene(shape=ExcessInP2(delta=0.0587), flow=Steady(chi=1.0), t_end=0.006, M=8), small),
        ("reversal chi = 20 (tests/test_ib_adaptive.py), ros2",
         Scene(shape=Ellipse(axis_ratio=0.8), flow=Reversal(chi=20.0, t0=0.002), t_end=0.004,
               M=8), {**small, "scheme": "ros2"}),
        ("threshold reversals chi = 20 (tests/test_ib_solver.py)",
         Scene(shape=Ellipse(axis_ratio=0.8),
               flow=ThresholdReversal(chi=20.0, threshold=0.6, relative=True, t_first=0.0),
               t_end=0.06, M=8), {**small, "save_every": 5}),
        ("reversal chi = 287, n = N = 32 (tests/test_ib_default_dt.py), trap",
         Scene(shape=Ellipse(axis_ratio=0.8), flow=Reversal(chi=287.0, t0=0.005), t_end=1e-3,
               M=32), {"n": 32, "N": 32, "scheme": "trap"}),
    ]  # fmt: skip
    out = []
    for name, sc, kw in runs:
        r = simulate(sc, **kw)
        i = r.info
        out.append({
            "scene": name, "settings": {k: v for k, v in kw.items()},
            "status": r.status.name, "message": r.message,
            "delta_poly0": i["delta_poly0"], "delta_drift": i["delta_drift"],
            "delta_drift_rel": i["delta_drift_rel"], "stretch_tol": i["stretch_tol"],
            "tension_first": float(r.tension[0]), "tension_min": float(r.tension.min()),
            "tension_max": float(r.tension.max()),
        })  # fmt: skip
        print(f"{name}: drift {i['delta_drift_rel']:.4f} of Delta0 {i['delta_poly0']:.4g} "
              f"-> {r.status.name}")  # fmt: skip
    return out


def committed() -> list[dict]:
    cases = json.loads((RES / "ib_sigma_offset.json").read_text())["cases"]
    exact = {k: v["exact_excess_of_state"] for k, v in cases.items()}
    out = []
    for f in sorted((RES / "bi_three").glob("*_ib_n*.json")):
        d = json.loads(f.read_text())
        csvf = f.with_suffix(".csv")
        if d.get("solver") != "ib" or not csvf.exists():
            continue
        with csvf.open() as fh:
            sig = np.array([float(row["sigma"]) for row in csv.DictReader(fh)])
        dd = d["N"] * (sig - sig[0]) / d["k_spring"]
        k = int(np.argmax(np.abs(dd)))
        d0 = exact[d["case"]]
        rel = abs(dd[k]) / max(d0, 1e-3)
        out.append({
            "file": str(f.relative_to(ROOT)), "case": d["case"], "n": d["n"], "N": d["N"],
            "stretch_tol": d["stretch_tol"], "status_in_file": d["status"],
            "saves": int(sig.size), "delta0_exact": d0, "delta_drift": float(abs(dd[k])),
            "delta_drift_rel": float(rel), "sigma_0": float(sig[0]),
            "sigma_at_max_drift": float(sig[k]),
            "status_now": d["status"] if d["status"] != "OK" else
            ("INACCURATE" if rel > TOL else "OK"),
        })  # fmt: skip
        print(f"{f.name}: drift {rel:.4f} (file {d['status']})")
    return out


def main() -> None:
    res = {
        "command": "OPENBLAS_NUM_THREADS=1 nice -n 5 python benchmarks/ib_delta_drift.py",
        "machine": machine_info(), "load_average": list(os.getloadavg()), "delta_tol": TOL,
        "delta_floor": 1e-3, "scenes": scenes(), "committed": committed(),
    }  # fmt: skip
    p = RES / "ib_delta_drift.json"
    p.write_text(json.dumps(res, indent=1) + "\n")
    print(f"wrote {p}")


if __name__ == "__main__":
    main()
