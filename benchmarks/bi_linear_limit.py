"""bicheck against the linear model in its own limit (issue 18 item 1; docs/bicheck.md 8.1),
at lam = 0.2, 1, 5 and amplitudes a = 0.1 .. 0.003, each a run of both solvers on one scene:

- two-mode exchange: p_2 = a, p_3 = a e^{0.7i}, no flow, to t = 0.25 (1 + lam) (p_2 grows,
  p_3 decays): max over the run of |p_m^BI - p_m^modes| / max |p_m^modes|, m = 2, 3;
- steady extensional flow: p_2 = a (the linear steady state), chi = 8 a, to t = 1 (8
  relaxation times of p_2): the final mean tension against the linear law (1 + lam) chi /
  |p_2| - 5/2 evaluated on bicheck's own |p_2|, and |p_2| against modes' final |p_2|;
- turning of an inclined ellipse: p_2 = a e^{-i pi/2} (45 degrees), chi = 5 a, to t = 0.01:
  the change of the inclination angle against modes'.

Relative differences; fitted log-log slope over a (expected 2). The step tolerance scales as
0.01 a^3 (time_tol; mode_rtol off) so that the time error stays below the a^2 difference. Usage:

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bi_linear_limit.py

writes benchmarks/results/bi_linear_limit.json and .png."""

from __future__ import annotations

import math

import numpy as np
from _bi_common import RES, machine, write

import bicheck
import modes
from modes import diagnostics as D

LAMS = (0.2, 1.0, 5.0)
AMPS = (0.1, 0.03, 0.01, 0.003)
N = 48
M = 12


def _scene(p2: complex, p3: complex, flow: modes.flows.FlowProtocol, lam: float,
           t_end: float) -> modes.Scene:  # fmt: skip
    vals = [p2, p3] + [0.0] * (M - 3)
    return modes.Scene(params=modes.ModelParams(lam=lam), shape=modes.scene.FromArray(
        values=tuple(vals)), flow=flow, M=M, t_end=t_end)  # fmt: skip


def _pair(sc: modes.Scene, a: float) -> tuple[bicheck.BIResult, modes.Result]:
    bi = bicheck.simulate(sc, N=N, time_tol=0.01 * a**3, mode_rtol=None, save_every=1,
                          conservation_tol=1.0)  # fmt: skip
    lin = modes.simulate(sc, "rk4", dt=sc.t_end / 4000, save_every=1, drift_tol=None)
    return bi, lin


def exchange(lam: float, a: float) -> dict:
    sc = _scene(a, a * np.exp(0.7j), modes.Steady(chi=0.0), lam, 0.25 * (1 + lam))
    bi, lin = _pair(sc, a)
    out = {}
    for m in (2, 3):
        pl = np.interp(bi.t, lin.t, lin.p[:, m - 2].real) + 1j * np.interp(
            bi.t, lin.t, lin.p[:, m - 2].imag)  # fmt: skip
        out[f"p{m}"] = float(np.max(np.abs(bi.p[:, m - 2] - pl)) / np.max(np.abs(pl)))
    out["status"] = bi.status.name
    return out


def steady(lam: float, a: float) -> dict:
    chi = 8.0 * a
    sc = _scene(a, 0.0, modes.Steady(chi=chi), lam, 1.0)
    bi, lin = _pair(sc, a)
    p2 = abs(bi.p[-1, 0])
    law = (1 + lam) * chi / p2 - 2.5
    return {"sigma": float(abs(bi.sigma[-1] - law) / abs(law)),
            "p2": float(abs(p2 - abs(lin.p[-1, 0])) / abs(lin.p[-1, 0])),
            "sigma_bi": float(bi.sigma[-1]), "sigma_law": float(law),
            "status": bi.status.name}  # fmt: skip


def turning(lam: float, a: float) -> dict:
    chi = 5.0 * a
    sc = _scene(a * np.exp(-0.5j * math.pi), 0.0, modes.Steady(chi=chi), lam, 0.01)
    bi, lin = _pair(sc, a)
    th_bi = bi.angle[-1] - bi.angle[0]
    th_lin = float(D.inclination(lin.p[-1]) - D.inclination(lin.p[0]))
    return {"angle": float(abs(th_bi - th_lin) / abs(th_lin)), "dtheta_bi": float(th_bi),
            "dtheta_modes": th_lin, "status": bi.status.name}  # fmt: skip


def main() -> None:
    m0 = machine()
    rows = []
    for lam in LAMS:
        for a in AMPS:
            row = {"lam": lam, "a": a, "exchange": exchange(lam, a), "steady": steady(lam, a),
                   "turning": turning(lam, a)}  # fmt: skip
            print(row, flush=True)
            rows.append(row)
    slopes = {}
    for lam in LAMS:
        sub = [r for r in rows if r["lam"] == lam]
        a = np.array([r["a"] for r in sub])
        for prob, key in (("exchange", "p2"), ("exchange", "p3"), ("steady", "sigma"),
                          ("steady", "p2"), ("turning", "angle")):  # fmt: skip
            d = np.array([r[prob][key] for r in sub])
            slopes[f"{prob}.{key} lam={lam:g}"] = float(np.polyfit(np.log(a), np.log(d), 1)[0])
    write("bi_linear_limit", {"machine_start": m0, "machine_end": machine(), "N": N, "M": M,
                              "rows": rows, "slopes": slopes})  # fmt: skip
    _plot(rows, slopes)


def _plot(rows: list[dict], slopes: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    probs = (("exchange", "p2", "two-mode exchange |dp_2|"), ("steady", "sigma",
             "steady flow tension"), ("turning", "angle", "turning angle"))  # fmt: skip
    for ax, (prob, key, title) in zip(axs, probs, strict=True):
        for lam, mk in zip(LAMS, "osd", strict=True):
            sub = [r for r in rows if r["lam"] == lam]
            a = [r["a"] for r in sub]
            d = [r[prob][key] for r in sub]
            s = slopes[f"{prob}.{key} lam={lam:g}"]
            ax.loglog(a, d, mk + "-", label=f"lam = {lam:g}: slope {s:.2f}")
        a = np.array(AMPS)
        ax.loglog(a, 0.5 * d[0] * (a / a[0]) ** 2, "k:", label="a^2")
        ax.set_title(title)
        ax.set_xlabel("amplitude a")
        ax.legend(fontsize=8)
    axs[0].set_ylabel("relative difference bicheck - modes")
    fig.tight_layout()
    fig.savefig(RES / "bi_linear_limit.png", dpi=120)


if __name__ == "__main__":
    main()
