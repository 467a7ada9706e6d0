"""Study 4: period between tension peaks against C_h (thesis Fig 4.10; docs/studies.md 4)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from _studies_common import (
    CH_THESIS,
    PERIOD_READINGS,
    THESIS,
    ThresholdChoice,
    _plt,
    elong,
    fit_table,
    fname,
    inclination_deg,
    peak_times,
    period_events,
    period_readings,
    periods,
    run_columns,
    series_of,
    sizes_for,
    stages,
    threshold_specs,
)
from study_threshold import _fold

import modes


# --------------------------------------------------------------------------------------------
# study 4: period between tension peaks against C_h (Fig 4.10)
# --------------------------------------------------------------------------------------------
def study_period(out: Path, size: str, choice: ThresholdChoice, ctx: Any) -> dict[str, Any]:
    z = sizes_for("period-vs-ch", size, ctx.solver)
    M, tp_end, n_sto = z["M"], z["tp_end"], z["n_sto"]
    case = elong(4.0)
    chs = tuple(getattr(ctx, "ch_subset", None) or z.get("ch", CH_THESIS))
    rows, trace, events, timing = [], [], [], {}
    plan = {}
    for ch in chs:
        det, sto = threshold_specs(ctx, "period-vs-ch", case, ch, choice, M, tp_end, n_sto,
                                   20_000, 4000 + ch, settings=z.get("settings"),
                                   tp_end_det=z.get("tp_end_det"))  # fmt: skip
        plan[ch] = [("det", 0, det)] + [("sto", r.realization, r) for r in sto]
        if z.get("tp_end_asym"):  # deterministic, asymmetric seed (odd modes, Im p_2)
            asym = threshold_specs(ctx, "period-vs-ch", case, ch, choice, M, tp_end, 0, 20_000,
                                   0, symmetric=False, settings=z.get("settings"),
                                   tp_end_det=z["tp_end_asym"])[0]  # fmt: skip
            plan[ch].insert(1, ("det_asym", 0, asym))
    results = ctx.run([r for v in plan.values() for _, _, r in v])
    for ch in chs:
        frac = choice.fraction(case, ch, M)
        done = [results[r.key] for _, _, r in plan[ch] if results[r.key] is not None]
        timing[f"C_h={ch}_s"] = sum(r.wall_time_s or 0.0 for r in done)
        for kind, k, run in plan[ch]:
            res = results[run.key]
            cols = run_columns(run, res, ctx)
            head = {"C_h_thesis": ch, "threshold_fraction": frac,
                    "p2_threshold": choice.p2(case, ch, M), "rule": choice.rule,
                    "unit": choice.unit, "kind": kind, "realization": k, "M": M}  # fmt: skip
            if res is None or not res.ok:  # reported with its status, counted nowhere
                rows.append({**head, **cols})
                continue
            s = series_of(res)
            skip = run.tp_end / 3  # the transient of the first reversals left out
            take = stages(case, s, window_prime=2.0)["t_prime_p2_takes_over"]
            if kind == "det_asym" and np.isfinite(take):
                # the 45-degree state only: after p_2 took over for good (if later than t'/3)
                skip = max(skip, take)
            tp = np.asarray(case.tprime(s.t))
            late = np.nonzero(tp > skip)[0]
            ang = _fold(inclination_deg(s.p[late[:: max(1, late.size // 2000)]]))
            pr = periods(case, s, skip_prime=skip)
            rd = period_readings(case, s, skip_prime=skip)
            rows.append({**head, **pr, "wall_s": s.wall, **cols,
                         **{f"reading_{q}": v for q, v in rd.items()},
                         "period_skip_prime": skip, "t_prime_p2_takes_over": take,
                         "incl_after_skip_mean_deg": float(ang.mean()),
                         "incl_after_skip_p5_deg": float(np.percentile(ang, 5)),
                         "incl_after_skip_p95_deg": float(np.percentile(ang, 95))})  # fmt: skip
            events += [{"C_h_thesis": ch, "kind": kind, "realization": k, "seed": run.seed,
                        "solver": run.solver, **e}
                       for e in period_events(case, s, skip_prime=skip)]  # fmt: skip
            keep = tp > 1.5  # the trace (Fig 4.10 a-d) from just after the first reversal
            tpk = peak_times(tp[keep], s.sigma_avg[keep])
            for a, p in zip(tpk[1:], np.diff(tpk), strict=True):
                trace.append(
                    {"C_h_thesis": ch, "kind": kind, "realization": k, "t_prime": a, "period": p}
                )
    df = pd.DataFrame(rows)
    df.to_csv(out / fname(ctx, "period_vs_ch.csv"), index=False)
    tr = pd.DataFrame(trace, columns=["C_h_thesis", "kind", "realization", "t_prime", "period"])
    tr.to_csv(out / fname(ctx, "period_vs_ch_trace.csv"), index=False)
    pd.DataFrame(events).to_csv(out / fname(ctx, "period_vs_ch_events.csv"), index=False)
    ok = df[df.status == "OK"].reindex(
        columns=list(df.columns) + [c for c in ("period_peaks_mean", "reversal_interval_mean")
                                    if c not in df.columns])  # fmt: skip
    readings = reading_table(ok)
    agg = (
        ok.groupby(["C_h_thesis", "kind"])
        .period_peaks_mean.agg(["mean", "min", "max"])
        .reset_index()
    )
    rev = ok.groupby(["C_h_thesis", "kind"]).reversal_interval_mean.agg(["mean", "min", "max"])
    agg = agg.join(rev.add_prefix("rev_").reset_index(drop=True))
    plt = _plt()
    fig, ax = plt.subplots(1, 5, figsize=(20, 4))
    for j, ch in enumerate(CH_THESIS):
        g = tr[tr.C_h_thesis == ch]
        for (kind, _k), h in g.groupby(["kind", "realization"]):
            ax[j].plot(
                h.t_prime,
                h.period,
                ".",
                ms=2,
                color=KIND_COLOR[kind],
                alpha=0.4 if kind == "sto" else 1,
            )
        ax[j].set_title(f"C_h = {ch} (f = {choice.fraction(case, ch, M):.3g}): period vs t'")
        ax[j].set_xlabel("t'")
    th = THESIS["period_vs_ch"]
    d = agg[agg.kind == "det"]
    s_ = agg[agg.kind == "sto"]
    ax[4].plot(d.C_h_thesis, d["mean"], "o-", color="C0", label=f"{ctx.solver} det")
    ax[4].errorbar(
        s_.C_h_thesis,
        s_["mean"],
        yerr=[s_["mean"] - s_["min"], s_["max"] - s_["mean"]],
        fmt="s-",
        color="C3",
        capsize=3,
        label=f"{ctx.solver} sto ({n_sto})",
    )
    lab = ctx.solver
    ax[4].plot(d.C_h_thesis, d["rev_mean"], "+:", color="C0", ms=10, label=f"{lab} det, reversals")
    ax[4].plot(s_.C_h_thesis, s_["rev_mean"], "x:", color="C3", ms=8, label=f"{lab} sto, reversals")
    a_ = agg[agg.kind == "det_asym"]
    if len(a_):
        ax[4].plot(a_.C_h_thesis, a_["mean"], "^-", color=KIND_COLOR["det_asym"],
                   label=f"{lab} det, asymmetric seed (45-degree state)")  # fmt: skip
    ax[4].plot(th["C_h"], th["det"], "o--", color="C0", mfc="none", label="thesis det (IB)")
    ax[4].plot(th["C_h"], th["sto"], "s--", color="C3", mfc="none", label="thesis sto (IB)")
    ax[4].set_xlabel(
        f"C_h (rule {choice.rule}; unit {modes.flows.THRESHOLD_UNITS[choice.unit].label})"
    )
    ax[4].set_ylabel("period between tension peaks, t'")
    ax[4].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / fname(ctx, "period_vs_ch.png"), dpi=100)
    plt.close(fig)
    return {
        "sizes": {
            "M": M,
            "t_prime_end": tp_end,
            "t_prime_end_asym": z.get("tp_end_asym"),
            "n_stochastic": n_sto,
            "fractions": [choice.fraction(case, c, M) for c in CH_THESIS],
            **choice.describe(),
        },
        "timing_s": timing,
        "table": agg.to_dict(orient="records"),
        "readings": readings,
        "readings_C_h": list(CH_THESIS),
    }


KIND_COLOR = {"det": "C0", "det_asym": "C2", "sto": "C3"}


def reading_table(ok: pd.DataFrame) -> dict[str, Any]:
    """For each reading of the period (PERIOD_READINGS) and kind: the mean, min and max over the
    OK runs at every C_h, and how it fits the thesis's row (fit_table); the alternation of the
    tension peaks (alt_ratio, alt_rel, peaks per reversal) per C_h. docs/studies.md 4b."""
    th = THESIS["period_vs_ch"]
    out: dict[str, Any] = {}
    for kind in ("det", "det_asym", "sto"):
        g = ok[ok.kind == kind]
        if g.empty:
            continue
        for q in PERIOD_READINGS:
            col = f"reading_{q}"
            by = g.groupby("C_h_thesis")[col]
            vals = np.array([by.mean().get(c, np.nan) for c in CH_THESIS], dtype=float)
            out[f"{kind}/{q}"] = {
                "mean": vals.tolist(),
                "min": [float(by.min().get(c, np.nan)) for c in CH_THESIS],
                "max": [float(by.max().get(c, np.nan)) for c in CH_THESIS],
                "n": [int(by.count().get(c, 0)) for c in CH_THESIS],
                # det_asym (the 45-degree state) against the stochastic row (the hypothesis of
                # docs/studies.md 4b), and against the deterministic one in "vs_det"
                "thesis": th["sto" if kind == "det_asym" else kind],
                **fit_table(vals, np.array(th["sto" if kind == "det_asym" else kind], float)),
                **(
                    {"vs_det": fit_table(vals, np.array(th["det"], dtype=float))}
                    if kind == "det_asym"
                    else {}
                ),
            }
        alt_cols = ["reading_alt_ratio", "reading_alt_rel", "reading_peaks_per_reversal"]
        alt = g.groupby("C_h_thesis")[alt_cols].agg(["mean", "min", "max"])
        out[f"{kind}/alternation"] = {
            f"{c}/{stat}": [float(alt[(c, stat)].get(ch, np.nan)) for ch in CH_THESIS]
            for c in alt_cols
            for stat in ("mean", "min", "max")
        }  # fmt: skip
    return out
