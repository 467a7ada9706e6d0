"""Study 4: period between tension peaks against C_h (thesis Fig 4.10; docs/studies.md 4)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from _studies_common import (
    CH_THESIS,
    SIZES,
    THESIS,
    ThresholdChoice,
    _plt,
    elong,
    peak_times,
    periods,
    threshold_runs,
)

import modes


# --------------------------------------------------------------------------------------------
# study 4: period between tension peaks against C_h (Fig 4.10)
# --------------------------------------------------------------------------------------------
def study_period(out: Path, size: str, choice: ThresholdChoice) -> dict[str, Any]:
    z = SIZES["period-vs-ch"][size]
    M, tp_end, n_sto = z["M"], z["tp_end"], z["n_sto"]
    case = elong(4.0)
    rows, trace, timing = [], [], {}
    for ch in CH_THESIS:
        frac = choice.fraction(case, ch, M)
        t1 = time.perf_counter()
        det, sto = threshold_runs(case, ch, choice, M, tp_end, n_sto, 20_000, 4000 + ch)
        timing[f"C_h={ch}_s"] = time.perf_counter() - t1
        for kind, k, s in [("det", 0, det)] + [("sto", k, s) for k, s in enumerate(sto)]:
            pr = periods(case, s, skip_prime=tp_end / 3)
            rows.append(
                {
                    "C_h_thesis": ch,
                    "threshold_fraction": frac,
                    "p2_threshold": choice.p2(case, ch, M),
                    "rule": choice.rule,
                    "unit": choice.unit,
                    "kind": kind,
                    "realization": k,
                    "M": M,
                    **pr,
                    "wall_s": s.wall,
                }
            )
            tp = np.asarray(case.tprime(s.t))
            keep = tp > 1.5  # the trace (Fig 4.10 a-d) from just after the first reversal
            tpk = peak_times(tp[keep], s.sigma_avg[keep])
            for a, p in zip(tpk[1:], np.diff(tpk), strict=True):
                trace.append(
                    {"C_h_thesis": ch, "kind": kind, "realization": k, "t_prime": a, "period": p}
                )
    df = pd.DataFrame(rows)
    df.to_csv(out / "period_vs_ch.csv", index=False)
    tr = pd.DataFrame(trace)
    tr.to_csv(out / "period_vs_ch_trace.csv", index=False)
    agg = (
        df.groupby(["C_h_thesis", "kind"])
        .period_peaks_mean.agg(["mean", "min", "max"])
        .reset_index()
    )
    rev = df.groupby(["C_h_thesis", "kind"]).reversal_interval_mean.agg(["mean", "min", "max"])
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
                color="C0" if kind == "det" else "C3",
                alpha=1 if kind == "det" else 0.4,
            )
        ax[j].set_title(f"C_h = {ch} (f = {choice.fraction(case, ch, M):.3g}): period vs t'")
        ax[j].set_xlabel("t'")
    th = THESIS["period_vs_ch"]
    d = agg[agg.kind == "det"]
    s_ = agg[agg.kind == "sto"]
    ax[4].plot(d.C_h_thesis, d["mean"], "o-", color="C0", label="linear det")
    ax[4].errorbar(
        s_.C_h_thesis,
        s_["mean"],
        yerr=[s_["mean"] - s_["min"], s_["max"] - s_["mean"]],
        fmt="s-",
        color="C3",
        capsize=3,
        label=f"linear sto ({n_sto})",
    )
    ax[4].plot(d.C_h_thesis, d["rev_mean"], "+:", color="C0", ms=10, label="linear det, reversals")
    ax[4].plot(s_.C_h_thesis, s_["rev_mean"], "x:", color="C3", ms=8, label="linear sto, reversals")
    ax[4].plot(th["C_h"], th["det"], "o--", color="C0", mfc="none", label="thesis det (IB)")
    ax[4].plot(th["C_h"], th["sto"], "s--", color="C3", mfc="none", label="thesis sto (IB)")
    ax[4].set_xlabel(
        f"C_h (rule {choice.rule}; unit {modes.flows.THRESHOLD_UNITS[choice.unit].label})"
    )
    ax[4].set_ylabel("period between tension peaks, t'")
    ax[4].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "period_vs_ch.png", dpi=100)
    plt.close(fig)
    return {
        "sizes": {
            "M": M,
            "t_prime_end": tp_end,
            "n_stochastic": n_sto,
            "fractions": [choice.fraction(case, c, M) for c in CH_THESIS],
            **choice.describe(),
        },
        "timing_s": timing,
        "table": agg.to_dict(orient="records"),
    }
