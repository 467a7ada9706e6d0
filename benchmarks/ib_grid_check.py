"""The IB's grid check of the periodic studies (issue 19 item 3): n = 128, 256, 512 vs bicheck.

    python benchmarks/studies.py period-vs-ch --solver ib --size grid --suffix grid --yes
    python benchmarks/studies.py period-vs-ch --solver ib --size grid --suffix n256_grid \\
        --setting n=256 --setting N=512 --yes
    python benchmarks/studies.py period-vs-ch --solver ib --size grid --suffix n512_grid \\
        --setting n=512 --setting N=1024 --yes                    # optional third grid
    python benchmarks/studies.py period-vs-ch --solver bi --size grid --suffix grid --yes
    python benchmarks/studies.py period-vs-ch --solver bi --size grid --suffix N160_grid \\
        --setting N=160 --yes                       # the reference (also N=320, N320_grid)
    python benchmarks/studies.py period-vs-ch --solver ib --size grid --only-kind det --yes \\
        --setting n=256 --setting N=512 --setting images=corrected --suffix n256_corrected_grid
    python benchmarks/studies.py period-vs-ch --solver ib --size grid --only-kind det --yes \\
        --setting n=384 --setting N=512 --setting box=9 --suffix n384_box9_grid   # same h, box 9 R
    # every C_h (the C_h = 100 runs are reused): --size grid-all, the same commands with the
    # suffixes grid_all (n = 128, bicheck) and n256_grid_all (n = 256)
    python benchmarks/ib_grid_check.py        # -> results/studies/ib_grid_check.json

Reads the tables the study wrote (results/studies/period_vs_ch_ib_grid.csv,
period_vs_ch_ib_n256_grid.csv and, where it exists, period_vs_ch_ib_n512_grid.csv: the
elongated vesicle at C_h = 100, t' <= 6, one deterministic ROS2 run and 5 stochastic trapezoid
realizations per grid, periods read on t' = 2..6; and bicheck's deterministic run of the same
window, period_vs_ch_bi_grid.csv, the exact reference of the deterministic runs) and, per
reading (the reversal interval, the flow's full cycle, the peak-to-peak of every tension peak),
sets the grids side by side: over the OK stochastic runs the mean, its standard error (std /
sqrt(n), n the OK runs) and the difference of each finer grid to the next coarser one in units
of the combined standard error; for the deterministic runs the relative difference, and each
grid's relative error against bicheck. Counting rule of the studies: only runs with status OK
enter a statistic. The realizations of the two grids are independent draws (a seed draws
different noise on a different grid), so the comparison is of ensemble means, not run by run.
Every comparison is made at each C_h the tables hold.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from _bi_common import machine  # noqa: E402

RES = ROOT / "benchmarks" / "results" / "studies"
OUT = RES / "ib_grid_check.json"
# each grid's table: the every-C_h one (size grid-all) where it exists, else the C_h = 100 one
GRIDS = {"n128": ("period_vs_ch_ib_grid_all.csv", "period_vs_ch_ib_grid.csv"),
         "n256": ("period_vs_ch_ib_n256_grid_all.csv", "period_vs_ch_ib_n256_grid.csv"),
         "n512": ("period_vs_ch_ib_n512_grid.csv",)}  # fmt: skip
# the reference: bicheck at N = 160 (N = 320 gives the same full cycle to 4 digits at C_h = 100);
# its default N = 80 and the IB's deterministic variants (box, images) beside it
BI = ("period_vs_ch_bi_N160_grid_all.csv", "period_vs_ch_bi_N160_grid.csv")
DET_VARIANTS = {
    "bi_N80": ("period_vs_ch_bi_grid_all.csv", "period_vs_ch_bi_grid.csv"),
    "bi_N320": ("period_vs_ch_bi_N320_grid.csv",),
    "ib_n256_images_corrected": ("period_vs_ch_ib_n256_corrected_grid.csv",),
    "ib_n384_box9": ("period_vs_ch_ib_n384_box9_grid.csv",),
}
READINGS = ("reading_reversal_interval", "reading_full_cycle", "reading_peak_every")


def summary(df: pd.DataFrame) -> dict:
    """Per kind, the OK runs' readings: mean, std, standard error, n; and the statuses."""
    out: dict = {"statuses": df["status"].value_counts().to_dict()}
    ok = df[df["status"] == "OK"]
    for kind, g in ok.groupby("kind"):
        k: dict = {"n_ok": int(len(g)), "cpu_s": float(g["cpu_s"].sum())}
        for r in READINGS:
            x = g[r].astype(float)
            sd = float(x.std(ddof=1)) if len(x) > 1 else math.nan
            k[r] = {"mean": float(x.mean()), "std": sd,
                    "se": sd / math.sqrt(len(x)) if len(x) > 1 else math.nan}  # fmt: skip
        out[str(kind)] = k
    return out


