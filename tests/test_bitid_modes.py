"""The one-kernel refactor (permeation as a term of modes/_kernels.py, issue 12) is
bit-identical to the code before it on a fixed matrix of scenes x schemes x flows.

tests/data/bitid_modes_small.npz was written by the code before the refactor (main at
57c0624) with `PYTHONPATH=<that tree> python benchmarks/bitid_modes.py --small --out
tests/data/bitid_modes_small.npz`: 200 runs (M = 6, 120 steps, saves every 40 steps) over
3 impermeable scenes (constrained, fixed tension, noise) and 2 permeable ones, the flows
steady, reversal, threshold, square, sine and custom, every scheme the old code ran on them
(and project=True for rk2, heun, em). Each run's saved arrays are compared as int64 bit
patterns. Impermeable: every case bit-identical. Permeable: bit-identical too, except the
deterministic threshold runs, where the one kernel now locates the reversal inside the step
(as the impermeable kernel always did) instead of at the step's end; for those the saved
times and the status must still agree (docs/numerics.md 5).

The stored arrays predate the Fixman default (issue 10): `benchmarks/bitid_modes.py` runs
every case with fixman=False, so the noisy heun and sdeint_strat cases here also show that
fixman=False is exactly the scheme before the default changed.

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
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "tests" / "data" / "bitid_modes_small.npz"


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


def test_small_matrix_bit_identical_to_the_code_before_the_refactor():
    B = _bitid()
    ref = dict(np.load(REF, allow_pickle=False))
    cases = B.cases(True)
    assert len(cases) == 200 and len(ref) == 2 * len(cases)
    differ, grid_threshold, projected = [], [], []
    for c in cases:
        k = B.key(*c)
        new = B.pack(B.case_arrays(B.run_case(True, *c)))
        same = np.array_equal(new["sizes"], ref[f"{k}|sizes"]) and np.array_equal(
            new["all"].view(np.int64), ref[f"{k}|all"].view(np.int64)
        )
        if same:
            continue
        if c[3] and not c[0].startswith("perm"):  # the projection from moments (issue 22)
            assert np.array_equal(new["sizes"], ref[f"{k}|sizes"]), k  # status and sizes
            worst = _max_field_rel_diff(ref[f"{k}|all"], new["all"], new["sizes"])
            assert worst <= 1e-12, (k, worst)
            projected.append(k)
            continue
        if c[0] == "perm_det" and c[1] == "threshold":
            grid_threshold.append(k)
            n_t = int(ref[f"{k}|sizes"][1])
            assert np.array_equal(new["sizes"][:2], ref[f"{k}|sizes"][:2])  # status, len(t)
            assert np.array_equal(new["all"][:n_t], ref[f"{k}|all"][:n_t])  # t
            continue
        differ.append(k)
    assert differ == [], differ
    assert projected, "the projected cases were expected to change at round-off"
    # the permeable deterministic threshold runs are the only ones allowed to differ
    assert len(grid_threshold) <= len(B.PERM_DET), grid_threshold
