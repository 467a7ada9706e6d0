"""The area drift of thermal IB runs (issue 20; docs/ibcheck.md 4b): measured per step and split
into the continuous IB's own area rate and the time-step bias of the scheme.

The thermal scene of benchmarks/ib_si_thermal.py (Theta = 0.01, n = 32, N = 64, box 4), run
from t = 0 to t_end by a stepping loop of its own (the solver's Dynamics and scheme, no guards
or saves), with `area_correction` "none" (the step as before issue 20), "flux" (the time-step bias
projected out) or "area" (the area held at A0, the default).
Per step it records the polygon's area change dA of the scheme's raw step and the scheme's
quadrature of the continuous area rate Phi = grad A(X) . U(X) over its stage points
(ibcheck/area.py); sums over t >= t_skip give, per tau and relative to A0,

    slope       (A(t_end) - A(t_skip)) / (A0 (t_end - t_skip))      the area drift of the run
    rate_flux   sum(flux) / (A0 T)                 the continuous IB's area rate (leakage)
    bias        sum(dA - flux) / (A0 T)            the scheme's time-step bias (unprojected)

and for trap the prediction of docs/ibcheck.md 4b, (kT dt / 2) tr(H A (I + dt A / 2)^{-1} M)
/ A0 per tau with the exact mobility M (2N unit-force solves), stiffness A = M K (K the
Hessian of the spring + bending energy, central differences of the forces) and H the area
Hessian, at the state reached at t_skip. Usage:

    python benchmarks/ib_area_drift.py [--t-end 3] [--t-skip 1] [--seeds 2 3]
        [--runs midpoint:0.125 midpoint:0.25 midpoint:0.5 trap:1 trap:3 trap:10]
        [--area-correction none flux] [--out ib_area_drift.json] [--plot]

Writes benchmarks/results/<out> (and the chart ib_area_drift.png with --plot, from that file).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from ib_si_thermal import THETA, thermal_case

import ibcheck
from ibcheck.area import polygon_area
from ibcheck.schemes import make_scheme
from ibcheck.setup import make_dynamics
from modes.bench import machine_info

RES = Path(__file__).parent / "results"


def area_hessian(N: int) -> np.ndarray:
    """H of A = (1/2) sum (x_i y_{i+1} - x_{i+1} y_i), unknowns ordered (x_0..x_{N-1},
    y_0..y_{N-1})."""
    H = np.zeros((2 * N, 2 * N))
    for i in range(N):
        j, k = (i + 1) % N, (i - 1) % N
        H[i, N + j] += 0.5
        H[i, N + k] -= 0.5
    return H + H.T


def trap_prediction(dyn, X: np.ndarray, Y: np.ndarray, dts: list[float]) -> dict:  # noqa: ANN001
    """The predicted time-step bias of the area per tau, relative to A0 (docs/ibcheck.md 4b),
    for each dt: trap (kT dt / 2) tr(H A R M), R = (I + dt A / 2)^{-1}, A = M K; midpoint, to
    leading order in dt, (kT dt^2 / 4) tr(H A A M)."""
    N = X.size
    M = np.empty((2 * N, 2 * N))
    e = np.zeros(2 * N)
    for j in range(2 * N):
        e[:] = 0.0
        e[j] = 1.0
        ux, uy = dyn.mobility(X, Y, e[:N].copy(), e[N:].copy())
        M[:, j] = np.r_[ux, uy]
    M = 0.5 * (M + M.T)
    K = np.empty((2 * N, 2 * N))
    eps = 1e-7
    for j in range(2 * N):
        d = np.zeros(2 * N)
        d[j] = eps
        fp = np.r_[dyn.forces(X + d[:N], Y + d[N:])]
        fm = np.r_[dyn.forces(X - d[:N], Y - d[N:])]
        K[:, j] = -(fp - fm) / (2 * eps)
    K = 0.5 * (K + K.T)
    H = area_hessian(N)
    A = M @ K
    a0 = polygon_area(X, Y)
    kT = dyn.kT
    out, mid_lead = {}, {}
    eye = np.eye(2 * N)
    for dt in dts:
        R = np.linalg.inv(eye + 0.5 * dt * A)
        out[f"{dt:.6g}"] = 0.5 * kT * dt * float(np.trace(H @ A @ R @ M)) / a0
        # midpoint, leading order of the linear model (docs/ibcheck.md 4b):
        # (kT dt^2 / 4) tr(H A A M) per tau
        mid_lead[f"{dt:.6g}"] = 0.25 * kT * dt * dt * float(np.trace(H @ A @ A @ M)) / a0
    lam = np.linalg.eigvals(A).real
    return {"per_tau_by_dt": out, "midpoint_per_tau_by_dt": mid_lead,
            "lam_max_MK": float(lam.max()), "tr_HMKM": float(np.trace(H @ M @ K @ M))}  # fmt: skip


def run_one(scheme: str, factor: float, seed: int, t_end: float, t_skip: float,
            area_correction: str, predict: bool) -> dict:  # fmt: skip
    sc, base = thermal_case(t_end, seed)
    s = replace(ibcheck.IBSettings(), **base, scheme=scheme, area_correction=area_correction)
    dyn, X, Y, _, _ = make_dynamics(sc, s)
    dts = dyn.stable_dt(X, Y)[0]
    dt = factor * dts
    nsteps = int(math.ceil(t_end / dt - 1e-9))
    dt = t_end / nsteps
    sch = make_scheme(scheme, dyn, X, Y)
    rng = np.random.default_rng(seed)
    a0 = polygon_area(X, Y)
    chi = lambda t: 0.0  # noqa: E731
    k_skip = int(round(t_skip / dt))
    sum_da = sum_flux = 0.0
    t0 = time.perf_counter()
    pred = None
    a_skip = a0
    for k in range(nsteps):
        if k == k_skip:
            a_skip = polygon_area(X, Y)
            if predict:
                pred = trap_prediction(dyn, X, Y, [dt])
        X, Y = sch.step(X, Y, k * dt, dt, chi, rng)
        if k >= k_skip:
            sum_da += sch.last_area_change
            sum_flux += sch.last_area_flux
    T = (nsteps - k_skip) * dt
    a1 = polygon_area(X, Y)
    return {"scheme": scheme, "factor": factor, "seed": seed, "dt": dt, "dt_stable": dts,
            "area_correction": area_correction, "t_end": t_end, "t_skip": t_skip,
            "steps": nsteps, "slope": (a1 - a_skip) / (a0 * T), "rate_flux": sum_flux / (a0 * T),
            "bias": (sum_da - sum_flux) / (a0 * T), "end_area_rel": a1 / a0 - 1.0,
            "prediction": pred, "wall_s": time.perf_counter() - t0}  # fmt: skip


def plot(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = json.loads(path.read_text())
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    style = {("midpoint", "none"): ("C0", "o", "-"), ("trap", "none"): ("C3", "s", "-"),
             ("midpoint", "flux"): ("C0", "o", "--"), ("trap", "flux"): ("C3", "s", "--"),
             ("midpoint", "area"): ("C0", "^", ":"),
             ("trap", "area"): ("C3", "v", ":")}  # fmt: skip
    for (scheme, corr), (c, mk, ls) in style.items():
        rows = [r for r in d["rows"] if r["scheme"] == scheme and r["area_correction"] == corr]
        if not rows:
            continue
        fs = sorted({r["factor"] for r in rows})
        x = [np.mean([r["dt"] for r in rows if r["factor"] == f]) for f in fs]
        y = [[r["slope"] for r in rows if r["factor"] == f] for f in fs]
        m = np.array([np.mean(v) for v in y])
        se = np.array([np.std(v, ddof=1) / math.sqrt(len(v)) if len(v) > 1 else 0 for v in y])
        lab = f"{scheme}, area slope, area_correction={corr}" + (
            " (before)" if corr == "none" else ""
        )
        ax.errorbar(x, m, yerr=se, color=c, marker=mk, ls=ls, label=lab, capsize=3)
        if corr == "none":
            b = [np.mean([r["bias"] for r in rows if r["factor"] == f]) for f in fs]
            ax.plot(
                x,
                b,
                color=c,
                marker=mk,
                mfc="none",
                ls="none",
                ms=10,
                label=f"{scheme}, measured time-step bias (dA - quadrature of Phi)",
            )
        if corr == "none":
            key = "per_tau_by_dt" if scheme == "trap" else "midpoint_per_tau_by_dt"
            pr = [np.mean([r["prediction"][key][f"{r['dt']:.6g}"] for r in rows
                           if r["factor"] == f and r["prediction"]]) for f in fs]  # fmt: skip
            ax.plot(x, pr, color=c, ls=":", label=f"{scheme}, predicted bias (4b)")
    ax.axhline(5e-6, color="k", lw=0.8, ls=":")
    ax.axhline(-5e-6, color="k", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_xlabel("dt (tau)")
    ax.set_ylabel("area slope d(A/A0)/dt per tau (mean +- stderr over seeds)")
    ax.set_title("thermal scene (Theta 0.01, n 32, N 64); black: +-1e-3 / 200 tau", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path.with_suffix(".png"), dpi=120)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-end", type=float, default=3.0)
    ap.add_argument("--t-skip", type=float, default=1.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--runs", nargs="+", default=["midpoint:0.125", "midpoint:0.25",
                    "midpoint:0.5", "trap:1", "trap:3", "trap:10"])  # fmt: skip
    ap.add_argument("--area-correction", nargs="+", default=["none", "flux"])
    ap.add_argument("--out", default="ib_area_drift.json")
    ap.add_argument("--plot", action="store_true", help="only redraw the chart from --out")
    a = ap.parse_args(argv)
    path = RES / a.out
    if a.plot:
        plot(path)
        return
    rows = []
    for corr in a.area_correction:
        for spec in a.runs:
            scheme, f = spec.split(":")
            for seed in a.seeds:
                predict = corr == "none" and seed == a.seeds[0]
                row = run_one(scheme, float(f), seed, a.t_end, a.t_skip, corr, predict)
                print(json.dumps(row), flush=True)
                rows.append(row)
                out = {"theta": THETA, "scene": "benchmarks/ib_si_thermal.py thermal_case",
                       "rows": rows, "machine": machine_info(),
                       "loadavg": os.getloadavg()}  # fmt: skip
                path.write_text(json.dumps(out, indent=1))
    plot(path)


if __name__ == "__main__":
    main()
