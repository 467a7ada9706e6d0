"""Where bicheck's time goes, before and after the speed work (issue 18 item 5; docs/bicheck.md
8.4): cProfile of the quasi-circular single reversal (N = 160, t' = 0 .. 1.5, as bi_reversal.py)
and of the elongated threshold run to t' = 5 (N = 96, as bi_threshold.py), by the bicheck of a
reference revision (default c8828b7) and by this checkout's, each in a fresh subprocess
(OPENBLAS_NUM_THREADS=1), the internal time summed by category (the dense LU solve, the dense
operator products, the single-layer kernel, the matrix-free products and GMRES, FFT and
geometry, mode extraction, the rest). Plus, for the reference code, why its steps were rejected
on the elongated single reversal (N = 96, to t' = 3): which criterion (position or mode
tolerance) and whether the limiting Fourier coefficient had fallen by more than 2x within the
states the error estimate is made of (a coefficient passing through zero, where a tolerance
relative to its momentary size collapses to mode_atol) ("history").

"split": where one run of bi_three.py's quasi-circular scene seeded at the reversal (the cost
ladder's, docs/bicheck.md 10) spends its time, at N = 80, M = 36 (default tolerances and
mode_rtol 1e-3) and N = 256, M = 60 (the converged reference), by the bicheck of --split-ref
(default 90b4ef2, before the per-step overhead work) and by this checkout's, alternating in
fresh subprocesses, --split-repeat samples each: the wall without timers, then with a timer
around each category's functions (exclusive time: a nested call is charged to its own
category), per attempted step; plus the dispatch cost of a numba call (a no-op kernel of the
single layer's argument types). Usage:

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bi_profile.py [--ref c8828b7]
        [--split-ref 90b4ef2] [--parts split history] [--split-repeat 3]

writes benchmarks/results/bi_profile.json. (cProfile's own overhead inflates the many small
calls; the wall times to quote are bi_speed.json's.)"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from bi_speed import _child as _run_child  # noqa: E402
from bi_speed import _extract  # noqa: E402

CATEGORIES = {  # the first category whose key a function's name contains
    "mode extraction (modes_from_curve, saves)": ("modes/geometry.py",),
    "dense LU solve (scipy.linalg.solve / lu_factor)": ("_batched_linalg._solve", "lu_factor"),
    "dense operators S*B*, S*T* and assembly": ("system.py:", "operators", "assemble"),
    "single-layer kernel (numba)": ("_single_layer",),
    "matrix-free products and GMRES": ("apply_free", "rhs_free", "krylov.py", "_ds", "lu_solve"),
    "FFT and curve geometry": ("pocketfft", "geometry.py", "_fft", "fft"),
}

CHILD = r"""
import cProfile, io, json, math, os, pstats, sys, time
sys.path[:0] = [{code!r}, {root!r}, {bench!r}]
import numpy as np
import bicheck, modes
from _bi_common import CASES, reversal_scene
what = {what!r}
c = CASES["elong" if what != "quasi" else "quasi"]()
if what == "quasi":
    sc, N = reversal_scene("quasi"), 160
elif what == "threshold":
    sc = reversal_scene("elong", tp_end=5.0)
    sc, N = sc.replace(flow=modes.ThresholdReversal(chi=c.si.chi, t_first=c.t0)), 96
else:
    sc, N = reversal_scene("elong"), 96
