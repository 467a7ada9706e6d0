"""Bit identity of `ibcheck.convergence.refinement_areas` against the two loops it replaced
(the benchmark's in benchmarks/ib_convergence.py and the tests' in tests/test_ib_physics.py,
copied here in substance): final areas compared as int64 bit patterns, and the benchmark's
dA_rel against the committed results/ib_convergence.json.
Writes benchmarks/results/refinement_bitid.json.

Command: python benchmarks/refinement_bitid.py   (~2 min)
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ibcheck import simulate
from ibcheck.convergence import refinement_areas
from ibcheck.setup import LEGACY  # the settings of its committed results
from modes.bench import machine_info
from modes.scene import Ellipse, ModelParams, Scene

OUT = Path(__file__).parent / "results"


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(np.asarray(a).view(np.int64), np.asarray(b).view(np.int64)))


def _loop(sc: Scene, seeds: tuple[int, ...], levels: int, K: int, substeps: bool) -> np.ndarray:
    A = np.zeros((len(seeds), levels))
    for i, seed in enumerate(seeds):
        for k in range(levels):
            kw = {"noise_substeps": 2 ** (K - k), "seed": seed} if substeps else {}
            r = simulate(sc, n=32, N=64, box=4.0, dt=sc.t_end / (31 * 2**k), save_every=10**6,
                         **kw, **LEGACY)  # fmt: skip
            A[i, k] = r.area[-1]
    return A


def main() -> None:
    committed = json.loads((OUT / "ib_convergence.json").read_text())["time"]
    res: dict = {"machine": machine_info()}
    for noise in (False, True):  # the benchmark's form
        sc = Scene(params=ModelParams(theta=0.01), shape=Ellipse(axis_ratio=0.8), t_end=0.01,
                   M=8, noise=noise)  # fmt: skip
        seeds = (0, 1, 2, 3) if noise else (0,)
        A = _loop(sc, seeds, 6, 5, True)
        B, ok = refinement_areas(sc, seeds, levels=6, n=32, N=64, box=4.0)
        d = np.sqrt(np.mean(np.diff(B, axis=1) ** 2, axis=0)) / math.pi
        key = "stochastic" if noise else "deterministic"
        res[f"benchmark_{key}"] = {
            "bit_identical": _same(A, B),
            "all_ok": bool(ok.all()),
            "dA_rel_equals_committed": _same(d, committed[key]["dA_rel"]),
        }
    sc = Scene(shape=Ellipse(axis_ratio=0.8), t_end=0.01, M=8)  # test_area_converges_in_time_...
    B, _ = refinement_areas(sc, levels=5, n0=31, n=32, N=64, box=4.0)
    res["test_deterministic_bit_identical"] = _same(_loop(sc, (0,), 5, 0, False), B)
    sc = Scene(params=ModelParams(theta=0.01), shape=Ellipse(axis_ratio=0.8), t_end=0.01, M=8,
               noise=True)  # fmt: skip  # test_stochastic_same_noise_refinement_converges
    B, _ = refinement_areas(sc, (0, 1, 2, 3), levels=4, finest=5, n=32, N=64, box=4.0)
    res["test_stochastic_bit_identical"] = _same(_loop(sc, (0, 1, 2, 3), 4, 5, True), B)
    print(json.dumps(res, indent=1))
    (OUT / "refinement_bitid.json").write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
