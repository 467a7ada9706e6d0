"""The one-kernel refactor (permeation as a term of modes/_kernels.py, issue 12) matches the
code before it on a fixed matrix of scenes x schemes x flows: bit for bit on every path that
is deterministic across CPUs, to a stated tolerance on the paths that go through BLAS/LAPACK.

tests/data/bitid_modes_small.npz was written by the code before the refactor (main at
57c0624) with `PYTHONPATH=<that tree> python benchmarks/bitid_modes.py --small --out
tests/data/bitid_modes_small.npz`: 200 runs (M = 6, 120 steps, saves every 40 steps) over
3 impermeable scenes (constrained, fixed tension, noise) and 2 permeable ones, the flows
steady, reversal, threshold, square, sine and custom, every scheme the old code ran on them
(and project=True for rk2, heun, em).

Which paths are bit patterns of every machine (issue 21): the numba kernels (euler, rk2, rk4,
etd2, em, heun, expou, permeable or not) call no BLAS, and numba compiles them without
fast-math, so their arithmetic is the same IEEE operations in the same order on any x86-64 CPU.
Measured (benchmarks/bitid_cross_cpu.py, results/bitid_cross_cpu.json): the numba cases are
bit-identical to the stored arrays under OPENBLAS_CORETYPE = Haswell, Zen, SkylakeX,
Sandybridge and Prescott, with numpy's SIMD dispatch cut to its baseline
(NPY_DISABLE_CPU_FEATURES) and with numba compiling for a generic CPU (NUMBA_CPU_NAME=generic).
The scipy references bdf/radau (LU factorizations and triangular solves in LAPACK, numpy dot
products in the right-hand side) and the sdeint peers (numpy dot products: BLAS) are not: OpenBLAS
is built with DYNAMIC_ARCH and picks its kernels by CPU, so their last bits differ between CPUs.
Those are compared to a tolerance (LAPACK_RTOL, PEER_RTOL below, each justified there); their
status, sizes and time grid must still be exact.

Permeable: bit-identical too, except the deterministic threshold runs, where the one kernel now
locates the reversal inside the step (as the impermeable kernel always did) instead of at the
step's end; for those the saved times and the status must still agree (docs/numerics.md 6).

The stored arrays predate the Fixman default (issue 10): `benchmarks/bitid_modes.py` runs
every case with fixman=False, so the noisy heun and sdeint_strat cases here also show that
fixman=False is exactly the scheme before the default changed.

CI runs this file under two OpenBLAS core types (.ci/run). Before issue 21 this test compared
every case as bit patterns and failed under OPENBLAS_CORETYPE=SkylakeX (the kernels OpenBLAS picks
on an AVX-512 machine) with differ = the 8 bdf/radau cases and noise|steady|sdeint_strat,
noise|reversal|sdeint_strat.

Since issue 22 the projection of every kernel scheme but expou (project=True: the rk2, heun
and em cases marked "proj") is computed from the moments of the state (modes/_kernels.py
`_solve_projection`, docs/stochastic.md 7) instead of by a Newton solve with an exp per mode
and iteration: the same projection to round-off, not the same bits. Those cases must keep
their status and array sizes and agree field by field to 1e-12 of the field's largest
magnitude (measured on the full matrix: at most 9.0e-15,
benchmarks/results/bitid_issue22_modes.json); every other case stays bit-identical.
"""

from __future__ import annotations

import importlib.util
from functools import cache
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "tests" / "data" / "bitid_modes_small.npz"

#: BLAS/LAPACK-backed methods: compared to a tolerance, not as bit patterns
LAPACK = ("bdf", "radau")
PEERS = ("sdeint_ito", "sdeint_strat")

#: bdf/radau run with rtol = 1e-6, atol = 1e-10 (benchmarks/bitid_modes.py). solve_ivp keeps
#: each step's local error below rtol |y| + atol; a last-bit change in an LU solve can flip a
#: step-size or Newton decision, after which the two runs are two approximations of the same
#: solution, each within its global error, so they differ by at most the sum of the two.
#: Measured (results/bitid_cross_cpu.json): global error of p at these tolerances (vs Radau at
#: rtol 1e-13) up to 15 rtol (1.45e-5, fixed|reversal|bdf under SkylakeX and Prescott), so up
#: to ~30 rtol in Delta (quadratic in p); largest cross-kernel difference of any field from
#: the stored arrays 2.86e-5 (Delta, the same case), all other cases <= 1.3e-10.
#: Allowed: 200 rtol relative to the field's largest value (7x the worst measured).
LAPACK_RTOL = 200 * 1e-6
#: sdeint: fixed steps, no decisions: only the dot products' rounding differs, growing over
#: 120 steps. Measured largest difference 5.1e-16 relative; allowed 1e-12 (~4500 eps).
PEER_RTOL = 1e-12


