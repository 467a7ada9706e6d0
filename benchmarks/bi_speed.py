"""bicheck's cost before and after the speed work of issue 18 item 5 (docs/bicheck.md 8.4): the
same runs by the bicheck of a reference git revision (default c8828b7, the merge of the first
bicheck: a dense LU per step, the plain step control) and by this checkout's, alternating in
fresh subprocesses so both see the same load, with the load average recorded around every run,
and the answers (t'*, m*, min sigma; reversals) of both, to show they move by less than the
solver's own tolerance spread. Runs (at the default settings; OPENBLAS_NUM_THREADS=1):

  quasi      the thesis's quasi-circular single reversal as in bi_reversal.py (seeded 1e-6 in
             modes 2..70 at t = 0), N = 160, to t' = 1.5
  quasi_s2   the quasi-circular vesicle seeded at the reversal (bi_three.py's scene: the
             common state at t' = 1-, seed in modes 3..40), N = 160, t' = 1 .. 1.5; plus the
             steady phase before it (bi_three.state's run), N = 160
  elong      the elongated (0.4) single reversal as in bi_reversal.py, N = 96, to t' = 3
  threshold  the elongated threshold-reversal run of bi_threshold.py, N = 96, to t' = 30

Usage:

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bi_speed.py [--runs quasi ...]
        [--ref c8828b7] [--repeat 1] [--name bi_speed]

writes benchmarks/results/bi_speed.json (or NAME.json)."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RUNS = ("quasi", "quasi_s2", "elong", "threshold")

CHILD = r"""
import json, os, sys, time
sys.path[:0] = [{code!r}, {root!r}, {bench!r}]
import numpy as np
import bicheck, modes
from _bi_common import CASES, reversal_numbers, reversal_scene, tprime
what = {what!r}
assert os.path.dirname(bicheck.__file__).startswith({code!r}), bicheck.__file__
load0 = os.getloadavg()
out = {{"what": what, "bicheck": os.path.dirname(bicheck.__file__)}}
t0 = time.perf_counter()
if what in ("quasi", "elong"):
    N = 160 if what == "quasi" else 96
    sc = reversal_scene(what)
    r = bicheck.simulate(sc, N=N, save_dt=sc.t_end / 1500)
    out.update(reversal_numbers(what, r.t, r.p, r.sigma, sc.flow.t0))
elif what == "threshold":
    c = CASES["elong"]()
    sc = reversal_scene("elong", tp_end=30.0)
    sc = sc.replace(flow=modes.ThresholdReversal(chi=c.si.chi, t_first=c.t0))
    N = 96
    r = bicheck.simulate(sc, N=N, save_dt=sc.t_end / 3000)
    out["reversal_tp"] = np.asarray(tprime("elong", r.reversal_times)).tolist()
    out["n_reversals"] = len(r.reversal_times)
else:  # quasi_s2: the steady phase, then the seeded reversed phase (bi_three.py)
    import bi_three as B
    N = 160
    c = CASES["quasi"]()
    sc0 = B._full_scene("quasi").replace(t_end=c.t0)
    r0 = bicheck.simulate(sc0, N=N)
    out["steady_wall_s"] = time.perf_counter() - t0
    out["steady_n_steps"] = r0.info["n_steps"]
    sc = B.stage2_scene("quasi")
    r = bicheck.simulate(sc, N=N, M=B.BI_M["quasi"], save_dt=sc.t_end / 1000)
    nb = B.numbers("quasi", r.t, r.p, r.sigma)
    out.update({{"tp_star": nb["tp_star"], "m_star": nb["m_star"], "sigma_min": nb["sigma_min"]}})
out["wall_s"] = time.perf_counter() - t0
i = r.info
out.update({{"N": N, "status": r.status.name, "n_steps": i["n_steps"],
             "n_rejected": i["n_rejected"], "n_solves": i["n_solves"],
             "area_drift": i["area_drift"], "length_drift": i["length_drift"],
             "linear_solver": i.get("linear_solver", "lu"),
             "gmres_mean_iterations": i.get("gmres_mean_iterations"),
             "preconditioner_refreshes": i.get("preconditioner_refreshes"),
             "load_average_before": load0, "load_average_after": os.getloadavg()}})
print("RESULT " + json.dumps(out, default=float))
"""


def _extract(rev: str, into: Path) -> Path:
    """The bicheck package of git revision `rev` under `into`."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "bicheck"], check=True,
                          capture_output=True).stdout  # fmt: skip
    with tarfile.open(fileobj=BytesIO(data)) as tf:
        tf.extractall(into, filter="data")
    return into


def _child(what: str, code: Path, template: str = CHILD) -> dict:
    """Run `template` (formatted with code, root, bench, what) in a fresh Python with `code`
    first on the path, one BLAS thread and a numba cache of its own; its RESULT line parsed
    (bi_profile.py uses it with its own template)."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    # numba caches of the reference code in its own directory
    env["NUMBA_CACHE_DIR"] = str(code / ".numba_cache")
    src = template.format(bench=str(HERE), code=str(code), root=str(ROOT), what=what)
    p = subprocess.run([sys.executable, "-c", src], capture_output=True, text=True, env=env,
                       cwd=str(code), check=False)  # fmt: skip
    line = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
    if p.returncode or not line:
        raise RuntimeError(f"{what} in {code}: {p.stderr[-3000:]}")
    return json.loads(line[0][7:])


def main() -> None:
    sys.path.insert(0, str(HERE))
    from _bi_common import machine, write

    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", nargs="+", default=list(RUNS), choices=RUNS)
    ap.add_argument("--ref", default="c8828b7")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--name", default="bi_speed", help="result file name (benchmarks/results/)")
    a = ap.parse_args()
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "bicheck"],
                           capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    out = {"reference_revision": a.ref, "this_revision": head, "bicheck_uncommitted": bool(dirty),
           "machine_start": machine(), "runs": []}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        old = _extract(a.ref, Path(tmp))
        for what in a.runs:
            # compile both codes' numba kernels once (not timed)
            for code in (old, ROOT):
                subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, "
                                f"{str(code)!r}); import bicheck.stokes"],
                               env=dict(os.environ, NUMBA_CACHE_DIR=str(code / ".numba_cache"))
                               if code is old else None, check=True, cwd=str(code))  # fmt: skip
            for k in range(a.repeat):
                order = (("before", old), ("after", ROOT)) if k % 2 == 0 else (
                    ("after", ROOT), ("before", old))  # fmt: skip
                pair = {}
                for tag, code in order:
                    t = time.perf_counter()
                    pair[tag] = _child(what, code)
                    print(what, tag, f"{time.perf_counter() - t:.1f} s",
                          {q: pair[tag].get(q) for q in ("wall_s", "n_steps", "n_rejected",
                                                          "tp_star", "m_star", "sigma_min",
                                                          "n_reversals")}, flush=True)  # fmt: skip
                pair["speedup"] = pair["before"]["wall_s"] / pair["after"]["wall_s"]
                out["runs"].append({"what": what, "repeat": k, **pair})
    out["machine_end"] = machine()
    write(a.name, out)


if __name__ == "__main__":
    main()
