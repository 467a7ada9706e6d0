"""Study 5: which reading of the thesis's threshold rule and of the unit of C_h reproduces its
chapter-4 period table and its 45-degree final state (docs/studies.md 5).

For every rule (modes.flows.RULES) and every reading of C_h (the "ch-*" units of
modes.flows.THRESHOLD_UNITS), on the elongated vesicle at S = 4 with the linear model:
- periods: C_h = 20, 50, 100, 200, one seeded deterministic run and n_sto stochastic runs each,
  t' = 0..tp_period, the period between tension peaks over t' > tp_period / 3 (as
  period-vs-ch), against the thesis's table; the low mode m = 3..6 with the largest mean |p_m|
  over the same window (the thesis: 4th mode det, 5th/4th sto);
- final state: C_h = 100, n_sto stochastic runs to t' = tp_final: whether the flow still
  reverses in the last 5 % of the run, the inclination angle over the last 10 % (axial mean of
  each realization, and its 5-95 % range), the stage-2 mode (modes.diagnostics-based `stages`),
  against the thesis's 44.99 deg mean and 38-51 deg oscillation (section 3.3.3, Fig 3.25).
"""

from __future__ import annotations

import math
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
    axial,
    elong,
    fit_table,
    fname,
    inclination_deg,
    period_readings,
    periods,
    run_columns,
    series_of,
    sizes_for,
    stages,
    threshold_specs,
)

import modes

UNITS = tuple(u for u in modes.flows.THRESHOLD_UNITS if u.startswith("ch-"))
THESIS_ANGLE = THESIS["threshold"]


def _low_mode(case: Any, s: Any, skip_prime: float) -> int:
    """The mode m = 3..6 with the largest mean |p_m| over t' > skip_prime."""
    tp = np.asarray(case.tprime(s.t))
    w = tp > skip_prime
    return int(np.argmax(np.mean(np.abs(s.p[w, 1:5]), axis=0)) + 3)


def _period_specs(ctx: Any, choice: ThresholdChoice, z: dict[str, Any]) -> list[tuple]:
    case, M, tp_end, n_sto = elong(4.0), z["M"], z["tp_period"], z["n_sto"]
    out = []
    for ch in z.get("ch", CH_THESIS):
        det, sto = threshold_specs(ctx, "rule-unit", case, ch, choice, M, tp_end, n_sto, 6000,
                                   4000 + ch, settings=z.get("settings"),
                                   tag="periods")  # fmt: skip
        out += [(ch, "det", 0, det)] + [(ch, "sto", r.realization, r) for r in sto]
    return out


def _periods(ctx: Any, choice: ThresholdChoice, z: dict[str, Any], specs: list[tuple],
             results: dict[str, Any]) -> list[dict[str, Any]]:  # fmt: skip
    case, M, tp_end = elong(4.0), z["M"], z["tp_period"]
    rows = []
    for ch, kind, k, run in specs:
        res = results[run.key]
        head = {"rule": choice.rule, "unit": choice.unit, "C_h": ch, "kind": kind,
                "realization": k, "p2_threshold": choice.p2(case, ch, M),
                "threshold_fraction": choice.fraction(case, ch, M)}  # fmt: skip
        if res is None or not res.ok:  # reported with its status, counted nowhere
            rows.append({**head, **run_columns(run, res, ctx)})
            continue
        s = series_of(res)
        pr = periods(case, s, skip_prime=tp_end / 3)
        rd = period_readings(case, s, skip_prime=tp_end / 3)
        rows.append({**head, "low_mode": _low_mode(case, s, tp_end / 3), **pr,
                     **run_columns(run, res, ctx),
                     **{f"reading_{q}": v for q, v in rd.items()}})  # fmt: skip
    return rows


def _final_specs(ctx: Any, choice: ThresholdChoice, z: dict[str, Any]) -> list[Any]:
    case, M, tp_end, n_sto = elong(4.0), z["M"], z["tp_final"], z["n_sto"]
    return threshold_specs(ctx, "rule-unit", case, 100, choice, M, tp_end, n_sto, 6000, 5000,
                           det=False, settings=z.get("settings"), tag="final")[1]  # fmt: skip


