"""Bit-identity matrix of `modes.simulate`: scenes x schemes x flows, saved arrays to an npz.

    python benchmarks/bitid_modes.py --out new.npz                 # run the matrix
    PYTHONPATH=/work/main python benchmarks/bitid_modes.py --out ref.npz   # the same on main
    python benchmarks/bitid_modes.py --compare ref.npz new.npz \\
        --json benchmarks/results/bitid_modes.json                # int64 bit patterns
    python benchmarks/bitid_modes.py --small --out tests/data/bitid_small.npz  # test data

A refactor of the kernels must leave every impermeable run bit-identical (docs/numerics.md 5):
the comparison views each saved float array (t, p, sigma, sigma_avg, chi, delta, reversal
times; complex p as its real and imaginary parts) as int64 and requires equal bit patterns.
Permeable runs (psi > 0) are compared by their largest relative difference (round-off).
The script imports `modes` from PYTHONPATH first (so the same file runs old and new code).

The full matrix (not --small, whose arrays tests/data/bitid_modes_small.npz stores) also runs
the Fixman drift (option "fixman": heun projected with fixman=True, sdeint_strat with
fixman=True, on the noisy scene) and the Python peers on the permeable scenes (bdf, radau on
perm_det; sdeint_ito, sdeint_strat on perm_noise), so that the drift of every peer is in it
(issue 17: the drift written once, modes/equation.py).
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if not any(Path(p).resolve() == ROOT for p in sys.path if p) and "modes" not in sys.modules:
    sys.path.append(str(ROOT))  # after PYTHONPATH: PYTHONPATH=/work/main runs main's code

import modes  # noqa: E402
from modes.osmosis import ExponentialDecay, VantHoff  # noqa: E402

FIELDS = ("t", "p", "sigma", "sigma_avg", "chi", "delta", "reversal_times", "R", "area", "Pi")
DET = ("euler", "rk2", "rk4", "etd2", "em", "heun", "expou", "bdf", "radau", "sdeint_ito",
       "sdeint_strat")  # fmt: skip
STO = ("em", "heun", "expou", "sdeint_ito", "sdeint_strat")
PERM_DET = ("euler", "rk2", "rk4", "etd2", "em", "heun")  # main's permeable kernel's methods
PERM_STO = ("em", "heun")
#: the full matrix only (not in the stored small matrix): the peers on the permeable scenes
PERM_PEERS = {"perm_det": ("bdf", "radau"), "perm_noise": ("sdeint_ito", "sdeint_strat")}
#: the full matrix only: the Fixman drift (option "fixman") on the noisy scene
FIXMAN = ("heun", "sdeint_strat")


def _chi_custom(t: float) -> float:
    return 5.0 * math.cos(40.0 * t) + 1.0


def flows(chi: float = 5.0) -> dict[str, Any]:
    return {
        "steady": modes.Steady(chi=chi),
        "reversal": modes.Reversal(chi=chi, t0=0.02),
        "threshold": modes.ThresholdReversal(
            chi=8 * chi, threshold=0.5, t_first=0.002, rule="rearm"
        ),  # the rule of the old code
        "square": modes.Periodic(chi=chi, period=0.02),
        "sine": modes.Periodic(chi=chi, period=0.03, waveform="sine"),
        "custom": modes.Custom(func=_chi_custom),
    }


def scenes(small: bool) -> dict[str, modes.Scene]:
    M = 6 if small else 12
    t_end = 0.03 if small else 0.05
    ell = modes.Ellipse(axis_ratio=0.8, seed_amplitude=1e-3, seed_rng=2)
    return {
        "det": modes.Scene(params=modes.ModelParams(lam=1.0), shape=ell, M=M, t_end=t_end),
        "fixed": modes.Scene(params=modes.ModelParams(lam=2.0, tension=3.0), shape=ell, M=M,
                             t_end=t_end),  # fmt: skip
        "noise": modes.Scene(params=modes.ModelParams(lam=1.0, theta=0.01),
                             shape=modes.Equilibrium(delta=0.06), M=M, t_end=t_end,
                             noise=True),  # fmt: skip
        "perm_det": modes.Scene(params=modes.ModelParams(lam=0.5, psi=0.05), shape=ell, M=M,
                                t_end=t_end, osmosis=VantHoff(c_out=200.0, c_in0=190.0)),
        "perm_noise": modes.Scene(params=modes.ModelParams(lam=1.0, psi=0.02, theta=0.01,
                                                           mobility="additive"),
                                  shape=modes.Equilibrium(delta=0.06), M=M, t_end=t_end,
                                  noise=True, osmosis=ExponentialDecay(Pi0=50.0, k=20.0)),
    }  # fmt: skip


def cases(small: bool) -> list[tuple[str, str, str, bool | str]]:
    """(scene, flow, method, project) of the matrix; project "fixman": the Fixman drift on
    (heun also projected), full matrix only."""
    out: list[tuple[str, str, str, bool | str]] = []
    for sname in scenes(small):
        perm = sname.startswith("perm")
        noisy = sname.endswith("noise")
        methods = (PERM_STO if noisy else PERM_DET) if perm else (STO if noisy else DET)
        if not small:
            methods = methods + PERM_PEERS.get(sname, ())
        for fname in flows():
            for meth in methods:
                if meth.startswith("sdeint") and fname == "threshold":
                    continue  # not supported by the peers
                if small and meth in ("bdf", "radau", "sdeint_ito", "sdeint_strat"):
                    if fname not in ("steady", "reversal"):
                        continue
                out.append((sname, fname, meth, False))
                if meth in ("rk2", "heun", "em") and not perm and sname != "fixed":
                    out.append((sname, fname, meth, True))
                if not small and sname == "noise" and meth in FIXMAN:
                    out.append((sname, fname, meth, "fixman"))
    return out


def run_case(small: bool, sname: str, fname: str, meth: str, project: bool | str) -> modes.Result:
    sc = scenes(small)[sname].replace(flow=flows()[fname])
    dt = 2.5e-4
    # project and drift_tol given explicitly: the old code's defaults (no projection, no drift
    # status), whatever the defaults of simulate are now
    kw: dict[str, Any] = {"save_every": 40 if small else 10, "seed": 11, "progress": False,
                          "project": bool(project), "drift_tol": None}  # fmt: skip
    if meth in ("bdf", "radau"):
        kw.update(rtol=1e-6, atol=1e-10)
    if project == "fixman":
        kw.update(project=meth == "heun", fixman=True)
    elif "fixman" in inspect.signature(modes.simulate).parameters:
        # fixman=False: the old code's schemes (no metric drift); since issue 10 the default
        # adds it to noisy heun/sdeint_strat, which the stored arrays predate. Code without
        # the argument (the refactor's base) always ran without it.
        kw["fixman"] = False
    return modes.simulate(sc, meth, dt, **kw)


def key(sname: str, fname: str, meth: str, project: bool | str) -> str:
    opt = project if isinstance(project, str) else ("proj" if project else "plain")
    return f"{sname}|{fname}|{meth}|{opt}"


def case_arrays(r: modes.Result) -> dict[str, np.ndarray]:
    """The saved arrays of one run (complex p as (..., 2) real and imaginary parts)."""
    out = {"status": np.array([r.status], dtype=np.int64)}
    for f in FIELDS:
        v = getattr(r, f)
        if v is None:
            continue
        v = np.asarray(v)
        if np.iscomplexobj(v):
            v = np.stack([v.real, v.imag], axis=-1)
        out[f] = np.ascontiguousarray(v, dtype=np.float64)
    return out


def pack(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One float64 vector of all fields in FIELDS order and their sizes (the small matrix:
    two npz entries per case instead of eleven)."""
    fl = [arrays[f].ravel() for f in FIELDS if f in arrays]
    sizes = [arrays["status"][0]] + [arrays[f].size if f in arrays else -1 for f in FIELDS]
    return {"all": np.concatenate(fl), "sizes": np.array(sizes, dtype=np.int64)}


