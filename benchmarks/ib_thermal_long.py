"""Long thermal runs (issue 20; docs/ibcheck.md 4b): the thermal scene of
benchmarks/ib_si_thermal.py (Theta = 0.01, Delta = 0.006 in p_2, n = 32, N = 64, box 4, M = 12)
for t_end (200 tau) with the explicit midpoint rule at its default step and trap at F x the
explicit stable step, several seeds; per run the end area, the mean spring tension of the
first and the second half of t >= t_skip with batch-mean standard errors, and <|p_m|^2>. The
pooled runs of a (scheme, factor, settings) give the equipartition ratios
<|p_m|^2> / (Theta / E_m(sigma_bar)) for m = 3..8 (docs/model.md 5; sigma_bar from the mean
field of the measured band m = 2..12, as in tests/test_ib_thermal.py), with standard errors
from the batch means of all runs. Usage:

    python benchmarks/ib_thermal_long.py run --scheme midpoint --factor 0.5 --seed 1
        [--t-end 200] [--legacy]         # one run -> results/ib_thermal_long/<name>.json
    python benchmarks/ib_thermal_long.py report   # pools the runs -> results/ib_thermal_long.json

--legacy runs with the settings before issue 20 (noise_draw="grid", area_correction="none").
Each run file keeps the batch means (5 tau batches) of the tension, area and |p_m|^2 from
which the report recomputes every number.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np
from ib_si_thermal import THETA, thermal_case
from scipy.optimize import brentq

import ibcheck
from ibcheck.setup import LEGACY
from modes.bench import machine_info

RES = Path(__file__).parent / "results"
DIR = RES / "ib_thermal_long"
T_SKIP = 2.0
BATCH = 5.0


def run(scheme: str, factor: float, seed: int, t_end: float, legacy: bool) -> Path:
    sc, base = thermal_case(t_end, seed)
    dts = ibcheck.simulate(sc.replace(t_end=1e-9), **base, dt=1e-9).info["dt_stable"]
    dt = None if scheme == "midpoint" else factor * dts
    extra = dict(LEGACY) if legacy else {}
    save = max(1, int(round(0.02 / (factor * dts))))
    t0 = time.perf_counter()
    r = ibcheck.simulate(sc, **base, scheme=scheme, dt=dt, save_every=save, **extra)
    wall = time.perf_counter() - t0
    sel = r.t >= T_SKIP
    t = r.t[sel]
    nb = int(round((t[-1] - T_SKIP) / BATCH))
    edges = T_SKIP + BATCH * np.arange(nb + 1)
    idx = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, nb - 1)
    P = np.abs(r.modes[sel]) ** 2
    bm = lambda v: [float(np.mean(v[idx == k])) for k in range(nb)]  # noqa: E731
    out = {"scheme": scheme, "factor": factor, "seed": seed, "legacy": legacy,
           "settings": {k: getattr(r.settings, k) for k in ("noise_draw", "area_correction")},
           "dt": r.info["dt"], "dt_stable": dts, "t_end": t_end, "status": r.status,
           "message": r.message, "steps": r.info["nsteps"], "save_every": save,
           "area0": float(r.area[0]), "area_end_rel": float(r.area[-1] / r.area[0] - 1),
           "area_max_abs_rel": float(np.max(np.abs(r.area / r.area[0] - 1))),
           "batch_tau": BATCH, "t_skip": T_SKIP, "batch_edges": edges.tolist(),
           "tension_batches": bm(r.tension[sel]), "area_batches": bm(r.area[sel]),
           "p2_batches": [bm(P[:, j]) for j in range(P.shape[1])],
           "wall_s": wall, "loadavg": os.getloadavg(), "machine": machine_info()}  # fmt: skip
    DIR.mkdir(parents=True, exist_ok=True)
    name = f"{scheme}_{factor:g}x_seed{seed}{'_legacy' if legacy else ''}.json"
    path = DIR / name
    path.write_text(json.dumps(out, indent=1))
    return path


def _se(v: np.ndarray) -> float:
    return float(np.std(v, ddof=1) / math.sqrt(v.size)) if v.size > 1 else math.nan


def report() -> dict:
    runs = [json.loads(p.read_text()) for p in sorted(DIR.glob("*.json"))]
    groups: dict[tuple, list] = {}
    for r in runs:
        groups.setdefault((r["scheme"], r["factor"], r["legacy"]), []).append(r)
    m = np.arange(2, 13)
    rows = []
    for (scheme, factor, legacy), rs in sorted(groups.items()):
        # pooled batches (all runs): tension halves, equipartition
        ten = [np.array(r["tension_batches"]) for r in rs]
        half = [len(v) // 2 for v in ten]
        first = np.concatenate([v[:h] for v, h in zip(ten, half, strict=True)])
        second = np.concatenate([v[h:] for v, h in zip(ten, half, strict=True)])
        Pb = np.concatenate([np.array(r["p2_batches"]).T for r in rs])  # (batches, modes)
        P = Pb.mean(axis=0)
        dband = float(np.sum((m * m - 1) * P))
        sbar = brentq(lambda x, d=dband: float(np.sum(THETA / (m * m - 1.5 + x)) - d), -2.49,
                      1e4)  # fmt: skip
        ratio = P / (THETA / ((m * m - 1) * (m * m - 1.5 + sbar)))
        se = Pb.std(axis=0, ddof=1) / math.sqrt(Pb.shape[0]) / P * ratio
        sig = float(np.concatenate(ten).mean())
        ratio_s = P / (THETA / ((m * m - 1) * (m * m - 1.5 + sig)))
        # the polygon's discrete symbol m_h = (N / pi) sin(m pi / N) in place of m (the
        # node-scale softness of docs/ibcheck.md 5-6; N = 64), mean field solved with it too
        mh2 = ((64 / math.pi) * np.sin(m * math.pi / 64)) ** 2
        sbar_h = brentq(lambda x, d=dband, q=mh2: float(np.sum(THETA * (m * m - 1) / ((q - 1)
                        * (q - 1.5 + x))) - d), -2.4, 1e4)  # fmt: skip
        ratio_h = P / (THETA / ((mh2 - 1) * (mh2 - 1.5 + sbar_h)))
        se_h = Pb.std(axis=0, ddof=1) / math.sqrt(Pb.shape[0]) / P * ratio_h
        diff = float(second.mean() - first.mean())
        diff_se = math.hypot(_se(first), _se(second))
        rows.append({
            "scheme": scheme, "factor": factor, "legacy": legacy, "runs": len(rs),
            "seeds": [r["seed"] for r in rs], "dt": rs[0]["dt"], "t_end": rs[0]["t_end"],
            "status": [r["status"] for r in rs],
            "area_end_rel": [r["area_end_rel"] for r in rs],
            "area_max_abs_rel": [r["area_max_abs_rel"] for r in rs],
            "tension_first_half": float(first.mean()), "tension_first_half_se": _se(first),
            "tension_second_half": float(second.mean()), "tension_second_half_se": _se(second),
            "tension_difference": diff, "tension_difference_se": diff_se,
            "tension_difference_z": diff / diff_se if diff_se > 0 else math.nan,
            "sigma_bar": sbar, "sigma_springs": sig,
            "ratio_m3_8_mean_field": ratio[1:7].tolist(), "ratio_m3_8_stderr": se[1:7].tolist(),
            "ratio_m3_8_spring_tension": ratio_s[1:7].tolist(),
            "sigma_bar_discrete": sbar_h, "ratio_m3_8_discrete": ratio_h[1:7].tolist(),
            "ratio_m3_8_discrete_stderr": se_h[1:7].tolist(),
            "max_dev_m3_8_discrete": float(np.max(np.abs(ratio_h[1:7] - 1))),
            "max_dev_m3_8": float(np.max(np.abs(ratio[1:7] - 1))),
            "batches": int(Pb.shape[0]), "wall_s": [r["wall_s"] for r in rs],
            "loadavg": [r["loadavg"] for r in rs]})  # fmt: skip
    out = {"theta": THETA, "scene": "benchmarks/ib_si_thermal.py thermal_case", "rows": rows,
           "machine": machine_info()}  # fmt: skip
    (RES / "ib_thermal_long.json").write_text(json.dumps(out, indent=1))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["run", "report"])
    ap.add_argument("--scheme", default="midpoint")
    ap.add_argument("--factor", type=float, default=0.5, help="x the explicit stable step")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--t-end", type=float, default=200.0)
    ap.add_argument("--legacy", action="store_true")
    a = ap.parse_args(argv)
    if a.what == "run":
        print(run(a.scheme, a.factor, a.seed, a.t_end, a.legacy))
    else:
        for r in report()["rows"]:
            print(json.dumps({k: r[k] for k in ("scheme", "factor", "legacy", "runs",
                  "area_end_rel", "tension_difference", "tension_difference_se",
                  "ratio_m3_8_mean_field", "ratio_m3_8_stderr")}))  # fmt: skip


if __name__ == "__main__":
    main()