def _final(ctx: Any, choice: ThresholdChoice, z: dict[str, Any], specs: list[Any],
           results: dict[str, Any]) -> list[dict[str, Any]]:  # fmt: skip
    case, tp_end = elong(4.0), z["tp_final"]
    rows = []
    for run in specs:
        res = results[run.key]
        k = run.realization
        if res is None or not res.ok:
            rows.append({"rule": choice.rule, "unit": choice.unit, "realization": k,
                         **run_columns(run, res, ctx)})  # fmt: skip
            continue
        s = series_of(res)
        tp = np.asarray(case.tprime(s.t))
        rev = np.asarray(case.tprime(s.reversals))
        last = np.nonzero(tp >= 0.9 * tp_end)[0]
        ang = inclination_deg(s.p[last[:: max(1, last.size // 300)]])
        mean_ax, R = axial(ang)
        lo, hi = np.percentile(np.abs(ang), [5, 95])
        rows.append({
            "rule": choice.rule, "unit": choice.unit, "realization": k,
            "n_reversals": int(rev.size),
            "t_prime_last_reversal": float(rev[-1]) if rev.size else float("nan"),
            "reversing_at_end": bool(rev.size and rev[-1] >= 0.95 * tp_end),
            "final_axial_mean_deg": mean_ax, "final_abs_axial_mean_deg": abs(mean_ax),
            "final_R": R, "final_abs_p5_deg": float(lo), "final_abs_p95_deg": float(hi),
            "stage2_mode": stages(case, s, window_prime=2.0)["stage2_mode"],
            "wall_s": s.wall, **run_columns(run, res, ctx),
        })  # fmt: skip
    return rows


FINAL_COLUMNS = ["rule", "unit", "realization", "n_reversals", "t_prime_last_reversal",
                 "reversing_at_end", "final_axial_mean_deg", "final_abs_axial_mean_deg",
                 "final_R", "final_abs_p5_deg", "final_abs_p95_deg", "stage2_mode", "wall_s",
                 "status"]  # fmt: skip


def _summary(per: pd.DataFrame, fin: pd.DataFrame) -> list[dict[str, Any]]:
    th = THESIS["period_vs_ch"]
    out = []
    for (rule, unit), g in per.groupby(["rule", "unit"], sort=False):
        row: dict[str, Any] = {"rule": rule, "unit": unit,
                               "unit_meaning": modes.flows.THRESHOLD_UNITS[unit].label}  # fmt: skip
        errs = []
        for kind in ("det", "sto"):
            vals = []
            for j, ch in enumerate(CH_THESIS):
                h = g[(g.C_h == ch) & (g.kind == kind)].period_peaks_mean
                m = float(h.mean())
                row[f"{kind}_{ch}"] = m
                if kind == "sto":
                    row[f"sto_{ch}_std"] = float(h.std())
                    row[f"sto_{ch}_n"] = int(h.notna().sum())
                errs.append(abs(m / th[kind][j] - 1) if math.isfinite(m) else math.inf)
                vals.append(m)
                lm = g[(g.C_h == ch) & (g.kind == kind)].low_mode
                row[f"{kind}_{ch}_low_mode"] = int(lm.mode().iloc[0]) if lm.size else -1
            v = np.array(vals)
            ok = np.isfinite(v) & (v > 0)
            row[f"{kind}_slope"] = (
                float(np.polyfit(np.log(np.array(CH_THESIS)[ok]), np.log(v[ok]), 1)[0])
                if ok.sum() >= 2
                else float("nan")
            )
        row["max_rel_err"] = float(max(errs))
        row["mean_rel_err"] = float(np.mean(errs))
        f = fin[(fin.rule == rule) & (fin.unit == unit)]
        row["final_n"] = len(f)
        row["final_reversing"] = int(f.reversing_at_end.sum())
        row["final_abs_angle_mean_deg"] = float(f.final_abs_axial_mean_deg.mean())
        row["final_abs_angle_std_deg"] = float(f.final_abs_axial_mean_deg.std())
        row["final_abs_p5_deg"] = float(f.final_abs_p5_deg.mean())
        row["final_abs_p95_deg"] = float(f.final_abs_p95_deg.mean())
        row["stage2_mode_sto"] = int(f.stage2_mode.mode().iloc[0]) if len(f) else -1
        out.append(row)
    return out


def study_rule_unit(out: Path, size: str, choice: ThresholdChoice, ctx: Any) -> dict[str, Any]:
    """All (rule, unit) pairs; `choice` only supplies the dwell (its rule and unit are the
    defaults the summary names)."""
    z = sizes_for("rule-unit", size, ctx.solver)
    per_rows, fin_rows, timing = [], [], {}
    pairs = []
    for rule in z.get("rules", modes.flows.RULES):
        for unit in z.get("units", UNITS):
            c = ThresholdChoice(
                rule=rule, unit=unit, dwell_prime=choice.dwell_prime, ch_delta=choice.ch_delta
            )
            pairs.append((c, _period_specs(ctx, c, z), _final_specs(ctx, c, z)))
    every = [r for _, ps, fs in pairs for r in [q[-1] for q in ps] + fs]
    results = ctx.run(every)
    for c, ps, fs in pairs:
        per_rows += _periods(ctx, c, z, ps, results)
        fin_rows += _final(ctx, c, z, fs, results)
        timing[f"{c.rule}/{c.unit}_s"] = sum(
            (results[r.key].wall_time_s or 0.0) for r in [q[-1] for q in ps] + fs
            if results[r.key] is not None)  # fmt: skip
    per = pd.DataFrame(per_rows)
    per.to_csv(out / fname(ctx, "rule_unit_periods.csv"), index=False)
    fin = pd.DataFrame(fin_rows).reindex(columns=list(dict.fromkeys(
        [*(fin_rows[0] if fin_rows else {}), *FINAL_COLUMNS])))  # fmt: skip
    fin.to_csv(out / fname(ctx, "rule_unit_final.csv"), index=False)
    per_ok = per[per.status == "OK"]
    fin_ok = fin[fin.status == "OK"]
    table = _summary(per_ok, fin_ok)
    pd.DataFrame(table).to_csv(out / fname(ctx, "rule_unit.csv"), index=False)
    readings = _readings(per_ok)
    pd.DataFrame(readings).to_csv(out / fname(ctx, "rule_unit_readings.csv"), index=False)
    _plot(out / fname(ctx, "rule_unit.png"), per_ok, fin_ok, z["n_sto"])
    best = min(table, key=lambda r: r["max_rel_err"])
    return {
        "sizes": {**z, "vesicle": "elong", "S": 4.0, "dwell_prime": choice.dwell_prime},
        "timing_s": timing,
        "default": {"rule": choice.rule, "unit": choice.unit},
        "best_period_fit": {
            "rule": best["rule"],
            "unit": best["unit"],
            "max_rel_err": best["max_rel_err"],
        },  # fmt: skip
        "table": table,
        "readings": readings,
    }


def _readings(per: pd.DataFrame) -> list[dict[str, Any]]:
    """Every (rule, unit, kind, reading of the period) against the thesis's table: the mean
    over the OK runs at each C_h and fit_table's errors (docs/studies.md 4b)."""
    th = THESIS["period_vs_ch"]
    out = []
    if per.empty or "reading_reversal_interval" not in per.columns:
        return out
    for (rule, unit, kind), g in per.groupby(["rule", "unit", "kind"], sort=False):
        for q in PERIOD_READINGS:
            by = g.groupby("C_h")[f"reading_{q}"].mean()
            vals = np.array([by.get(c, np.nan) for c in CH_THESIS], dtype=float)
            out.append({"rule": rule, "unit": unit, "kind": kind, "reading": q,
                        **{f"C_h_{c}": v for c, v in zip(CH_THESIS, vals, strict=True)},
                        **fit_table(vals, np.array(th[kind], dtype=float))})  # fmt: skip
    return out


def _plot(path: Path, per: pd.DataFrame, fin: pd.DataFrame, n_sto: int) -> None:
    plt = _plt()
    th = THESIS["period_vs_ch"]
    rules = list(modes.flows.RULES)
    fig, ax = plt.subplots(1, len(rules) + 1, figsize=(5.2 * (len(rules) + 1), 4.4))
    for j, rule in enumerate(rules):
        g = per[per.rule == rule]
        for i, unit in enumerate(dict.fromkeys(g.unit)):
            h = g[g.unit == unit]
            d = h[h.kind == "det"].groupby("C_h").period_peaks_mean.mean()
            s = h[h.kind == "sto"].groupby("C_h").period_peaks_mean.agg(["mean", "min", "max"])
            ax[j].plot(d.index, d.values, "o-", color=f"C{i}", ms=3, label=f"{unit} det")
            ax[j].errorbar(s.index * 1.04, s["mean"], yerr=[s["mean"] - s["min"],
                           s["max"] - s["mean"]], fmt="s:", color=f"C{i}", ms=3,
                           capsize=2)  # fmt: skip
        ax[j].plot(th["C_h"], th["det"], "k*-", ms=10, label="thesis det")
        ax[j].plot(th["C_h"], th["sto"], "kx--", ms=8, label="thesis sto")
        ax[j].set_xscale("log")
        ax[j].set_yscale("log")
        ax[j].set_xlabel("C_h")
        ax[j].set_title(f"rule {rule}: period (t'); sto: mean, min-max of {n_sto}")
        ax[j].legend(fontsize=6)
    a = ax[-1]
    for j, rule in enumerate(rules):
        f = fin[fin.rule == rule]
        a.plot(np.full(len(f), j) + np.linspace(-0.3, 0.3, len(f)), f.final_abs_axial_mean_deg,
               ".", color=f"C{j}", label=rule)  # fmt: skip
    a.axhline(THESIS_ANGLE["inclination_mean_deg"], color="k", ls="--", lw=0.7)
    for v in THESIS_ANGLE["inclination_oscillation_deg"]:
        a.axhline(v, color="k", ls=":", lw=0.7)
    a.set_xticks(range(len(rules)), rules)
    a.set_ylabel("final |inclination| (axial mean over the last 10 %), deg")
    a.set_title("C_h = 100, all units; thesis 44.99 (38-51)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