def run_matrix(small: bool) -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {}
    for c in cases(small):
        a = case_arrays(run_case(small, *c))
        for f, v in (pack(a) if small else a).items():
            arrays[f"{key(*c)}|{f}"] = v
    return arrays


def compare(ref: dict[str, np.ndarray], new: dict[str, np.ndarray]) -> dict[str, Any]:
    """Per case: bit-identical (int64 views equal) or the largest relative difference."""
    rows: dict[str, Any] = {}
    for k in sorted(ref):
        case = k.rsplit("|", 1)[0]
        row = rows.setdefault(case, {"identical": True, "max_rel_diff": 0.0, "fields": 0})
        a = ref[k]
        b = new.get(k)
        row["fields"] += 1
        if b is None or a.shape != b.shape:
            row["identical"] = False
            row["max_rel_diff"] = -1.0
            row.setdefault("missing_or_shape", []).append(k.rsplit("|", 1)[1])
            continue
        if a.dtype == np.float64:
            same = np.array_equal(a.view(np.int64), b.view(np.int64))
        else:
            same = np.array_equal(a, b)
        if not same:
            row["identical"] = False
            scale = max(float(np.max(np.abs(a))) if a.size else 0.0, 1e-300)
            d = float(np.max(np.abs(a - b))) / scale if a.size else 0.0
            if row["max_rel_diff"] >= 0.0:
                row["max_rel_diff"] = max(row["max_rel_diff"], d)
    imp = {k: v for k, v in rows.items() if not k.startswith("perm")}
    per = {k: v for k, v in rows.items() if k.startswith("perm")}
    changed = [v for v in imp.values() if not v["identical"]]
    return {
        "n_cases": len(rows),
        "impermeable_cases": len(imp),
        "impermeable_all_bit_identical": all(v["identical"] for v in imp.values()),
        "impermeable_not_identical": sorted(k for k, v in imp.items() if not v["identical"]),
        # since issue 22 the projected cases may change at round-off (the projection from
        # moments, docs/stochastic.md 7); any other impermeable case must be bit-identical
        "impermeable_not_identical_unprojected": sorted(
            k for k, v in imp.items() if not v["identical"] and not k.endswith("|proj")
        ),
        "impermeable_max_rel_diff": max((v["max_rel_diff"] for v in changed), default=0.0),
        "permeable_cases": len(per),
        "permeable_bit_identical": sum(v["identical"] for v in per.values()),
        "permeable_not_identical": sorted(k for k, v in per.items() if not v["identical"]),
        "note": "max_rel_diff -1: an array changed shape (e.g. a different number of reversals)",
        "cases": rows,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--small", action="store_true", help="the small matrix of the test")
    ap.add_argument("--out", help="write the matrix's arrays to this npz")
    ap.add_argument("--compare", nargs=2, metavar=("REF", "NEW"), help="compare two npz files")
    ap.add_argument("--json", help="write the comparison here")
    a = ap.parse_args(argv)
    if a.compare:
        ref, new = (dict(np.load(f, allow_pickle=False)) for f in a.compare)
        res = compare(ref, new)
        res["command"] = " ".join(["python benchmarks/bitid_modes.py", *(argv or sys.argv[1:])])
        res["ref"], res["new"] = a.compare
        summary = {k: v for k, v in res.items() if k != "cases"}
        print(json.dumps(summary, indent=2))
        if a.json:
            Path(a.json).write_text(json.dumps(res, indent=1) + "\n")
        return
    arrays = run_matrix(a.small)
    print(f"modes from {Path(modes.__file__).parent}: {len(cases(a.small))} cases")
    if a.out:
        np.savez_compressed(a.out, **arrays)
        print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