def _bitid():
    spec = importlib.util.spec_from_file_location(
        "bitid_modes", ROOT / "benchmarks" / "bitid_modes.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _max_field_rel_diff(a: np.ndarray, b: np.ndarray, sizes: np.ndarray) -> float:
    """Largest over the packed fields (`pack`: sizes[1:] per field, -1 absent) of
    max |a - b| / max |a| of the field."""
    worst, i = 0.0, 0
    for size in sizes[1:]:
        if size < 0:
            continue
        x, y = a[i : i + size], b[i : i + size]
        i += size
        if size:
            worst = max(worst, float(np.max(np.abs(x - y)) / max(np.max(np.abs(x)), 1e-300)))
    return worst


@cache
def _matrix() -> tuple[object, dict, dict]:
    """(the bitid module, the stored arrays, this machine's arrays), computed once."""
    B = _bitid()
    ref = dict(np.load(REF, allow_pickle=False))
    new = {B.key(*c): B.pack(B.case_arrays(B.run_case(True, *c))) for c in B.cases(True)}
    return B, ref, new


def _fields(B, sizes: np.ndarray, flat: np.ndarray) -> dict[str, np.ndarray]:
    out, off = {}, 0
    for f, n in zip(B.FIELDS, sizes[1:], strict=True):
        if n >= 0:
            out[f], off = flat[off : off + n], off + int(n)
    return out


def test_matrix_is_complete():
    B, ref, new = _matrix()
    assert len(new) == 200 and len(ref) == 2 * len(new)
    assert {k.split("|")[2] for k in new} >= {*LAPACK, *PEERS, "euler", "etd2", "expou"}


def test_numba_kernel_cases_bit_identical_to_the_code_before_the_refactor():
    """Every case that runs on the numba kernels: the saved arrays as int64 bit patterns."""
    B, ref, new = _matrix()
    differ, grid_threshold, projected = [], [], []
    for k, a in new.items():
        sname, fname, meth, _ = k.split("|")
        if meth in LAPACK + PEERS:
            continue
        same = np.array_equal(a["sizes"], ref[f"{k}|sizes"]) and np.array_equal(
            a["all"].view(np.int64), ref[f"{k}|all"].view(np.int64)
        )
        if same:
            continue
        if "proj" in k.split("|")[3] and not sname.startswith("perm"):
            # the projection from moments (issue 22): status and sizes exact, 1e-12 relative
            assert np.array_equal(a["sizes"], ref[f"{k}|sizes"]), k
            worst = _max_field_rel_diff(ref[f"{k}|all"], a["all"], a["sizes"])
            assert worst <= 1e-12, (k, worst)
            projected.append(k)
            continue
        if sname == "perm_det" and fname == "threshold":
            grid_threshold.append(k)
            n_t = int(ref[f"{k}|sizes"][1])
            assert np.array_equal(a["sizes"][:2], ref[f"{k}|sizes"][:2])  # status, len(t)
            assert np.array_equal(a["all"][:n_t], ref[f"{k}|all"][:n_t])  # t
            continue
        differ.append(k)
    assert differ == [], differ
    assert projected, "the projected cases were expected to change at round-off"
    # the permeable deterministic threshold runs are the only ones allowed to differ
    assert len(grid_threshold) <= len(B.PERM_DET), grid_threshold


@pytest.mark.parametrize("group", ["lapack", "peers"])
def test_blas_backed_cases_match_to_the_stated_tolerance(group: str):
    """bdf/radau (LAPACK_RTOL) and the sdeint peers (PEER_RTOL): status, sizes and saved times
    exact; every other field within the tolerance relative to its largest value."""
    B, ref, new = _matrix()
    methods, tol = (LAPACK, LAPACK_RTOL) if group == "lapack" else (PEERS, PEER_RTOL)
    keys = [k for k in new if k.split("|")[2] in methods]
    assert len(keys) == (8 if group == "lapack" else 12)
    worst = {}
    for k in keys:
        rs, ns = ref[f"{k}|sizes"], new[k]["sizes"]
        assert np.array_equal(rs, ns), (k, rs, ns)  # status and every field's length
        r, n = _fields(B, rs, ref[f"{k}|all"]), _fields(B, ns, new[k]["all"])
        assert np.array_equal(r["t"], n["t"]), k
        for f in r:
            scale = float(np.max(np.abs(r[f]))) if r[f].size else 0.0
            d = float(np.max(np.abs(n[f] - r[f]))) if r[f].size else 0.0
            worst[f"{k}|{f}"] = d / scale if scale > 0 else d
    bad = {k: v for k, v in worst.items() if not v <= tol}
    assert bad == {}, bad


def test_ci_runs_the_readme_command_and_the_identity_tests_under_two_openblas_core_types():
    """.ci/run: the README's test line verbatim, then this file under OPENBLAS_CORETYPE =
    Haswell and a second core type (SkylakeX or Sandybridge), then with numba generic. Failed
    on main: .ci/run ran the README line only."""
    import re

    ci = (ROOT / ".ci" / "run").read_text()
    readme = (ROOT / "README.md").read_text()
    (line,) = [b.strip() for b in re.findall(r"^```bash\n(.*?)^```", readme, re.S | re.M)
               if "pytest" in b and "python3 -m venv" in b]  # fmt: skip
    lines = [x.strip() for x in ci.splitlines()]
    assert line in lines
    after = "\n".join(lines[lines.index(line) + 1 :])
    assert re.search(r"for core in Haswell \"\$second\"", after) and "second=SkylakeX" in ci
    assert "second=Sandybridge" in ci
    assert after.count("OPENBLAS_CORETYPE=$core python -m pytest") == 1
    assert after.count("tests/test_bitid_modes.py") == 2 and "NUMBA_CPU_NAME=generic" in after
