"""The side-by-side page of the periodic studies (docs/studies.md): for each study, the thesis's
claim, the linear model, bicheck and the IB, each with its spread, read from the result files
the study commands wrote (benchmarks/results/studies/STUDY[_SOLVER].csv/.json; a solver
whose files are missing is listed as not run). Writes side_by_side.json and one figure per
study, side_by_side_<study>.png.

    python benchmarks/studies.py side-by-side
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from _studies_common import CH_THESIS, PERIOD_READINGS, STRAINS, THESIS, _plt

SOLVERS = ("linear", "bi", "ib")
# the columns of the page: (label, solver, suffix of its result files). The linear model twice:
# at its own threshold (its quadratic Delta converts C_h) and at the nonlinear solvers' (the
# exact ellipse's Delta, --ch-delta exact: the same |p_2| threshold as bicheck and the IB);
# bicheck at t' <= 300 and on the IB's window (short, t' <= 10); the IB at its default springs
# and its deterministic threshold runs with stiffer springs (stretch_tol 3e-4, the cure the
# delta_tol status names for the quasi-circular run; docs/studies.md 2)
SOURCES = (("linear", "linear", ""), ("linear-exact", "linear", "exactdelta"),
           ("bi", "bi", ""), ("bi-short", "bi", "short"), ("ib", "ib", ""),
           ("ib-stiff", "ib", "st3e-4"))  # fmt: skip
COLORS = {"linear": "C0", "linear-exact": "C9", "bi": "C2", "bi-short": "C8", "ib": "C3",
          "ib-stiff": "C1", "thesis": "k"}  # fmt: skip


def _stem(name: str, solver: str, suffix: str = "") -> str:
    s = name if solver == "linear" else f"{name}_{solver}"
    return s + (f"_{suffix}" if suffix else "")


def _read(out: Path, name: str, solver: str, suffix: str = "") -> tuple[Any, Any]:
    c, j = out / f"{_stem(name, solver, suffix)}.csv", out / f"{_stem(name, solver, suffix)}.json"
    return (pd.read_csv(c) if c.exists() else None,
            json.loads(j.read_text()) if j.exists() else None)  # fmt: skip


def _f(x: Any) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return math.nan
    return v


def _stats(v: np.ndarray) -> dict[str, Any]:
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    if not v.size:
        return {"n": 0}
    return {"n": int(v.size), "mean": float(v.mean()),
            "std": float(v.std(ddof=1)) if v.size > 1 else math.nan,
            "min": float(v.min()), "max": float(v.max())}  # fmt: skip


def _status_counts(df: pd.DataFrame | None) -> dict[str, int]:
    if df is None or "status" not in df.columns:
        return {}
    return {str(k): int(v) for k, v in df.status.value_counts().items()}


def _cost(js: dict | None) -> dict[str, Any]:
    if js is None:
        return {}
    s = js.get("sessions") or {}
    return {"runs_cpu_s": (js.get("runs") or {}).get("cpu_s"),
            "wall_s_all_sessions": s.get("wall_s_total", js.get("wall_time_s")),
            "wall_s_last_session": js.get("wall_time_s"),
            "load_average_last": js.get("load_average")}  # fmt: skip


# --------------------------------------------------------------------------------------------
def threshold(out: Path) -> dict[str, Any]:
    res: dict[str, Any] = {"thesis": {
        "stage2": "4-fold (deterministic), 3-fold (stochastic), Figs 3.10, 3.14; elongated "
                  "stochastic: p_4 then p_3 (Fig 3.21)",
        "stage_times_s": "quasi-circular stochastic stage 2 at t = 40-86 s (t' = 160-344), "
                         "p_2 dominant again after (Fig 3.13)",
        "final_angle": "about 45 deg, oscillating between 38 and 51 deg; normal over "
                       "realizations with mean 44.99 deg (Fig 3.25)"}}  # fmt: skip
    for label, solver, suffix in SOURCES:
        df, js = _read(out, "threshold", solver, suffix)
        if df is None:
            res[label] = "not run"
            continue
        r: dict[str, Any] = {"statuses": _status_counts(df), "cost": _cost(js),
                             "t_prime_end": (js or {}).get("sizes", {}).get("t_prime_end"),
                             "t_prime_end_det": (js or {}).get("sizes", {}).get(
                                 "t_prime_end_det")}  # fmt: skip
        for (case, kind), gall in df.groupby(["case", "kind"]):
            key = f"{case}/{kind}"
            g = gall[gall.status == "OK"]
            d: dict[str, Any] = {"n_ok": len(g), "n_all": len(gall),
                                 "statuses": _status_counts(gall)}  # fmt: skip
            r[key] = d
            if g.empty:
                continue
            vc = g.stage2_mode.value_counts().sort_index()
            d["stage2_mode_counts"] = {str(int(m)): int(n) for m, n in vc.items()}
            d["p2_takes_over"] = _stats(g.t_prime_p2_takes_over)
            d["p2_takes_over_n_never"] = int(g.t_prime_p2_takes_over.isna().sum())
            d["stage2_start"] = _stats(g.t_prime_stage2_start)
            fold = np.minimum(g.incl_final_deg % 180, 180 - g.incl_final_deg % 180)
            d["final_abs_angle"] = _stats(fold)
            d["band_last10pct"] = [_f(g.incl_last10pct_min_deg.min()),
                                   _f(g.incl_last10pct_max_deg.max())]  # fmt: skip
            d["axial_before_last_reversal"] = _stats(g.incl_before_last_rev_axial_deg.abs())
            d["locked"] = int(g.locked.sum())
            d["m_star"] = {c: _stats(g[c]) for c in g.columns if c.startswith("m_star_tp")}
            fin = (js or {}).get("final_inclination", {}).get(key, {})
            d["normality"] = {k: fin.get(k) for k in ("final_abs_shapiro_p", "pooled_shapiro_p",
                                                      "pooled_p5_deg", "pooled_p95_deg",
                                                      "pooled_mean_deg", "pooled_n")}  # fmt: skip
        r["period_readings_C_h100"] = (js or {}).get("period_readings_C_h100", {})
        res[label] = r
    return res


def mstar(out: Path) -> dict[str, Any]:
    res: dict[str, Any] = {"thesis": THESIS["mstar_vs_chi"]}
    for label, solver, suffix in SOURCES:
        df, js = _read(out, "mstar_vs_chi", solver, suffix)
        if df is None:
            res[label] = "not run"
            continue
        ok = df[df.status == "OK"]
        r: dict[str, Any] = {"statuses": _status_counts(df), "cost": _cost(js)}
        for (S, kind), g in ok.groupby(["S", "kind"]):
            r[f"S={S:g}/{kind}"] = _stats(g.m_star)
        res[label] = r
    return res


def period(out: Path) -> dict[str, Any]:
    th = THESIS["period_vs_ch"]
    res: dict[str, Any] = {"thesis": {"C_h": list(CH_THESIS), "det": th["det"],
                                      "sto": th["sto"]}}  # fmt: skip
    for label, solver, suffix in SOURCES:
        df, js = _read(out, "period_vs_ch", solver, suffix)
        # the threshold study's runs at C_h = 100 carry the same readings (the IB's
        # stochastic periods come from there)
        tj = _read(out, "threshold", solver, suffix)[1] or {}
        at100 = tj.get("period_readings_C_h100", {})
        if df is None and not at100:
            res[label] = "not run"
            continue
        r = {"statuses": _status_counts(df), "cost": _cost(js),
             "readings": (js or {}).get("readings", {}),
             "t_prime_end": (js or {}).get("sizes", {}).get("t_prime_end"),
             "threshold_runs_C_h100": at100,
             "threshold_t_prime_end": tj.get("sizes", {}).get("t_prime_end")}  # fmt: skip
        if df is not None and (df.kind == "det_asym").any():
            r["asym"] = _asym_rows(df)
        res[label] = r
    return res


ASYM_COLS = ("status", "reading_full_cycle", "reading_peak_every", "reading_alt_rel",
             "t_prime_p2_takes_over", "period_skip_prime", "incl_after_skip_mean_deg",
             "incl_after_skip_p5_deg", "incl_after_skip_p95_deg")  # fmt: skip


def _asym_rows(df: pd.DataFrame) -> list[dict[str, Any]]:
    """Per C_h: the asymmetric-seed deterministic run (det_asym: p_2 takes over at about 45
    degrees) beside the mirror-symmetric one (det), with the columns of ASYM_COLS."""
    rows = []
    for ch in CH_THESIS:
        row: dict[str, Any] = {"C_h": ch}
        for kind in ("det", "det_asym"):
            g = df[(df.C_h_thesis == ch) & (df.kind == kind)]
            for c in ASYM_COLS:
                row[f"{kind}/{c}"] = g[c].iloc[0] if len(g) and c in g.columns else None
        rows.append(row)
    return rows


def rule_unit(out: Path) -> dict[str, Any]:
    res: dict[str, Any] = {}
    for label, solver, suffix in SOURCES:
        df, js = _read(out, "rule_unit_readings", solver, suffix)
        if df is None or df.empty:
            res[label] = "not run"
            continue
        best = df.sort_values("max_rel_err").groupby("kind").head(3)
        ru = _read(out, "rule_unit", solver, suffix)[1] or {}
        res[label] = {"best": best.to_dict(orient="records"), "cost": _cost(ru),
                      "statuses": (ru.get("runs") or {}).get("statuses")}  # fmt: skip
    return res


# --------------------------------------------------------------------------------------------
def _plot_threshold(path: Path, out: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(2, 3, figsize=(22, 8.5))
    for i, case in enumerate(("quasi", "elong")):
        for j, (label, solver, suffix) in enumerate(SOURCES):
            df, _ = _read(out, "threshold", solver, suffix)
            if df is None:
                continue
            ok = df[(df.status == "OK") & (df.case == case)]
            for k, kind in enumerate(("det", "det_asym", "sto")):
                g = ok[ok.kind == kind]
                if g.empty:
                    continue
                x = j * 4 + k + np.linspace(-0.15, 0.15, len(g))
                ax[i, 0].plot(x, g.stage2_mode, "o", color=COLORS[label], alpha=0.7)
                tk = g.t_prime_p2_takes_over.to_numpy(dtype=float)
                ax[i, 1].plot(x, np.where(np.isfinite(tk), tk, g.t_prime_end), "o",
                              mfc="none" if kind != "sto" else COLORS[label],
                              color=COLORS[label])  # fmt: skip
                fold = np.minimum(g.incl_final_deg % 180, 180 - g.incl_final_deg % 180)
                ax[i, 2].plot(x, fold, "o", color=COLORS[label], alpha=0.7)
                lo, hi = g.incl_last10pct_min_deg, g.incl_last10pct_max_deg
                lo_f = np.minimum(lo % 180, 180 - lo % 180)
                hi_f = np.minimum(hi % 180, 180 - hi % 180)
                if kind == "sto":
                    ax[i, 2].vlines(x, np.minimum(lo_f, hi_f), np.maximum(lo_f, hi_f),
                                    color=COLORS[label], alpha=0.3)  # fmt: skip
        ticks = [j * 4 + k for j in range(len(SOURCES)) for k in range(3)]
        labels = [f"{s[0]}\n{k}" for s in SOURCES for k in ("det", "asym", "sto")]
        for a in ax[i]:
            a.set_xticks(ticks, labels, fontsize=7)
        ax[i, 0].set_ylabel("stage-2 mode")
        ax[i, 0].set_title(f"{case}: stage-2 mode per run (thesis: 4 det, 3 sto)")
        ax[i, 1].set_title(f"{case}: t' at which p_2 takes over (open: not by the end)")
        ax[i, 2].axhline(44.99, color="k", ls="--", lw=0.8)
        ax[i, 2].axhspan(38, 51, color="k", alpha=0.08)
        ax[i, 2].set_title(f"{case}: final |angle| (deg), last-10 % range; thesis 44.99, 38-51")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _plot_mstar(path: Path, out: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for j, (label, solver, suffix) in enumerate(SOURCES):
        df, _ = _read(out, "mstar_vs_chi", solver, suffix)
        if df is None:
            continue
        ok = df[df.status == "OK"]
        for kind, mk in (("det", "o-."), ("sto", "s")):
            g = ok[ok.kind == kind].groupby("S").m_star.agg(["mean", "min", "max"])
            if g.empty:
                continue
            x = g.index * (1 + 0.04 * (j - 2))
            ax.errorbar(x, g["mean"], yerr=[g["mean"] - g["min"], g["max"] - g["mean"]],
                        fmt=mk, color=COLORS[label], capsize=3, mfc="none" if kind == "det"
                        else COLORS[label], label=f"{label} {kind}")  # fmt: skip
    ax.set_xscale("log", base=2)
    ax.set_xticks(STRAINS, [f"{s:g}" for s in STRAINS])
    ax.set_xlabel("S (1/s)")
    ax.set_ylabel("m* at min |p_2| of the last period")
    ax.set_title("m* against S (thesis Fig 4.5: det ~4, sto varies more, grows slightly)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _plot_period(path: Path, out: Path) -> None:
    plt = _plt()
    th = THESIS["period_vs_ch"]
    fig, ax = plt.subplots(2, len(PERIOD_READINGS), figsize=(22, 8), sharey=True)
    for i, kind in enumerate(("det", "sto")):
        for j, q in enumerate(PERIOD_READINGS):
            a = ax[i, j]
            a.plot(CH_THESIS, th[kind], "k*--", ms=10, label="thesis (IB)")
            for label, solver, suffix in SOURCES:
                _, js = _read(out, "period_vs_ch", solver, suffix)
                rd = (js or {}).get("readings", {}).get(f"{kind}/{q}")
                if rd:
                    m = np.array(rd["mean"], dtype=float)
                    lo = np.array(rd["min"], dtype=float)
                    hi = np.array(rd["max"], dtype=float)
                    err = _num(rd["max_rel_err"], ".2f")
                    a.errorbar(CH_THESIS, m, yerr=[m - lo, hi - m], fmt="o-", capsize=3,
                               color=COLORS[label], label=f"{label} (max err {err})")  # fmt: skip
                # beside the stochastic row: the asymmetric-seed deterministic runs (their
                # 45-degree state; docs/studies.md 4b)
                ra = (js or {}).get("readings", {}).get(f"det_asym/{q}") if kind == "sto" else None
                if ra:
                    e = _num(ra["max_rel_err"], ".2f")
                    a.plot(CH_THESIS, np.array(ra["mean"], dtype=float), "^:", ms=8,
                           color=COLORS[label], mfc="none",
                           label=f"{label} det_asym (max err {e})")  # fmt: skip
                # the threshold study's runs at C_h = 100 (elongated): the IB's stochastic data
                tj = _read(out, "threshold", solver, suffix)[1] or {}
                t100 = tj.get("period_readings_C_h100", {}).get(f"elong/{kind}", {}).get(q, {})
                if t100.get("n"):
                    m1 = t100["mean"]
                    a.errorbar([100 * (1.06 if solver == "ib" else 1.03)], [m1],
                               yerr=[[m1 - t100["min"]], [t100["max"] - m1]], fmt="D",
                               capsize=3, color=COLORS[label], mfc="none",
                               label=f"{label} threshold runs ({t100['n']})")  # fmt: skip
            a.set_xscale("log")
            a.set_yscale("log")
            a.set_title(f"{kind}: {q.replace('_', ' ')}")
            a.set_xlabel("C_h")
            a.legend(fontsize=7)
    ax[0, 0].set_ylabel("period (t')")
    ax[1, 0].set_ylabel("period (t')")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _plot_rule_unit(path: Path, out: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(16, 5), sharey=True)
    for i, kind in enumerate(("det", "sto")):
        a = ax[i]
        labels: list[str] = []
        for j, (label, solver, suffix) in enumerate(SOURCES):
            df, _ = _read(out, "rule_unit_readings", solver, suffix)
            if df is None or df.empty:
                continue
            g = df[(df.rule == "re") & (df.kind == kind)]
            if not labels:
                labels = [f"{u}\n{q}" for u, q in zip(g.unit, g.reading, strict=True)]
            keys = [f"{u}\n{q}" for u, q in zip(g.unit, g.reading, strict=True)]
            x = np.array([labels.index(k) for k in keys if k in labels]) + 0.16 * (j - 2)
            y = g.max_rel_err.to_numpy()[[k in labels for k in keys]]
            a.bar(x, np.minimum(y, 3), width=0.16, color=COLORS[label], label=label)
        a.set_xticks(range(len(labels)), labels, rotation=90, fontsize=6)
        a.axhline(0.15, color="k", ls=":", lw=0.8)
        a.set_title(f"rule re, {kind}: max relative error against the thesis table")
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# --------------------------------------------------------------------------------------------
# the page's tables (side_by_side.md, quoted by docs/studies.md)
# --------------------------------------------------------------------------------------------
def _num(x: Any, fmt: str = ".3g") -> str:
    v = _f(x)
    return "-" if not math.isfinite(v) else format(v, fmt)


def _spread(st: dict[str, Any] | None, fmt: str = ".3g") -> str:
    """mean +- std (min-max, n) of a _stats dict; the value alone for one run."""
    if not st or not st.get("n"):
        return "-"
    if st["n"] == 1:
        return _num(st["mean"], fmt)
    return (f"{_num(st['mean'], fmt)} +- {_num(st.get('std'), fmt)} "
            f"({_num(st['min'], fmt)}-{_num(st['max'], fmt)}, n = {st['n']})")  # fmt: skip


def _window(r: dict[str, Any], kind: str) -> str:
    te = r.get("t_prime_end_det") if kind.startswith("det") else r.get("t_prime_end")
    return _num(te if te is not None else r.get("t_prime_end"), "g")


def md_threshold(res: dict[str, Any]) -> list[str]:
    head = ("| vesicle, runs | source | t' window | OK / all | stage-2 mode (runs) "
            "| stage 2 from t' | p_2 takes over at t' (runs that did) "
            "| final abs angle over realizations (deg) "
            "| pooled last-10 % 5-95 % band (deg) | Shapiro p (final; pooled) "
            "| axial mean, 5 t' before the last reversal (deg) |")  # fmt: skip
    lines = [head, "|" + "---|" * 11]
    for case in ("quasi", "elong"):
        for kind in ("det", "det_asym", "sto"):
            for label, _s, _x in SOURCES:
                r = res.get(label)
                if not isinstance(r, dict) or f"{case}/{kind}" not in r:
                    continue
                d = r[f"{case}/{kind}"]
                modes_ = ", ".join(f"{m}: {n}" for m, n in d.get("stage2_mode_counts", {}).items())
                tk = d.get("p2_takes_over", {})
                took = (f"{_spread(tk)} ({tk.get('n', 0)} of {d['n_ok']})" if d["n_ok"]
                        else "-")  # fmt: skip
                nm = d.get("normality") or {}
                band = (f"{_num(nm.get('pooled_p5_deg'), '.1f')}-"
                        f"{_num(nm.get('pooled_p95_deg'), '.1f')}"
                        if nm.get("pooled_n") else "-")  # fmt: skip
                sh = (f"{_num(nm.get('final_abs_shapiro_p'), '.2f')}; "
                      f"{_num(nm.get('pooled_shapiro_p'), '.2g')}"
                      if nm.get("pooled_n") else "-")  # fmt: skip
                st = ", ".join(f"{k}: {v}" for k, v in d.get("statuses", {}).items())
                lines.append(
                    f"| {case} {kind} | {label} | {_window(r, kind)} | {d['n_ok']} / "
                    f"{d['n_all']} ({st}) | {modes_ or '-'} | {_spread(d.get('stage2_start'))} "
                    f"| {took} | {_spread(d.get('final_abs_angle'), '.1f')} | {band} | {sh} "
                    f"| {_spread(d.get('axial_before_last_reversal'), '.2f')} |")  # fmt: skip
    return lines


def md_mstar(res: dict[str, Any]) -> list[str]:
    lines = ["| source | S = 4: det / sto | S = 8 | S = 16 | S = 32 |", "|---|---|---|---|---|"]
    for label, _s, _x in SOURCES:
        r = res.get(label)
        if not isinstance(r, dict):
            continue
        cells = [f"{_spread(r.get(f'S={S:g}/det'))} / {_spread(r.get(f'S={S:g}/sto'))}"
                 for S in STRAINS]  # fmt: skip
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def md_period(res: dict[str, Any]) -> list[str]:
    th = res["thesis"]
    lines = ["| reading | kind | source | C_h = 20 / 50 / 100 / 200 (min-max over runs) "
             "| max (mean) rel. error | thesis / ours (fitted factor) |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for q in PERIOD_READINGS:
        for kind in ("det", "det_asym", "sto"):
            if kind != "det_asym":
                lines.append(f"| {q} | {kind} | thesis | "
                             + " / ".join(f"{v:g}" for v in th[kind]) + " | | |")  # fmt: skip
            for label, _s, _x in SOURCES:
                r = res.get(label)
                rd = r.get("readings", {}).get(f"{kind}/{q}") if isinstance(r, dict) else None
                if not rd:
                    continue
                cells = []
                for m, lo, hi, n in zip(rd["mean"], rd["min"], rd["max"], rd["n"], strict=True):
                    cells.append(_num(m) if n <= 1 else f"{_num(m)} ({_num(lo)}-{_num(hi)})")
                kl = "det_asym (errors vs the thesis's sto row)" if kind == "det_asym" else kind
                lines.append(f"| {q} | {kl} | {label} | " + " / ".join(cells)
                             + f" | {_num(rd['max_rel_err'], '.2f')} "
                             f"({_num(rd['mean_rel_err'], '.2f')}) "
                             f"| {_num(rd['factor'], '.2f')} |")  # fmt: skip
    return lines


def md_period_c100(res: dict[str, Any]) -> list[str]:
    """The threshold study's runs at C_h = 100 (elongated): every reading, with the
    alternation of the peaks; the thesis's C_h = 100 entry beside."""
    cols = [*PERIOD_READINGS, "alt_ratio", "peaks_per_reversal"]
    lines = ["| source (threshold runs, t' window) | kind | OK runs | " + " | ".join(cols)
             + " | thesis at C_h = 100 |", "|" + "---|" * (len(cols) + 4)]  # fmt: skip
    for label, _s, _x in SOURCES:
        r = res.get(label)
        if not isinstance(r, dict):
            continue
        for kind in ("det", "det_asym", "sto"):
            d = r.get("threshold_runs_C_h100", {}).get(f"elong/{kind}")
            if not d:
                continue
            cells = []
            for q in cols:
                v = d.get(q, {})
                if not v.get("n"):
                    cells.append("-")
                elif v["n"] == 1 or abs(v["max"] - v["min"]) < 5e-4 * abs(v["mean"]):
                    cells.append(_num(v["mean"]))
                else:
                    cells.append(f"{_num(v['mean'])} ({_num(v['min'])}-{_num(v['max'])})")
            lines.append(f"| {label} ({_num(r.get('threshold_t_prime_end'), 'g')}) | {kind} | "
                         f"{d['n_ok']} | " + " | ".join(cells)
                         + f" | {_num(d.get('thesis_C_h100'), 'g')} |")  # fmt: skip
    return lines


