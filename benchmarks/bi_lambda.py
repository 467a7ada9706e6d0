"""Viscosity ratio lambda != 1 (issue 18 item 6; docs/bicheck.md 11): does lambda only rescale
time, as the 2D linear theory says (docs/model.md 3-4: every rate is m (m^2 - 3/2 + sigma) /
(2 (1 + lambda)), the tension sigma = (1 + lambda) chi / |p_2| - 5/2)?

At a fixed strain rate gdot (chi = sqrt(2 pi) gdot tau / (1 + lambda)) the linear model at
lambda is the lambda = 1 model slowed down by s = (1 + lambda) / 2: p_m^lambda(s t) = p_m^1(t)
when every time of the protocol (reversal, t_end) is scaled by s too; the tension is the same at
corresponding times. So each run here is the thesis's scene at lambda = 0.1, 1, 10 with gdot of
the thesis (S = 4 1/s, tau of the thesis) and its times scaled by s, and is plotted against
t'_s = S t / s. The rescaling is exact for the linear model (checked here on its own runs) and is
what bicheck -- the nonlinear boundary-integral solver with the double layer of the viscosity
contrast (docs/bicheck.md 2.3) -- tests:

  single  the single reversal at t'_s = 1, seeded at the reversal as in bi_three.py (the
          shape of the run's own steady phase at t'_s = 1-, plus 1e-6 e^{i phi_m} in modes
          3..40, rng 0), to t'_s = 1.5 (quasi-circular 0.8, N = 160) and 3 (elongated 0.4,
          N = 96); bicheck and the linear model (same protocol)
  thresh  the elongated threshold-reversal run of bi_threshold.py (seeded at t = 0 in modes
          2..40, first reversal at t'_s = 1, then rule "re" at 0.5 sqrt(Delta/3)) to
          t'_s = 30 (N = 96), bicheck and the linear model

Reported: t'*_s, m*, min sigma of each run, the reversal times (t'_s) of the threshold runs and
their intervals, and the departure of each lambda from lambda = 1 (relative differences, and the
largest difference of |p_2|(t'_s) over the run) for both solvers (`departure_from_lam1`), and
bicheck at each lambda against the linear model at the same lambda, i.e. the lambda = 1 linear
model rescaled (`bi_vs_linear`, signed bicheck - linear). Usage:

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bi_lambda.py [--runs single thresh]
        [--lams 0.1 1 10] [--cases quasi elong]

writes benchmarks/results/bi_lambda.json and bi_lambda.png; one file per run under
benchmarks/results/bi_lambda/ (skipped when present)."""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import numpy as np
from _bi_common import CASES, RES, SEED, machine

import bicheck
import modes
from modes import diagnostics as D
from modes.geometry import excess_length

RUNS = RES / "bi_lambda"
LAMS = (0.1, 1.0, 10.0)
TP_END = {"quasi": 1.5, "elong": 3.0}
N_BI = {"quasi": 160, "elong": 96}
M_REC = {"quasi": 70, "elong": 40}
BI_M = {"quasi": 60, "elong": 40}
SEED_LO, SEED_HI, SEED_RNG = 3, 40, 0
TP_THRESH = 30.0


def s_of(lam: float) -> float:
    """The linear theory's time scale factor (1 + lambda) / 2."""
    return 0.5 * (1.0 + lam)


def _scene(case: str, lam: float, flow: modes.flows.FlowProtocol, t_end: float, M: int,
           shape: modes.scene.InitialShape | None = None) -> modes.Scene:  # fmt: skip
    c = CASES[case]()
    sc = c.scene(flow, M, t_end, False, shape=shape)
    return sc.replace(**{"params.lam": lam})


def _chi(case: str, lam: float) -> float:
    """chi at lambda for the thesis's strain rate: chi_1 * 2 / (1 + lambda)."""
    return CASES[case]().si.chi / s_of(lam)


def _t(case: str, tp_scaled: float, lam: float) -> float:
    """The time (tau) of t'_s = S t / s at lambda."""
    return CASES[case]().that(tp_scaled) * s_of(lam)


def _tps(case: str, lam: float, t: np.ndarray) -> np.ndarray:
    return np.asarray(CASES[case]().tprime(np.asarray(t))) / s_of(lam)


