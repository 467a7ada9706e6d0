"""Step-size control of the IB through many threshold reversals (issue 19 item 0;
docs/ibcheck.md 3d). Usage:

    python benchmarks/ib_adaptive.py elongated [--tp-end 30] [--tp-fine 3] [--n 128]
        [--tols 0 1e-4] [--adaptive-only --out NAME.json]
    python benchmarks/ib_adaptive.py work-precision [--n 128] [--tp-end 3] [--tols ..] [--fixed ..]
    python benchmarks/ib_adaptive.py tree-cost [--n 128] [--steps 60]
    python benchmarks/ib_adaptive.py convergence REF.json:RUN FILE.json:RUN ...

- elongated: the thesis's elongated vesicle (axis ratio 0.4, S = 4 1/s) under threshold
  reversals (C_h = 100, rule "re", unit "ch-share", first reversal timed at t' = 1; the
  reading of benchmarks/_studies_common.py), ros2, n = 128, N = 256, box 6, M = 32, to
  t' = tp_end: (a) the fixed default step (the old default: status INACCURATE, its message
  names a step), (b) the fixed step that message names, to t' = tp_fine only (its cost per t'
  is extrapolated, not run to the end), (c) the adaptive default (time_tol 1e-6), and at
  time_tol 1e-4 (the fixed-step verdict's tolerance, for contrast). Reversal count, accepted /
  rejected steps, wall time, status, and the reversal times of (a) and (c) against (b) over
  t' <= tp_fine. --adaptive-only runs only (c) at --tols (0: the default), compared with the
  first (a convergence check of the long run: e.g. --tols 1e-7 0 --tp-end 10 --tp-fine 10).
  Writes results/ib_adaptive_elongated.json.
- work-precision: the same scene and grid to t' = tp_end (four reversals): the error of |p_2|
  at t_end (hit exactly by every run) and of the reversal times against wall time, ros2 at
  fixed steps dt0 x 1, 1/2, ..., 1/16 (dt0 the default) and adaptive at time_tol 1e-3 .. 1e-7;
  reference: the explicit midpoint rule, adaptive (its reversals located), at its stability
  cap 0.5 x the explicit stable step (an independent scheme whose time error at that step is
  far below ros2's, docs/ibcheck.md 3b). Writes results/ib_adaptive_work_precision.json.
- tree-cost: the noise draws of one trap step (PeriodicStokes.noise_hat through
  Dynamics.whole_step_noise) from numpy's Generator and from the virtual Brownian tree on an
  adaptive-like step sequence, and a whole noisy trap step, at n (same process, interleaved).
  Writes results/ib_adaptive_tree_cost.json.

- convergence: reversal times of stored runs against a stored reference run over its window
  (no run; writes results/ib_adaptive_convergence.json).

Each file carries the machine, the load average before and after, and the command; the
accepted steps of each adaptive run go to <file>_steps.npz beside it (the JSON keeps their
summary: quantiles, counts below dt0 / 10 and 1e-6, a log10 histogram).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _studies_common import ThresholdChoice, elong  # noqa: E402

import ibcheck  # noqa: E402
from modes.bench import machine_info  # noqa: E402

RES = Path(__file__).parent / "results"
BOX = 6.0
M = 32
CH = 100.0
# the scene as the result files describe it (key order kept: "case" .. "t_first_prime")
SCENE_INFO = {"case": "elong", "S": 4.0, "C_h": CH, "rule": "re", "unit": "ch-share",
              "t_first_prime": 1.0}  # fmt: skip


def _scene(tp_end: float, noise: bool = False):  # noqa: ANN202
    case = elong(4.0)
    flow = ThresholdChoice().flow(case, CH, case.t0)
    return case, case.scene(flow, M, case.that(tp_end), noise)


def _settings(n: int, **kw: Any) -> ibcheck.IBSettings:
    return ibcheck.IBSettings(n=n, N=2 * n, box=BOX, scheme=kw.pop("scheme", "ros2"), **kw)


def _row(case: Any, r: ibcheck.IBResult, wall: float) -> dict[str, Any]:
    i = r.info
    rev = np.asarray(r.reversal_times)
    out = {
        "status": r.status.name,
        "message": r.message,
        "wall_s": wall,
        "t_end_prime": float(case.tprime(r.t[-1])),
        "steps": int(i["steps_done"]),
        "dt": float(i["dt"]),
        "dt_stable_explicit": float(i["dt_stable"]),
        "local_error_max": float(i.get("local_error_max", math.nan)),
        "local_error_t_prime": float(case.tprime(i.get("local_error_t", math.nan))),
        "reversals": int(rev.size),
        "reversal_times_prime": [float(x) for x in case.tprime(rev)],
        "mean_stage_iterations": float(i.get("mean_stage_iterations", math.nan)),
        "p2_end": float(abs(r.modes[-1, 0])),
    }
    if i.get("adaptive"):
        dts = np.asarray(i["dt_history"])
        out.update(
            adaptive=True,
            steps_accepted=int(i["steps_accepted"]),
            steps_rejected=int(i["steps_rejected"]),
            rejected_error=int(i["rejected_error"]),
            rejected_guard=int(i["rejected_guard"]),
            rejected_location=int(i["rejected_location"]),
            steps_at_dt_min=int(i["steps_at_dt_min"]),
            dt_min=float(i["dt_min"]),
            dt_max=float(i["dt_max"]),
            reversal_tol=float(i["reversal_tol"]),
            time_tol=float(i["time_tol"]),
            dt_used_min=float(dts.min()),
            dt_used_median=float(np.median(dts)),
            dt_used_max=float(dts.max()),
            dt_history=[float(x) for x in dts],
            t_history=[float(x) for x in i["t_history"]],
        )
    return out


def _run(sc: Any, st: ibcheck.IBSettings, **kw: Any) -> tuple[ibcheck.IBResult, float]:
    t0 = time.perf_counter()
    r = ibcheck.simulate(sc, st, **kw)
    return r, time.perf_counter() - t0


def _dt_summary(dts: np.ndarray, dt0: float) -> dict[str, Any]:
    """What the docs quote of a run's step sequence (the sequence itself goes to the .npz)."""
    q = (0.0, 0.01, 0.1, 0.5, 0.9, 0.99, 1.0)
    edges = np.arange(-9.0, -3.75, 0.25)
    hist, _ = np.histogram(np.log10(dts), bins=edges)
    return {
        "n": int(dts.size),
        "quantiles": {f"{x:g}": float(np.quantile(dts, x)) for x in q},
        "n_below_dt0_over_10": int(np.sum(dts < 0.1 * dt0)),
        "n_below_1e-6": int(np.sum(dts < 1e-6)),
        "log10_histogram": {"edges": [float(e) for e in edges], "counts": hist.tolist()},
    }


