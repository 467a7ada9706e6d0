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


def test_small_matrix_bit_identical_to_the_code_before_the_refactor():
    B = _bitid()
    ref = dict(np.load(REF, allow_pickle=False))
    cases = B.cases(True)
    assert len(cases) == 200 and len(ref) == 2 * len(cases)
    differ, grid_threshold = [], []
    for c in cases:
        k = B.key(*c)
        new = B.pack(B.case_arrays(B.run_case(True, *c)))
        same = np.array_equal(new["sizes"], ref[f"{k}|sizes"]) and np.array_equal(
            new["all"].view(np.int64), ref[f"{k}|all"].view(np.int64)
        )
        if same:
            continue
        if c[0] == "perm_det" and c[1] == "threshold":
            grid_threshold.append(k)
            n_t = int(ref[f"{k}|sizes"][1])
            assert np.array_equal(new["sizes"][:2], ref[f"{k}|sizes"][:2])  # status, len(t)
            assert np.array_equal(new["all"][:n_t], ref[f"{k}|all"][:n_t])  # t
            continue
        differ.append(k)
    assert differ == [], differ
    # the permeable deterministic threshold runs are the only ones allowed to differ
    assert len(grid_threshold) <= len(B.PERM_DET), grid_threshold
