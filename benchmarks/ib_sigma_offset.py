"""Why the IB's min sigma is 12-13 % more negative than bicheck's on the quasi-circular single
reversal and within 0.7 % on the elongated one (docs/bicheck.md 10, "The IB's min-sigma offset").

The scene is that of benchmarks/bi_three.py (the common seeded state at the reversal, reversed
steady flow, the IB at box 6, images "corrected", ROS2, its step as there), cut at t' = 1.1
(quasi; the IB's min sigma is at t' = 1.01-1.05) / 1.2 (elongated; bicheck's at 1.115).

The mechanism tested (derivation in docs/bicheck.md 10): the IB's mean spring tension is
sigma = k_s (L / N - dL) (thesis eq. A.12), so its membrane length is a linear function of the
tension it reports, L = N (dL + sigma / k_s), exactly. At fixed area a length change is a change
of the excess length: Delta_IB(sigma) = Delta_0 + g (sigma - sigma_0), g = N / (k_s R), with
sigma_0 the pre-tension of the state (+4183 quasi, +471 elongated). After the reversal the
tension must swing to about -sigma_0, so the springs give up g * 2 sigma_0 of excess length --
2 pi * 2 stretch_tol of it at the springs' design tension -- which is 23 % of the quasi-circular
vesicle's Delta = 0.0587 but 1.3 % of the elongated one's 1.42. A vesicle with less excess holds
the reversed flow with a more negative tension (all excess in p_2: sigma = -(1 + lambda) chi /
|p_2| - 5/2, |p_2| = sqrt(Delta / 3), docs/model.md 4), so the IB's tension is that of a
vesicle with the smaller Delta.

Measured, per IB run (n, stretch_tol):
- sigma_min and its t', the polygon's excess Delta at t = 0 and at the minimum, minus the regular
  N-gon's own L / R - 2 pi (the polygon of a circle; `ngon_excess`), and the identity L(t_min) -
  L(0) = N (sigma_min - sigma_0) / k_s;
- "compliance": bicheck (exact inextensibility, N_BI) from the common state rescaled to the IB's
  excess at its minimum: the tension an inextensible membrane needs with the IB's Delta;
  "remainder" = IB / that - 1: everything else (grid, kernel, box, time step, definitions);
- the arclength-weighted mean of the springs' tensions at the minimum beside the plain mean
  (the IB's sigma) -- the definitions (bicheck: arclength mean of sigma_H; both solvers' forces
  are the Helfrich one, so no kappa H^2 shift between them);
- the lag: the springs' tension relaxes to the hold value at the rate gamma = 2 sum_m (m^2 - 1)
  A_m |p_m|^2 / g per tau (A_m = m / (2 (1 + lambda)); from d Delta / dt = -2 sum (m^2 - 1) A_m
  |p_m|^2 (sigma - sigma_hold), docs/model.md 4), predicted from the IB's modes at t = 0 and at
  the minimum, against the rate fitted to log(sigma - sigma_min) over the fall.
Per case, without an IB run: the predicted IB min sigma, sigma* = sigma_BI(Delta_0 + g (sigma* -
sigma_0)), by fixed-point iteration on bicheck runs (g from the IB's settings), per stretch_tol;
and the IB's sigma_min extrapolated to stretch_tol -> 0 (quadratic fit in stretch_tol at each n).

`--full`: whole-length (t' = 1.5) quasi-circular runs with stiff springs at half the step of
bi_three.py (stable there; at the full step stretch_tol 1e-4 stops UNSTABLE at t' ~ 1.19): t'*,
m*, min sigma as bi_three.py computes them, written to benchmarks/results/ib_sigma_offset_full.json.

Usage (minutes; writes benchmarks/results/ib_sigma_offset.json):

    OPENBLAS_NUM_THREADS=1 nice -n 5 python benchmarks/ib_sigma_offset.py
    ... ib_sigma_offset.py --quick      # n = 128 only, two stretch_tol (a smoke run, not stored)
    ... ib_sigma_offset.py --full       # ~2, 2 and 10 min
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from typing import Any

import bi_three as B
import numpy as np
from _bi_common import CASES, RES, machine
from scipy.optimize import brentq

import bicheck
import ibcheck
import modes
from modes.geometry import radius_function

OUT = RES / "ib_sigma_offset.json"
CMD = "OPENBLAS_NUM_THREADS=1 nice -n 5 python benchmarks/ib_sigma_offset.py"
TP_CUT = {"quasi": 1.1, "elong": 1.2}
N_BI = 128  # bicheck's N: its quasi min sigma is -4188.04 at N = 128 .. 256 (bi_three.json)
LAM = 1.0  # the scenes' viscosity ratio
RUNS = {  # (n, stretch_tol) per case: the grid series at the default springs, and stiffer ones
    "quasi": [(128, 1e-3), (256, 1e-3), (512, 1e-3), (1024, 1e-3),
              (128, 5e-4), (128, 2.5e-4), (128, 1e-4), (128, 5e-5),
              (256, 5e-4), (256, 2.5e-4), (256, 1e-4),
              (512, 1e-4)],
    "elong": [(128, 1e-3), (256, 1e-3), (512, 1e-3),
              (256, 5e-4), (256, 2.5e-4), (256, 1e-4)],
}  # fmt: skip
QUICK = {"quasi": [(128, 1e-3), (128, 1e-4)], "elong": [(128, 1e-3)]}
# (n, stretch_tol, dt_scale), quasi-circular, t' to 1.5
FULL = [(512, 1e-4, 0.5), (512, 2.5e-4, 0.5), (1024, 1e-4, 0.5)]


# ---------------------------------------------------------------------------------------------
# geometry (independent of both solvers' extraction)
# ---------------------------------------------------------------------------------------------
def exact_excess(p: np.ndarray, n_phi: int = 8192) -> float:
    """L / R - 2 pi of the curve r(phi) = 1 + p(phi) (p_0 from the area, docs/model.md 2), R the
    equal-area radius: L = int sqrt(r^2 + r'^2) dphi, A = int r^2 / 2 dphi (trapezoid on a
    periodic grid: spectral)."""
    phi = np.linspace(0.0, 2.0 * np.pi, n_phi, endpoint=False)
    r = radius_function(p, phi)
    k = np.fft.fftfreq(n_phi, 1.0 / n_phi)
    dr = np.real(np.fft.ifft(1j * k * np.fft.fft(r)))
    h = 2.0 * np.pi / n_phi
    L = float(np.sum(np.sqrt(r * r + dr * dr)) * h)
    A = float(np.sum(0.5 * r * r) * h)
    return L / math.sqrt(A / math.pi) - 2.0 * math.pi


def ngon_excess(N: int) -> float:
    """L / R - 2 pi of the regular N-gon (R its equal-area radius): the polygon's own excess,
    2 N sin(pi/N) / sqrt(N sin(2 pi/N) / (2 pi)) - 2 pi (about 2 pi * pi^2 / (6 N^2))."""
    perimeter = 2.0 * N * math.sin(math.pi / N)
    radius = math.sqrt(N * math.sin(2 * math.pi / N) / (2 * math.pi))
    return perimeter / radius - 2 * math.pi


def _seeded_state(case: str) -> np.ndarray:
    st = B.state(case)
    return B.seeded(np.array(st["p_re"]) + 1j * np.array(st["p_im"]))


def _cut(case: str) -> modes.Scene:
    c = CASES[case]()
    return B.stage2_scene(case).replace(t_end=c.that(TP_CUT[case]) - c.t0)


# ---------------------------------------------------------------------------------------------
# bicheck at a given excess length
# ---------------------------------------------------------------------------------------------
_BI_CACHE: dict[tuple[str, float], dict] = {}


def bi_at_excess(case: str, delta: float | None) -> dict[str, Any]:
    """min sigma of bicheck (N_BI) from the common state rescaled (all modes by one factor f) to
    the exact excess `delta` (None: f = 1), over the cut run."""
    key = (case, float("nan") if delta is None else round(delta, 12))
    if key in _BI_CACHE:
        return _BI_CACHE[key]
    q = _seeded_state(case)
    f = 1.0
    if delta is not None:
        f = brentq(lambda f: exact_excess(f * q) - delta, 0.3, 1.5, xtol=1e-14)
    sc = _cut(case).replace(shape=modes.FromArray(values=tuple(f * q)))
    t1 = time.perf_counter()
    r = bicheck.simulate(sc, N=N_BI, M=B.BI_M[case], save_dt=sc.t_end / 200)
    i = int(np.argmin(r.sigma))
    c = CASES[case]()
    out = {"f": f, "delta_target": delta, "delta_bi_t0": float(r.length[0] / r.R[0] - 2 * math.pi),
           "sigma_min": float(r.sigma[i]), "tp_min": float(1 + c.tprime(r.t[i])),
           "min_inside": bool(i < r.t.size - 1), "status": r.status.name,
           "wall_s": time.perf_counter() - t1}  # fmt: skip
    _BI_CACHE[key] = out
    return out


def bi_on_shape(case: str, p: np.ndarray) -> dict[str, Any]:
    """bicheck's (N_BI) tension at t = 0 on the shape p (the IB's modes at its minimum) in the
    reversed flow: what an inextensible membrane of exactly that shape carries."""
    M = min(B.BI_M[case], p.size + 1)
    sc = _cut(case)
    sc = sc.replace(shape=modes.FromArray(values=tuple(p)), M=p.size + 1, t_end=sc.t_end / 200)
    r = bicheck.simulate(sc, N=N_BI, M=M)
    return {"sigma_t0": float(r.sigma[0]), "delta_bi_t0": float(r.length[0] / r.R[0] - 2 * math.pi),
            "exact_excess_of_modes": exact_excess(p), "status": r.status.name}  # fmt: skip


# ---------------------------------------------------------------------------------------------
# one IB run
# ---------------------------------------------------------------------------------------------
def _ib_dt(case: str, n: int, sc: modes.Scene) -> float:
    from ibcheck.solve import default_dt

    st0 = B._ib_settings(case, n, sc)
    probe = ibcheck.simulate(sc.replace(t_end=1e-9), st0, dt=1e-9)
    info = probe.info
    return default_dt(sc.replace(M=B.DT_M), st0, info["dt_stable"], info["tension_scale"])


def ib_run(case: str, n: int, stretch_tol: float) -> dict[str, Any]:
    c = CASES[case]()
    sc = _cut(case)
    dt = _ib_dt(case, n, sc)  # the step of bi_three.py (the same at every stretch_tol)
    s = replace(B._ib_settings(case, n, sc, dt, stretch_tol), save_every=1)
    t1 = time.perf_counter()
    r = ibcheck.simulate(sc, s)
    wall = time.perf_counter() - t1
    N = 2 * n
    k_s, dL = float(r.info["k_spring"]), float(r.info["dL"])
    tp = 1.0 + np.asarray(c.tprime(r.t))
    s0 = float(r.tension[0])
    R0 = float(r.R[0])
    delta_poly = r.length / r.R - 2 * math.pi
    ng = ngon_excess(N)
    g = N / (k_s * R0)  # d Delta / d sigma of the springs (eq. A.12 at fixed area)
    # the lag: predicted relaxation rate of the tension (per tau, then per t')
    m = np.arange(2, r.modes.shape[1] + 2)
    A_m = m / (2 * (1 + LAM))
    per_tp = float(c.tprime(1.0))  # t' per tau

    def gamma(j: int) -> float:
        return float(2 * np.sum((m * m - 1) * A_m * np.abs(r.modes[j]) ** 2) / g) / per_tp

    # the minimum after the springs' start-up: t' >= 1 + max(5 / gamma, 3 steps) (stiff springs
    # relax faster than a step; ROS2's first steps then overshoot, e.g. -616 at step 1 for the
    # elongated vesicle at stretch_tol 1e-4, n = 256)
    skip = max(5.0 / gamma(0), 3.0 * (tp[1] - tp[0]))
    j0 = int(np.searchsorted(tp, 1.0 + skip))
    i = j0 + int(np.argmin(r.tension[j0:]))
    i_raw = int(np.argmin(r.tension))
    smin = float(r.tension[i])

    span = s0 - smin
    above = r.tension[: i + 1] - smin
    fall = np.flatnonzero((above > 0.1 * span) & (above < 0.9 * span))
    rate = math.nan
    if fall.size >= 3:
        rate = float(-np.polyfit(tp[fall], np.log(r.tension[fall] - smin), 1)[0])
    # arclength-weighted mean spring tension at the minimum (the plain mean is r.tension)
    ex = np.roll(r.X[i], -1) - r.X[i]
    ey = np.roll(r.Y[i], -1) - r.Y[i]
    le = np.hypot(ex, ey)
    T = k_s * (le - dL)
    d_min_eff = float(delta_poly[i] - ng)
    bi = bi_at_excess(case, d_min_eff)
    shape = bi_on_shape(case, r.modes[i])
    return {
        "case": case, "n": n, "N": N, "stretch_tol": stretch_tol, "dt": float(r.info["dt"]),
        "k_spring": k_s, "dL": dL, "status": r.status.name, "message": r.message,
        "steps": r.info.get("steps_done"), "wall_s": wall,
        "sigma_0": s0, "sigma_min": smin, "tp_min": float(tp[i]),
        "min_inside": bool(i < tp.size - 1), "startup_skip_tp": skip,
        "sigma_min_raw": float(r.tension[i_raw]), "tp_min_raw": float(tp[i_raw]),
        "sigma_min_arclength_weighted": float(np.sum(T * le) / np.sum(le)),
        "max_stretch": float(np.max(r.stretch[: i + 1])),
        "p2_0": float(abs(r.modes[0, 0])), "p2_at_min": float(abs(r.modes[i, 0])),
        "ngon_excess": ng, "delta_poly_0": float(delta_poly[0]),
        "delta_poly_min": float(delta_poly[i]),
        "delta_eff_0": float(delta_poly[0] - ng), "delta_eff_min": d_min_eff,
        "delta_loss_rel": float((delta_poly[0] - delta_poly[i]) / (delta_poly[0] - ng)),
        "g_ddelta_dsigma": g,
        "length_identity": {"L_min_minus_L0": float(r.length[i] - r.length[0]),
                            "N_dsigma_over_ks": float(N * (smin - s0) / k_s)},
        "area_drift_at_min": float(r.area[i] / r.area[0] - 1),
        "lag_rate_per_tp": {"predicted_t0": gamma(0), "predicted_at_min": gamma(i),
                            "fitted_fall_10_90": rate},
        "bi_at_ib_excess": bi,
        "bi_on_ib_shape": shape,
    }  # fmt: skip


def predict(case: str, k_s: float, N: int, sigma0: float, delta0: float, iters: int = 5) -> dict:
    """sigma* = sigma_BI(delta0 + g (sigma* - sigma0)), g = N / k_s (R = 1), by iteration."""
    g = N / k_s
    sig = bi_at_excess(case, None)["sigma_min"]
    hist = [sig]
    for _ in range(iters):
        sig = bi_at_excess(case, delta0 + g * (sig - sigma0))["sigma_min"]
        hist.append(sig)
    return {"g": g, "iterates": hist, "sigma_star": sig, "delta_star": delta0 + g * (sig - sigma0)}


def full_runs() -> None:
    """The whole single reversal with stiff springs (bi_three.run_ib, not stored there); runs
    already in the result file are kept (a stopped run loses nothing)."""
    keys = ("n", "dt", "dt_scale", "stretch_tol", "k_spring", "status", "message", "steps",
            "wall_s", "max_stretch", "load_average_start", "tp_star", "m_star",
            "sigma_min")  # fmt: skip
    path = RES / "ib_sigma_offset_full.json"
    out: dict[str, Any] = {"command": f"{CMD} --full", "case": "quasi", "runs": []}
    if path.exists():
        out = json.loads(path.read_text())
    ref = json.loads((B.RUNS / "quasi_bi_N256.json").read_text())
    out["bi_reference_N256"] = {k: ref[k] for k in ("tp_star", "m_star", "sigma_min")}
    for n, st, dts in FULL:
        if any((r["n"], r["stretch_tol"], r["dt_scale"]) == (n, st, dts) for r in out["runs"]):
            continue
        row = B.run_ib("quasi", n, dt_scale=dts, store=False, stretch_tol=st)
        e = {k: row[k] / ref[k] - 1 for k in ("tp_star", "m_star", "sigma_min")}
        out["runs"].append({**{k: row.get(k) for k in keys}, "rel_vs_bi": e, "machine": machine()})
        print(json.dumps(out["runs"][-1], default=float), flush=True)
        path.write_text(json.dumps(out, indent=1, default=float) + "\n")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--full", action="store_true", help="whole-length stiff-spring runs")
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    a = ap.parse_args(argv)
    if a.full:
        full_runs()
        return
    plan = QUICK if a.quick else RUNS
    cmd = CMD + (" " + " ".join(sys.argv[1:]) if sys.argv[1:] else "")
    out: dict[str, Any] = {"command": cmd, "machine_start": machine(), "N_bi": N_BI,
                           "tp_cut": TP_CUT, "cases": {}}  # fmt: skip
    for case in a.cases:
        ref = bi_at_excess(case, None)
        q = _seeded_state(case)
        d: dict[str, Any] = {"bi_reference": ref, "exact_excess_of_state": exact_excess(q),
                             "ib": [], "predicted": {}, "extrapolated_to_stiff": {}}  # fmt: skip
        out["cases"][case] = d
        for n, st in plan[case]:
            row = ib_run(case, n, st)
            d["ib"].append(row)
            key = f"st{st:g}"
            if key not in d["predicted"]:  # k_s N depends on stretch_tol only (k_s dL fixed)
                d["predicted"][key] = predict(case, row["k_spring"], row["N"], row["sigma_0"],
                                              row["delta_eff_0"])  # fmt: skip
            row["compliance_rel"] = row["bi_at_ib_excess"]["sigma_min"] / ref["sigma_min"] - 1
            row["remainder_rel"] = row["sigma_min"] / row["bi_at_ib_excess"]["sigma_min"] - 1
            row["total_rel"] = row["sigma_min"] / ref["sigma_min"] - 1
            row["shape_rel"] = row["bi_on_ib_shape"]["sigma_t0"] / ref["sigma_min"] - 1
            on_shape = row["bi_on_ib_shape"]["sigma_t0"]
            row["remainder_at_ib_shape_rel"] = row["sigma_min"] / on_shape - 1
            print(json.dumps({k: row[k] for k in ("case", "n", "stretch_tol", "status", "sigma_min",
                                                  "tp_min", "delta_loss_rel", "total_rel",
                                                  "compliance_rel", "remainder_rel", "shape_rel",
                                                  "remainder_at_ib_shape_rel", "wall_s")}),
                  flush=True)  # fmt: skip
            row["predicted_rel_error"] = row["sigma_min"] / d["predicted"][key]["sigma_star"] - 1
            if not a.quick:
                out["machine_end"] = machine()
                OUT.write_text(json.dumps(out, indent=1, default=float) + "\n")
        for n in sorted({r["n"] for r in d["ib"]}):
            rows = [r for r in d["ib"] if r["n"] == n and r["status"] == "OK" and r["min_inside"]]
            if len(rows) >= 3:
                x = np.array([r["stretch_tol"] for r in rows])
                y = np.array([r["sigma_min"] for r in rows])
                cf = np.polyfit(x, y, 2)
                d["extrapolated_to_stiff"][f"n{n}"] = {
                    "stretch_tol": x.tolist(), "sigma_min": y.tolist(),
                    "quadratic_fit": cf.tolist(),
                    "sigma_min_at_0": float(cf[-1]),
                    "rel_to_bi": float(cf[-1] / ref["sigma_min"] - 1),
                }  # fmt: skip
    out["machine_end"] = machine()
    txt = json.dumps(out, indent=1, default=float) + "\n"
    if a.quick:
        print(txt)
    else:
        OUT.write_text(txt)


if __name__ == "__main__":
    main()