out = {{"what": what, "N": N}}
if what == "rejections":
    import bicheck.solve as S
    G, log = {{}}, []
    real_step = S._Run.step
    def step(self, dt, chi):
        G["X"], G["hist"] = self.X, [h[1] for h in self.hist]
        G["mode"], G["fell"] = None, False
        r = real_step(self, dt, chi)
        log.append((G.get("mode"), G.get("fell"), r[2] / self.s.time_tol if math.isfinite(r[2])
                    else float("nan"), self.ratio))
        return r
    def mode_ratio(err, xi, rtol, atol, *others, sizes=()):
        n = xi.size // 2
        ek = np.abs(np.fft.fft(err[:n] + 1j * err[n:])) / n
        zk = np.abs(np.fft.fft(xi[:n] + 1j * xi[n:])) / n
        mom = zk.copy()
        for X in (others[0] if others else ()):  # this revision's scale: the stencil's max
            zk = np.maximum(zk, np.abs(np.fft.fft(X[:n] + 1j * X[n:])) / n)
        for z in sizes:  # this revision's: the same sizes, computed once per state
            zk = np.maximum(zk, z)
        r = ek / (atol + rtol * zk)
        k = int(np.argmax(r))
        sz = [np.abs(np.fft.fft(X[:n] + 1j * X[n:]))[k] / n for X in [G["X"], *G["hist"]]]
        G["mode"], G["fell"] = float(r[k]), bool(max(sz) > 2.0 * mom[k])
        return float(r[k])
    S._Run.step = step
    S.mode_ratio = mode_ratio
    r = bicheck.simulate(sc, N=N, save_dt=sc.t_end / 1500)
    rej = [e for e in log if e[3] > 1.0]
    out.update({{"attempts": len(log), "n_steps": r.info["n_steps"],
                 "n_rejected": r.info["n_rejected"],
                 "rejected_by_mode_tolerance": sum(1 for e in rej if e[0] is not None
                                                  and e[0] >= e[2]),
                 "rejected_by_position_tolerance": sum(1 for e in rej if e[0] is None
                                                      or e[0] < e[2]),
                 "rejected_where_the_limiting_coefficient_fell_2x_in_the_stencil":
                     sum(1 for e in rej if e[1])}})
else:
    bicheck.simulate(sc.replace(t_end=sc.t_end * 0.01), N=N)  # compile, not profiled
    pr = cProfile.Profile()
    t0 = time.perf_counter()
    pr.enable()
    r = bicheck.simulate(sc, N=N, save_dt=sc.t_end / 1500)
    pr.disable()
    out["wall_profiled_s"] = time.perf_counter() - t0
    st = pstats.Stats(pr)
    rows = []
    for (fn, line, name), (cc, nc, tt, ct, callers) in st.stats.items():
        rows.append((f"{{fn}}:{{line}}({{name}})", tt, nc))
    out["functions"] = sorted(rows, key=lambda x: -x[1])[:40]
    out["total_internal_s"] = sum(x[1] for x in rows)
    out.update({{"n_steps": r.info["n_steps"], "n_rejected": r.info["n_rejected"],
                 "n_solves": r.info["n_solves"], "load_average": os.getloadavg()}})
print("RESULT " + json.dumps(out, default=float))
"""


SPLIT_CHILD = r"""
import json, os, sys, time
sys.path[:0] = [{code!r}, {root!r}, {bench!r}]
import numpy as np
import scipy.linalg as sla
import bicheck
import bicheck.geometry as G, bicheck.krylov as K, bicheck.solve as S, bicheck.stokes as ST
import bicheck.system as Y
import bi_three as B
spec = json.loads({what!r})
N, M, kw = spec["N"], spec["M"], spec["kw"]
sc = B.stage2_scene("quasi")
bicheck.simulate(sc.replace(t_end=sc.t_end * 0.01), N=N, M=M)  # compile, not timed
def run():
    t0 = time.perf_counter()
    r = bicheck.simulate(sc, N=N, M=M, save_dt=sc.t_end / 1000, **kw)
    return r, time.perf_counter() - t0
r, wall = run()  # unwrapped
acc, cnt, stack = {{}}, {{}}, []
def wrap(obj, name, cat):
    f = getattr(obj, name, None)
    if f is None:
        return
    def w(*a, **k):
        t0 = time.perf_counter()
        stack.append(0.0)
        try:
            return f(*a, **k)
        finally:
            el = time.perf_counter() - t0
            child = stack.pop()
            acc[cat] = acc.get(cat, 0.0) + el - child
            cnt[cat] = cnt.get(cat, 0) + 1
            if stack:
                stack[-1] += el
    setattr(obj, name, w)
for obj, name, cat in {targets}:
    wrap(eval(obj), name, cat)
