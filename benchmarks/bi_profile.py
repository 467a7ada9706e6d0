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
relative to its momentary size collapses to mode_atol). Usage:

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bi_profile.py [--ref c8828b7]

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

CATEGORIES = {
    "dense LU solve (scipy.linalg.solve / lu_factor)": ("_batched_linalg._solve", "lu_factor"),
    "dense operators S*B*, S*T* and assembly": ("system.py:", "operators", "assemble"),
    "single-layer kernel (numba)": ("_single_layer",),
    "matrix-free products and GMRES": ("apply_free", "rhs_free", "krylov.py", "_ds", "lu_solve"),
    "FFT and curve geometry": ("pocketfft", "geometry.py", "_fft", "fft"),
    "mode extraction (modes_from_curve, saves)": ("modes/geometry.py",),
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
    def mode_ratio(err, xi, rtol, atol, *others):
        n = xi.size // 2
        ek = np.abs(np.fft.fft(err[:n] + 1j * err[n:])) / n
        zk = np.abs(np.fft.fft(xi[:n] + 1j * xi[n:])) / n
        mom = zk.copy()
        for X in (others[0] if others else ()):  # this revision's scale: the stencil's max
            zk = np.maximum(zk, np.abs(np.fft.fft(X[:n] + 1j * X[n:])) / n)
        r = ek / (atol + rtol * zk)
        k = int(np.argmax(r))
        sizes = [np.abs(np.fft.fft(X[:n] + 1j * X[n:]))[k] / n for X in [G["X"], *G["hist"]]]
        G["mode"], G["fell"] = float(r[k]), bool(max(sizes) > 2.0 * mom[k])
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
    a = ap.parse_args()
    out: dict = {"reference_revision": a.ref, "machine_start": machine(), "profiles": []}
    out["blas_threads_lu"] = _blas()
    print(out["blas_threads_lu"], flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        old = _extract(a.ref, Path(tmp))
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
    write("bi_profile", out)


if __name__ == "__main__":
    main()