def compact(out: dict[str, Any]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The result with every run's dt_history / t_history replaced by `_dt_summary`, and those
    sequences as arrays for an .npz beside it (a per-step JSON list is megabytes)."""
    arrays: dict[str, np.ndarray] = {}

    def walk(d: Any, path: str) -> Any:
        if isinstance(d, dict):
            if "dt_history" in d:
                dts = np.asarray(d.pop("dt_history"), dtype=float)
                arrays[f"{path}/dt"] = dts
                arrays[f"{path}/t_end"] = np.asarray(d.pop("t_history"), dtype=float)
                d["dt_summary"] = _dt_summary(dts, float(d["dt"]))
            return {k: walk(v, f"{path}/{k}" if path else k) for k, v in d.items()}
        if isinstance(d, list):
            return [walk(v, f"{path}/{i}") for i, v in enumerate(d)]
        return d

    return walk(out, ""), arrays


def _write(name: str, out: dict[str, Any], argv: list[str], load0: float) -> None:
    out["machine"] = machine_info()
    out["load_avg_1min_before"] = load0
    out["load_avg_1min_after"] = os.getloadavg()[0]
    out["command"] = "python benchmarks/ib_adaptive.py " + " ".join(argv)
    _save(name, out)


def _save(name: str, out: dict[str, Any]) -> None:
    RES.mkdir(exist_ok=True)
    small, arrays = compact(out)
    (RES / name).write_text(json.dumps(small, indent=1))
    print("wrote", RES / name)
    if arrays:
        steps = RES / (Path(name).stem + "_steps.npz")
        np.savez_compressed(steps, **arrays)
        print("wrote", steps, "(the accepted steps: <run>/dt, <run>/t_end)")


def elongated(
    n: int, tp_end: float, tp_fine: float, tols: list[float | None], adaptive_only: bool = False
) -> dict:
    case, sc = _scene(tp_end)
    se = 200
    runs: dict[str, Any] = {}
    if not adaptive_only:
        # (a) the fixed default step (the step before the step control)
        r, w = _run(sc, _settings(n, save_every=se, adaptive=False))
        runs["fixed_default"] = _row(case, r, w)
        print("fixed default", r.status.name, r.message, f"{w:.0f} s")
        # (b) the step its message names, over t' <= tp_fine
        msg = r.message
        named = float(msg.split("use dt <=")[1].split()[0]) if "use dt <=" in msg else r.info["dt"]
        _, sc_f = _scene(tp_fine)
        rf, wf = _run(sc_f, _settings(n, save_every=se * 20, adaptive=False, dt=named))
        runs["fixed_named"] = _row(case, rf, wf)
        runs["fixed_named"]["named_dt"] = named
        runs["fixed_named"]["wall_s_per_t_prime"] = wf / (tp_fine - 0.0)
        runs["fixed_named"]["wall_s_extrapolated_to_tp_end"] = wf * tp_end / tp_fine
        print("fixed named", rf.status.name, rf.message, f"{wf:.0f} s")
    # (c) the adaptive default (time_tol None), and at other tolerances
    wa = math.nan
    for tol in tols:
        key = "adaptive" if tol is None else f"adaptive_tol{tol:g}"
        ra, w = _run(sc, _settings(n, save_every=10, time_tol=tol))
        runs[key] = _row(case, ra, w)
        wa = w if tol is None else wa
        print(key, ra.status.name, ra.message, f"{w:.0f} s")
    # reversal times over t' <= tp_fine against (b); adaptive_only: against the first run
    refk = "fixed_named" if not adaptive_only else next(iter(runs))
    ref = np.asarray(runs[refk]["reversal_times_prime"])
    cmp: dict[str, Any] = {}
    for k in [k for k in runs if k != refk]:
        x = np.asarray(runs[k]["reversal_times_prime"])
        x = x[x <= tp_fine]
        m = min(x.size, ref.size)
        cmp[k] = {
            "n_compared": m,
            "max_abs_diff_t_prime": float(np.max(np.abs(x[:m] - ref[:m]))) if m else None,
            "diffs_t_prime": [float(v) for v in (x[:m] - ref[:m])],
        }

    def interval_stats(k: str) -> dict[str, Any]:
        iv = np.diff(np.asarray(runs[k]["reversal_times_prime"]))[1:]  # after t_first
        if not iv.size:
            return {}
        return {"n": int(iv.size), "mean": float(iv.mean()), "min": float(iv.min()),
                "max": float(iv.max())}  # fmt: skip

    return {
        "scene": {**SCENE_INFO, "M": M, "tp_end": tp_end, "tp_fine": tp_fine},
        "grid": {"n": n, "N": 2 * n, "box": BOX, "scheme": "ros2"},
        "runs": runs,
        (
            "reversal_times_vs_fixed_named"
            if refk == "fixed_named"
            else f"reversal_times_vs_{refk}"
        ): cmp,  # fmt: skip
        "reversal_interval_prime": {k: interval_stats(k) for k in runs},
        "speedup_adaptive_vs_named_fixed_extrapolated": (
            runs["fixed_named"]["wall_s_extrapolated_to_tp_end"] / wa
            if "fixed_named" in runs and "adaptive" in runs
            else None
        ),
    }


def work_precision(n: int, tp_end: float, tols: list[float], fixed: list[float]) -> dict:
    case, sc = _scene(tp_end)
    big = 10**9  # save only the start and t_end
    # the reference: the explicit midpoint rule, adaptive (reversals located), at its cap
    # (time_tol 1e-4: its steps are set by the cap, its estimate stays below 4.3e-5)
    ref, wref = _run(sc, _settings(n, scheme="midpoint", adaptive=True, save_every=big,
                                   time_tol=1e-4))  # fmt: skip
    p_ref = abs(ref.modes[-1, 0])
    rev_ref = np.asarray(case.tprime(ref.reversal_times))
    print("reference", ref.status.name, ref.message, ref.info["steps_done"], f"{wref:.0f} s")
    from ibcheck.solve import default_dt

    probe = ibcheck.simulate(sc.replace(t_end=1e-9), _settings(n, adaptive=False), dt=1e-9)
    dt0 = default_dt(sc, _settings(n), probe.info["dt_stable"], probe.info["tension_scale"])
    # interleave the two kinds so load changes hit both alike
    plan: list[tuple[str, float]] = []
    for k in range(max(len(fixed), len(tols))):
        plan += [("fixed", fixed[k])] if k < len(fixed) else []
        plan += [("adaptive", tols[k])] if k < len(tols) else []
    rows = []
    for kind, v in plan:
        if kind == "fixed":
            r, w = _run(sc, _settings(n, adaptive=False, save_every=big), dt=dt0 * v)
        else:
            r, w = _run(sc, _settings(n, save_every=big, time_tol=v))
        row = _row(case, r, w)
        for k in ("dt_history", "t_history"):
            row.pop(k, None)
        rev = np.asarray(row["reversal_times_prime"])
        m = min(rev.size, rev_ref.size)
        row.update(
            kind=kind,
            value=v,
            p2_error=abs(abs(r.modes[-1, 0]) - p_ref),
            reversal_time_max_error_prime=float(np.max(np.abs(rev[:m] - rev_ref[:m]))),
        )
        rows.append(row)
        print(kind, v, r.status.name, row["steps"], f"{w:.1f} s", f"err {row['p2_error']:.3g}",
              f"rev err {row['reversal_time_max_error_prime']:.3g}")  # fmt: skip
    return {
        "scene": {**SCENE_INFO, "M": M, "tp_end": tp_end},
        "grid": {"n": n, "N": 2 * n, "box": BOX},
        "dt_default": dt0,
        "reference": {**_row(case, ref, wref), "scheme": "midpoint", "p2_end": p_ref},
        "rows": rows,
    }


def tree_cost(n: int, steps: int) -> dict[str, Any]:
    from ibcheck.brownian import VirtualBrownianTree
    from ibcheck.setup import make_dynamics
    from ibcheck.solve import SNAP
    from modes.scene import Ellipse, ModelParams, Scene

    sc = Scene(params=ModelParams(theta=0.01), shape=Ellipse(axis_ratio=0.9), noise=True,
               t_end=1.0, M=8)  # fmt: skip
    s = _settings(n, scheme="trap", adaptive=False)
    dyn, X, Y, _, _ = make_dynamics(sc, s)
    rng = np.random.default_rng(0)
    tree = VirtualBrownianTree(0, sc.t_end)
    h = 1e-4
    jitter = np.random.default_rng(1).uniform(0.7, 1.3, steps)  # an adaptive-like sequence

    def plain() -> None:
        for _ in range(steps):
            dyn.whole_step_noise(rng, h)

    def with_tree() -> None:
        t = 0.0
        for j in range(steps):
            t1 = tree.snap(t + h * jitter[j], SNAP * h * jitter[j])
            tree.set_interval(t, t1)
            dyn.whole_step_noise(tree, t1 - t)
            t = t1

    from ibcheck.schemes import make_scheme

    scheme = make_scheme("trap", dyn, X, Y)

    def trap_steps() -> None:
        x, y = X, Y
        for _ in range(max(5, steps // 6)):
            x, y = scheme.step(x, y, 0.0, h, lambda t: 0.0, rng)

    times: dict[str, list[float]] = {"plain": [], "tree": [], "trap_step": []}
    for _ in range(3):
        for k, fn, cnt in (("plain", plain, steps), ("tree", with_tree, steps),
                           ("trap_step", trap_steps, max(5, steps // 6))):  # fmt: skip
            t0 = time.perf_counter()
            fn()
            times[k].append((time.perf_counter() - t0) / cnt)
    best = {k: float(min(v)) for k, v in times.items()}
    return {
        "n": n,
        "steps": steps,
        "s_per_step_best_of_3": best,
        "all_s_per_step": times,
        "tree_over_plain_draw": best["tree"] / best["plain"],
        "tree_extra_over_trap_step": (best["tree"] - best["plain"]) / best["trap_step"],
    }


def convergence(ref_file: str, ref_run: str, other: list[str]) -> dict[str, Any]:
    """Reversal times of runs stored in result files (FILE:RUN) against run ref_run of
    ref_file over the reference's window: the largest difference, the one at the last common
    reversal, and the mean threshold interval (after t_first) over the same reversals."""
    ref = json.loads((RES / ref_file).read_text())["runs"][ref_run]
    r0 = np.asarray(ref["reversal_times_prime"])
    t_max = float(ref["t_end_prime"])

    def stats(x: np.ndarray) -> dict[str, Any]:
        x = x[x <= t_max]
        m = min(x.size, r0.size)
        d = x[:m] - r0[:m]
        iv = np.diff(x[:m])[1:]
        return {"n_compared": int(m), "max_abs_diff_t_prime": float(np.max(np.abs(d))),
                "diff_at_last_t_prime": float(d[-1]), "mean_interval_prime": float(iv.mean()),
                "mean_interval_relative_to_reference": float(iv.mean() / np.diff(r0)[1:].mean()
                                                             - 1.0)}  # fmt: skip

    out: dict[str, Any] = {
        "reference": f"{ref_file}:{ref_run}",
        "t_max_prime": t_max,
        "reference_mean_interval_prime": float(np.diff(r0)[1:].mean()),
    }
    for spec in other:
        f, run = spec.split(":")
        x = np.asarray(json.loads((RES / f).read_text())["runs"][run]["reversal_times_prime"])
        out[spec] = stats(x)
    return out


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser()
    ap.add_argument(
        "what", choices=("elongated", "work-precision", "tree-cost", "compact", "convergence")
    )
    ap.add_argument(
        "files",
        nargs="*",
        help="compact: result files written with the step "
        "histories inline (before the .npz split) to rewrite as JSON + .npz",
    )
    ap.add_argument("--n", type=int, default=None)
    ap.add_argument("--tp-end", type=float, default=None)
    ap.add_argument("--tp-fine", type=float, default=3.0)
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument(
        "--adaptive-only",
        action="store_true",
        help="elongated: only the adaptive runs (--tols), compared with the first",
    )
    ap.add_argument("--out", default=None, help="result file name under benchmarks/results")
    ap.add_argument("--tols", type=float, nargs="+", default=None,
                    help="time_tol values (work-precision: default 1e-3 .. 1e-7; elongated: "
                    "default 0 1e-4, 0 = the default tolerance)")  # fmt: skip
    ap.add_argument("--fixed", type=float, nargs="+", default=[1.0, 0.5, 0.25, 0.125, 0.0625],
                    help="fixed steps as multiples of the default step")  # fmt: skip
    a = ap.parse_args(argv)
    a.tols_given = a.tols is not None
    if a.tols is None:
        a.tols = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7]
    load0 = os.getloadavg()[0]
    if a.what == "compact":  # the same split `_write` makes, for an existing full file
        for f in a.files:
            _save(Path(f).name, json.loads(Path(f).read_text()))
        return
    if a.what == "convergence":  # files: REF_FILE:REF_RUN FILE:RUN ...
        rf, rr = a.files[0].split(":")
        out = convergence(rf, rr, a.files[1:])
        _write(a.out or "ib_adaptive_convergence.json", out, argv, load0)
        return
    if a.what == "elongated":
        tols = [None if t <= 0 else t for t in (a.tols if a.tols_given else [0.0, 1e-4])]
        out = elongated(a.n or 128, a.tp_end or 30.0, a.tp_fine, tols, a.adaptive_only)
        _write(a.out or "ib_adaptive_elongated.json", out, argv, load0)
    elif a.what == "work-precision":
        out = work_precision(a.n or 128, a.tp_end or 3.0, a.tols, a.fixed)
        _write("ib_adaptive_work_precision.json", out, argv, load0)
    else:
        out = tree_cost(a.n or 128, a.steps)
        _write("ib_adaptive_tree_cost.json", out, argv, load0)


if __name__ == "__main__":
    main()