r2, wall_w = run()
i = r.info
attempts = i["n_steps"] + i["n_rejected"]
out = {{"N": N, "M": M, "kw": kw, "wall_s": wall, "wall_instrumented_s": wall_w,
       "n_steps": i["n_steps"], "n_rejected": i["n_rejected"], "n_solves": i["n_solves"],
       "n_saves": int(r.t.size), "gmres_mean_iterations": i.get("gmres_mean_iterations"),
       "preconditioner_refreshes": i.get("preconditioner_refreshes"),
       "same_answers_instrumented": bool(np.array_equal(r.X, r2.X)),
       **B.numbers("quasi", r.t, r.p, r.sigma)}}
acc["step loop, step control, acceptance (the rest: Python)"] = wall_w - sum(acc.values())
out["exclusive_s"] = acc
out["calls"] = cnt
out["per_attempted_step_us"] = {{k: 1e6 * v / attempts for k, v in acc.items()}}
# numba dispatch: a no-op njit function of the single-layer kernel's argument types
from numba import njit
@njit
def nop(x, y, sa, tx, ty, R, o):
    return None
x = np.zeros(N); o = np.zeros((2 * N, 2 * N))
nop(x, x, x, x, x, x, o)
ts = []
for _ in range(7):
    t0 = time.perf_counter()
    for _ in range(2000):
        nop(x, x, x, x, x, x, o)
    ts.append((time.perf_counter() - t0) / 2000)
out["numba_dispatch_us_per_call"] = 1e6 * float(np.median(ts))
nk = cnt.get("S* and D* kernels (numba)", 0)
out["numba_dispatch_s"] = nk * float(np.median(ts))
out["load_average"] = os.getloadavg()
print("RESULT " + json.dumps(out, default=float))
"""

# (object expression in the child, attribute, category): exclusive times (a category's
# nested calls are charged to their own category); attributes a revision lacks are skipped
SPLIT_TARGETS = [
    ("ST", "_single_layer", "S* and D* kernels (numba)"),
    ("ST", "_double_layer", "S* and D* kernels (numba)"),
    ("Y.StepSystem", "operators_free", "lagged geometry X* (Curve, operators_free)"),
    ("K.KrylovSolver", "_refresh", "preconditioner refresh (dense S*B*, S*T*, assembly, LU)"),
    ("Y.StepSystem", "operators", "preconditioner refresh (dense S*B*, S*T*, assembly, LU)"),
    ("Y.StepSystem", "apply_free", "GMRES: matrix-free products (apply_free, rhs_free)"),
    ("Y.StepSystem", "rhs_free", "GMRES: matrix-free products (apply_free, rhs_free)"),
    ("sla", "lu_solve", "GMRES: preconditioner solves (LU triangular solves)"),
    ("K", "_lu_solve", "GMRES: preconditioner solves (LU triangular solves)"),
    ("K", "gmres", "GMRES: Arnoldi, Givens (krylov.gmres itself)"),
    ("S", "coefficients", "error estimate and BDF2 coefficients"),
    ("S", "local_error_vector", "error estimate and BDF2 coefficients"),
    ("S", "mode_ratio", "error estimate and BDF2 coefficients"),
    ("S._Run", "_sizes", "error estimate and BDF2 coefficients"),
    ("S", "restore_area", "area correction (restore_area; no reparametrisation in bicheck)"),
    ("S._Record", "add", "saves (mode extraction modes_from_curve, angle, record)"),
]
SPLIT_RUNS = [(80, 36, {}), (80, 36, {"mode_rtol": 1e-3}), (256, 60, {})]


def _split(N: int, M: int, kw: dict, code: Path) -> dict:
    """Where the time of one run of bi_three.py's quasi-circular stage-2 scene goes: wall
    without and with timers, exclusive time per category, per attempted step."""
    spec = json.dumps({"N": N, "M": M, "kw": kw})
    tmpl = SPLIT_CHILD.replace("{targets}", repr(SPLIT_TARGETS))
    return _run_child(spec, code, tmpl)


def _child(what: str, code: Path) -> dict:
    return _run_child(what, code, CHILD)


def _categorize(res: dict) -> dict[str, float]:
    cats = dict.fromkeys(CATEGORIES, 0.0)
    cats["other"] = 0.0
    for name, tt, _ in res["functions"]:
        for cat, keys in CATEGORIES.items():
            if any(k in name for k in keys):
                cats[cat] += tt
                break
        else:
            cats["other"] += tt
    # the functions beyond the 40 listed
    cats["other"] += res["total_internal_s"] - sum(x[1] for x in res["functions"])
    return {k: round(v, 3) for k, v in cats.items()}


BLAS_CHILD = r"""
import json, os, sys, time
sys.path.insert(0, {root!r})
import numpy as np, scipy.linalg as sla
from bicheck._blas import _openblas, blas_threads
out = {{"threads_default": [g() for g, _ in _openblas()], "load_average": os.getloadavg()}}
rng = np.random.default_rng(0)
for n in (288, 480, 768):
    A = rng.standard_normal((n, n)) + n * np.eye(n)
    row = {{}}
    for label in ("default", "one"):
        ts = []
        for _ in range(15):
            if label == "one":
                with blas_threads(1):
                    t = time.perf_counter(); sla.lu_factor(A); ts.append(time.perf_counter() - t)
            else:
                t = time.perf_counter(); sla.lu_factor(A); ts.append(time.perf_counter() - t)
        row[label + "_median_ms"] = 1e3 * float(np.median(ts))
    out[str(n)] = row
