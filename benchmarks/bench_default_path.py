"""The cost of the default noisy heun step against the plain one (issue 22), A/B in one run.

    python benchmarks/bench_default_path.py                 # this tree
    python benchmarks/bench_default_path.py --ab OLD_TREE   # OLD_TREE's modes against this one
        [--Ms 32,64,128,256,512] [--rounds 6] [--reps 3]
    # writes benchmarks/results/bench_default_path.json

Scene: `modes.bench.thermal_scene(M)` (Theta = 1e-3, Delta = 0.06, the length constraint,
noise on, no flow), heun at the default step `suggest_dt(scene, "heun")`, one save, n_steps =
max(2000, 1.5e6 / (M - 1)) (one kernel chunk). Five timed pieces per M, each one call of
`modes.simulate(scene, "heun", dt, save_every=n_steps, seed=...)` (drawing included):
  default     project and fixman not given: what simulate does (projection + Fixman drift)
  plain       project=False, fixman=False
  projection  project=True, fixman=False
  fixman      project=False, fixman=True
  draws       rng.standard_normal((n_steps, M - 1, 2)) alone (PCG64, as simulate draws)
Clock: this thread's CPU time (time.thread_time; every piece is single-threaded). Each worker
process warms its numba cache, then for `reps` repetitions times the five pieces in an order
rotated each repetition; `rounds` workers per tree, alternating (old, new, new, old, ...) when
--ab is given. Reported: medians over all repetitions of a tree, the median of the paired
ratios default / plain (and the others / plain, / draws) within each repetition, and with
--ab the median of the per-round ratios new / old of each piece. The load average is recorded
at the start and the end.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "bench_default_path.json"
VALUES_PER_RUN = 1_500_000
PIECES = ("default", "plain", "projection", "fixman", "draws")
OPTIONS: dict[str, dict[str, bool]] = {"default": {}, "plain": {"project": False, "fixman": False},
                                       "projection": {"project": True, "fixman": False},
                                       "fixman": {"project": False, "fixman": True}}  # fmt: skip
WHY = {"plain": "the plain scheme, the reference of the comparison",
       "projection": "the projection alone (its cost)",
       "fixman": "the Fixman drift alone (its cost)"}  # fmt: skip


def setup(M: int) -> tuple[Any, float, int]:
    import modes
    from modes.bench import thermal_scene

    n = max(2000, VALUES_PER_RUN // (M - 1))
    sc0 = thermal_scene(M)
    dt = float(modes.suggest_dt(sc0, "heun"))
    return sc0.replace(t_end=n * dt), dt, n


def time_piece(M: int, piece: str, seed: int) -> tuple[float, Any]:
    import modes
    from modes.status import Status

    sc, dt, n = setup(M)
    if piece == "draws":
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))
        c0 = time.thread_time()
        x = rng.standard_normal((n, M - 1, 2))
        c = time.thread_time() - c0
        del x
        return c / n, None
    c0 = time.thread_time()
    r = modes.simulate(sc, "heun", dt, save_every=n, seed=seed, progress=False,
                       **OPTIONS[piece])  # fmt: skip
    c = time.thread_time() - c0
    # the unprojected pieces drift off the constraint over the run (INACCURATE:
    # finished, off its tolerance); that is the scheme, not the timing's concern
    if r.status is not Status.OK and not (r.status is Status.INACCURATE
                                          and not r.info["project"]):  # fmt: skip
        raise RuntimeError(f"M={M} {piece}: {r.message}")
    return c / n, r


def worker(Ms: list[int], reps: int) -> dict[str, Any]:
    """All pieces at every M in this process; per M and piece the list of s/step."""
    import modes

    for M in Ms:  # compile / load the numba cache of every specialization
        sc, dt, _ = setup(M)
        for piece in PIECES[:-1]:
            modes.simulate(sc.replace(t_end=50 * dt), "heun", dt, seed=0, progress=False,
                           **OPTIONS[piece])  # fmt: skip
    out: dict[str, Any] = {"modes_file": modes.__file__, "per_M": {}, "info": {}}
    for M in Ms:
        res: dict[str, list[float]] = {p: [] for p in PIECES}
        for rep in range(reps):
            order = PIECES[rep % len(PIECES) :] + PIECES[: rep % len(PIECES)]
            for piece in order:
                s, r = time_piece(M, piece, 1000 + rep)
                res[piece].append(s)
                if r is not None and rep == 0:
                    out["info"].setdefault(str(M), {})[piece] = {
                        "project": bool(r.info.get("project")),
                        "fixman": bool(r.info.get("fixman")),
                        "status": int(r.status),
                    }
        out["per_M"][str(M)] = res
    return out


def run_workers(trees: dict[str, str], Ms: list[int], rounds: int, reps: int) -> dict[str, Any]:
    res: dict[str, list[dict[str, Any]]] = {k: [] for k in trees}
    names = list(trees)
    for rnd in range(rounds):
        order = names if rnd % 2 == 0 else names[::-1]
        for which in order:
            env = dict(os.environ, PYTHONPATH=trees[which])
            cmd = [sys.executable, __file__, "--worker", ",".join(map(str, Ms)), str(reps)]
            out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True,
                                 cwd=trees[which])  # fmt: skip
            res[which].append(json.loads(out.stdout.strip().splitlines()[-1]))
            res[which][-1]["load_average_after"] = os.getloadavg()
        print(f"round {rnd + 1}/{rounds} done, load {os.getloadavg()}", flush=True)
    return res


def summarize(res: dict[str, list[dict[str, Any]]], Ms: list[int]) -> dict[str, Any]:
    table: dict[str, Any] = {}
    for M in Ms:
        key = str(M)
        row: dict[str, Any] = {}
        for tree, runs in res.items():
            allv = {p: np.concatenate([r["per_M"][key][p] for r in runs]) for p in PIECES}
            med = {p: float(np.median(v)) for p, v in allv.items()}
            paired = {p: float(np.median(allv[p] / allv["plain"])) for p in PIECES}
            to_draw = {p: float(np.median(allv[p] / allv["draws"])) for p in PIECES}
            row[tree] = {"median_us_per_step": {p: 1e6 * v for p, v in med.items()},
                         "median_paired_ratio_to_plain": paired,
                         "median_paired_ratio_to_draws": to_draw,
                         "n_samples": int(allv["plain"].size)}  # fmt: skip
        if "old" in res:
            row["new_over_old"] = {
                p: float(np.median([
                    np.median(n_["per_M"][key][p]) / np.median(o_["per_M"][key][p])
                    for o_, n_ in zip(res["old"], res["new"], strict=True)]))
                for p in PIECES
            }  # fmt: skip
        table[key] = row
    return table


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--worker":
        print(json.dumps(worker([int(x) for x in argv[1].split(",")], int(argv[2]))))
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--Ms", default="32,64,128,256,512")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--ab", metavar="OLD_TREE", help="time OLD_TREE's modes against this tree's")
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    import modes
    from modes.bench import machine_info

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from _options import record

    Ms = [int(x) for x in a.Ms.split(",")]
    trees = {"new": str(ROOT)}
    if a.ab:
        trees = {"old": str(Path(a.ab).resolve()), "new": str(ROOT)}
    load0 = os.getloadavg()
    t0 = time.time()
    res = run_workers(trees, Ms, a.rounds, a.reps)
    table = summarize(res, Ms)
    runs = []
    for piece in PIECES[:-1]:  # what ran (this tree's first worker), against the defaults
        sc, dt, _ = setup(Ms[0])
        info = res["new"][0]["info"][str(Ms[0])][piece]
        runs.append(record(piece, sc, "heun", project=info["project"], fixman=info["fixman"],
                           why=WHY.get(piece, "")))  # fmt: skip
    cmd = "python benchmarks/bench_default_path.py" + (f" --ab {a.ab}" if a.ab else "")
    cmd += f" --Ms {a.Ms} --rounds {a.rounds} --reps {a.reps}"
    summary = {M: {"default_over_plain": table[M]["new"]["median_paired_ratio_to_plain"]["default"],
                   **({"plain_new_over_old": table[M]["new_over_old"]["plain"],
                       "default_new_over_old": table[M]["new_over_old"]["default"]}
                      if a.ab else {})} for M in table}  # fmt: skip
    out = {"command": cmd, "machine": machine_info(), "modes_version": modes.__version__,
           "load_average_start": load0, "load_average_end": os.getloadavg(),
           "elapsed_s": time.time() - t0, "clock": "thread CPU time (time.thread_time)",
           "trees": trees, "modes_files": {k: v[0]["modes_file"] for k, v in res.items()},
           "scene": "modes.bench.thermal_scene(M), heun, dt = suggest_dt(scene, 'heun')",
           "steps_per_run": {str(M): setup(M)[2] for M in Ms},
           "dt": {str(M): setup(M)[1] for M in Ms}, "runs": runs,
           "target_default_over_plain": 1.1, "summary": summary, "per_M": table,
           "raw": res}  # fmt: skip
    Path(a.out).write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(summary, indent=1))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
