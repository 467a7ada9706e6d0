"""How many steps an adaptive IB run takes, against what the plan predicts (issue 19 item 1).

    python benchmarks/ib_adaptive_steps.py [--store DIR]   # -> results/ib_adaptive_steps.json

Reads every stored IB run of the studies (`benchmarks/studies.py`'s per-run store, default
out/studies/ib; the runs that ended OK, i.e. reached their t_end) and, for each, sets its
accepted steps beside two bases a plan can compute before running: the fixed default step's
count t_end / dt_default and t_end / dt_max (dt_max the step controller's largest step,
`ibcheck.solve.adaptive_bounds`), and beside the plan's predicted steps with the constants in
code when it ran (`ibcheck/solver.py` ADAPTIVE_STEPS, ADAPTIVE_STEPS_NOISY). The elongated
threshold run of `benchmarks/ib_adaptive.py elongated` (results/ib_adaptive_elongated.json,
deterministic, t' = 30, 101 reversals) is added from its file. The file keeps every run's
numbers, so its summary (per noise: min / max of each ratio) is recomputed from it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _bi_common import machine  # noqa: E402

from ibcheck.solver import ADAPTIVE_STEPS, ADAPTIVE_STEPS_NOISY, _adaptive_dt_max  # noqa: E402
from modes.scene import Scene  # noqa: E402
from modes.solvers import registry  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "ib_adaptive_steps.json"
PLAN_KEYS = ("n", "N", "box", "scheme")


def stored_rows(folder: Path) -> list[dict]:
    from ibcheck.setup import IBSettings, make_dynamics
    from ibcheck.solve import default_dt

    ib = registry.get("ib")
    rows, cache = [], {}
    for f in sorted(folder.glob("*.json")):
        d = json.loads(f.read_text())
        if d.get("solver") != "ib" or d["status"] != "OK":
            continue
        sc = Scene.from_dict(d["scene"])
        given = {k: d["settings"][k] for k in PLAN_KEYS if k in d["settings"]}
        key = json.dumps([sc.to_dict(), given], sort_keys=True, default=str)
        if key not in cache:
            plan = ib.plan(sc, seeds=(0,), **given)
            ss = IBSettings(**{**plan.settings, "dt": None})
            dyn, X, Y, (_, _, tscale), _ = make_dynamics(sc, ss)
            dt_stable, _ = dyn.stable_dt(X, Y)
            cache[key] = (plan.steps, default_dt(sc, ss, dt_stable, tscale),
                          _adaptive_dt_max(sc, ss))  # fmt: skip
        plan_steps, dt_default, dt_max = cache[key]
        steps = int(d["n_steps"])
        rows.append({
            "file": f.name, "scene": sc.name, "noise": bool(sc.noise),
            "scheme": d["settings"]["scheme"], "n": d["settings"]["n"], "t_end": sc.t_end,
            "steps": steps, "dt_default": dt_default, "dt_max": dt_max,
            "fixed_steps": sc.t_end / dt_default, "t_end_over_dt_max": sc.t_end / dt_max,
            "per_fixed": steps / (sc.t_end / dt_default),
            "per_t_end_over_dt_max": steps / (sc.t_end / dt_max),
            "plan_steps": plan_steps, "plan_over_measured": plan_steps / steps,
            "wall_s": d["wall_time_s"],
        })  # fmt: skip
    return rows


def elongated_rows() -> list[dict]:
    """The deterministic threshold run to t' = 30 (benchmarks/ib_adaptive.py elongated)."""
    d = json.loads((ROOT / "benchmarks/results/ib_adaptive_elongated.json").read_text())
    fixed = d["runs"]["fixed_default"]
    rows = []
    for name in ("adaptive", "adaptive_tol0.0001"):
        r = d["runs"][name]
        t_end = fixed["steps"] * fixed["dt"]
        rows.append({
            "file": f"ib_adaptive_elongated.json:{name}", "scene": "elong C_h=100 t'=30",
            "noise": False, "scheme": d["grid"]["scheme"], "n": d["grid"]["n"],
            "t_end": t_end, "time_tol": r["time_tol"], "steps": r["steps_accepted"],
            "dt_default": fixed["dt"], "dt_max": r["dt_max"], "fixed_steps": fixed["steps"],
            "t_end_over_dt_max": t_end / r["dt_max"],
            "per_fixed": r["steps_accepted"] / fixed["steps"],
            "per_t_end_over_dt_max": r["steps_accepted"] / (t_end / r["dt_max"]),
        })  # fmt: skip
    return rows


def summary(rows: list[dict]) -> dict:
    out = {}
    for noise in (False, True):
        g = [r for r in rows if r["noise"] == noise]
        s = {"runs": len(g)}
        for k in ("per_fixed", "per_t_end_over_dt_max", "plan_over_measured"):
            v = [r[k] for r in g if k in r and math.isfinite(r[k])]
            if v:
                s[k] = [min(v), max(v)]
        out["noisy" if noise else "deterministic"] = s
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", default=str(ROOT / "out" / "studies"),
                    help="the studies' store (its ib/ folder is read)")  # fmt: skip
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    rows = stored_rows(Path(a.store) / "ib") + elongated_rows()
    res = {
        "command": "python benchmarks/ib_adaptive_steps.py" + (
            f" --store {a.store}" if a.store != str(ROOT / "out" / "studies") else ""),
        "constants": {"ADAPTIVE_STEPS": ADAPTIVE_STEPS,
                      "ADAPTIVE_STEPS_NOISY": ADAPTIVE_STEPS_NOISY},
        "summary": summary(rows), "rows": rows, "machine": machine(),
        "load_avg": list(os.getloadavg()),
    }  # fmt: skip
    Path(a.out).write_text(json.dumps(res, indent=1))
    print(json.dumps(res["summary"], indent=1))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
