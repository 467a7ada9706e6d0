"""Convergence of bicheck (issue 18 item 2; docs/bicheck.md 8.2):

- spectral in N: the seeded quasi-circular (0.8) and elongated (0.4) thesis scenes advanced
  by the same fixed steps (euler, 4 steps of dt = 2e-6, so the time error is the same for
  every N) at N = 24 .. 256 and N = 1024: the error against N = 1024 of the modes p_m, m <=
  10, and of the mean tension falls exponentially until round-off;
- order in dt: the thesis's single reversal to t' = 1.2 (through the reversal at t' = 1) at
  fixed dt = h, h/2, h/4, h/8 (h = t_end / 200) for each scheme, against h/32, at N = 64: the
  fitted order of the final positions' error.

Usage: OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bi_convergence.py [--part N|dt]
writes benchmarks/results/bi_convergence.json and .png."""

from __future__ import annotations

import argparse
import json

import numpy as np
from _bi_common import RES, machine, reversal_scene, tprime

import bicheck
from bicheck.schemes import SCHEMES

NS = (24, 32, 48, 64, 96, 128, 192, 256)
M_SEED = 40  # modes 2..40 seeded with 1e-6 (benchmarks/_bi_common.py)
N_REF = 1024


def spectral(case: str) -> dict:
    sc = reversal_scene(case, m_seed=M_SEED)
    kw = dict(scheme="euler", dt=2e-6, t_end=8e-6, M=10, save_every=1, time_tol=1.0,
              conservation_tol=1.0)  # fmt: skip
    ref = bicheck.simulate(sc, N=N_REF, **kw)
    out = []
    for N in NS:
        r = bicheck.simulate(sc, N=N, **kw)
        ep = float(np.max(np.abs(r.p[-1] - ref.p[-1])))
        es = float(abs(r.sigma[-1] - ref.sigma[-1]) / abs(ref.sigma[-1]))
        out.append({"N": N, "err_p": ep, "err_sigma_rel": es, "wall_s": r.info["wall_time_s"]})
        print(case, out[-1], flush=True)
    return {"case": case, "N_ref": N_REF, "sigma_ref": float(ref.sigma[-1]),
            "p2_ref": abs(complex(ref.p[-1, 0])), "runs": out}  # fmt: skip


def order(case: str, N: int = 64) -> dict:
    sc = reversal_scene(case, tp_end=1.2, m_seed=M_SEED)
    T = sc.t_end
    out = {"case": case, "N": N, "t_end": T, "tp_end": float(tprime(case, T))}
    for name in sorted(SCHEMES):
        kw = dict(N=N, M=N // 2 - 2, scheme=name, save_every=10**6, time_tol=1.0,
                  conservation_tol=1.0, area_correction=False)  # fmt: skip
        n0 = 200
        ref = bicheck.simulate(sc, dt=T / (32 * n0), **kw)
        errs, dts = [], []
        for k in (1, 2, 4, 8):
            r = bicheck.simulate(sc, dt=T / (k * n0), **kw)
            errs.append(float(np.max(np.hypot(r.X[-1] - ref.X[-1], r.Y[-1] - ref.Y[-1]))))
            dts.append(T / (k * n0))
            print(case, name, k, errs[-1], flush=True)
        fit = float(np.polyfit(np.log(dts), np.log(errs), 1)[0])
        out[name] = {"dt": dts, "err": errs, "fitted_order": fit, "declared": SCHEMES[name].order}
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--part", choices=["N", "dt", "both"], default="both")
    a = ap.parse_args()
    path = RES / "bi_convergence.json"
    data = json.loads(path.read_text()) if path.exists() else {}
    if a.part in ("N", "both"):
        data["spectral"] = {"machine_start": machine(),
                            "cases": [spectral(c) for c in ("quasi", "elong")],
                            "machine_end": machine()}  # fmt: skip
    if a.part in ("dt", "both"):
        data["order"] = {"machine_start": machine(),
                         "cases": [order(c) for c in ("quasi", "elong")],
                         "machine_end": machine()}  # fmt: skip
    path.write_text(json.dumps(data, indent=1) + "\n")
    _plot(data)


def _plot(data: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    for c in data.get("spectral", {}).get("cases", []):
        N = [r["N"] for r in c["runs"]]
        axs[0].semilogy(N, [r["err_p"] for r in c["runs"]], "o-", label=f"{c['case']}: p_m")
        axs[0].semilogy(N, [r["err_sigma_rel"] for r in c["runs"]], "s--",
                        label=f"{c['case']}: mean sigma (rel.)")  # fmt: skip
    axs[0].set_xlabel("N")
    axs[0].set_ylabel(f"error vs N = {N_REF}")
    axs[0].legend(fontsize=8)
    for c in data.get("order", {}).get("cases", []):
        for name in sorted(SCHEMES):
            o = c[name]
            axs[1].loglog(o["dt"], o["err"], "o-",
                          label=f"{c['case']} {name}: order {o['fitted_order']:.2f}")  # fmt: skip
    axs[1].set_xlabel("dt (tau)")
    axs[1].set_ylabel("position error at t' = 1.2 (R0)")
    axs[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(RES / "bi_convergence.png", dpi=120)


if __name__ == "__main__":
    main()