def md_period_asym(res: dict[str, Any]) -> list[str]:
    """Per C_h: the full cycle of the asymmetric-seed run in its 45-degree state (readings after
    max(t'_end / 3, the take-over)) against the thesis's stochastic and deterministic rows and
    the mirror-symmetric run's (t'_end / 3 on)."""
    th = res["thesis"]
    lines = ["| source | C_h | det_asym status | p_2 takes over at t' | read over t' > "
             "| abs inclination there, mean (5-95 %) (deg) | det_asym full cycle "
             "| / thesis sto | / thesis det | det (symmetric) full cycle | thesis sto | thesis det "
             "| det_asym peak-to-peak (every peak) | det_asym alt_rel |",
             "|" + "---|" * 14]  # fmt: skip
    for label, _s, _x in SOURCES:
        r = res.get(label)
        if not isinstance(r, dict) or not r.get("asym"):
            continue
        for j, row in enumerate(r["asym"]):
            ok = row["det_asym/status"] == "OK"
            fc = _f(row["det_asym/reading_full_cycle"]) if ok else float("nan")
            sto, det = th["sto"][j], th["det"][j]
            sym = (_f(row["det/reading_full_cycle"]) if row["det/status"] == "OK"
                   else float("nan"))  # fmt: skip
            incl = (f"{_num(row['det_asym/incl_after_skip_mean_deg'], '.1f')} "
                    f"({_num(row['det_asym/incl_after_skip_p5_deg'], '.1f')}-"
                    f"{_num(row['det_asym/incl_after_skip_p95_deg'], '.1f')})" if ok
                    else "-")  # fmt: skip
            lines.append(
                f"| {label} | {row['C_h']} | {row['det_asym/status']} "
                f"| {_num(row['det_asym/t_prime_p2_takes_over'] if ok else None, '.1f')} "
                f"| {_num(row['det_asym/period_skip_prime'] if ok else None, '.1f')} | {incl} "
                f"| {_num(fc)} | {_num(fc / sto, '.3f')} | {_num(fc / det, '.3f')} "
                f"| {_num(sym)} | {sto:g} | {det:g} "
                f"| {_num(row['det_asym/reading_peak_every'] if ok else None)} "
                f"| {_num(row['det_asym/reading_alt_rel'] if ok else None, '.2f')} |")  # fmt: skip
    return lines


