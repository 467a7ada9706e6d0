"""The flagship linear-vs-nonlinear comparison at grids that resolve the wrinkles (issue 9 4;
docs/studies.md 1b, docs/ibcheck.md 11): the thesis's single reversal (Figs 3.3-3.5; S = 4 1/s,
reversed at t' = 1) for the quasi-circular (0.8) and the elongated (0.4) vesicle, run by the IB
at n = 256 and n = 512 (N = 2n, box 6), deterministic (scheme ros2) and stochastic (scheme trap,
K realizations), t' = 0 .. 1.5 (quasi-circular) and 0 .. 3 (elongated). Reports t'*, m* at
t'*, min sigma per run, the grid convergence (n = 256 vs 512), the linear model's numbers
(benchmarks/results/studies/reversal.csv) and the thesis's IB numbers. Usage:

    python benchmarks/ib_flagship.py run  [--cases quasi elong] [--n 256 512] [--realizations 4]
                                          [--jobs 2] [--tp-end T]   # default 1.5 / 3.0
    python benchmarks/ib_flagship.py plan        # dt, steps of each run, nothing run
    python benchmarks/ib_flagship.py halving [--n 256]  # deterministic runs at dt / 2
    python benchmarks/ib_flagship.py report      # aggregate the finished runs

`run` writes one file per run under benchmarks/results/ib_flagship/ (<case>_n<n>_<kind><k>
.json with the run's numbers, wall time and machine, and .csv with its |p_2|, |p_m*|, sigma,
m*(t')), skipping runs already there (so a killed run resumes); `report` writes
benchmarks/results/ib_flagship.json and ib_flagship.png."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from ibcheck.setup import LEGACY  # the settings of its committed results

sys.path.insert(0, str(Path(__file__).parent))
from _studies_common import THESIS, Series, _plt, elong, quasi, star  # noqa: E402

import ibcheck  # noqa: E402
import modes  # noqa: E402
from modes import diagnostics as D  # noqa: E402
from modes.bench import machine_info  # noqa: E402

RES = Path(__file__).parent / "results"
RUNS = RES / "ib_flagship"
OUT_NAME = "ib_flagship"
BOX = 6.0
M_CASE = {"quasi": 64, "elong": 48}  # recorded modes (m* ~ 20-26 and ~ 10; N/4 >= 64)
# the step: ibcheck.solve.default_dt (the fastest linear rate of the modes m <= DT_M at the
# springs' tension scale, docs/ibcheck.md 3b) with DT_M = 32: the recorded m <= 64 would
# include the strongly damped m > 40 of the steady flow, whose rates do not need resolving
# (they decay to the noise floor either way); the dt-halving check `halving` measures what
# the step costs in t'*, m*
DT_M = {"quasi": 32, "elong": 32}
SCHEME = {"det": "ros2", "sto": "trap"}
# the settings of the committed results (before issue 20); `--new` runs with the defaults
SETTINGS_EXTRA: dict = dict(LEGACY)
SCHEME_EXTRA: dict = {}
CASES = {"quasi": quasi, "elong": elong}
# run length in t' = S t: the quasi-circular t'* is ~1.16 (linear model), the elongated one
# 2.4-2.6 in the linear model and 1.53-1.73 in the thesis's IB, so it runs to t' = 3
TP_END = {"quasi": 1.5, "elong": 3.0}


def _scene(case_name: str, noise: bool, tp_end: float | None) -> modes.Scene:
    case = CASES[case_name]()
    tp_end = TP_END[case_name] if tp_end is None else tp_end
    flow = modes.Reversal(chi=case.si.chi, t0=case.t0)
    return case.scene(flow, M_CASE[case_name], case.that(tp_end), noise)


def _settings(n: int, kind: str, k: int, save_every: int = 10) -> ibcheck.IBSettings:
    # accuracy_bound inf: the step is set by the modes m <= DT_M (above), not by the
    # recorded m <= 64 that the scheme's default bound would use
    return ibcheck.IBSettings(n=n, N=2 * n, box=BOX, scheme=SCHEME[kind], seed=1000 + k,
                              save_every=save_every, **SETTINGS_EXTRA,
                              scheme_options={"accuracy_bound": math.inf,
                                              **SCHEME_EXTRA})  # fmt: skip


def _name(case: str, n: int, kind: str, k: int) -> str:
    return f"{case}_n{n}_{kind}{k}"


def _plan_one(case: str, n: int, kind: str, tp_end: float | None) -> dict:
    from ibcheck.solve import default_dt

    sc = _scene(case, kind == "sto", tp_end)
    st = _settings(n, kind, 0)
    r = ibcheck.simulate(sc.replace(t_end=1e-9), st, dt=1e-9)
    dt = default_dt(sc.replace(M=DT_M[case]), st, r.info["dt_stable"], r.info["tension_scale"])
    return {"case": case, "n": n, "kind": kind, "dt": dt, "dt_stable_explicit":
            r.info["dt_stable"], "factor": dt / r.info["dt_stable"],
            "nsteps": int(math.ceil(sc.t_end / dt))}  # fmt: skip


def run_one(
    case_name: str, n: int, kind: str, k: int, tp_end: float | None, dt_scale: float = 1.0
) -> dict:
    """One IB run; writes its JSON and CSV under RUNS and returns the row."""
    case = CASES[case_name]()
    sc = _scene(case_name, kind == "sto", tp_end)
    # about 600 saved states over the run
    plan = _plan_one(case_name, n, kind, tp_end)
    se = max(1, int(plan["nsteps"] / dt_scale) // 600)
    st = _settings(n, kind, k, save_every=se)
    t1 = time.perf_counter()
    r = ibcheck.simulate(sc, st, dt=plan["dt"] * dt_scale)
    wall = time.perf_counter() - t1
    s = Series(r.t, r.modes, r.tension, r.tension, r.chi, np.array([case.t0]), wall)
    st_ = star(case, s, case.t0) if r.t[-1] >= case.t0 else {}
    row = {"case": case_name, "n": n, "N": 2 * n, "box": BOX, "kind": kind, "realization": k,
           "seed": st.seed, "scheme": st.scheme, "M": r.modes.shape[1] + 1, "dt": r.info["dt"],
           "dt_stable_explicit": r.info["dt_stable"],
           "dt_factor": r.info["dt"] / r.info["dt_stable"], "steps": r.info["steps_done"],
           "symbol_refreshes": r.info.get("symbol_refreshes", 0),
           "area_correction": st.area_correction,
           "status": r.status, "message": r.message, "wall_s": wall,
           "local_error_max": r.info.get("local_error_max"),
           "mean_stage_iterations": r.info.get("mean_stage_iterations"), **st_,
           "machine": machine_info(), "load_avg_1min": os.getloadavg()[0]}  # fmt: skip
    row["dt_scale"] = dt_scale
    RUNS.mkdir(parents=True, exist_ok=True)
    name = _name(case_name, n, kind, k) + ("" if dt_scale == 1.0 else f"_dt{dt_scale:g}")
    mk = int(round(st_.get("m_star", 2)))
    mk = min(max(mk, 2), r.modes.shape[1] + 1)
    pd.DataFrame(
        {
            "t_prime": case.tprime(r.t),
            "p2": np.abs(r.modes[:, 0]),
            "m_round": mk,
            "p_mstar": np.abs(r.modes[:, mk - 2]),
            "sigma": r.tension,
            "m_star": D.dominant_mode(r.modes),
        }
    ).to_csv(RUNS / f"{name}.csv", index=False)
    (RUNS / f"{name}.json").write_text(json.dumps(row, indent=1))
    print(json.dumps({q: row[q] for q in ("case", "n", "kind", "realization", "status",
                                          "wall_s")}
                     | {q: row.get(q) for q in ("t_star_prime", "m_star", "min_sigma")}),
          flush=True)  # fmt: skip
    return row


def _todo(cases: list[str], ns: list[int], K: int) -> list[tuple[str, int, str, int]]:
    jobs = []
    for n in ns:
        for case in cases:
            jobs.append((case, n, "det", 0))
            jobs += [(case, n, "sto", k) for k in range(K)]
    return [j for j in jobs if not (RUNS / f"{_name(*j)}.json").exists()]


def _linear() -> pd.DataFrame:
    p = RES / "studies" / "reversal.csv"
    return pd.read_csv(p) if p.exists() else pd.DataFrame()


def report() -> dict:
    rows = [json.loads(p.read_text()) for p in sorted(RUNS.glob("*.json"))]
    allrows = pd.DataFrame(rows)
    df = allrows[allrows.dt_scale == 1.0]
    half = allrows[allrows.dt_scale != 1.0]
    out: dict = {"box": BOX, "runs": len(rows), "groups": {}, "convergence": {},
                 "linear_model": {}, "thesis_ib": THESIS["reversal"]}  # fmt: skip
    q = ["t_star_prime", "m_star", "min_sigma", "wall_s"]
    for (case, n, kind), g in df.groupby(["case", "n", "kind"]):
        out["groups"][f"{case}/n{n}/{kind}"] = {
            "realizations": len(g),
            "status": sorted(set(int(x) for x in g.status)),
            **{f"{c}_mean": float(g[c].mean()) for c in q if c in g},
            **{f"{c}_std": float(g[c].std(ddof=1)) if len(g) > 1 else 0.0 for c in q if c in g},
            "dt": float(g.dt.iloc[0]),
            "dt_factor": float(g.dt_factor.iloc[0]),
            "steps": int(g.steps.iloc[0]),
        }
    for case in CASES:
        for kind in ("det", "sto"):
            # (256, 512) under the plain key; finer pairs named by their grids
            for lo, hi in ((256, 512), (512, 1024)):
                a, b = (out["groups"].get(f"{case}/n{n}/{kind}") for n in (lo, hi))
                key = f"{case}/{kind}" if lo == 256 else f"{case}/{kind}/n{lo}_vs_n{hi}"
                if a and b:
                    out["convergence"][key] = {
                        f"{c}_rel_diff": abs(a[f"{c}_mean"] - b[f"{c}_mean"]) / abs(b[f"{c}_mean"])
                        for c in ("t_star_prime", "m_star", "min_sigma")
                    }
    out["halving"] = {}
    for _, h in half.iterrows():
        b = df[(df.case == h.case) & (df.n == h.n) & (df.kind == h.kind)
               & (df.realization == h.realization)]  # fmt: skip
        if len(b):
            b = b.iloc[0]
            out["halving"][f"{h.case}/n{h.n}/{h.kind}{h.realization}"] = {
                "dt": float(b["dt"]), "dt_half": float(h["dt"]),
                **{f"{c}_rel_change": float(abs(h[c] - b[c]) / abs(b[c]))
                   for c in ("t_star_prime", "m_star", "min_sigma")},
            }  # fmt: skip
    lin = _linear()
    if not lin.empty:
        for (case, kind), g in lin[lin.kind.isin(["det", "sto"])].groupby(["case", "kind"]):
            out["linear_model"][f"{case}/{kind}"] = {
                f"{c}_mean": float(g[c].mean()) for c in ("t_star_prime", "m_star", "min_sigma")
            } | {"realizations": len(g)}
    out["machine"] = machine_info()
    # the table quoted in docs/studies.md 1b (printed, from the numbers above)
    print("| vesicle | run | n (N = 2n) | scheme, dt / explicit | t'* | m* at t'* | min sigma |"
          " wall per run (s) |\n|---|---|---|---|---|---|---|---|")  # fmt: skip
    for key, g in out["groups"].items():
        case, n, kind = key.split("/")
        k = g["realizations"]
        run = "IB det" if kind == "det" else f"IB sto ({k})"

        def f(c: str, d: int, g: dict = g) -> str:
            m, sd = g[f"{c}_mean"], g[f"{c}_std"]
            return f"{m:.{d}f}" if g["realizations"] == 1 else f"{m:.{d}f} +- {sd:.{d}f}"

        print(f"| {case} | {run} | {n[1:]} | {SCHEME[kind]}, {g['dt_factor']:.1f} | "
              f"{f('t_star_prime', 3)} | {f('m_star', 1)} | {f('min_sigma', 0)} | "
              f"{g['wall_s_mean']:.0f} |")  # fmt: skip
    (RES / f"{OUT_NAME}.json").write_text(json.dumps(out, indent=1))
    _plot(df)
    print(json.dumps({k: out[k] for k in ("groups", "convergence", "halving", "linear_model")},
                     indent=1))  # fmt: skip
    return out


def _plot(df: pd.DataFrame) -> None:
    plt = _plt()
    fig, ax = plt.subplots(2, 3, figsize=(15, 7.5))
    col = {256: "C0", 512: "C3", 1024: "C4"}
    for row, case in enumerate(CASES):
        for p in sorted(RUNS.glob(f"{case}_n*.csv")):
            if "_dt" in p.stem:
                continue
            n = int(p.stem.split("_n")[1].split("_")[0])
            kind = p.stem.rsplit("_", 1)[1]
            s = pd.read_csv(p)
            ls = "-" if kind.startswith("det") else ":"
            lw = 1.5 if kind.startswith("det") else 0.8
            lab = f"n={n} {kind[:3]}" if kind in ("det0", "sto0") else None
            ax[row, 0].semilogy(s.t_prime, s.p2, ls, color=col.get(n, "k"), lw=lw, label=lab)
            ax[row, 1].plot(s.t_prime, s.sigma, ls, color=col.get(n, "k"), lw=lw, label=lab)
            ax[row, 2].plot(s.t_prime, s.m_star, ls, color=col.get(n, "k"), lw=lw, label=lab)
        lin = _linear()
        if not lin.empty:
            for kind, mk in (("det", "s"), ("sto", "^")):
                g = lin[(lin.case == case) & (lin.kind == kind)]
                ax[row, 2].plot(g.t_star_prime, g.m_star, mk, color="k", ms=5,
                                label=f"linear model {kind} (t'*, m*)")  # fmt: skip
        d = df[df.case == case]
        for (n, kind), g in d.groupby(["n", "kind"]):
            ax[row, 2].plot(g.t_star_prime, g.m_star, "x" if kind == "det" else "+",
                            color=col.get(n, "k"), ms=9)  # fmt: skip
        th = THESIS["reversal"][case]
        if "det" in th:
            for kind in ("det", "sto"):
                ax[row, 2].plot(th[kind]["t_star_prime"], th[kind]["m_star"], "*", ms=12,
                                color="C2", label=f"thesis IB {kind}")  # fmt: skip
        title = "quasi-circular (0.8)" if case == "quasi" else "elongated (0.4)"
        ax[row, 0].set_title(f"{title}: IB |p_2|")
        ax[row, 1].set_title("IB tension sigma (kappa/R^2)")
        ax[row, 1].set_yscale("symlog", linthresh=10)
        ax[row, 2].set_title("m*(t'); markers: t'*, m* at t'*")
        for a in ax[row]:
            a.set_xlabel("t' = S t")
            a.axvline(1.0, color="k", lw=0.5)
            a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(RES / f"{OUT_NAME}.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=("run", "plan", "report", "halving"))
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--n", type=int, nargs="+", default=[256, 512])
    ap.add_argument("--realizations", type=int, default=4)
    ap.add_argument("--kinds", nargs="+", default=["det", "sto"], choices=["det", "sto"])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--tp-end", type=float, default=None, help="t' end (default TP_END)")
    ap.add_argument("--new", action="store_true", help="the changes of issue 20: default "
                    "settings (area projection of the noisy runs) and refresh_tol='auto' (the "
                    "deterministic runs' mobility symbol refreshed); runs in "
                    "results/ib_flagship_issue20/, report ib_flagship_issue20.json; "
                    "--jobs 1")  # fmt: skip
    a = ap.parse_args(argv)
    if a.new:
        global RUNS, OUT_NAME, SETTINGS_EXTRA, SCHEME_EXTRA
        RUNS, OUT_NAME, SETTINGS_EXTRA = RES / "ib_flagship_issue20", "ib_flagship_issue20", {}
        SCHEME_EXTRA = {"refresh_tol": "auto"}  # the symbol refresh (det 0.02, off with noise)
        RUNS.mkdir(parents=True, exist_ok=True)
        a.jobs = 1
    if a.what == "plan":
        for n in a.n:
            for case in a.cases:
                for kind in a.kinds:
                    print(json.dumps(_plan_one(case, n, kind, a.tp_end)), flush=True)
        return
    if a.what == "report":
        report()
        return
    if a.what == "halving":  # the deterministic runs at dt / 2
        todo = [(case, n) for n in a.n for case in a.cases
                if not (RUNS / f"{_name(case, n, 'det', 0)}_dt0.5.json").exists()]  # fmt: skip
        with ProcessPoolExecutor(max(1, a.jobs)) as ex:
            for f in [ex.submit(run_one, c, n, "det", 0, a.tp_end, 0.5) for c, n in todo]:
                f.result()
        report()
        return
    jobs = [j for j in _todo(a.cases, a.n, a.realizations) if j[2] in a.kinds]
    print(f"{len(jobs)} runs to do", flush=True)
    if a.jobs <= 1:
        for j in jobs:
            run_one(*j, a.tp_end)
    else:
        with ProcessPoolExecutor(a.jobs) as ex:
            for f in [ex.submit(run_one, *j, a.tp_end) for j in jobs]:
                f.result()
    report()


if __name__ == "__main__":
    main()
