"""Study 3: m* against flow strength (thesis Fig 4.5; docs/studies.md 3)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from _studies_common import (
    STRAINS,
    Case,
    Series,
    ThresholdChoice,
    _plt,
    elong,
    fname,
    run_columns,
    series_of,
    sizes_for,
    threshold_specs,
)

from modes import diagnostics as D


# --------------------------------------------------------------------------------------------
# study 3: m* against flow strength (Fig 4.5)
# --------------------------------------------------------------------------------------------
def mstar_last_period(case: Case, s: Series) -> dict[str, float]:
    """m* at the smallest |p_2| within the last complete interval between two reversals that
    holds at least 3 saved states (thesis section 4.1: "when p_2 reaches its minimum during the
    last period")."""
    rev = s.reversals
    idx = np.nonzero(s.t >= (rev[-1] if rev.size else 0.0))[0]
    for k in range(rev.size - 2, -1, -1):  # the last complete interval holding >= 3 states
        cand = np.nonzero((s.t >= rev[k]) & (s.t <= rev[k + 1]))[0]
        if cand.size >= 3:
            idx = cand
            break
    i = int(idx[np.argmin(np.abs(s.p[idx, 0]))])
    return {
        "t_prime": float(case.tprime(s.t[i])),
        "m_star": float(D.dominant_mode(s.p[i])),
        "n_reversals": int(rev.size),
    }


def study_mstar(out: Path, size: str, choice: ThresholdChoice, ctx: Any) -> dict[str, Any]:
    z = sizes_for("mstar-vs-chi", size, ctx.solver)
    M, tp_end, n_sto = z["M"], z["tp_end"], z["n_sto"]
    frac = choice.fraction(elong(4.0), 100, M)
    rows, timing = [], {}
    plan = {}
    for S in z.get("strains", STRAINS):
        det, sto = threshold_specs(ctx, "mstar-vs-chi", elong(S), 100, choice, M, tp_end, n_sto,
                                   8000, 3000 + int(S), settings=z.get("settings"),
                                   tp_end_det=z.get("tp_end_det"))  # fmt: skip
        plan[S] = [("det", 0, det)] + [("sto", r.realization, r) for r in sto]
    results = ctx.run([r for v in plan.values() for _, _, r in v])
    for S, runs in plan.items():
        case = elong(S)
        timing[f"S={S:g}_s"] = sum((results[r.key].wall_time_s or 0.0)
                                   for _, _, r in runs if results[r.key] is not None)  # fmt: skip
        for kind, k, run in runs:
            res = results[run.key]
            head = {"S": S, "chi": case.si.chi, "kind": kind, "realization": k, "M": M}
            cols = run_columns(run, res, ctx)
            if res is None or not res.ok:  # reported with its status, counted nowhere
                rows.append({**head, **cols})
                continue
            s = series_of(res)
            rows.append({**head, **mstar_last_period(case, s), "wall_s": s.wall, **cols})
    df = pd.DataFrame(rows)
    df.to_csv(out / fname(ctx, "mstar_vs_chi.csv"), index=False)
    ok = df[df.status == "OK"].reindex(columns=list(dict.fromkeys([*df.columns, "m_star"])))
    agg = ok.groupby(["S", "kind"]).m_star.agg(["mean", "std", "min", "max"]).reset_index()
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4.2))
    d = agg[agg.kind == "det"]
    ax.plot(d.S, d["mean"], "o-.", label="deterministic (seeded)")
    s_ = agg[agg.kind == "sto"]
    ax.errorbar(
        s_.S,
        s_["mean"],
        yerr=[s_["mean"] - s_["min"], s_["max"] - s_["mean"]],
        fmt="s",
        color="C3",
        capsize=3,
        label=f"stochastic, mean and range of {n_sto}",
    )
    ax.set_xscale("log", base=2)
    ax.set_xlabel("strain rate S (1/s)")
    ax.set_ylabel("m* at min |p2| of the last period")
    ax.set_title(
        f"elongated, C_h = 100 (f = {frac:.3g}; {choice.rule}, {choice.unit}), {ctx.solver}"
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / fname(ctx, "mstar_vs_chi.png"), dpi=110)
    plt.close(fig)
    return {
        "sizes": {
            "M": M,
            "t_prime_end": tp_end,
            "n_stochastic": n_sto,
            "threshold_fraction": frac,
            **choice.describe(),
        },
        "timing_s": timing,
        "table": agg.to_dict(orient="records"),
    }