def md_cost(payload: dict[str, Any]) -> list[str]:
    lines = ["| study | source | runs (statuses) | CPU of the runs (s) | wall, all sessions (s) "
             "| load average at the end |", "|---|---|---|---|---|---|"]  # fmt: skip
    for study, key in (("threshold", "threshold"), ("mstar-vs-chi", "mstar-vs-chi"),
                       ("period-vs-ch", "period-vs-ch"), ("rule-unit", "rule-unit")):  # fmt: skip
        for label, _s, _x in SOURCES:
            r = payload[key].get(label)
            if not isinstance(r, dict) or not r.get("cost"):
                continue
            c = r["cost"]
            st = ", ".join(f"{k}: {v}" for k, v in (r.get("statuses") or {}).items()) or "-"
            la = c.get("load_average_last") or []
            lines.append(f"| {study} | {label} | {st} | {_num(c.get('runs_cpu_s'), '.0f')} | "
                         f"{_num(c.get('wall_s_all_sessions'), '.0f')} | "
                         f"{_num(la[0] if la else None, '.1f')} |")  # fmt: skip
    return lines


def markdown(payload: dict[str, Any]) -> str:
    parts = ["# Side by side (written by `python benchmarks/studies.py side-by-side` from the "
             "result files; docs/studies.md quotes it)", "",
             "## threshold (C_h = 100, S = 4)", "", *md_threshold(payload["threshold"]), "",
             "## mstar-vs-chi (m* at the smallest |p_2| of the last period; det / sto)", "",
             *md_mstar(payload["mstar-vs-chi"]), "",
             "## period-vs-ch (elongated, t'; every reading)", "",
             *md_period(payload["period-vs-ch"]), "",
             "## the threshold runs at C_h = 100 (elongated): period readings and alternation",
             "", *md_period_c100(payload["period-vs-ch"]), "",
             "## period-vs-ch, asymmetric seed (det_asym): the full cycle in the 45-degree "
             "state", "", *md_period_asym(payload["period-vs-ch"]), "",
             "## cost", "", *md_cost(payload), ""]  # fmt: skip
    return "\n".join(parts)


def study_side_by_side(out: Path) -> dict[str, Any]:
    payload = {"threshold": threshold(out), "mstar-vs-chi": mstar(out),
               "period-vs-ch": period(out), "rule-unit": rule_unit(out)}  # fmt: skip
    (out / "side_by_side.md").write_text(markdown(payload))
    _plot_threshold(out / "side_by_side_threshold.png", out)
    _plot_mstar(out / "side_by_side_mstar_vs_chi.png", out)
    _plot_period(out / "side_by_side_period_vs_ch.png", out)
    _plot_rule_unit(out / "side_by_side_rule_unit.png", out)
    return payload
