"""Study 2: periodic |p_2|-threshold reversals (thesis Figs 3.6-3.25; docs/studies.md 2)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from _studies_common import (
    PERIOD_READINGS,
    SEED,
    THESIS,
    THESIS_MSTAR_TP,
    ThresholdChoice,
    _plt,
    _thin,
    axial,
    elong,
    fname,
    inclination_deg,
    period_events,
    period_readings,
    quasi,
    reversing_mean,
    run_columns,
    series_of,
    sizes_for,
    stages,
    threshold_specs,
    window_mean,
)

from modes import diagnostics as D
from modes.geometry import excess_length


# --------------------------------------------------------------------------------------------
# study 2: periodic threshold reversals (Figs 3.6-3.25)
# --------------------------------------------------------------------------------------------
def study_threshold(out: Path, size: str, choice: ThresholdChoice, ctx: Any) -> dict[str, Any]:
    z = sizes_for("threshold", size, ctx.solver)
    M, tp_end, n_sto, n_frames = z["M"], z["tp_end"], z["n_sto"], z["n_frames"]
    rows, incl_rows, series, timing, events = [], [], [], {}, []
    pooled: dict[tuple[str, str], list[np.ndarray]] = {}
    fracs: dict[str, float] = {}
    cases = [c for c in (quasi(), elong()) if c.name in z.get("cases", ("quasi", "elong"))]
    plan: dict[str, list[tuple[str, int, Any]]] = {}
    for case in cases:
        fracs[case.name] = choice.fraction(case, 100, M)
        det, sto = threshold_specs(ctx, "threshold", case, 100, choice, M, tp_end, n_sto,
                                   n_frames, 2000, settings=z.get("settings"),
                                   tp_end_det=z.get("tp_end_det"))  # fmt: skip
        runs = [("det", 0, det)]
        if case.name in z["asym"]:  # deterministic, asymmetric seed (odd modes, Im p_2)
            asym = threshold_specs(ctx, "threshold", case, 100, choice, M, tp_end, 0, n_frames,
                                   0, symmetric=False, settings=z.get("settings"),
                                   tp_end_det=z.get("tp_end_det"))[0]  # fmt: skip
            runs.append(("det_asym", 0, asym))
        plan[case.name] = runs + [("sto", r.realization, r) for r in sto]
    results = ctx.run([r for v in plan.values() for _, _, r in v])
    for case in cases:
        timing[f"{case.name}_s"] = sum(
            (results[r.key].wall_time_s or 0.0) for _, _, r in plan[case.name]
            if results[r.key] is not None
        )  # fmt: skip
        frac = fracs[case.name]
        for kind, k, run in plan[case.name]:
            res = results[run.key]
            cols = run_columns(run, res, ctx)
            if res is None or not res.ok:  # reported with its status, counted nowhere
                rows.append({"case": case.name, "kind": kind, "realization": k, **cols})
                continue
            s = series_of(res)
            tp_end = run.tp_end  # this run's window (a nonlinear solver's det runs are shorter)
            tp = np.asarray(case.tprime(s.t))
            stg = stages(case, s, window_prime=2.0)
            last = tp >= 0.9 * tp_end
            idx_last = np.nonzero(last)[0][:: max(1, last.sum() // 400)]
            ang = inclination_deg(s.p[idx_last])
            if res.ok and kind == "sto":
                pooled.setdefault((case.name, kind), []).append(_fold(ang))
            ms = D.dominant_mode(s.p)
            # the angle over the 5 t' before the last reversal: the p_2-dominated reversing
            # stage, before |p_2| locks above C_h and the flow stops reversing
            t_last = float(case.tprime(s.reversals[-1])) if s.reversals.size else tp[-1]
            w = np.nonzero((tp > t_last - 5.0) & (tp <= t_last))[0]
            ang_rev = inclination_deg(s.p[w[:: max(1, w.size // 200)]])
            # the conserved length: the linear model's quadratic Delta of its modes, a nonlinear
            # solver's measured L / R - 2 pi
            drift = excess_length(s.p) if run.solver == "linear" else np.asarray(res.delta)
            # the period readings at C_h = 100 (docs/studies.md 4b) over the last two thirds
            skip = tp_end / 3
            rd = period_readings(case, s, skip_prime=skip)
            events += [{"case": case.name, "kind": kind, "realization": k, "seed": run.seed,
                        "solver": run.solver, **e}
                       for e in period_events(case, s, skip_prime=skip)]  # fmt: skip
            row = {
                "case": case.name,
                "kind": kind,
                "realization": k,
                "C_h_thesis": 100,
                "threshold_fraction": frac,
                "rule": choice.rule,
                "unit": choice.unit,
                "M": M,
                **{q: v for q, v in stg.items() if q != "dominant"},
                "n_reversals": int(s.reversals.size),
                "t_prime_last_reversal": float(case.tprime(s.reversals[-1]))
                if s.reversals.size
                else float("nan"),
                "final_p2_over_max": float(abs(s.p[-1, 0]) / math.sqrt(excess_length(s.p[0]) / 3)),
                "m_star_t1_5": float(ms[min(int(np.searchsorted(tp, 1.5)), ms.size - 1)]),
                **{f"m_star_tp{x:g}": window_mean(tp, ms, x) for x in THESIS_MSTAR_TP},
                **{
                    f"mean_abs_p{m}_reversing": reversing_mean(tp, s.p[:, m - 2], t_last)
                    for m in (2, 3, 4)
                },
                "m_star_final": float(ms[-1]),
                "incl_final_deg": float(ang[-1]),
                "incl_last10pct_mean_deg": float(np.mean(ang)),
                "incl_last10pct_min_deg": float(np.min(ang)),
                "incl_last10pct_max_deg": float(np.max(ang)),
                "incl_before_last_rev_mean_deg": float(np.mean(ang_rev)),
                "incl_before_last_rev_axial_deg": axial(ang_rev)[0],
                "incl_before_last_rev_axial_R": axial(ang_rev)[1],
                "incl_before_last_rev_min_deg": float(np.min(ang_rev)),
                "incl_before_last_rev_max_deg": float(np.max(ang_rev)),
                "locked": bool(t_last < 0.95 * tp_end),
                "delta_drift": float((drift.max() - drift.min()) / drift.max()),
                "wall_s": s.wall,
                "period_skip_prime": skip,
                **{f"reading_{q}": v for q, v in rd.items()},
                **cols,
            }
            rows.append(row)
            if k == 0:
                series.append(_series_frame(case, kind, s, stg["dominant"], ms))
            incl_rows.append(
                {
                    "case": case.name,
                    "kind": kind,
                    "realization": k,
                    "incl_final_deg": row["incl_final_deg"],
                    "abs_incl_final_deg": abs(row["incl_final_deg"]),
                    "incl_before_last_rev_deg": row["incl_before_last_rev_axial_deg"],
                    "incl_before_last_rev_R": row["incl_before_last_rev_axial_R"],
                    "locked": row["locked"],
                }
            )
    df = pd.DataFrame(rows)
    df.to_csv(out / fname(ctx, "threshold.csv"), index=False)
    inc = pd.DataFrame(incl_rows, columns=INCL_COLUMNS)
    inc.to_csv(out / fname(ctx, "threshold_inclination.csv"), index=False)
    ser = (pd.concat(series, ignore_index=True) if series
           else pd.DataFrame(columns=["case", "kind", "t_prime", "p2", "p3", "p4", "sigma", "chi",
                                      "m_star", "incl_deg", "dominant_low_mode"]))  # fmt: skip
    ser.to_csv(out / fname(ctx, "threshold_series.csv"), index=False)
    pd.DataFrame(events).to_csv(out / fname(ctx, "threshold_events.csv"), index=False)
    _plot_threshold(out / fname(ctx, "threshold.png"), ser, inc, fracs, ctx.solver)
    agg = {}
    stages_agg = _stage_summary(df)
    for (c, k), g in inc.groupby(["case", "kind"]):
        b = g.incl_before_last_rev_deg
        agg[f"{c}/{k}"] = {
            "n": len(g),
            "n_locked": int(g.locked.sum()),
            "final_mean_deg": g.incl_final_deg.mean(),
            "final_std_deg": g.incl_final_deg.std(),
            "final_mean_abs_deg": g.abs_incl_final_deg.mean(),
            "before_last_rev_axial_mean_abs_deg": b.abs().mean(),
            "before_last_rev_axial_std_abs_deg": b.abs().std(),
            "before_last_rev_R_mean": g.incl_before_last_rev_R.mean(),
            **_angle_distribution(g, pooled.get((c, k), [])),
        }
    return {
        "sizes": {
            "M": M,
            "t_prime_end": z["tp_end"],
            "t_prime_end_det": z.get("tp_end_det", z["tp_end"]),
            "n_stochastic": n_sto,
            "C_h_thesis": 100,
            "threshold_fraction": fracs,
            "seed": SEED,
            **choice.describe(),
        },
        "timing_s": timing,
        "final_inclination": agg,
        "stages": stages_agg,
        "period_readings_C_h100": _period_summary(df),
    }


def _period_summary(df: pd.DataFrame) -> dict[str, Any]:
    """Per vesicle and kind, over the OK runs: every period reading at C_h = 100 (mean, min,
    max, n over the runs) and the peaks' alternation, with the thesis's C_h = 100 entry of its
    chapter-4 table (elongated vesicle; docs/studies.md 4b)."""
    th = THESIS["period_vs_ch"]
    out: dict[str, Any] = {}
    if "reading_peak_every" not in df.columns:
        return out
    for (c, k), g in df[df.status == "OK"].groupby(["case", "kind"]):
        d: dict[str, Any] = {"n_ok": len(g)}
        for q in (*PERIOD_READINGS, "alt_ratio", "alt_rel", "peaks_per_reversal"):
            v = g[f"reading_{q}"].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            d[q] = ({"n": int(v.size), "mean": float(v.mean()), "min": float(v.min()),
                     "max": float(v.max())} if v.size else {"n": 0})  # fmt: skip
        if c == "elong":
            d["thesis_C_h100"] = th["det" if k.startswith("det") else "sto"][2]
        out[f"{c}/{k}"] = d
    return out


def _angle_distribution(g: pd.DataFrame, pooled: list[np.ndarray]) -> dict[str, Any]:
    """The final-angle distribution over the realizations of one group (the thesis: normal,
    mean 44.99 deg, oscillating in 38-51 deg): mean, std and range of the final |angle| of
    each realization, Shapiro-Wilk on them (n realizations: weak for n < 8, stated), and the
    same of the pooled |angle| samples of the last 10 % of every run (correlated in time: the
    p-value is not that of independent draws), with their 5-95 % band."""
    from scipy.stats import shapiro

    fin = _fold(g.incl_final_deg.to_numpy())
    out: dict[str, Any] = {"final_abs_n": int(fin.size)}
    if fin.size:
        sd = float(fin.std(ddof=1)) if fin.size > 1 else float("nan")
        out.update(final_abs_mean_deg=float(fin.mean()), final_abs_std_deg=sd,
                   final_abs_min_deg=float(fin.min()),
                   final_abs_max_deg=float(fin.max()))  # fmt: skip
    if fin.size >= 3:
        w, p = shapiro(fin)
        out.update(final_abs_shapiro_W=float(w), final_abs_shapiro_p=float(p))
    if pooled:
        a = np.concatenate(pooled)
        w, p = shapiro(a[:: max(1, a.size // 5000)])
        out.update(pooled_n=int(a.size), pooled_mean_deg=float(a.mean()),
                   pooled_std_deg=float(a.std(ddof=1)),
                   pooled_p5_deg=float(np.percentile(a, 5)),
                   pooled_p95_deg=float(np.percentile(a, 95)),
                   pooled_min_deg=float(a.min()), pooled_max_deg=float(a.max()),
                   pooled_shapiro_W=float(w), pooled_shapiro_p=float(p))  # fmt: skip
    return out


def _stage_summary(df: pd.DataFrame) -> dict[str, Any]:
    """Per vesicle and kind, over the OK runs: how many runs had each stage-2 mode, when stage
    2 started and when p_2 took over for good (t'; how many runs it did by the end), and the
    statuses of the runs not counted."""
    out: dict[str, Any] = {}
    for (c, k), g in df.groupby(["case", "kind"]):
        ok = g[g.status == "OK"]
        st = g.status.value_counts().to_dict()
        d: dict[str, Any] = {"n_ok": len(ok), "statuses": {str(a): int(b) for a, b in st.items()}}
        if len(ok) and "stage2_mode" in ok.columns:
            vc = ok.stage2_mode.value_counts().sort_index()
            d["stage2_mode_counts"] = {str(int(m)): int(n) for m, n in vc.items()}
            for col, name in (("t_prime_stage2_start", "stage2_start"),
                              ("t_prime_p2_takes_over", "p2_takes_over")):  # fmt: skip
                v = ok[col].to_numpy(dtype=float)
                f = v[np.isfinite(v)]
                d[f"{name}_n"] = int(f.size)
                if f.size:
                    d[f"{name}_min"], d[f"{name}_median"], d[f"{name}_max"] = (
                        float(f.min()), float(np.median(f)), float(f.max()))  # fmt: skip
        out[f"{c}/{k}"] = d
    return out


INCL_COLUMNS = ["case", "kind", "realization", "incl_final_deg", "abs_incl_final_deg",
                "incl_before_last_rev_deg", "incl_before_last_rev_R", "locked"]  # fmt: skip


def _series_frame(case: Any, kind: str, s: Any, dominant: np.ndarray,
                  ms: np.ndarray) -> pd.DataFrame:  # fmt: skip
    tp = np.asarray(case.tprime(s.t))
    idx = _thin(s.t.size, 3000)
    return pd.DataFrame(
        {
            "case": case.name,
            "kind": kind,
            "t_prime": tp[idx],
            "p2": np.abs(s.p[idx, 0]),
            "p3": np.abs(s.p[idx, 1]),
            "p4": np.abs(s.p[idx, 2]),
            "sigma": s.sigma[idx],
            "chi": s.chi[idx],
            "m_star": ms[idx],
            "incl_deg": inclination_deg(s.p[idx]),
            "dominant_low_mode": dominant[idx],
        }
    )


def _fold(deg: pd.Series | np.ndarray) -> np.ndarray:
    """The angle between an axis and the x axis, in [0, 90] deg (+45 and -45 both 45)."""
    a = np.asarray(deg, dtype=float) % 180.0
    return np.minimum(a, 180.0 - a)


def _wrap(deg: pd.Series | np.ndarray) -> np.ndarray:
    """Angles of an axis (period 180 deg) shown in [-45, 135): +-90 are the same axis."""
    return (np.asarray(deg) + 45.0) % 180.0 - 45.0


def _plot_threshold(
    path: Path, ser: pd.DataFrame, inc: pd.DataFrame, fracs: dict[str, float], solver: str
) -> None:
    plt = _plt()
    panels = [
        ("quasi", "det"),
        ("quasi", "det_asym"),
        ("quasi", "sto"),
        ("elong", "det"),
        ("elong", "det_asym"),
    ]
    panels = [(c, k) for c, k in panels if ((ser.case == c) & (ser.kind == k)).any()]
    # no OK run to show (a --stored-only table of runs not yet made): one empty column
    fig, ax = plt.subplots(4, max(1, len(panels)), figsize=(5.6 * max(1, len(panels)), 13),
                           squeeze=False)  # fmt: skip
    for col, (case, kind) in enumerate(panels):
        g = ser[(ser.case == case) & (ser.kind == kind)]
        for m, c in ((2, "C0"), (3, "C1"), (4, "C2")):
            ax[0, col].semilogy(g.t_prime, g[f"p{m}"], color=c, lw=0.6, label=f"|p{m}|")
        ax[0, col].set_ylim(1e-12, 2)
        ax[0, col].set_title(
            f"{solver}: {case} {kind}: low modes (C_h = 100 -> f = {fracs[case]:.3g})"
        )
        ax[1, col].plot(g.t_prime, g.sigma, lw=0.4)
        ax[1, col].set_yscale("symlog", linthresh=10)
        ax[1, col].set_title("tension sigma")
        ax[2, col].plot(g.t_prime, g.m_star, lw=0.6)
        ax[2, col].set_title("m*(t')")
        ax[3, col].plot(g.t_prime, _wrap(g.incl_deg), lw=0.6)
        ax[3, col].axhline(45, color="k", lw=0.5, ls="--")
        ax[3, col].axhline(-45, color="k", lw=0.5, ls="--")
        ax[3, col].set_title("inclination angle (deg, axis: shown in [-45, 135))")
        ax[0, col].legend(fontsize=7)
        for a in ax[:, col]:
            a.set_xlabel("t' = S t")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(2, 3, figsize=(15, 7))
    g = ser[(ser.case == "elong") & (ser.kind == "sto")]
    for m, c in ((2, "C0"), (3, "C1"), (4, "C2")):
        ax[0, 0].semilogy(g.t_prime, g[f"p{m}"], color=c, lw=0.6, label=f"|p{m}|")
    ax[0, 0].legend(fontsize=7)
    ax[0, 0].set_title(f"{solver}: elong sto: low modes")
    ax[0, 1].plot(g.t_prime, g.sigma, lw=0.4)
    ax[0, 1].set_yscale("symlog", linthresh=10)
    ax[0, 1].set_title("elong sto: tension")
    ax[0, 2].plot(g.t_prime, g.m_star, lw=0.6)
    ax[0, 2].set_title("elong sto: m*(t') (thesis Fig 3.24)")
    ax[1, 0].plot(g.t_prime, _wrap(g.incl_deg), lw=0.6)
    ax[1, 0].axhline(45, color="k", lw=0.5, ls="--")
    ax[1, 0].axhline(-45, color="k", lw=0.5, ls="--")
    ax[1, 0].set_title("elong sto: inclination (deg) (thesis Fig 3.25a)")
    for j, case in enumerate(("quasi", "elong")):
        g = inc[(inc.case == case) & (inc.kind == "sto")]
        v = _wrap(g.incl_final_deg)
        bins = np.arange(-45, 136, 7.5)
        ax[1, 1 + j].hist(v, bins=bins, color="C3", alpha=0.6, label="at the end of the run")
        ax[1, 1 + j].hist(
            _wrap(g.incl_before_last_rev_deg),
            bins=bins,
            color="C0",
            alpha=0.6,
            label="mean over 5 t' before the last reversal",
        )
        ax[1, 1 + j].legend(fontsize=7)
        ax[1, 1 + j].axvline(45, color="k", ls="--", lw=0.7)
        ax[1, 1 + j].axvline(-45, color="k", ls="--", lw=0.7)
        ax[1, 1 + j].set_title(f"{case}: final inclination over {len(v)} realizations")
        ax[1, 1 + j].set_xlabel("deg")
    fig.tight_layout()
    # beside the study's figure, with its solver and suffix: threshold[_SOLVER][_SUFFIX].png ->
    # threshold_inclination[_SOLVER][_SUFFIX].png
    fig.savefig(path.with_name(path.name.replace("threshold", "threshold_inclination", 1)), dpi=100)
    plt.close(fig)