def seeded(p: np.ndarray) -> np.ndarray:
    m = np.arange(2, p.size + 2)
    phase = np.random.default_rng(SEED_RNG).uniform(0.0, 2.0 * np.pi, p.size)
    q = p + np.where((m >= SEED_LO) & (m <= SEED_HI), SEED * np.exp(1j * phase), 0.0)
    return q * math.sqrt(excess_length(p) / excess_length(q))


def _linear(sc: modes.Scene, case: str) -> modes.Result:
    from _studies_common import _run

    c = CASES[case]()
    dt = c.dt(sc.M, "rk2") * s_of(sc.params.lam)  # the rates scale with 1 / s
    return _run(sc, "rk2", dt, save_every=max(1, int(sc.t_end / dt) // 1500))


def _bi_info(r: bicheck.BIResult) -> dict[str, Any]:
    """The step counts and conservation of a bicheck run."""
    return {k: r.info[k] for k in ("n_steps", "n_rejected", "area_drift", "length_drift")}


def run_single(case: str, lam: float, solver: str) -> dict[str, Any]:
    chi = _chi(case, lam)
    t0 = _t(case, 1.0, lam)
    T = _t(case, TP_END[case], lam)
    M = M_REC[case]
    ell = modes.Ellipse(axis_ratio=CASES[case]().axis_ratio)
    pre = _scene(case, lam, modes.Steady(chi=chi), t0, M, ell)
    w = time.perf_counter()
    if solver == "bi":
        r0 = bicheck.simulate(pre, N=N_BI[case] + 32 if case == "quasi" else 128)
        p0 = r0.p[-1]
    else:
        r0 = _linear(pre, case)
        p0 = r0.p[-1]
    post = _scene(case, lam, modes.Steady(chi=-chi), T - t0, M,
                  modes.FromArray(values=tuple(seeded(p0))))  # fmt: skip
    if solver == "bi":
        r = bicheck.simulate(post, N=N_BI[case], M=BI_M[case], save_dt=post.t_end / 1000)
        info = _bi_info(r)
    else:
        r = _linear(post, case)
        info = {}
    wall = time.perf_counter() - w
    t = r.t + t0
    ts, i = D.t_star(t, r.p, t0)
    tp = _tps(case, lam, t)
    return {"kind": "single", "case": case, "lam": lam, "solver": solver, "s": s_of(lam),
            "chi": chi, "status": r.status.name, "wall_s": wall, **info,
            "abs_p2_at_reversal": float(abs(p0[0])),
            "tps_star": float(_tps(case, lam, ts)), "m_star": float(D.dominant_mode(r.p[i])),
            "sigma_min": float(np.min(r.sigma)),
            "series": _series(tp, r.p, r.sigma)}  # fmt: skip


def run_thresh(lam: float, solver: str) -> dict[str, Any]:
    case = "elong"
    c = CASES[case]()
    chi = _chi(case, lam)
    shape = modes.Ellipse(axis_ratio=c.axis_ratio, seed_amplitude=SEED)
    flow = modes.ThresholdReversal(chi=chi, t_first=_t(case, 1.0, lam))
    sc = _scene(case, lam, flow, _t(case, TP_THRESH, lam), 40, shape)
    w = time.perf_counter()
    if solver == "bi":
        r = bicheck.simulate(sc, N=N_BI[case], save_dt=sc.t_end / 3000)
        info = _bi_info(r)
    else:
        r = _linear(sc, case)
        info = {}
    wall = time.perf_counter() - w
    rev = _tps(case, lam, np.asarray(r.reversal_times))
    return {"kind": "thresh", "case": case, "lam": lam, "solver": solver, "s": s_of(lam),
            "chi": chi, "status": r.status.name, "wall_s": wall, **info,
            "reversal_tps": rev.tolist(), "n_reversals": int(rev.size),
            "mean_interval_tps": float(np.mean(np.diff(rev[2:]))) if rev.size > 3 else None,
            "series": _series(_tps(case, lam, r.t), r.p, r.sigma, 3000)}  # fmt: skip


def _series(tp: np.ndarray, p: np.ndarray, sig: np.ndarray, n: int = 600) -> dict[str, list]:
    k = max(1, len(tp) // n)
    return {"tps": tp[::k].tolist(), "p2": np.abs(p[::k, 0]).tolist(),
            "re_p2": p[::k, 0].real.tolist(),
            "m_star": np.atleast_1d(D.dominant_mode(p[::k])).tolist(),
            "sigma": sig[::k].tolist()}  # fmt: skip


def _one(kind: str, case: str, lam: float, solver: str) -> dict:
    name = f"{kind}_{case}_{solver}_lam{lam:g}"
    path = RUNS / f"{name}.json"
    if path.exists():
        return json.loads(path.read_text())
    row = run_single(case, lam, solver) if kind == "single" else run_thresh(lam, solver)
    row["machine"] = machine()
    RUNS.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(row, default=float))
    print({k: v for k, v in row.items() if k not in ("series", "machine", "reversal_tps")},
          flush=True)  # fmt: skip
    return row


def _p2_departure(a: dict, b: dict) -> float:
    """max over t'_s of | |p_2|_a - |p_2|_b | / max |p_2|_b (b interpolated to a's times)."""
    ta, pa = np.array(a["series"]["tps"]), np.array(a["series"]["p2"])
    tb, pb = np.array(b["series"]["tps"]), np.array(b["series"]["p2"])
    w = (ta >= tb[0]) & (ta <= tb[-1])
    return float(np.max(np.abs(pa[w] - np.interp(ta[w], tb, pb))) / np.max(pb))


def report(rows: list[dict]) -> dict:
    out: dict[str, Any] = {"lams": list(LAMS), "departure_from_lam1": [], "machine": machine()}
    by = {(r["kind"], r["case"], r["solver"], r["lam"]): r for r in rows}
    for (kind, case, solver, lam), r in sorted(by.items()):
        ref = by.get((kind, case, solver, 1.0))
        if ref is None or lam == 1.0:
            continue
        d = {"kind": kind, "case": case, "solver": solver, "lam": lam,
             "p2_max_departure": _p2_departure(r, ref)}  # fmt: skip
        if kind == "single":
            for k in ("tps_star", "m_star", "sigma_min"):
                d[f"{k}_rel_diff"] = abs(r[k] - ref[k]) / abs(ref[k])
        else:
            n = min(r["n_reversals"], ref["n_reversals"])
            d["n_reversals"] = [r["n_reversals"], ref["n_reversals"]]
            d["reversal_tps_max_diff"] = float(
                np.max(np.abs(np.array(r["reversal_tps"][:n]) - np.array(ref["reversal_tps"][:n])))
            )
            if r["mean_interval_tps"] and ref["mean_interval_tps"]:
                d["mean_interval_rel_diff"] = abs(r["mean_interval_tps"] - ref["mean_interval_tps"]
                                                  ) / ref["mean_interval_tps"]  # fmt: skip
        out["departure_from_lam1"].append(d)
    # bicheck at each lambda against the linear model at the same lambda (which is the
    # lambda = 1 model rescaled by (1 + lambda) / 2 to round-off: departure_from_lam1)
    out["bi_vs_linear"] = []
    for (kind, case, solver, lam), r in sorted(by.items()):
        lin = by.get((kind, case, "linear", lam))
        if solver != "bi" or lin is None:
            continue
        d = {"kind": kind, "case": case, "lam": lam, "p2_max_departure": _p2_departure(r, lin)}
        if kind == "single":
            for k in ("tps_star", "m_star", "sigma_min"):
                d[f"{k}_rel_diff"] = (r[k] - lin[k]) / abs(lin[k])  # signed: bi - linear
        else:
            d["n_reversals"] = [r["n_reversals"], lin["n_reversals"]]
            if r["mean_interval_tps"] and lin["mean_interval_tps"]:
                d["mean_interval_rel_diff"] = (r["mean_interval_tps"] - lin["mean_interval_tps"]
                                               ) / lin["mean_interval_tps"]  # fmt: skip
        out["bi_vs_linear"].append(d)
    out["runs"] = [{k: v for k, v in r.items() if k != "series"} for r in rows]
    return out


def plot(rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(4, 3, figsize=(15, 14.5))
    col = {0.1: "C0", 1.0: "k", 10.0: "C3"}
    panels = [("single", "quasi"), ("single", "elong"), ("thresh", "elong")]
    for i, (kind, case) in enumerate(panels):
        for r in rows:
            if r["kind"] != kind or r["case"] != case:
                continue
            s = r["series"]
            ls = "-" if r["solver"] == "bi" else ":"
            lab = f"{'bicheck' if r['solver'] == 'bi' else 'linear'} lambda={r['lam']:g}"
            c = col.get(r["lam"], "C2")
            ax[i, 0].semilogy(s["tps"], s["p2"], ls, color=c, lw=1, label=lab)
            y = s["m_star"] if kind == "single" else s["re_p2"]
            ax[i, 1].plot(s["tps"], y, ls, color=c, lw=1, label=lab)
            ax[i, 2].plot(s["tps"], s["sigma"], ls, color=c, lw=1, label=lab)
        name = {"quasi": "quasi-circular 0.8", "elong": "elongated 0.4"}[case]
        what = "single reversal (seeded at it)" if kind == "single" else "threshold reversals"
        ax[i, 0].set_title(f"{name}, {what}: |p_2|")
        ax[i, 1].set_title("m*" if kind == "single" else "Re p_2")
        ax[i, 2].set_title("mean tension sigma")
        ax[i, 2].set_yscale("symlog", linthresh=10)
        for a in ax[i]:
            a.set_xlabel("t'_s = S t / ((1 + lambda) / 2)")
            a.legend(fontsize=6)
    # where the rescaling breaks: the threshold runs' reversal intervals and the shift of each
    # reversal against lambda = 1 (the rescaled linear model: the same at every lambda)
    ref = {r["solver"]: r for r in rows if r["kind"] == "thresh" and r["lam"] == 1.0}
    for r in rows:
        if r["kind"] != "thresh":
            continue
        ls = "-" if r["solver"] == "bi" else ":"
        lab = f"{'bicheck' if r['solver'] == 'bi' else 'linear'} lambda={r['lam']:g}"
        c = col.get(r["lam"], "C2")
        rev = np.array(r["reversal_tps"])
        ax[3, 0].plot(rev[2:], np.diff(rev)[1:], ls, marker=".", color=c, lw=1, ms=3, label=lab)
        q = np.array(ref[r["solver"]]["reversal_tps"]) if r["solver"] in ref else None
        if q is not None and r["lam"] != 1.0:
            n = min(rev.size, q.size)
            ax[3, 1].plot(q[:n], rev[:n] - q[:n], ls, marker=".", color=c, lw=1, ms=3, label=lab)
    ax[3, 0].set_title("threshold runs: interval between reversals (t'_s)")
    ax[3, 0].set_xlabel("t'_s of the reversal")
    ax[3, 1].set_title("threshold runs: k-th reversal time minus lambda = 1's")
    ax[3, 1].set_xlabel("t'_s of lambda = 1's k-th reversal")
    ax[3, 1].axhline(0.0, color="0.6", lw=0.5)
    for a in ax[3, :2]:
        a.legend(fontsize=6)
    ax[3, 2].axis("off")
    fig.suptitle("lambda at fixed strain rate, time scaled by (1 + lambda)/2: the linear "
                 "theory's curves coincide; bicheck's show where the rescaling breaks")  # fmt: skip
    fig.tight_layout()
    fig.savefig(RES / "bi_lambda.png", dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", nargs="+", default=["single", "thresh"])
    ap.add_argument("--lams", type=float, nargs="+", default=list(LAMS))
    ap.add_argument("--cases", nargs="+", default=["quasi", "elong"])
    ap.add_argument("--solvers", nargs="+", default=["linear", "bi"])
    a = ap.parse_args()
    m0 = machine()
    rows = []
    for solver in a.solvers:
        for lam in a.lams:
            if "single" in a.runs:
                rows += [_one("single", case, lam, solver) for case in a.cases]
            if "thresh" in a.runs:
                rows.append(_one("thresh", "elong", lam, solver))
    rows = [json.loads(p.read_text()) for p in sorted(RUNS.glob("*.json"))]
    out = report(rows)
    out["machine_start"] = m0
    (RES / "bi_lambda.json").write_text(json.dumps(out, indent=1, default=float) + "\n")
    plot(rows)
    for d in out["departure_from_lam1"]:
        print(d)


if __name__ == "__main__":
    main()
