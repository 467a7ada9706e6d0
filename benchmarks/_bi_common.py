"""Shared pieces of the bicheck benchmarks (benchmarks/bi_*.py; docs/bicheck.md 8): the
machine record, the thesis's single-reversal scenes seeded for deterministic runs, and the
reversal diagnostics (t'*, m* at t'*, min sigma) of modes.diagnostics."""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # a shared 2-core box: one BLAS thread

import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

from _studies_common import elong, quasi  # noqa: E402

import modes  # noqa: E402
from modes import diagnostics as D  # noqa: E402
from modes.bench import machine_info  # noqa: E402

RES = HERE / "results"
SEED = 1e-6  # seed_amplitude of the initial shape: every mode 2..M, random phase (rng 0)
# modes seeded (2..M_SEED), beyond the unstable band after the reversal (docs/model.md 4:
# m^2 < 3/2 - sigma; sigma_min -4189 quasi-circular: m < 64.7; -479 elongated: m < 22):
# an unseeded unstable mode grows from round-off and makes the run depend on N
# (docs/bicheck.md 8.3)
M_SEED = {"quasi": 70, "elong": 40}
TP_END = {"quasi": 1.5, "elong": 3.0}  # run length in t' = S t (as benchmarks/ib_flagship.py)
CASES = {"quasi": quasi, "elong": elong}


def machine() -> dict[str, Any]:
    info = machine_info()
    info["load_average"] = os.getloadavg()
    info["OPENBLAS_NUM_THREADS"] = os.environ.get("OPENBLAS_NUM_THREADS")
    return info


def reversal_scene(case: str, tp_end: float | None = None, seed: float = SEED,
                   m_seed: int | None = None) -> modes.Scene:  # fmt: skip
    """The thesis's single reversal (S = 4 1/s, reversed at t' = 1) of the quasi-circular (0.8)
    or elongated (0.4) vesicle, deterministic, seeded with `seed` in modes 2..M_SEED[case]."""
    c = CASES[case]()
    tp = TP_END[case] if tp_end is None else tp_end
    shape = modes.Ellipse(axis_ratio=c.axis_ratio, seed_amplitude=seed)
    flow = modes.Reversal(chi=c.si.chi, t0=c.t0)
    M = M_SEED[case] if m_seed is None else m_seed
    return c.scene(flow, M, c.that(tp), False, shape=shape)


def tprime(case: str, t: np.ndarray | float) -> np.ndarray | float:
    return CASES[case]().tprime(t)


def reversal_numbers(case: str, t: np.ndarray, p: np.ndarray, sigma: np.ndarray,
                     t0: float) -> dict[str, float]:  # fmt: skip
    """t'* (smallest |p_2| after the reversal), m* at t'* (thesis eq. 3.2, floor 1e-5) and
    min sigma, as modes.diagnostics computes them."""
    ts, i = D.t_star(t, p, t0)
    return {
        "tp_star": float(tprime(case, ts)),
        "m_star": float(D.dominant_mode(p[i])),
        "sigma_min": float(np.min(sigma)),
    }


def write(name: str, payload: dict[str, Any]) -> Path:
    path = RES / f"{name}.json"
    path.write_text(json.dumps(payload, indent=1, default=float) + "\n")
    return path


__all__ = ["RES", "SEED", "M_SEED", "machine", "reversal_scene", "reversal_numbers", "write",
           "tprime", "math"]  # fmt: skip
