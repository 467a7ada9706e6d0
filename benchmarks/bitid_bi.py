"""Bit-identity matrix of bicheck runs (docs/bicheck.md 9): a fixed set of scenes -- the
quasi-circular and the elongated single reversal seeded at the reversal (bi_three.py's stage-2
scenes, N = 80 / 64, the cost ladder's coarse rungs, the quasi-circular one to its end; N = 256,
where d/ds is by FFT), the quasi-circular one at lambda = 0.2 and 5 (the double layer), an
elongated threshold-reversal run (two reversals: at t_first and one located by the rule), the
euler scheme, the dense-LU linear solver, fixed steps and a looser mode_rtol -- every saved
array of each run written to one npz. Run once with the code before a refactor and once after,
then compare bit patterns:

    PYTHONPATH=OLD python benchmarks/bitid_bi.py --out before.npz   # OLD: git archive REV bicheck
    PYTHONPATH=. python benchmarks/bitid_bi.py --out after.npz      # this checkout
    python benchmarks/bitid_bi.py --compare before.npz after.npz

The comparison views every float array as int64 (complex as two float64) and requires equality;
it writes benchmarks/results/bitid_bi.json. `bicheck` is imported before the benchmarks' helpers
(which put this checkout first on sys.path), so PYTHONPATH selects the bicheck under test (without
it, the installed one); the file records which bicheck each side imported."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import bicheck  # first: PYTHONPATH chooses the code under test

HERE = Path(__file__).resolve().parent
RES = HERE / "results"
ARRAYS = ("t", "p", "sigma", "area", "length", "R", "cx", "cy", "angle", "chi", "X", "Y",
          "spacing", "reversal_times")  # fmt: skip


def matrix() -> dict:
    """name -> (scene, settings overrides)."""
    sys.path.insert(1, str(HERE))
    import bi_three as B

    import modes

    q, e = B.stage2_scene("quasi"), B.stage2_scene("elong")
    c = B.CASES["elong"]()
    thr = B._full_scene("elong").replace(
        flow=modes.ThresholdReversal(chi=c.si.chi, t_first=0.3 * c.t0), t_end=1.8 * c.t0,
        M=24, shape=modes.Ellipse(axis_ratio=0.4, seed_amplitude=1e-6),
    )  # fmt: skip
    sd = {"save_dt": q.t_end / 1000}
    return {
        "quasi_N80_M36": (q, {"N": 80, "M": 36, **sd}),
        "quasi_N80_M36_rtol1e-3": (q, {"N": 80, "M": 36, "mode_rtol": 1e-3, **sd}),
        "quasi_N96_M44_part": (q.replace(t_end=0.3 * q.t_end), {"N": 96, "M": 44, **sd}),
        "quasi_N256_M60_part": (q.replace(t_end=0.05 * q.t_end), {"N": 256, "M": 60, **sd}),
        "elong_N64_M24_part": (e.replace(t_end=0.25 * e.t_end), {"N": 64, "M": 24,
                                                                 "save_dt": e.t_end / 1000}),
        "quasi_lam0.2_part": (q.replace(**{"params.lam": 0.2}, t_end=0.2 * q.t_end),
                              {"N": 80, "M": 36, **sd}),
        "quasi_lam5_part": (q.replace(**{"params.lam": 5.0}, t_end=0.2 * q.t_end),
                            {"N": 80, "M": 36, **sd}),
        "elong_threshold": (thr, {"N": 64, "save_every": 5}),
        "quasi_euler_part": (q.replace(t_end=0.1 * q.t_end), {"N": 80, "M": 36,
                                                              "scheme": "euler", **sd}),
        "quasi_lu_part": (q.replace(t_end=0.2 * q.t_end), {"N": 80, "M": 36,
                                                           "linear_solver": "lu", **sd}),
        "quasi_fixed_dt_part": (q.replace(t_end=0.05 * q.t_end), {"N": 80, "M": 36,
                                                                  "dt": 2e-7, "save_every": 20}),
    }  # fmt: skip


def run(out: str) -> None:
    import numpy as np

    arrays: dict[str, np.ndarray] = {}
    meta: dict[str, dict] = {}
    for name, (sc, kw) in matrix().items():
        r = bicheck.simulate(sc, **kw)
        for k in ARRAYS:
            arrays[f"{name}/{k}"] = np.asarray(getattr(r, k))
        i = r.info
        meta[name] = {"status": r.status.name, "n_steps": i["n_steps"],
                      "n_rejected": i["n_rejected"], "n_solves": i["n_solves"],
                      "reversals": len(r.reversal_times)}  # fmt: skip
        print(name, meta[name], flush=True)
    np.savez(out, meta_json=json.dumps(meta), bicheck=bicheck.__file__, **arrays)


def compare(a: str, b: str) -> None:
    import numpy as np

    from modes.bench import machine_info

    za, zb = np.load(a), np.load(b)
    names = sorted(k for k in za.files if "/" in k)
    rows, same = [], 0
    for k in names:
        x, y = za[k], zb[k] if k in zb.files else None
        if y is None or x.shape != y.shape:
            ok = False
        else:
            xv = x.view(np.float64) if np.iscomplexobj(x) else x.astype(np.float64)
            yv = y.view(np.float64) if np.iscomplexobj(y) else y.astype(np.float64)
            ok = bool(np.array_equal(xv.view(np.int64), yv.view(np.int64)))
        same += ok
        if not ok:
            rows.append(k)
    out = {"before": str(za["bicheck"]), "after": str(zb["bicheck"]),
           "arrays": len(names), "identical": same, "differing": rows,
           "runs_before": json.loads(str(za["meta_json"])),
           "runs_after": json.loads(str(zb["meta_json"])), "machine": machine_info()}  # fmt: skip
    (RES / "bitid_bi.json").write_text(json.dumps(out, indent=1) + "\n")
    print(f"{same}/{len(names)} arrays identical", rows[:10])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out")
    ap.add_argument("--compare", nargs=2)
    a = ap.parse_args()
    if a.compare:
        compare(*a.compare)
    elif a.out:
        run(a.out)
    else:
        ap.error("give --out FILE or --compare A B")


if __name__ == "__main__":
    main()