def _table(names: tuple[str, ...]) -> Path | None:
    return next((RES / n for n in names if (RES / n).exists()), None)


def compare(s: dict, ref: dict) -> dict:
    """At one C_h: each grid's deterministic error against bicheck, its stochastic-minus-
    deterministic difference, and each finer grid's stochastic mean minus the next coarser's."""
    comp: dict = {}
    names = list(s)
    for r in READINGS:
        row: dict = {}
        for g in names:
            d, z = s[g].get("det", {}).get(r), s[g].get("sto", {}).get(r)
            if d and r in ref:
                row[f"det_{g}_vs_bi_rel"] = (d["mean"] - ref[r]) / ref[r]
            if d and z:
                row[f"sto_minus_det_{g}_rel"] = (z["mean"] - d["mean"]) / d["mean"]
                row[f"sto_minus_det_{g}_in_se"] = ((z["mean"] - d["mean"]) / z["se"]
                                                   if z["se"] > 0 else math.nan)  # fmt: skip
        for coarse, fine in zip(names, names[1:], strict=False):
            a, b = s[coarse].get("sto", {}).get(r), s[fine].get("sto", {}).get(r)
            if a and b:
                se = math.hypot(a["se"], b["se"])
                row[f"sto_{fine}_minus_{coarse}_rel"] = (b["mean"] - a["mean"]) / b["mean"]
                row[f"sto_{fine}_minus_{coarse}_in_se"] = ((b["mean"] - a["mean"]) / se
                                                           if se > 0 else math.nan)  # fmt: skip
        comp[r] = row
    return comp


def main() -> None:
    grids = {g: t for g, n in GRIDS.items() if (t := _table(n)) is not None}
    bi_path = _table(BI)
    if "n128" not in grids or "n256" not in grids or bi_path is None:
        raise SystemExit("missing tables: run the study commands of the docstring (n = 128, "
                         "256 and bicheck at least)")  # fmt: skip
    tabs = {g: pd.read_csv(p) for g, p in grids.items()}
    bi = pd.read_csv(bi_path)
    bi = bi[(bi["status"] == "OK") & (bi["kind"] == "det")]
    per_ch: dict = {}
    for ch in sorted(set().union(*(set(t["C_h_thesis"]) for t in tabs.values()))):
        s = {g: summary(t[t["C_h_thesis"] == ch]) for g, t in tabs.items()
             if (t["C_h_thesis"] == ch).any()}  # fmt: skip
        b = bi[bi["C_h_thesis"] == ch]
        ref = {r: float(b[r].iloc[0]) for r in READINGS} if len(b) else {}
        var: dict = {}
        for name, files in DET_VARIANTS.items():
            path = _table(files)
            if path is None:
                continue
            v = pd.read_csv(path)
            allv = v[v["C_h_thesis"] == ch]
            sto = summary(allv[allv["kind"] == "sto"]) if (allv["kind"] == "sto").any() else None
            v = v[(v["status"] == "OK") & (v["kind"] == "det") & (v["C_h_thesis"] == ch)]
            if sto is not None and "sto" in sto and len(v):
                z, d0 = sto["sto"]["reading_full_cycle"], float(v["reading_full_cycle"].iloc[0])
                sto["sto_minus_det_full_cycle_rel"] = (z["mean"] - d0) / d0
                sto["sto_minus_det_full_cycle_in_se"] = (z["mean"] - d0) / z["se"]
            if len(v):
                var[name] = {r: {"value": float(v[r].iloc[0]),
                                 "vs_bi_rel": (float(v[r].iloc[0]) - ref[r]) / ref[r]
                                 if r in ref else None} for r in READINGS}  # fmt: skip
                var[name]["table"] = str(path.relative_to(ROOT))
                if sto is not None:
                    var[name]["stochastic"] = sto
        per_ch[str(int(ch))] = {"grids": s, "bicheck_det": ref, "comparisons": compare(s, ref),
                                "det_variants": var}  # fmt: skip
    out = {"command": "python benchmarks/ib_grid_check.py", "machine": machine(),
           "tables": {g: str(p.relative_to(ROOT)) for g, p in grids.items()},
           "bicheck_table": str(bi_path.relative_to(ROOT)), "C_h": per_ch}  # fmt: skip
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    for ch, v in per_ch.items():
        print(f"C_h = {ch}:", json.dumps(v["comparisons"]["reading_full_cycle"]))


if __name__ == "__main__":
    main()