print("RESULT " + json.dumps(out))
"""


def _blas() -> dict:
    """LU of an n x n matrix (the step system's 3N) with OpenBLAS's default threads and with
    one (bicheck._blas.blas_threads), alternating in one process, OPENBLAS_NUM_THREADS unset."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    p = subprocess.run([sys.executable, "-c", BLAS_CHILD.format(root=str(ROOT))],
                       capture_output=True, text=True, env=env, check=True)  # fmt: skip
    return json.loads([ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")][0][7:])


def main() -> None:
    from _bi_common import machine, write

    ap = argparse.ArgumentParser()
    ap.add_argument("--ref", default="c8828b7")
    ap.add_argument("--split-ref", default="90b4ef2", help="the revision the split profile "
                    "compares with (before the per-step overhead work)")  # fmt: skip
    ap.add_argument("--parts", nargs="+", default=["split", "history"],
                    choices=["split", "history"])  # fmt: skip
    ap.add_argument("--split-repeat", type=int, default=3, help="samples of each split run "
                    "and code (alternating; quote the fastest: the least disturbed)")  # fmt: skip
    ap.add_argument("--name", default="bi_profile")
    a = ap.parse_args()
    out: dict = {"reference_revision": a.ref, "split_reference_revision": a.split_ref,
                 "machine_start": machine(), "profiles": [], "split": []}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        if "split" in a.parts:
            base = _extract(a.split_ref, Path(tmp) / "split_ref")
            for k, (N, M, kw) in enumerate(SPLIT_RUNS):
                order = [("before", base), ("after", ROOT)]
                for rep in range(a.split_repeat):  # alternating, the order flipped each time
                    for tag, code in order if (k + rep) % 2 == 0 else order[::-1]:
                        res = _split(N, M, kw, code)
                        res["code"], res["repeat"] = tag, rep + 1
                        by = {c: round(v, 3) for c, v in res["exclusive_s"].items()}
                        print("split", N, M, kw, tag, round(res["wall_s"], 3), by, flush=True)
                        out["split"].append(res)
        if "history" in a.parts:
            out["blas_threads_lu"] = _blas()
            print(out["blas_threads_lu"], flush=True)
            old = _extract(a.ref, Path(tmp) / "ref")
            out["rejections_reference"] = _child("rejections", old)
            out["rejections_this"] = _child("rejections", ROOT)
            print(out["rejections_reference"], out["rejections_this"], flush=True)
            for what in ("quasi", "threshold"):
                for tag, code in (("before", old), ("after", ROOT)):
                    res = _child(what, code)
                    res["by_category_s"] = _categorize(res)
                    res["code"] = tag
                    print(what, tag, res["wall_profiled_s"], res["by_category_s"], flush=True)
                    out["profiles"].append(res)
    out["machine_end"] = machine()
    write(a.name, out)


if __name__ == "__main__":
    main()
