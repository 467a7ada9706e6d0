"""Check that the studies on the run engine reproduce the committed linear result files.

    python benchmarks/studies_refactor_check.py [--out DIR] [--store DIR] [--reuse]
        [--committed DIR] [--report NAME]

Reruns the four periodic studies (threshold, mstar-vs-chi, period-vs-ch, rule-unit) with the
linear model at their default sizes into DIR (default /tmp/studies-refactor-check; --reuse
compares what is already there), then compares every column of each committed CSV of
benchmarks/results/studies/ except the timing ones (wall_s) with the regenerated file, value by
value as IEEE bit patterns (int64 views of the parsed float64; strings as strings). Where a value
differs, the run behind it is recomputed by the path the studies used before the engine
(`modes.simulate` in this process, benchmarks/_studies_common.run_stochastic) to say whether
the engine or the environment moved it. Writes
benchmarks/results/studies/refactor_check.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

FILES = {
    "threshold": ["threshold.csv", "threshold_inclination.csv", "threshold_series.csv"],
    "mstar-vs-chi": ["mstar_vs_chi.csv"],
    "period-vs-ch": ["period_vs_ch.csv", "period_vs_ch_trace.csv"],
    "rule-unit": ["rule_unit.csv", "rule_unit_periods.csv", "rule_unit_final.csv"],
}
TIMING = {"wall_s"}


def _bits(x: np.ndarray) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).view(np.int64)


def compare(committed: Path, new: Path, keep: int = 3) -> dict:
    """Compare every non-timing column of two CSVs value by value as bit patterns. The report
    keeps, per differing column, what its headline needs: the count of differing values, the
    largest difference in ulps, absolute and relative (with the row and both values of the
    largest relative one), and the first `keep` differences as examples; `differing_rows` the
    first 20 rows with any difference (the pre-engine reruns pick theirs from it)."""
    a, b = pd.read_csv(committed), pd.read_csv(new)
    cols = [c for c in a.columns if c not in TIMING]
    missing = [c for c in cols if c not in b.columns]
    out: dict = {"rows": len(a), "columns": len(cols), "missing": missing}
    if out["missing"] or len(a) != len(b):
        out["identical"] = False
        out["rows_new"] = len(b)
        return out
    by_col: dict[str, dict] = {}
    rows: set[int] = set()
    for c in cols:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        if x.dtype.kind in "fiub" and y.dtype.kind in "fiub":
            xf, yf = x.astype(float), y.astype(float)
            xb, yb = _bits(xf), _bits(yf)
            nan = np.isnan(xf) & np.isnan(yf)
            bad = np.nonzero((xb != yb) & ~nan)[0]
            if not bad.size:
                continue
            ulps = np.abs(xb[bad] - yb[bad])
            absd = np.abs(yf[bad] - xf[bad])
            with np.errstate(divide="ignore", invalid="ignore"):
                rel = np.where(xf[bad] != 0, absd / np.abs(xf[bad]), np.nan)
            i_rel = int(bad[np.nanargmax(rel)]) if np.isfinite(rel).any() else None
            by_col[c] = {
                "n_differ": int(bad.size),
                "max_ulps": int(ulps.max()),
                "max_abs_diff": float(absd.max()),
                "max_rel_diff": float(np.nanmax(rel)) if i_rel is not None else None,
                "max_rel_at": None if i_rel is None else {
                    "row": i_rel, "committed": float(xf[i_rel]), "new": float(yf[i_rel])},
                "examples": [{"row": int(i), "committed": float(xf[i]), "new": float(yf[i]),
                              "ulps": int(abs(int(xb[i]) - int(yb[i])))} for i in bad[:keep]],
            }  # fmt: skip
        else:
            bad = np.nonzero(x.astype(str) != y.astype(str))[0]
            if not bad.size:
                continue
            by_col[c] = {"n_differ": int(bad.size),
                         "examples": [{"row": int(i), "committed": str(x[i]), "new": str(y[i])}
                                      for i in bad[:keep]]}  # fmt: skip
        rows.update(int(i) for i in bad)
    out["identical"] = not by_col
    out["n_differ"] = int(sum(v["n_differ"] for v in by_col.values()))
    out["by_column"] = by_col
    out["n_rows_differ"] = len(rows)
    out["differing_rows"] = sorted(rows)[:20]
    out["max_rel_diff_by_column"] = {c: v["max_rel_diff"] for c, v in by_col.items()
                                     if v.get("max_rel_diff") is not None}  # fmt: skip
    return out


def old_path_final(row: pd.Series) -> float:
    """final_axial_mean_deg of one rule-unit final-state run by the pre-engine path."""
    from _studies_common import SIZES as Z
    from _studies_common import (
        ThresholdChoice,
        axial,
        elong,
        inclination_deg,
        run_stochastic,
    )

    z = Z["rule-unit"]["default"]
    case, M, tp_end = elong(4.0), z["M"], z["tp_final"]
    c = ThresholdChoice(rule=row["rule"], unit=row["unit"])
    t_end = case.that(tp_end)
    s = run_stochastic(case, c.flow(case, 100, case.t0), M, t_end,
                       max(1, int(t_end / case.dt(M, "heun") / 6000)),
                       seed=5000 + int(row["realization"]))  # fmt: skip
    tp = np.asarray(case.tprime(s.t))
    last = np.nonzero(tp >= 0.9 * tp_end)[0]
    return axial(inclination_deg(s.p[last[:: max(1, last.size // 300)]]))[0]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("/tmp/studies-refactor-check"))
    ap.add_argument("--store", type=Path, default=None)
    ap.add_argument("--reuse", action="store_true", help="compare the files already in --out")
    ap.add_argument(
        "--committed",
        type=Path,
        default=HERE / "results" / "studies",
        help="the files to compare with (default: the committed ones)",
    )
    ap.add_argument(
        "--report",
        default="refactor_check",
        help="name of the report (benchmarks/results/studies/NAME.json)",
    )
    a = ap.parse_args(argv)
    import studies

    if not a.reuse:
        store = a.store or (a.out / "store")
        for st in FILES:
            rc = studies.main([st, "--out", str(a.out), "--store", str(store), "--yes"])
            if rc:
                return rc
    report: dict = {"command": "python benchmarks/studies_refactor_check.py "
                    + " ".join(argv if argv is not None else sys.argv[1:]),
                    "load_average": list(os.getloadavg()), "files": {}}  # fmt: skip
    for files in FILES.values():
        for f in files:
            report["files"][f] = compare(a.committed / f, a.out / f)
    fin = report["files"]["rule_unit_final.csv"]
    rows = fin.get("differing_rows", [])[:5]  # at most 5 reruns
    if rows:
        committed = pd.read_csv(a.committed / "rule_unit_final.csv")
        report["rule_unit_final_old_path"] = []
        for i in rows:
            v = old_path_final(committed.iloc[i])
            new = float(pd.read_csv(a.out / "rule_unit_final.csv").final_axial_mean_deg[i])
            report["rule_unit_final_old_path"].append({
                "row": i, "old_path_today": v,
                "committed": float(committed.final_axial_mean_deg[i]), "engine": new,
                "engine_equals_old_path_today": bool(_bits(np.array([v]))[0]
                                                     == _bits(np.array([new]))[0]),
            })  # fmt: skip
    path = HERE / "results" / "studies" / f"{a.report}.json"
    path.write_text(json.dumps(report, indent=1))
    for f, r in report["files"].items():
        n = r.get("n_differ", 0)
        print(f"{f}: {'identical' if r['identical'] else f'{n} values differ'} "
              f"({r['rows']} rows x {r['columns']} columns)")  # fmt: skip
    for r in report.get("rule_unit_final_old_path", []):
        print(f"  rule_unit_final row {r['row']}: engine == pre-engine path today: "
              f"{r['engine_equals_old_path_today']}")  # fmt: skip
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
