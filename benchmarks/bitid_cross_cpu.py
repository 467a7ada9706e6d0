"""Which cases of the bit-identity matrix are bit patterns of every CPU, and by how much the
BLAS/LAPACK-backed ones differ between CPUs (issue 21; the tolerances of tests/test_bitid_modes.py).

    python benchmarks/bitid_cross_cpu.py [--out benchmarks/results/bitid_cross_cpu.json]

Runs the small matrix (benchmarks/bitid_modes.py --small: 200 cases) in one subprocess per
variant and compares each case with the stored arrays of tests/data/bitid_modes_small.npz
(written on another machine by the code before the refactor):

- OPENBLAS_CORETYPE = Haswell, Zen, SkylakeX, Sandybridge, Prescott: the kernels OpenBLAS
  (DYNAMIC_ARCH) would pick on other CPUs (SkylakeX only where the CPU has AVX-512),
- NPY_DISABLE_CPU_FEATURES: numpy's own SIMD loops cut to its baseline (an older CPU),
- NUMBA_CPU_NAME=generic (own cache folder): numba compiles for a generic x86-64 CPU.

Per case: bit-identical or not, and the largest difference of each field relative to its
largest value. For bdf/radau also the global error of the stored run and of this variant's run
against a Radau solution at rtol = 1e-13, atol = 1e-16 (what the tolerance rtol = 1e-6 buys).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "tests" / "data" / "bitid_modes_small.npz"
OUT = ROOT / "benchmarks" / "results" / "bitid_cross_cpu.json"


def _has_avx512() -> bool:
    try:
        return "avx512f" in Path("/proc/cpuinfo").read_text()
    except OSError:
        return False


def variants() -> dict[str, dict[str, str]]:
    v = {f"OPENBLAS_CORETYPE={c}": {"OPENBLAS_CORETYPE": c}
         for c in ("Haswell", "Zen", "SkylakeX", "Sandybridge", "Prescott")}  # fmt: skip
    if not _has_avx512():
        del v["OPENBLAS_CORETYPE=SkylakeX"]
    v["numpy baseline SIMD"] = {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL"}
    v["NUMBA_CPU_NAME=generic"] = {"NUMBA_CPU_NAME": "generic"}
    return v


def worker(out: str) -> None:
    """Run the matrix here and write per-case comparisons with the stored arrays to out."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import bitid_modes as B

    import modes

    ref = dict(np.load(REF, allow_pickle=False))
    rows = {}
    for c in B.cases(True):
        k = B.key(*c)
        res = B.run_case(True, *c)
        new = B.pack(B.case_arrays(res))
        rs = ref[f"{k}|sizes"]
        same = np.array_equal(new["sizes"], rs) and np.array_equal(
            new["all"].view(np.int64), ref[f"{k}|all"].view(np.int64))  # fmt: skip
        row: dict = {"identical": bool(same)}
        if not same and np.array_equal(new["sizes"], rs):
            off, diffs = 0, {}
            for f, n in zip(B.FIELDS, rs[1:], strict=True):
                if n < 0:
                    continue
                a, b = ref[f"{k}|all"][off : off + n], new["all"][off : off + n]
                off += int(n)
                if not np.array_equal(a.view(np.int64), b.view(np.int64)):
                    s = float(np.max(np.abs(a)))
                    diffs[f] = float(np.max(np.abs(a - b))) / (s if s > 0 else 1.0)
            row["max_rel_diff"] = diffs
        elif not same:
            row["sizes_differ"] = True
        if c[2] in ("bdf", "radau"):
            sc = B.scenes(True)[c[0]].replace(flow=B.flows()[c[1]])
            acc = modes.simulate(sc, "radau", 2.5e-4, save_every=40, progress=False,
                                 drift_tol=None, rtol=1e-13, atol=1e-16)  # fmt: skip
            pa = acc.p
            pr = ref[f"{k}|all"][int(rs[1]) : int(rs[1]) + int(rs[2])].reshape(pa.shape + (2,))
            pr = pr[..., 0] + 1j * pr[..., 1]
            s = float(np.max(np.abs(pa)))
            row["global_error_p_stored"] = float(np.max(np.abs(pr - pa))) / s
            row["global_error_p_here"] = float(np.max(np.abs(res.p - pa))) / s
        rows[k] = row
    Path(out).write_text(json.dumps(rows))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        worker(a.worker)
        return
    load = [os.getloadavg()[0]]
    result: dict = {"command": "python benchmarks/bitid_cross_cpu.py", "variants": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name, extra in variants().items():
            env = {**os.environ, **extra, "PYTHONPATH": str(ROOT)}
            if "NUMBA_CPU_NAME" in extra:
                env["NUMBA_CACHE_DIR"] = str(Path(tmp) / "numba_generic")
            f = Path(tmp) / "rows.json"
            subprocess.run([sys.executable, __file__, "--worker", str(f)], env=env, check=True)
            rows = json.loads(f.read_text())
            load.append(os.getloadavg()[0])
            differ = {k: v for k, v in rows.items() if not v["identical"]}
            by_method: dict = {}
            for k, v in rows.items():
                m = k.split("|")[2]
                d = by_method.setdefault(m, {"cases": 0, "identical": 0, "max_rel_diff": 0.0})
                d["cases"] += 1
                d["identical"] += v["identical"]
                if "max_rel_diff" in v:
                    d["max_rel_diff"] = max(d["max_rel_diff"], *v["max_rel_diff"].values())
                for g in ("global_error_p_stored", "global_error_p_here"):
                    if g in v:
                        d[g] = max(d.get(g, 0.0), v[g])
            result["variants"][name] = {"env": extra, "not_identical": differ,
                                        "by_method": by_method}  # fmt: skip
            print(name, {m: (d["identical"], d["cases"]) for m, d in by_method.items()})
    result["machine"] = {"cpu": platform.processor() or platform.machine(),
                         "avx512": _has_avx512(), "python": platform.python_version(),
                         "numpy": np.__version__, "loadavg_1min": load}  # fmt: skip
    Path(a.out).write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
