"""The cost model of bicheck's plan() measured (issue 19 item 1: "a cost plan printed before it
starts"; docs/bicheck.md 8.6).

    OPENBLAS_NUM_THREADS=1 nice -n 5 python benchmarks/bi_plan_model.py [--store DIR]
        # -> benchmarks/results/bi_plan_model.json
    python benchmarks/bi_plan_model.py --part stored   # reread the store, keep the timed runs

Parts:
- "stored": every bicheck study run of `benchmarks/studies.py`'s per-run store (default
  out/studies, its bi/ folder; the runs that ended OK, with their steady phase KEY-pre.json)
  read phase by phase: the strain of each phase (`bicheck.solver.strain_parts`: before the
  flow first reverses, and after), its accepted steps, steps per unit strain, the plan's steps
  (with the constants in code when it ran) against the measured ones, and the plan's wall time
  against the CPU seconds the store's record measured for the whole job (runs.jsonl cpu_s,
  every attempt).
- "timed" (run here, at nice 5 beside whatever else the box runs): the elongated
  threshold-reversal phase of the studies (C_h = 100, t' = 1..6, from the exact ellipse) at N
  = 64, 80, 128, 160 (seconds per accepted step, steps per strain in N), at N = 80 with time_tol
  1e-5 and 1e-7, the thesis's single reversals (benchmarks/_bi_common.reversal_scene), and
  no-flow relaxations of both vesicles (t_end = 0.1, 1, 5 tau).
- "fit": the constants the plan uses (bicheck/solver.py), each the envelope (largest) of its
  measured ratio, and the power law a N^b of the seconds per step. They are copied into the
  code by hand and the benchmark run again (`--part stored` is enough when only the step
  constants change), so that the file's plan/measured ratios show the code's model.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _bi_common import machine, reversal_scene  # noqa: E402

import modes  # noqa: E402
from bicheck import solver as bs  # noqa: E402
from modes.scene import Scene  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "bi_plan_model.json"
N_LADDER = (64, 80, 128, 160)
TOLS = (1e-5, 1e-7)
TP_END = 6.0  # the timed threshold phase: t' = 1..6


def _stats(v: list[float]) -> dict[str, float] | None:
    v = [x for x in v if x is not None and math.isfinite(x)]
    if not v:
        return None
    return {"min": float(min(v)), "median": float(np.median(v)), "max": float(max(v)), "n": len(v)}


def _records(folder: Path) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    path = folder / "runs.jsonl"
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            prev = out.get(rec["key"], {})
            rec["cpu_s_all"] = (prev.get("cpu_s_all") or 0.0) + (rec.get("cpu_s") or 0.0)
            out[rec["key"]] = rec
    return out


def _plan(scene: Scene, settings: dict[str, Any]) -> Any:
    keys = set(bs.SOLVER.settings_keys())
    given = {k: v for k, v in settings.items() if k in keys and v is not None}
    return bs.SOLVER.plan(scene, **given)


def stored_rows(folder: Path) -> list[dict]:
    recs = _records(folder)
    # the steady phase of a case is the same scene in every run: a run stored without its
    # KEY-pre.json takes another run's (same scene name) with its own pre_n_steps
    pres = {}
    for f in sorted(folder.glob("*-pre.json")):
        d = json.loads(f.read_text())
        if d.get("status") == "OK":
            pres.setdefault(d["scene"]["name"], d)
    rows = []
    for f in sorted(folder.glob("*.json")):
        if f.name.endswith("-pre.json"):
            continue
        d = json.loads(f.read_text())
        pre_f = f.with_name(f.stem + "-pre.json")
        if d.get("solver") != "bi" or d["status"] != "OK":
            continue
        if pre_f.exists():
            pre = json.loads(pre_f.read_text())
        elif d["scene"]["name"] in pres and d["extras"].get("pre_n_steps"):
            pre = {**pres[d["scene"]["name"]], "n_steps": d["extras"]["pre_n_steps"],
                   "from": "another run's steady phase, this run's pre_n_steps"}  # fmt: skip
            assert abs(pre["scene"]["t_end"] - d["extras"]["t0"]) <= 1e-12 * d["extras"]["t0"]
        else:
            continue
        rec = recs.get(f.stem, {})
        row: dict[str, Any] = {"key": f.stem, "study": rec.get("study"), "case": rec.get("case"),
                               "kind": rec.get("kind"), "tp_end": rec.get("tp_end"),
                               "C_h": rec.get("C_h"), "N": d["extras"].get("N")}  # fmt: skip
        plan_steps, plan_wall, steps = 0, 0.0, 0
        for phase, dd, n in (("pre", pre, pre["n_steps"]),
                             ("post", d, d["n_steps"] - pre["n_steps"])):  # fmt: skip
            sc = Scene.from_dict(dd["scene"])
            before, after = bs.strain_parts(sc)
            p = _plan(sc, dd["settings"])
            row[phase] = {"flow": sc.flow.__class__.__name__, "t_end": sc.t_end,
                          "strain_before_reversal": before, "strain_after": after,
                          "steps": int(n), "pre_from": dd.get("from", "its file"),
                          "n_rejected": None if "from" in dd else dd["extras"].get("n_rejected"),
                          "steps_per_strain": n / (before + after) if before + after else None,
                          "plan_steps": p.steps, "plan_over_measured": p.steps / n,
                          # the fixed step's accuracy bound as a base (not in the model)
                          "per_t_end_over_dt_bound": n / (sc.t_end / dd["extras"]["dt_bound"]),
                          }  # fmt: skip
            plan_steps += p.steps
            plan_wall += p.wall_s
            steps += n
        cpu = rec.get("cpu_s_all")
        row.update(steps=steps, plan_steps=plan_steps, plan_over_measured=plan_steps / steps,
                   cpu_s=cpu, wall_time_s=d.get("wall_time_s"), plan_wall_s=plan_wall,
                   cpu_s_per_step=cpu / steps if cpu else None,
                   plan_wall_over_cpu=plan_wall / cpu if cpu else None)  # fmt: skip
        rows.append(row)
    return rows


def _timed(scene: Scene, **settings: Any) -> dict[str, Any]:
    from bicheck.solve import simulate

    p = bs.SOLVER.plan(scene, **settings)
    t0 = time.perf_counter()
    c0 = time.process_time()
    r = simulate(scene, **settings)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    before, after = bs.strain_parts(scene)
    n = int(r.n_steps)
    return {"N": int(p.settings["N"]), "time_tol": p.settings["time_tol"], "t_end": scene.t_end,
            "flow": scene.flow.__class__.__name__, "status": r.status.name, "steps": n,
            "n_rejected": r.info.get("n_rejected"), "n_solves": r.info.get("n_solves"),
            "wall_s": wall, "cpu_s": cpu, "seconds_per_step": wall / n,
            "strain_before_reversal": before, "strain_after": after,
            "steps_per_strain": n / (before + after) if before + after else None,
            "plan_steps": p.steps, "plan_over_measured": p.steps / n,
            "plan_wall_s": p.wall_s, "plan_wall_over_wall": p.wall_s / wall,
            "load_average": list(os.getloadavg())}  # fmt: skip


def timed_rows() -> dict[str, list[dict]]:
    from _studies_common import ThresholdChoice, elong, quasi
    from _studies_engine import StudyRun

    from bicheck.solve import simulate

    simulate(modes.Scene(M=3, t_end=1e-4), N=16)  # compile / load the kernels
    ch = ThresholdChoice()
    thr = StudyRun(solver="bi", case="elong", S=4.0, C_h=100.0, kind="det", seed=0, tp_end=TP_END,
                   M=32, rule=ch.rule, unit=ch.unit).post_scene(None)  # fmt: skip
    out: dict[str, list[dict]] = {"threshold_N": [], "threshold_tol": [], "reversal": [],
                                  "rest": []}  # fmt: skip
    for N in N_LADDER:
        # M: the recorded modes, at most N / 2 - 2 (30 at N = 64; bicheck.solve.check)
        out["threshold_N"].append(_timed(thr, N=N, M=min(thr.M, N // 2 - 2)))
        print("threshold", out["threshold_N"][-1], flush=True)
    for tol in TOLS:
        out["threshold_tol"].append(_timed(thr, N=80, time_tol=tol))
        print("tol", out["threshold_tol"][-1], flush=True)
    for case in ("quasi", "elong"):
        sc = reversal_scene(case)  # seeded in modes 2..M_SEED: N = 160 records them
        out["reversal"].append({"case": case, **_timed(sc, N=160, M=min(sc.M, 78))})
        print("reversal", out["reversal"][-1], flush=True)
    for c in (quasi(), elong()):
        for T in (0.1, 1.0, 5.0):
            sc = c.scene(modes.Steady(chi=0.0), 32, T, False)
            out["rest"].append({"case": c.name, **_timed(sc, N=80)})
            print("rest", out["rest"][-1], flush=True)
    return out


def _up(x: float, digits: int = 2) -> float:
    """x rounded up to `digits` significant figures (an envelope stays one)."""
    e = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return math.ceil(x / e - 1e-9) * e


def fit(stored: list[dict], timed: dict[str, list[dict]]) -> dict[str, Any]:
    post = [r["post"]["steps_per_strain"] for r in stored]
    pre = [r["pre"]["steps_per_strain"] for r in stored]
    rest = [r["steps"] for r in timed["rest"]]
    ladder = timed["threshold_N"]
    N = np.array([r["N"] for r in ladder], dtype=float)
    y = np.array([r["seconds_per_step"] for r in ladder])
    b, loga = np.polyfit(np.log(N / 80.0), np.log(y), 1)
    pred = np.exp(loga) * (N / 80.0) ** b
    tol = {r["time_tol"]: r["steps"] for r in timed["threshold_tol"]}
    tol[1e-6] = next(r["steps"] for r in ladder if r["N"] == 80)
    ts = sorted(tol)
    slope = float(np.polyfit(np.log(ts), np.log([tol[t] for t in ts]), 1)[0])
    hi = [r for r in ladder if r["N"] >= 80]
    n_exp = round(float(np.polyfit(np.log([r["N"] / 80.0 for r in hi]),
                                   np.log([r["steps"] for r in hi]), 1)[0]), 2)  # fmt: skip
    k_steady = _up(max(pre))
    # a single reversal: its steps less the steady part's, per strain after it, at N = 80
    one = [
        (r["steps"] - k_steady * r["strain_before_reversal"] * max(1.0, r["N"] / 80) ** n_exp)
        / (r["strain_after"] * max(1.0, r["N"] / 80) ** n_exp)
        for r in timed["reversal"]
    ]
    return {
        "STEPS_PER_STRAIN": _up(max(post)),
        "STEPS_PER_STRAIN_ONE_REVERSAL": _up(max(one)),
        "STEPS_PER_STRAIN_STEADY": k_steady,
        "STEPS_REST": _up(max(rest)),
        "STEPS_N_EXP": n_exp,
        "steps_vs_time_tol_slope": slope,
        "STEP_COST_80": float(f"{math.exp(loga):.3g}"),
        "STEP_COST_EXP": float(f"{b:.3g}"),
        "step_cost_max_rel_misfit": float(np.max(np.abs(pred / y - 1))),
        "measured": {"post_steps_per_strain": _stats(post), "pre_steps_per_strain": _stats(pre),
                     "rest_steps": _stats(rest),
                     "one_reversal_steps_per_strain_after_at_N80": one,
                     "threshold_steps_per_strain_by_N": {
                         str(r["N"]): r["steps_per_strain"] for r in ladder},
                     "steps_by_time_tol": {f"{t:g}": tol[t] for t in ts}},
        "how": "envelopes: the largest measured ratio rounded up to 2 figures; STEPS_N_EXP: "
               "least squares of log(steps) on log(N / 80) (N >= 80) of the timed threshold "
               "phase; steps_vs_time_tol_slope: the same on log(time_tol) at N = 80 (not in the "
               "model); step cost: least squares of log(seconds per step) on log(N / 80) over "
               "the N ladder",
    }  # fmt: skip


def summary(stored: list[dict], timed: dict[str, list[dict]]) -> dict[str, Any]:
    out: dict[str, Any] = {
        "stored_runs": len(stored),
        "plan_over_measured_steps": _stats([r["plan_over_measured"] for r in stored]),
        "plan_over_measured_steps_post": _stats([r["post"]["plan_over_measured"] for r in stored]),
        "plan_over_measured_steps_pre": _stats([r["pre"]["plan_over_measured"] for r in stored]),
        "post_steps_per_t_end_over_dt_bound": _stats(
            [r["post"]["per_t_end_over_dt_bound"] for r in stored]
        ),
        "plan_wall_over_cpu": _stats([r["plan_wall_over_cpu"] for r in stored]),
        "cpu_s_per_step": _stats([r["cpu_s_per_step"] for r in stored]),
        "by_study": {},
    }
    for st in sorted({r["study"] for r in stored if r["study"]}):
        g = [r for r in stored if r["study"] == st]
        out["by_study"][st] = {
            "runs": len(g),
            "plan_over_measured_steps": _stats([r["plan_over_measured"] for r in g]),
            "plan_wall_over_cpu": _stats([r["plan_wall_over_cpu"] for r in g]),
            "cpu_s_sum": float(sum(r["cpu_s"] or 0.0 for r in g)),
            "plan_wall_s_sum": float(sum(r["plan_wall_s"] for r in g)),
        }
    for k, v in timed.items():
        out[f"timed_{k}"] = {
            "plan_over_measured_steps": _stats([r["plan_over_measured"] for r in v]),
            "plan_wall_over_wall": _stats([r["plan_wall_over_wall"] for r in v]),
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", default=str(ROOT / "out" / "studies"),
                    help="the studies' store (its bi/ folder is read, never written)")  # fmt: skip
    ap.add_argument("--part", choices=("all", "stored"), default="all",
                    help="stored: reread the store, keep the timed runs of --out")  # fmt: skip
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    m0, t0 = machine(), time.time()
    stored = stored_rows(Path(a.store) / "bi")
    if a.part == "stored":
        old = json.loads(Path(a.out).read_text())
        # the kept timed runs, their plan columns recomputed with the code's constants
        timed, m_timed = _replan(old["timed"]), old["machine_timed"]
    else:
        timed = timed_rows()
        m_timed = {"start": m0, "end": machine(), "wall_s": time.time() - t0}
    cmd = "python benchmarks/bi_plan_model.py"
    if a.store != str(ROOT / "out" / "studies"):
        cmd += f" --store {a.store}"
    res = {
        "what": "bicheck plan() cost model: steps per strain and seconds per step, measured",
        "command": f"OPENBLAS_NUM_THREADS=1 nice -n 5 {cmd}" + (
            f"  (then {cmd} --part stored)" if a.part == "stored" else ""),
        "constants_in_code": {k: getattr(bs, k) for k in (
            "STEPS_PER_STRAIN", "STEPS_PER_STRAIN_ONE_REVERSAL", "STEPS_PER_STRAIN_STEADY",
            "STEPS_REST", "STEPS_N_EXP", "STEP_COST_80", "STEP_COST_EXP")},
        "fit": fit(stored, timed), "summary": summary(stored, timed),
        "stored": stored, "timed": timed, "machine_timed": m_timed,
        "machine_stored": machine(),
    }  # fmt: skip
    Path(a.out).write_text(json.dumps(res, indent=1, default=float))
    print(json.dumps({k: res[k] for k in ("constants_in_code", "fit")}, indent=1, default=float))
    print(json.dumps(res["summary"], indent=1, default=float))
    print(f"wrote {a.out}")


def _replan(timed: dict[str, list[dict]]) -> dict[str, list[dict]]:
    """The kept timed runs' plan columns with the constants in code now (their scenes rebuilt
    as timed_rows builds them)."""
    from _studies_common import ThresholdChoice, elong, quasi
    from _studies_engine import StudyRun

    ch = ThresholdChoice()
    thr = StudyRun(solver="bi", case="elong", S=4.0, C_h=100.0, kind="det", seed=0, tp_end=TP_END,
                   M=32, rule=ch.rule, unit=ch.unit).post_scene(None)  # fmt: skip
    cases = {"quasi": quasi(), "elong": elong()}
    for k, rows in timed.items():
        for r in rows:
            if k.startswith("threshold"):
                sc = thr
            elif k == "reversal":
                sc = reversal_scene(r["case"])
            else:
                sc = cases[r["case"]].scene(modes.Steady(chi=0.0), 32, r["t_end"], False)
            p = bs.SOLVER.plan(sc, N=r["N"], M=min(sc.M, r["N"] // 2 - 2), time_tol=r["time_tol"])
            r.update(plan_steps=p.steps, plan_over_measured=p.steps / r["steps"],
                     plan_wall_s=p.wall_s, plan_wall_over_wall=p.wall_s / r["wall_s"])  # fmt: skip
    return timed


if __name__ == "__main__":
    main()
