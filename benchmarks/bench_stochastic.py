"""Speed of the stochastic schemes, and the stochastic column of the thesis's Table 3.1.

    python benchmarks/bench_stochastic.py            # speed; writes results/bench_stochastic.json
    python benchmarks/bench_stochastic.py --quick    # the same with fewer repetitions
    python benchmarks/bench_stochastic.py --table31  # Heun's Delta error at h..h/8 (thesis scene)
    python benchmarks/bench_stochastic.py --validation  # the numbers behind tests/test_stochastic
    python benchmarks/bench_stochastic.py --ab /work/main  # old tree vs this one, one run;
                                                    # writes results/bench_stochastic_ab.json
                                                    # (--ab-out FILE: elsewhere)

Speed: the per-step cost of modes.simulate with "em", "heun", "expou" as simulate runs them
by default (em and heun projected, heun with the Fixman drift), and the plain heun
(project=False, fixman=False) beside them (noise on, length constraint, no flow, an
equilibrium start, dt = 1/4 of the explicit limit, one save) against the cost of drawing the
same normal numbers alone, rng.standard_normal((n_steps, M - 1, 2)) with the same bit
generator, in the same process; repetitions interleaved, medians reported. Against
sdeint.stratHeun on the same SDE (modes.solve.sdeint_functions, dW given), per step: with the
Fixman drift against the default heun, without it against the plain heun.
Then the per-step cost against M = 16..512 with a log-log slope. Times are this thread's CPU
time (time.thread_time; every timed piece is single-threaded), which a busy shared machine
perturbs much less than wall time (also recorded). docs/performance.md quotes the results.

--ab OLD: the per-step cost of the same runs with `modes` imported from OLD and from this tree,
in alternating worker processes (OLD, new, OLD, new, ...; each worker warms its numba cache
first), medians over the rounds and the median of the paired new/old ratios (docs/numerics.md
5: the one-kernel refactor must cost nothing per step on impermeable scenes).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib.util
import inspect
import json
import math
import os
import platform
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, os.environ.get("MODES_TREE", str(ROOT)))  # --ab workers: the tree to time

import modes  # noqa: E402
from modes import noise  # noqa: E402
from modes.solve import sdeint_functions  # noqa: E402
from modes.status import Status  # noqa: E402

THETA, DELTA = 1.81e-3, 0.0587  # the thesis's Theta and quasi-circular Delta
#: the timed runs: em, heun and expou as `simulate(scene, method, dt)` runs them by default
#: (em and heun projected onto the constraint, heun with the Fixman drift: docs/stochastic.md
#: 1 and 7), and beside them the plain heun (project=False, fixman=False), the scheme the
#: figures before issue 22 described. Their options are recorded in the result file
#: (benchmarks/_options.py; tests/test_bench_options.py).
RUNS: dict[str, tuple[str, dict[str, bool]]] = {
    "em": ("em", {}), "heun": ("heun", {}), "expou": ("expou", {}),
    "heun_plain": ("heun", {"project": False, "fixman": False}),
}  # fmt: skip
METHODS = tuple(RUNS)
WHY = {"heun_plain": "the plain scheme beside the default (issue 22)"}
#: The Table 3.1 column only: the plain heun of the thesis's table, project=False (its Delta
#: drift is what the table measures; the default projection would hold Delta to round-off)
#: and fixman=False (empty for an older tree without the argument).
FX = {"project": False, **({"fixman": False} if "fixman" in inspect.signature(modes.simulate)
                          .parameters else {})}  # fmt: skip
VALUES_PER_RUN = 1_500_000  # normals' complex values per timed run (one kernel chunk)


def machine() -> dict[str, Any]:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "affinity": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "date_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "modes": modes.__version__,
    }


def bench_scene(M: int, t_end: float = 1.0) -> modes.Scene:
    return modes.Scene(
        params=modes.ModelParams(lam=1.0, theta=THETA),
        shape=modes.Equilibrium(delta=DELTA),
        flow=modes.Steady(chi=0.0),
        M=M,
        t_end=t_end,
        noise=True,
    )


def step_for(M: int) -> tuple[float, int]:
    """Steps per timed run, and dt = 1/4 of Heun's explicit limit at the mean-field tension or
    a step short enough that Euler-Maruyama, which drifts off Delta at ~Theta sum m / 2 per
    tau (docs/stochastic.md 2), grows Delta by at most 50 % over the run. The cost does not
    depend on dt."""
    sc = bench_scene(M)
    n = max(2000, VALUES_PER_RUN // (M - 1))
    sbar = noise.mean_field_tension(M, DELTA, THETA)
    em_rate = THETA * np.sum(np.arange(2, M + 1)) / 2.0  # d Delta / dt of EM, docs/stochastic.md
    dt = min(0.25 * modes.stable_dt(sc, "heun", max(sbar, 0.0)), 0.5 * DELTA / em_rate / n)
    return dt, n


class Clock:
    """CPU time of this thread (what a busy shared machine perturbs least) and wall time."""

    def __enter__(self) -> Clock:
        self.c0, self.w0 = time.thread_time(), time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self.cpu = time.thread_time() - self.c0
        self.wall = time.perf_counter() - self.w0


def _sim(sc: modes.Scene, run: str, dt: float, **kw: Any) -> modes.Result:
    method, opts = RUNS[run]
    r = modes.simulate(sc, method, dt, progress=False, **opts, **kw)
    # the unprojected plain heun drifts off the constraint over a run (finished,
    # off its tolerance, INACCURATE); that is the scheme, not the timing's concern
    if r.status is not Status.OK and not (r.status is Status.INACCURATE
                                          and not r.info.get("project")):  # fmt: skip
        raise RuntimeError(f"{run} M={sc.M}: {r.message}")
    return r


def time_sim(M: int, run: str, seed: int, out: dict[str, Any] | None = None) -> tuple[float, float]:
    dt, n = step_for(M)
    sc = bench_scene(M, t_end=n * dt)
    with Clock() as c:
        r = _sim(sc, run, dt, save_every=n, seed=seed)
    if out is not None and run not in out:
        out[run] = (sc, r)
    return c.cpu / n, c.wall / n


def time_draw(M: int, seed: int) -> tuple[float, float]:
    _, n = step_for(M)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))
    with Clock() as c:
        x = rng.standard_normal((n, M - 1, 2))
    del x
    return c.cpu / n, c.wall / n


def time_kernel_only(M: int, method: str, xi: np.ndarray) -> tuple[float, float]:
    """simulate with xi given: the kernel and the Python setup, no drawing."""
    dt, n = step_for(M)
    sc = bench_scene(M, t_end=n * dt)
    with Clock() as c:
        _sim(sc, method, dt, save_every=n, xi=xi)
    return c.cpu / n, c.wall / n


def time_sdeint(M: int, n: int = 400, fixman: bool = True) -> tuple[float, float]:
    """sdeint.stratHeun per step on the scene's SDE: with the Fixman drift (fixman=True, what
    `simulate(scene, "sdeint_strat", dt)` runs by default) or without (the plain SDE)."""
    import sdeint

    dt, _ = step_for(M)
    sc = bench_scene(M, t_end=n * dt)
    f, G = sdeint_functions(sc, fixman=fixman)
    p0 = sc.initial_modes()
    y0 = np.concatenate([p0.real, p0.imag])
    dW = np.random.default_rng(0).standard_normal((n, 2 * (M - 1))) * math.sqrt(dt)
    tspan = np.linspace(0.0, n * dt, n + 1)
    with Clock() as c, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sdeint.stratHeun(f, G, y0, tspan, dW=dW)
    return c.cpu / n, c.wall / n


def run_speed(reps: int, Ms: list[int], seen: dict[str, Any] | None = None) -> dict[str, Any]:
    for M in Ms:  # compile / warm caches
        for m in METHODS:
            dt, _ = step_for(M)
            _sim(bench_scene(M, 50 * dt), m, dt, seed=0)
    out: dict[str, Any] = {"per_M": {}, "clock": "thread CPU time (time.thread_time)"}
    keys = [*METHODS, "draw"]
    for M in Ms:
        _, n = step_for(M)
        xi = np.random.default_rng(1).standard_normal((n, M - 1, 2))
        cpu: dict[str, list[float]] = {k: [] for k in keys}
        wall: dict[str, list[float]] = {k: [] for k in keys}
        kern: dict[str, list[float]] = {k: [] for k in METHODS}
        for rep in range(reps):
            for m in METHODS:
                for k, (c, w) in (("draw", time_draw(M, 1000 + rep)),
                                  (m, time_sim(M, m, 1000 + rep, seen))):  # fmt: skip
                    cpu[k].append(c)
                    wall[k].append(w)
                kern[m].append(time_kernel_only(M, m, xi)[0])
        med = {k: float(np.median(v)) for k, v in cpu.items()}
        nm_ = len(METHODS)
        ratio_cpu = {m: float(np.median(np.array(cpu[m]) / np.array(cpu["draw"][i::nm_])))
                     for i, m in enumerate(METHODS)}  # fmt: skip
        plain = np.array(cpu["heun_plain"])
        ratio_plain = {m: float(np.median(np.array(cpu[m]) / plain)) for m in METHODS}
        row: dict[str, Any] = {
            "n_steps_per_run": n,
            "dt": step_for(M)[0],
            "repetitions": reps,
            "median_s_per_step": med,
            "median_wall_s_per_step": {k: float(np.median(v)) for k, v in wall.items()},
            "median_s_per_step_xi_given": {k: float(np.median(v)) for k, v in kern.items()},
            "ratio_to_draw": {m: med[m] / med["draw"] for m in METHODS},
            "median_paired_ratio_to_draw": ratio_cpu,
            "median_paired_ratio_to_heun_plain": ratio_plain,
        }
        out["per_M"][str(M)] = row
        print(
            f"M={M:4d} draw {med['draw'] * 1e9:8.0f} ns/step  "
            + "  ".join(f"{m} {med[m] * 1e9:8.0f} ({med[m] / med['draw']:.2f}x)" for m in METHODS),
            flush=True,
        )
    logM = np.log([float(M) for M in Ms])
    out["loglog_slope"] = {}
    for k in keys:
        y = np.log([out["per_M"][str(M)]["median_s_per_step"][k] for M in Ms])
        big = [i for i, M in enumerate(Ms) if M >= 64]
        out["loglog_slope"][k] = {
            "all_M": float(np.polyfit(logM, y, 1)[0]),
            "M_ge_64": float(np.polyfit(logM[big], y[big], 1)[0]) if len(big) > 1 else None,
        }
    return out


def run_sdeint(M: int, reps: int) -> dict[str, Any]:
    """Per step, interleaved: sdeint.stratHeun with the Fixman drift against our default heun
    (the same SDE, both as simulate runs them by default), and the plain SDE against the
    plain heun."""
    t: dict[str, list[float]] = {"sde": [], "heun": [], "sde_plain": [], "heun_plain": []}
    for i in range(reps):
        t["sde"].append(time_sdeint(M, fixman=True)[0])
        t["heun"].append(time_sim(M, "heun", 2000 + i)[0])
        t["sde_plain"].append(time_sdeint(M, fixman=False)[0])
        t["heun_plain"].append(time_sim(M, "heun_plain", 2000 + i)[0])
    med = {k: float(np.median(v)) for k, v in t.items()}
    print(f"M={M}: default: sdeint.stratHeun {med['sde'] * 1e6:.1f} us/step, heun "
          f"{med['heun'] * 1e9:.0f} ns/step: {med['sde'] / med['heun']:.0f}x faster; plain: "
          f"{med['sde_plain'] / med['heun_plain']:.0f}x")  # fmt: skip
    return {"M": M, "steps_sdeint": 400, "sdeint_stratHeun_s_per_step": med["sde"],
            "heun_s_per_step": med["heun"], "speedup": med["sde"] / med["heun"],
            "plain_sdeint_stratHeun_s_per_step": med["sde_plain"],
            "plain_heun_s_per_step": med["heun_plain"],
            "plain_speedup": med["sde_plain"] / med["heun_plain"],
            "note": "default: sdeint_functions(scene, fixman=True) vs heun as simulate runs it "
                    "(projection + Fixman); plain: sdeint_functions(scene) vs heun "
                    "project=False, fixman=False"}  # fmt: skip


# --------------------------------------------------------------------------------------------
# Table 3.1, stochastic column
# --------------------------------------------------------------------------------------------
def table31(Ms: list[int], seeds: list[int]) -> list[dict[str, Any]]:
    """Err = (max Delta - min Delta) / max Delta of stochastic Heun on modes.thesis_scene at
    dt = h, h/2, h/4, h/8 (h = 1e-5 s) on one Brownian path refined."""
    rows = []
    h = float(modes.SIParameters().nondim_time(1e-5))
    for M in Ms:
        scene = modes.thesis_scene(noise=True, M=M)
        n0 = int(round(scene.t_end / h))
        for seed in seeds:
            xi = np.random.default_rng(seed).standard_normal((8 * n0, M - 1, 2))
            lev = [xi]
            for _ in range(3):
                lev.insert(0, (lev[0][0::2] + lev[0][1::2]) / math.sqrt(2.0))
            errs = []
            for k, x in zip((1, 2, 4, 8), lev, strict=True):
                r = modes.simulate(scene, "heun", scene.t_end / (n0 * k), xi=x, progress=False,
                                   **FX)  # fmt: skip
                errs.append(r.delta_drift if r.status is Status.OK else float("nan"))
            e = np.array(errs)
            loc = np.log2(e[:-1] / e[1:])
            fit = float(np.polyfit(np.log([1, 0.5, 0.25, 0.125]), np.log(e), 1)[0])
            rows.append({"M": M, "seed": seed, "err": errs, "local_order": loc.tolist(),
                         "fitted_order": fit})  # fmt: skip
            print(f"M={M:3d} seed={seed}  Err " + " ".join(f"{v:.3e}" for v in errs)
                  + "  local orders " + " ".join(f"{v:.2f}" for v in loc)
                  + f"  fit {fit:.2f}", flush=True)  # fmt: skip
    print("thesis Table 3.1 stochastic RK2: 4.2e-7 at h, order 2.0 (h = 1e-5 s = "
          f"{h:.4g} tau)")  # fmt: skip
    return rows


def validation() -> None:
    """Print the measured numbers of tests/test_stochastic.py (same code, same seeds)."""
    spec = importlib.util.spec_from_file_location("ts", ROOT / "tests" / "test_stochastic.py")
    assert spec is not None and spec.loader is not None
    ts = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ts)
    print("== Ito vs Stratonovich: Delta drift rate per tau (M=16, Theta=0.01, Delta0=0.05)")
    em_r, he_r = [], []
    for dt in ts.ITO_DTS:
        meas, pred = ts._ito_runs("em", dt)
        h, _ = ts._ito_runs("heun", dt)
        se = (meas - pred).std(ddof=1) / math.sqrt(ts.ITO_R)
        em_r.append(meas.mean())
        he_r.append(h.mean())
        print(
            f"dt={dt:.1e}  EM {meas.mean():.4f} (predicted {pred.mean():.4f}, SE of diff "
            f"{se:.4f})  Heun {h.mean():.3e} +- {h.std(ddof=1) / math.sqrt(ts.ITO_R):.1e}"
        )
    print(
        f"Heun fitted order {ts.fit_order(ts.ITO_DTS, he_r):.2f};  EM dt->0 limit tr(W P C P^T)"
        f" ~ Theta sum(m)/(1+lam) = {ts.ITO_THETA * np.sum(np.arange(2, ts.ITO_M + 1)) / 2:.4f}"
    )
    print("== expou, fixed tension s0 = 5, M = 16, Theta = 0.1: <|p_m|^2> E_m(s0) / Theta")
    for factor, n_steps in ((0.5, 400_000), (100.0, 40_000)):
        dt = factor * ts._explicit_limit(16, ts.S0)
        r = modes.simulate(ts._fixed_scene(16, 0.1, n_steps * dt), "expou", dt, seed=5)
        a2 = np.abs(r.p[n_steps // 10 :]) ** 2 * ts.E_m(16, ts.S0) / 0.1
        stats = [ts.mean_and_se(a2[None, :, k]) for k in range(15)]
        dev = [abs(s[0] - 1) / s[1] for s in stats]
        print(
            f"dt = {factor}x limit ({dt:.3g}), {n_steps} steps: ratios "
            + " ".join(f"{s[0]:.3f}" for s in stats)
            + f"; SE {min(s[1] for s in stats):.3f}..{max(s[1] for s in stats):.3f};"
            f" max |ratio - 1| / SE = {max(dev):.2f}"
        )
    print("== equipartition numbers: see tests/test_stochastic.py::equipartition_numbers")
    num = ts.equipartition_numbers()
    print(
        f"sigma_bar {num['sbar']:.3f}; Delta drift over a run: mean {np.mean(num['drift']):.4f}"
        f" max {np.max(num['drift']):.4f}"
    )
    print(" m   heun    SE      CB      surface  z_CB  z_surf")
    for k in range(len(num["heun"])):
        z1 = (num["heun"][k] - num["cb"][k]) / math.hypot(num["se"][k], num["se_cb"][k])
        z2 = (num["heun"][k] - num["surf"][k]) / math.hypot(num["se"][k], num["se_surf"][k])
        print(
            f"{k + 2:2d}  {num['heun'][k]:.4f}  {num['se'][k]:.4f}  {num['cb'][k]:.4f}  "
            f"{num['surf'][k]:.4f}  {z1:5.1f}  {z2:5.1f}"
        )


def ab_worker(Ms: list[int], reps: int) -> dict[str, Any]:
    """Per-step CPU time of each method (drawing included, and xi given) in this process."""
    for M in Ms:  # compile / warm caches
        for m in METHODS:
            dt, _ = step_for(M)
            _sim(bench_scene(M, 50 * dt), m, dt, seed=0)
    out: dict[str, Any] = {"modes_file": modes.__file__}
    for M in Ms:
        _, n = step_for(M)
        xi = np.random.default_rng(1).standard_normal((n, M - 1, 2))
        row: dict[str, float] = {}
        for m in METHODS:
            row[m] = float(np.median([time_sim(M, m, 1000 + r)[0] for r in range(reps)]))
            row[m + "_xi"] = float(np.median([time_kernel_only(M, m, xi)[0]
                                              for _ in range(reps)]))  # fmt: skip
        out[str(M)] = row
    return out


def run_ab(old: str, Ms: list[int], rounds: int, reps: int) -> dict[str, Any]:
    import subprocess

    trees = {"old": str(Path(old).resolve()), "new": str(ROOT)}
    res: dict[str, list[dict[str, Any]]] = {"old": [], "new": []}
    for rnd in range(rounds):
        for which in ("old", "new") if rnd % 2 == 0 else ("new", "old"):
            env = dict(os.environ, MODES_TREE=trees[which], PYTHONPATH=trees[which])
            cmd = [sys.executable, __file__, "--ab-worker", ",".join(map(str, Ms)), str(reps)]
            out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            res[which].append(json.loads(out.stdout.strip().splitlines()[-1]))
        print(f"round {rnd + 1}/{rounds} done", flush=True)
    table: dict[str, Any] = {}
    for M in Ms:
        row: dict[str, Any] = {}
        for k in res["old"][0][str(M)]:
            o = np.array([r[str(M)][k] for r in res["old"]])
            nw = np.array([r[str(M)][k] for r in res["new"]])
            row[k] = {
                "old_median_s_per_step": float(np.median(o)),
                "new_median_s_per_step": float(np.median(nw)),
                "ratio_of_medians": float(np.median(nw) / np.median(o)),
                "median_paired_ratio": float(np.median(nw / o)),
                "old_all": o.tolist(),
                "new_all": nw.tolist(),
            }
        table[str(M)] = row
        print(f"M={M:4d} " + "  ".join(f"{k} {row[k]['ratio_of_medians']:.3f}"
                                       for k in row), flush=True)  # fmt: skip
    return {"trees": trees, "modes_files": {k: v[0]["modes_file"] for k, v in res.items()},
            "rounds": rounds, "reps_per_round": reps, "clock": "thread CPU time",
            "per_M": table}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--ab-worker":
        print(json.dumps(ab_worker([int(x) for x in argv[1].split(",")], int(argv[2]))))
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    ap.add_argument("--table31", action="store_true", help="stochastic column of Table 3.1")
    ap.add_argument("--validation", action="store_true", help="numbers behind the tests")
    ap.add_argument("--ab", metavar="OLD_TREE", help="time OLD_TREE's modes against this tree's")
    ap.add_argument("--rounds", type=int, default=6, help="--ab: alternating rounds")
    ap.add_argument(
        "--ab-out", help="--ab: the result file (default results/bench_stochastic_ab.json)"
    )
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "bench_stochastic.json"))
    a = ap.parse_args(argv)
    if a.table31:
        table31([16, 24, 32, 48, 64, 96], [1])
        table31([32], [2, 3])
        return
    if a.validation:
        validation()
        return
    if a.ab:
        load0 = os.getloadavg()
        ab = run_ab(a.ab, [16, 64, 256], 4 if a.quick else a.rounds, 2 if a.quick else 3)
        summary = {M: {k: v["ratio_of_medians"] for k, v in row.items()}
                   for M, row in ab["per_M"].items()}  # fmt: skip
        out = {"machine": machine(), "command": "python benchmarks/bench_stochastic.py --ab "
               + a.ab + (" --quick" if a.quick else f" --rounds {a.rounds}")
               + (f" --ab-out {a.ab_out}" if a.ab_out else ""), "tolerance": 1.03,
               "load_average_start": load0, "load_average_end": os.getloadavg(),
               "summary_new_over_old": summary, **ab}  # fmt: skip
        path = Path(a.ab_out) if a.ab_out else Path(a.out).with_name("bench_stochastic_ab.json")
        path.write_text(json.dumps(out, indent=2) + "\n")
        print(json.dumps(summary, indent=2))
        print(f"wrote {path}")
        return
    reps = 3 if a.quick else 11
    info = machine()
    print(json.dumps(info))
    load0 = os.getloadavg()
    seen: dict[str, Any] = {}
    speed = run_speed(reps, [16, 32, 64, 128, 256, 512], seen)
    sde = run_sdeint(64, 3 if a.quick else 5)
    m64 = speed["per_M"]["64"]
    summary = {
        "M64_ratio_to_draw": m64["ratio_to_draw"],
        "M64_paired_ratio_to_heun_plain": m64["median_paired_ratio_to_heun_plain"],
        "target_ratio_to_draw": 1.2,
        "M64_meets_draw_target": {k: v <= 1.2 for k, v in m64["ratio_to_draw"].items()},
        "sdeint_speedup_M64": sde["speedup"],
        "sdeint_speedup_M64_plain": sde["plain_speedup"],
        "target_sdeint_speedup": 15.0,
        "loglog_slope": speed["loglog_slope"],
    }
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from _options import record

    runs = [record(k, sc, RUNS[k][0], r, why=WHY.get(k, "")) for k, (sc, r) in seen.items()]
    sc64 = bench_scene(64, t_end=400 * step_for(64)[0])
    runs += [record("sdeint_strat (stratHeun, per step)", sc64, "sdeint_strat", project=False,
                    fixman=True),
             record("sdeint_strat plain (stratHeun, per step)", sc64, "sdeint_strat",
                    project=False, fixman=False,
                    why="the plain SDE, beside heun_plain")]  # fmt: skip
    cmd = "python benchmarks/bench_stochastic.py" + (" --quick" if a.quick else "")
    out = {"command": cmd, "machine": info, "load_average_start": load0,
           "load_average_end": os.getloadavg(),
           "scene": {"theta": THETA, "delta": DELTA, "lam": 1.0, "chi": 0.0,
                     "dt": "1/4 of heun's explicit limit at the mean-field tension"},
           "runs": runs, "summary": summary, "speed": speed, "sdeint": sde}  # fmt: skip
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
