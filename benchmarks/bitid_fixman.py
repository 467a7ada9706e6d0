"""Bit-identity of heun with the Fixman drift across a kernel change (the drift moved onto the
fused path, modes/_kernels.py `_heun_fused`; issue 22: the drift as a second impulse and the
projection from moments, equal to round-off, the largest relative difference recorded):
20 runs (M = 8, 20; flows steady, reversal, square, sine, threshold; project off/on;
Theta = 0.25, Delta = 0.05, 500 steps, fixman=True: with project on, the default noisy heun),
saved arrays compared as int64 bit patterns (docs/numerics.md 5).

    PYTHONPATH=<old tree> python benchmarks/bitid_fixman.py --out old.npz
    python benchmarks/bitid_fixman.py --out new.npz
    python benchmarks/bitid_fixman.py --compare old.npz new.npz \\
        --json benchmarks/results/bitid_fixman.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if not any(Path(p).resolve() == ROOT for p in sys.path if p) and "modes" not in sys.modules:
    sys.path.append(str(ROOT))  # after PYTHONPATH, as benchmarks/bitid_modes.py

import modes  # noqa: E402

FIELDS = ("p", "sigma", "sigma_avg", "delta", "t", "chi", "reversal_times")


def flows() -> dict[str, modes.flows.FlowProtocol]:
    return {"steady": modes.Steady(chi=5.0), "reversal": modes.Reversal(chi=5.0, t0=0.004),
            "square": modes.Periodic(chi=5.0, period=0.004),
            "sine": modes.Periodic(chi=5.0, period=0.006, waveform="sine"),
            "threshold": modes.ThresholdReversal(chi=40.0, threshold=0.5, t_first=0.002,
                                                 rule="rearm")}  # fmt: skip


def run_matrix() -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for M in (8, 20):
        for fn, fl in flows().items():
            for proj in (False, True):
                sc = modes.Scene(params=modes.ModelParams(lam=1.0, theta=0.25),
                                 shape=modes.Equilibrium(delta=0.05), M=M, t_end=0.01,
                                 noise=True, flow=fl)  # fmt: skip
                r = modes.simulate(sc, "heun", 2e-5, seed=3, save_every=7, project=proj,
                                   drift_tol=None, fixman=True)  # fmt: skip
                k = f"{M}|{fn}|{'proj' if proj else 'plain'}"
                for f in FIELDS:
                    v = np.asarray(getattr(r, f))
                    if np.iscomplexobj(v):
                        v = np.stack([v.real, v.imag], -1)
                    out[f"{k}|{f}"] = np.ascontiguousarray(v, dtype=np.float64)
                out[f"{k}|status"] = np.array([r.status], dtype=np.float64)
    return out


def _same(old: np.lib.npyio.NpzFile, new: np.lib.npyio.NpzFile, k: str) -> bool:
    if k not in new.files or old[k].shape != new[k].shape:
        return False
    return bool(np.array_equal(old[k].view(np.int64), new[k].view(np.int64)))


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max |a| (-1 if the shapes differ)."""
    if a.shape != b.shape:
        return -1.0
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(a))), 1e-300)) if a.size else 0.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out")
    ap.add_argument("--compare", nargs=2, metavar=("OLD", "NEW"))
    ap.add_argument("--json")
    ap.add_argument("--old", default="", help="what OLD is (recorded in the json)")
    ap.add_argument("--new", default="", help="what NEW is (recorded in the json)")
    a = ap.parse_args()
    if a.out:
        np.savez(a.out, **run_matrix())
        print(f"wrote {a.out} ({modes.__file__})")
    if a.compare:
        old, new = (np.load(f) for f in a.compare)
        differ = sorted(k for k in old.files if not _same(old, new, k))
        runs = sorted({k.rsplit("|", 1)[0] for k in old.files})
        rel = {k: _rel(old[k], new[k]) for k in differ}
        res = {"command": "python benchmarks/bitid_fixman.py --compare OLD NEW", "old": a.old,
               "new": a.new, "runs": len(runs), "arrays": len(old.files), "differ": differ,
               "bit_identical": not differ and set(old.files) == set(new.files),
               "same_shapes": all(k in new.files and old[k].shape == new[k].shape
                                  for k in old.files),
               "max_rel_diff": max(rel.values(), default=0.0),
               "max_rel_diff_per_array": rel}  # fmt: skip
        print(json.dumps(res, indent=1))
        if a.json:
            Path(a.json).write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
