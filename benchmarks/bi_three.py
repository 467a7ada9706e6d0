"""Three solvers on the thesis's single reversal, seeded identically (issue 18 items 4 and 5;
docs/bicheck.md 10): `bicheck` (boundary integral), `ibcheck` (immersed boundary, n = 128, 256,
512, box 6, images "corrected", ROS2) and `modes` (the linear model), on the quasi-circular
(0.8, `modes.thesis_scene`'s vesicle) and the elongated (0.4) vesicle, S = 4 1/s, reversed at
t' = 1, deterministic.

**The seed is added at the reversal.** A seed added at t = 0 does not survive the steady flow
before the reversal in the quasi-circular case: at sigma ~ +4200 every mode m >= 3 decays at
m (m^2 - 3/2 + sigma) / 4 per tau, a 1e-6 seed falls to 1e-12 (m = 3) .. 1e-15 (m >= 9) by
t' = 1 -- the nonlinear solvers' round-off -- so the wrinkles grew from each solver's own
round-off and m* depended on N (docs/bicheck.md 8.3). Here every solver starts from one common
state at the reversal (t' = 1-): the shape bicheck computes for the steady phase (N = 192,
converged to round-off in the modes, docs/bicheck.md 8.2), p_m for m = 2..M_REC, plus the seed
1e-6 e^{i phi_m} in modes 3..40 (phi_m uniform, numpy.random.default_rng(0), the same numbers
for every solver), rescaled to keep the excess length; then the reversed steady flow to
t' = 1.5 (quasi) / 3 (elongated). The IB starts with its springs at the state's mean tension
(`pretension`) and the tension scale of the flagship runs (docs/ibcheck.md 12). The linear model
is also run from its own steady phase with the same seed added at its own reversal
("linear, own steady phase").

Runs are stored one per file under benchmarks/results/bi_three/ (<case>_<solver>_<size>.json
with the numbers, wall time, machine and load, and .csv with |p_2|, m*, sigma over t'),
skipped when present, so a stopped run loses nothing. Each IB job also times bicheck on the same
scene right after it, in the same process (the cost ratio of item 5 under the same load).
Usage:

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bi_three.py state     # the common states
    ... bi_three.py bi [--cases quasi elong] [--N 128 160 192 256]
    ... bi_three.py linear
    ... bi_three.py ib [--n 128 256 512] [--cases ...]     # minutes to an hour per n = 512 run
    ... bi_three.py cost --n 256 512 [--repeat 2]   # item 5: IB and bicheck's ladder, one process
    ... bi_three.py report      # benchmarks/results/bi_three.json, bi_three.png
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import replace
from typing import Any

import numpy as np
import pandas as pd
from _bi_common import CASES, RES, machine

import bicheck
import modes
from modes import diagnostics as D
from modes.geometry import excess_length

RUNS = RES / "bi_three"
M_REC = 70  # modes carried by the state (the quasi-circular unstable band is m < 64.7)
SEED, SEED_LO, SEED_HI, SEED_RNG = 1e-6, 3, 40, 0
TP_END = {"quasi": 1.5, "elong": 3.0}
STATE_N = 192  # bicheck's N for the steady phase
BOX = 6.0
DT_M = 32  # the IB's step: the fastest linear rate of m <= 32 (benchmarks/ib_flagship.py)
BI_N = {"quasi": [128, 160, 192, 256], "elong": [96, 128, 160, 192]}
# modes bicheck records in the stage-2 runs (N >= 2 (M + 2)); the unstable bands after the
# reversal are m < 64.7 (quasi) and m < 22 (elongated)
BI_M = {"quasi": 60, "elong": 40}
# item 5's cost runs also try bicheck on coarser (N, M): fewer recorded modes (m* is ~28 and
# ~10.5) allow a smaller N (N >= 2 (M + 2)); the cheapest run at least as accurate as the IB's
# is the one compared. (72, 34) is the coarsest quasi-circular rung: below N ~ 80 a step costs
# about the same (per-call overhead, benchmarks/bi_profile.py), so fewer nodes save little.
BI_COARSE = {"quasi": [(72, 34), (80, 36), (96, 44)], "elong": [(64, 24), (80, 32)]}
# ... and at a looser step tolerance: mode_rtol 1e-3 (default 1e-4), the loosest of the
# tolerance study (`bi-tol`, TOL_VARIANTS), over which bicheck's t'*, m*, min sigma were shown to
# stay within its own spread (docs/bicheck.md 10); eligible as "the same accuracy" like any
# rung, since each rung's m* error is measured against the same reference (the converged
# default-tolerance run, bi N = 256 / 192)
BI_TOL_RUNGS = {"quasi": [(72, 34, 1e-3), (80, 36, 1e-3), (96, 44, 1e-3), (128, 60, 1e-3)],
                "elong": [(64, 24, 1e-3), (80, 32, 1e-3), (96, 40, 1e-3)]}  # fmt: skip
# probes looser than the tolerance study: measured and reported, not eligible (bicheck's own
# spread was not established there, so an error found small at one of them may be luck)
BI_TOL_PROBES = {"quasi": [(80, 36, 3e-3), (80, 36, 1e-2)],
                 "elong": [(64, 24, 3e-3), (64, 24, 1e-2)]}  # fmt: skip
ELIGIBLE_MODE_RTOL = 1e-3


# ---------------------------------------------------------------------------------------------
# scenes
# ---------------------------------------------------------------------------------------------
def _full_scene(case: str, M: int = M_REC) -> modes.Scene:
    c = CASES[case]()
    flow = modes.Reversal(chi=c.si.chi, t0=c.t0)
    return c.scene(flow, M, c.that(TP_END[case]), False)


def seeded(p: np.ndarray) -> np.ndarray:
    """p (m = 2..M_REC) plus the seed in modes SEED_LO..SEED_HI, rescaled to keep Delta."""
    m = np.arange(2, p.size + 2)
    phase = np.random.default_rng(SEED_RNG).uniform(0.0, 2.0 * np.pi, p.size)
    q = p + np.where((m >= SEED_LO) & (m <= SEED_HI), SEED * np.exp(1j * phase), 0.0)
    return q * math.sqrt(excess_length(p) / excess_length(q))


def state(case: str) -> dict[str, Any]:
    """The common state at the reversal (bicheck, N = STATE_N), cached in RUNS."""
    path = RUNS / f"state_{case}.json"
    if path.exists():
        return json.loads(path.read_text())
    c = CASES[case]()
    sc = _full_scene(case).replace(t_end=c.t0)
    t1 = time.perf_counter()
    r = bicheck.simulate(sc, N=STATE_N)
    out = {"case": case, "N": STATE_N, "status": r.status.name, "t0": c.t0,
           "p_re": r.p[-1].real.tolist(), "p_im": r.p[-1].imag.tolist(),
           "sigma": float(r.sigma[-1]), "abs_p2": float(abs(r.p[-1, 0])),
           "wall_s": time.perf_counter() - t1, "n_steps": r.info["n_steps"],
           "machine": machine()}  # fmt: skip
    RUNS.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1))
    return out


def seed_decay(case: str) -> dict[str, Any]:
    """Why the seed goes in at the reversal: |p_m| at t' = 1- of the steady phase seeded at t = 0
    (1e-6 in modes 2..M_REC, random phases, as benchmarks/_bi_common.reversal_scene) and of the
    unseeded one (bicheck, N = STATE_N), cached in RUNS."""
    path = RUNS / f"seed_decay_{case}.json"
    if path.exists():
        return json.loads(path.read_text())
    from _bi_common import reversal_scene

    c = CASES[case]()
    out: dict[str, Any] = {"case": case, "N": STATE_N, "t0": c.t0, "m": list(range(2, M_REC + 1))}
    for tag, amp in (("seeded_at_t0", SEED), ("unseeded", 0.0)):
        sc = reversal_scene(case, seed=amp, m_seed=M_REC).replace(t_end=c.t0)
        r = bicheck.simulate(sc, N=STATE_N)
        out[f"abs_p_{tag}"] = np.abs(r.p[-1]).tolist()
        out[f"status_{tag}"] = r.status.name
    out["machine"] = machine()
    path.write_text(json.dumps(out, indent=1))
    return out


def stage2_scene(case: str) -> modes.Scene:
    """The reversed flow from the seeded common state (t = 0 here is the reversal)."""
    st = state(case)
    c = CASES[case]()
    p = np.array(st["p_re"]) + 1j * np.array(st["p_im"])
    shape = modes.FromArray(values=tuple(seeded(p)))
    return c.scene(modes.Steady(chi=-c.si.chi), M_REC, c.that(TP_END[case]) - c.t0, False,
                   shape=shape).replace(name=f"{case}: seeded at the reversal")  # fmt: skip


# ---------------------------------------------------------------------------------------------
# numbers of a run
# ---------------------------------------------------------------------------------------------
def numbers(case: str, t: np.ndarray, p: np.ndarray, sigma: np.ndarray) -> dict[str, float]:
    """t'* (smallest |p_2|; refined by a parabola through the three saves around it), m* at the
    save of the minimum (modes.diagnostics, floor 1e-5), min sigma; t in the stage-2 frame."""
    c = CASES[case]()
    ts, i = D.t_star(t, p, 0.0)
    a = np.abs(p[:, 0])
    tr = ts
    if 0 < i < len(t) - 1:
        x, y = t[i - 1 : i + 2], a[i - 1 : i + 2]
        cf = np.polyfit(x - t[i], y, 2)
        if cf[0] > 0:
            tr = float(t[i] - 0.5 * cf[1] / cf[0])
    return {"tp_star": float(1.0 + c.tprime(tr)), "tp_star_save": float(1.0 + c.tprime(ts)),
            "m_star": float(D.dominant_mode(p[i])), "p2_min": float(a[i]),
            "sigma_min": float(np.min(sigma)), "t_end_reached": bool(i < len(t) - 1)}  # fmt: skip


def _store(name: str, case: str, row: dict, t: np.ndarray, p: np.ndarray, sig: np.ndarray) -> dict:
    c = CASES[case]()
    RUNS.mkdir(parents=True, exist_ok=True)
    pd.DataFrame({"t_prime": 1.0 + np.asarray(c.tprime(t)), "p2": np.abs(p[:, 0]),
                  "m_star": np.atleast_1d(D.dominant_mode(p)), "sigma": sig}
                 ).to_csv(RUNS / f"{name}.csv", index=False)  # fmt: skip
    # the spectrum at t* (what m* is computed from)
    i = D.t_star(t, p, 0.0)[1]
    row["spectrum_at_t_star"] = np.abs(p[i]).tolist()
    row["machine"] = machine()
    (RUNS / f"{name}.json").write_text(json.dumps(row, indent=1, default=float))
    print(json.dumps({k: v for k, v in row.items() if k not in ("spectrum_at_t_star", "machine")},
                     default=float), flush=True)  # fmt: skip
    return row


def run_bi(case: str, N: int, store: bool = True, M: int | None = None, **kw: Any) -> dict:
    sc = stage2_scene(case)
    M = BI_M[case] if M is None else M
    t1 = time.perf_counter()
    r = bicheck.simulate(sc, N=N, M=M, save_dt=sc.t_end / 1000, **kw)
    wall = time.perf_counter() - t1
    i = r.info
    row = {"case": case, "solver": "bi", "N": N, "M": M, **kw, "status": r.status.name,
           "wall_s": wall, "n_steps": i["n_steps"], "n_rejected": i["n_rejected"],
           "area_drift": i["area_drift"], "length_drift": i["length_drift"],
           "area_correction": i["area_correction"],
           "area_corrected_total": i["area_corrected_total"],
           **numbers(case, r.t, r.p, r.sigma)}  # fmt: skip
    if not store:
        return row
    return _store(f"{case}_bi_N{N}", case, row, r.t, r.p, r.sigma)


TOL_VARIANTS = {"rtol1e-3": {"mode_rtol": 1e-3}, "rtol1e-5": {"mode_rtol": 1e-5},
                "ttol1e-7": {"time_tol": 1e-7}}  # fmt: skip


def _store_row(name: str, row: dict) -> None:
    row["machine"] = machine()
    (RUNS / f"{name}.json").write_text(json.dumps(row, indent=1, default=float))
    print(json.dumps({k: v for k, v in row.items() if k != "machine"}, default=float), flush=True)


def run_linear(case: str) -> list[dict]:
    from _studies_common import _run

    c = CASES[case]()
    sc = stage2_scene(case)
    dt = c.dt(M_REC, "rk2")
    t1 = time.perf_counter()
    r = _run(sc, "rk2", dt, save_every=max(1, int(sc.t_end / dt) // 1000))
    row = {"case": case, "solver": "linear", "variant": "common state", "dt": dt,
           "status": r.status.name, "wall_s": time.perf_counter() - t1,
           **numbers(case, r.t, r.p, r.sigma)}  # fmt: skip
    rows = [_store(f"{case}_linear_common", case, row, r.t, r.p, r.sigma)]
    # its own steady phase, the same seed at its own reversal
    full = _full_scene(case)
    pre = _run(full.replace(flow=modes.Steady(chi=c.si.chi), t_end=c.t0), "rk2", dt,
               save_every=1000)  # fmt: skip
    own = sc.replace(shape=modes.FromArray(values=tuple(seeded(pre.p[-1]))))
    r = _run(own, "rk2", dt, save_every=max(1, int(sc.t_end / dt) // 1000))
    row = {"case": case, "solver": "linear", "variant": "own steady phase", "dt": dt,
           "abs_p2_at_reversal": float(abs(pre.p[-1, 0])), "status": r.status.name,
           **numbers(case, r.t, r.p, r.sigma)}  # fmt: skip
    rows.append(_store(f"{case}_linear_own", case, row, r.t, r.p, r.sigma))
    return rows


def _ib_settings(case: str, n: int, sc: modes.Scene, dt: float | None = None,
                 stretch_tol: float | None = None):  # noqa: ANN202  # fmt: skip
    import ibcheck

    st = state(case)
    p2 = st["abs_p2"]
    ts = 10.0 + 2.0 * abs(sc.flow.chi) / max(p2, 0.05) + 2.5  # the flagship's scale
    return ibcheck.IBSettings(n=n, N=2 * n, box=BOX, scheme="ros2", images="corrected",
                              pretension=st["sigma"], tension_scale=ts, M=min(M_REC, n // 2),
                              stretch_tol=stretch_tol,
                              dt=dt, scheme_options={"accuracy_bound": math.inf})  # fmt: skip


def run_ib(case: str, n: int, with_bi: bool = False, dt_scale: float = 1.0,
           store: bool = True, stretch_tol: float | None = None) -> dict:  # fmt: skip
    import ibcheck
    from ibcheck.solve import default_dt

    sc = stage2_scene(case)
    st0 = _ib_settings(case, n, sc)
    probe = ibcheck.simulate(sc.replace(t_end=1e-9), st0, dt=1e-9)
    dt = default_dt(sc.replace(M=DT_M), st0, probe.info["dt_stable"],
                    probe.info["tension_scale"])  # fmt: skip
    dt *= dt_scale
    nsteps = int(math.ceil(sc.t_end / dt))
    s = _ib_settings(case, n, sc, dt, stretch_tol)
    s = replace(s, save_every=max(1, nsteps // 600))
    load0 = machine()["load_average"]
    t1 = time.perf_counter()
    r = ibcheck.simulate(sc, s)
    wall = time.perf_counter() - t1
    row = {"case": case, "solver": "ib", "n": n, "N": 2 * n, "box": BOX, "scheme": "ros2",
           "images": "corrected", "dt": r.info["dt"], "dt_scale": dt_scale,
           "stretch_tol": r.info.get("stretch_tol"), "k_spring": r.info.get("k_spring"),
           "stretch_tol_set": stretch_tol,
           "steps": r.info.get("steps_done"),
           "pretension": s.pretension, "tension_scale": s.tension_scale,
           "status": r.status.name, "message": r.message, "wall_s": wall,
           "max_stretch": float(np.max(r.stretch)), "load_average_start": load0,
           "local_error_max": r.info.get("local_error_max"),
           **numbers(case, r.t, r.modes, r.tension)}  # fmt: skip
    if with_bi:  # bicheck on the same scene, in the same process, right after (item 5)
        row["bi_same_run"] = (
            [run_bi(case, N, store=False) for N in BI_N[case]]
            + [run_bi(case, N, store=False, M=M) for N, M in BI_COARSE[case]]
            + [run_bi(case, N, store=False, M=M, mode_rtol=r)
               for N, M, r in BI_TOL_RUNGS[case] + BI_TOL_PROBES[case]]
        )  # fmt: skip
    if not store:
        return row
    name = f"{case}_ib_n{n}" + ("" if dt_scale == 1.0 else f"_dt{dt_scale:g}")
    name += "" if stretch_tol is None else f"_st{stretch_tol:g}"
    return _store(name, case, row, r.t, r.modes, r.tension)


# ---------------------------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------------------------
def _load(pattern: str) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(RUNS.glob(pattern))]


def report() -> dict:
    out: dict[str, Any] = {"seed": {"amplitude": SEED, "modes": [SEED_LO, SEED_HI],
                                    "rng": SEED_RNG, "when": "at the reversal (t' = 1)"},
                           "cases": {}, "machine": machine()}  # fmt: skip
    keys = ("tp_star", "m_star", "sigma_min")
    for case in CASES:
        bi = sorted(_load(f"{case}_bi_N*.json"), key=lambda r: r["N"])
        ib = sorted((r for r in _load(f"{case}_ib_n*.json") if r.get("dt_scale", 1.0) == 1.0
                     and r.get("stretch_tol_set") is None),
                    key=lambda r: r["n"])  # fmt: skip
        d_half = _load(f"{case}_ib_n*_dt*.json")
        d_st = _load(f"{case}_ib_n*_st*.json")
        lin = _load(f"{case}_linear_*.json")
        if not bi:
            continue
        ref = bi[-1]
        d: dict[str, Any] = {"state": {k: v for k, v in state(case).items()
                                       if k not in ("p_re", "p_im")},
                             "bi": [{k: r[k] for k in ("N", "status", "wall_s", "n_steps",
                                                        "n_rejected", *keys)} for r in bi],
                             "ib": [], "linear": [{k: r.get(k) for k in
                                                   ("variant", "status", *keys)} for r in lin],
                             "reference": f"bi N = {ref['N']}"}  # fmt: skip
        tol = _load(f"{case}_bitol_N*.json")
        d["bi_tolerance_study"] = [{k: r.get(k) for k in ("N", "mode_rtol", "time_tol", "status",
                                                           "n_steps", "wall_s", *keys)}
                                   for r in tol]  # fmt: skip
        base = [r for r in bi if r["N"] == (160 if case == "quasi" else 96)]
        if tol and base:
            d["bi_tolerance_spread"] = {
                k: max(abs(r[k] - base[0][k]) / abs(base[0][k]) for r in tol) for k in keys
            }
        d["bi_N_spread"] = {k: max(abs(r[k] - ref[k]) / abs(ref[k]) for r in bi[1:]) for k in keys}
        for r in ib:
            e = {k: abs(r[k] - ref[k]) / abs(ref[k]) for k in keys}
            row = {k: r[k] for k in ("n", "N", "status", "wall_s", "dt", "steps", "max_stretch",
                                     *keys)}  # fmt: skip
            row["rel_error_vs_bi"] = e
            d["ib"].append(row)
        d["ib_dt_check"] = {}
        for h in d_half:  # the same grid at a smaller dt: the IB's time error
            base = [r for r in ib if r["n"] == h["n"]]
            if base:
                d["ib_dt_check"][f"n{h['n']}_dt{h['dt_scale']:g}"] = {
                    "dt": base[0]["dt"], "dt_small": h["dt"], "wall_s": h["wall_s"],
                    **{f"{k}_rel_change": abs(h[k] - base[0][k]) / abs(base[0][k]) for k in keys},
                }  # fmt: skip
        d["ib_spring_check"] = {}
        for h in d_st:  # the same grid with stiffer springs: the IB's spring (length) error
            d["ib_spring_check"][f"n{h['n']}_st{h['stretch_tol_set']:g}"] = {
                "max_stretch": h["max_stretch"], "wall_s": h["wall_s"],
                **{k: h[k] for k in keys},
                **{f"{k}_rel_error_vs_bi": abs(h[k] - ref[k]) / abs(ref[k]) for k in keys},
            }  # fmt: skip
        if len(ib) >= 2:
            d["ib_observed_order_vs_bi"] = {
                f"n{a['n']}_n{b['n']}": {k: math.log2(a["rel_error_vs_bi"][k]
                                                      / b["rel_error_vs_bi"][k])
                                         for k in keys}
                for a, b in zip(d["ib"][:-1], d["ib"][1:], strict=True)
            }  # fmt: skip
        d["cost"] = []
        for r in _load(f"cost_{case}_ib_n*.json"):  # IB and bicheck in one process
            e = abs(r["m_star"] - ref["m_star"]) / ref["m_star"]
            same = r["bi_same_run"]
            for q in same:
                q["m_star_rel_error"] = abs(q["m_star"] - ref["m_star"]) / ref["m_star"]
                q["eligible"] = q.get("mode_rtol", 1e-4) <= ELIGIBLE_MODE_RTOL
            row = {"n": r["n"], "repeat": r.get("repeat", 1), "ib_wall_s": r["wall_s"],
                   "ib_m_star_rel_error": e,
                   "load_average_start": r["load_average_start"],
                   "eligible_mode_rtol_max": ELIGIBLE_MODE_RTOL,
                   "bi": [{k: q.get(k) for k in ("N", "M", "mode_rtol", "eligible", "status",
                                                 "wall_s", "n_steps", "n_rejected", "m_star",
                                                 "m_star_rel_error", "tp_star", "sigma_min")}
                          for q in same]}  # fmt: skip
            # the cheapest eligible run at least as accurate, over all rungs and over the
            # default-tolerance rungs alone (the ladder before the tolerance rungs)
            for key, pick in (("cheapest_bi_as_accurate", lambda q: q["eligible"]),
                              ("cheapest_bi_as_accurate_default_tolerance",
                               lambda q: "mode_rtol" not in q)):  # fmt: skip
                ok = [q for q in same if pick(q) and q["m_star_rel_error"] <= e]
                if ok:
                    q = min(ok, key=lambda q: q["wall_s"])
                    row[key] = {
                        "N": q["N"], "M": q.get("M"), "mode_rtol": q.get("mode_rtol"),
                        "wall_s": q["wall_s"], "m_star_rel_error": q["m_star_rel_error"],
                        "cost_ratio_ib_over_bi": r["wall_s"] / q["wall_s"],
                    }  # fmt: skip
            d["cost"].append(row)
        sd = seed_decay(case)
        m = np.array(sd["m"])
        a, u = np.array(sd["abs_p_seeded_at_t0"]), np.array(sd["abs_p_unseeded"])
        d["seed_decay_at_reversal"] = {
            "odd_modes_3_to_39_seeded_max": float(a[(m % 2 == 1) & (m <= 39)].max()),
            "odd_modes_3_to_39_seeded_min": float(a[(m % 2 == 1) & (m <= 39)].min()),
            "odd_modes_9_to_39_seeded_max": float(a[(m % 2 == 1) & (m >= 9) & (m <= 39)].max()),
            "odd_modes_3_to_39_unseeded_max": float(u[(m % 2 == 1) & (m <= 39)].max()),
            "p3_seeded": float(a[1]), "p3_unseeded": float(u[1]),
        }  # fmt: skip
        out["cases"][case] = d
    (RES / "bi_three.json").write_text(json.dumps(out, indent=1, default=float) + "\n")
    _plot()
    print(json.dumps(out, indent=1, default=float))
    return out


def _plot() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 3, figsize=(15, 7.5))
    for row, case in enumerate(CASES):
        for p in sorted(RUNS.glob(f"{case}_*.csv")):
            s = pd.read_csv(p)
            lab = p.stem.split("_", 1)[1]
            ls = "-" if "_bi_" in p.stem else ("--" if "_ib_" in p.stem else ":")
            ax[row, 0].semilogy(s.t_prime, s.p2, ls, lw=1, label=lab)
            ax[row, 1].plot(s.t_prime, s.sigma, ls, lw=1, label=lab)
            ax[row, 2].plot(s.t_prime, s.m_star, ls, lw=1, label=lab)
        title = "quasi-circular (0.8)" if case == "quasi" else "elongated (0.4)"
        ax[row, 0].set_title(f"{title}: |p_2|, seeded at the reversal")
        ax[row, 1].set_title("mean tension sigma")
        ax[row, 1].set_yscale("symlog", linthresh=10)
        ax[row, 2].set_title("m*(t')")
        for a in ax[row]:
            a.set_xlabel("t' = S t")
            a.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(RES / "bi_three.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=("state", "bi", "bi-tol", "linear", "ib", "cost", "report"))
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--N", type=int, nargs="+", default=None)
    ap.add_argument("--n", type=int, nargs="+", default=[128, 256, 512])
    ap.add_argument("--dt-scale", type=float, default=1.0, help="ib: dt x this (a dt check)")
    ap.add_argument("--repeat", type=int, default=1, help="cost: run the jobs this many times "
                    "(files cost_..._r2.json, ...)")  # fmt: skip
    ap.add_argument("--stretch-tol", type=float, default=None, help="ib: the springs' bound "
                    "(default 1e-3, ibcheck's); a spring check")  # fmt: skip
    a = ap.parse_args(argv)
    for case in a.cases:
        state(case)
    if a.what == "bi":
        for case in a.cases:
            for N in a.N or BI_N[case]:
                if not (RUNS / f"{case}_bi_N{N}.json").exists():
                    run_bi(case, N)
    elif a.what == "bi-tol":  # the step tolerances at one N: the solver's own spread
        for case in a.cases:
            N = {"quasi": 160, "elong": 96}[case]
            for tag, kw in TOL_VARIANTS.items():
                if not (RUNS / f"{case}_bitol_N{N}_{tag}.json").exists():
                    row = run_bi(case, N, store=False, **kw)
                    _store_row(f"{case}_bitol_N{N}_{tag}", row)
    elif a.what == "linear":
        for case in a.cases:
            run_linear(case)
    elif a.what == "ib":
        for n in a.n:
            for case in a.cases:
                tag = "" if a.dt_scale == 1.0 else f"_dt{a.dt_scale:g}"
                tag += "" if a.stretch_tol is None else f"_st{a.stretch_tol:g}"
                if not (RUNS / f"{case}_ib_n{n}{tag}.json").exists():
                    run_ib(case, n, dt_scale=a.dt_scale, stretch_tol=a.stretch_tol)
    elif a.what == "cost":  # item 5: IB runs each followed by bicheck runs, one process
        for k in range(a.repeat):  # repetitions: the same jobs again (the machine's noise)
            for n in a.n:
                for case in a.cases:
                    name = f"cost_{case}_ib_n{n}" + ("" if k == 0 else f"_r{k + 1}")
                    if not (RUNS / f"{name}.json").exists():
                        row = run_ib(case, n, with_bi=True, store=False)
                        row["repeat"] = k + 1
                        _store_row(name, row)
    elif a.what == "report":
        report()


if __name__ == "__main__":
    main()
