"""Peer comparisons in one run (docs/speed_accuracy.md). Usage:
    python benchmarks/bench_peers.py
(1) M = 256 stochastic scene: CPU time of sdeint.stratHeun at half its stability limit vs our
    schemes at the same (or better) strong error on the same Brownian path, for the defaults
    (heun projected with the Fixman drift vs sdeint_strat with it) and beside them the plain
    SDE (heun project=False, fixman=False, and expou, vs sdeint_strat fixman=False);
(2) deterministic reversal scene: scipy BDF at rtol vs our cheapest scheme at equal error
    (from benchmarks/results/work_precision.json);
(3) per-step cost of the deterministic kernel vs M (log-log slope).
Writes benchmarks/results/bench_peers.json."""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this tree's modes, whatever is installed
sys.path.insert(1, str(ROOT / "benchmarks"))
from _options import record  # noqa: E402

import modes  # noqa: E402
from modes.bench import machine_info, reversal_scene, thermal_scene  # noqa: E402

RES = Path(__file__).parent / "results"


def _rel(a, b):  # noqa: ANN001, ANN202
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _timed(fn, repeat=3):  # noqa: ANN001, ANN202
    """(result, median wall s, median process CPU s) of `repeat` calls. The CPU time of the
    process (all its threads: sdeint's dense algebra may use BLAS threads) is what the
    shared machine perturbs least; the ratios quoted are of CPU times."""
    ts, cs, out = [], [], None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    return out, float(np.median(ts)), float(np.median(cs))


#: the two pairs of the M = 256 comparison: each solves one SDE with one reference
#: (heun at 32x the finest step on the same path): "default", everything as simulate runs it
#: by default (heun projected with the Fixman drift, sdeint_strat with the Fixman drift), and
#: "plain", the SDE without the drift (heun project=False, fixman=False; sdeint_strat
#: fixman=False; expou, which has no Fixman drift, docs/stochastic.md 1)
PAIRS = {
    "default": {"ref": {}, "sdeint": {}, "ours": {"heun": {}}},
    "plain": {"ref": {"project": False, "fixman": False}, "sdeint": {"fixman": False},
              "ours": {"heun": {"project": False, "fixman": False}, "expou": {}}},
}  # fmt: skip
WHY = {"plain": "the plain SDE (no Fixman drift), beside the default (issue 22)"}


def m256(t_end: float = 4e-5) -> dict:
    M = 256
    sc = thermal_scene(M).replace(t_end=t_end)
    sig = float(modes.noise.mean_field_tension(M, 0.06, 1e-3))
    lim = modes.stable_dt(sc, "heun", sig + 50)
    n_s = 10 * max(1, math.ceil(t_end / (0.5 * lim) / 10))  # sdeint at half its limit
    fine = n_s * 32
    rng = np.random.default_rng(0)
    xi = rng.standard_normal((fine, M - 1, 2))

    def coarse(n, fine=fine, xi=xi):  # noqa: ANN001, ANN202
        r = fine // n
        return xi.reshape(n, r, M - 1, 2).sum(axis=1) / math.sqrt(r)

    xs = coarse(n_s)
    out = {"M": M, "t_end": t_end, "sdeint_steps": n_s, "reference_steps": fine, "pairs": {},
           "runs": []}  # fmt: skip
    for pair, opt in PAIRS.items():
        why = WHY.get(pair, "")
        ref = modes.simulate(sc, "heun", t_end / fine, save_every=fine // 10, xi=xi,
                             **opt["ref"])  # fmt: skip
        sd, w_sd, c_sd = _timed(lambda opt=opt: modes.simulate(
            sc, "sdeint_strat", t_end / n_s, save_every=n_s // 10, xi=xs, **opt["sdeint"]),
            1)  # fmt: skip
        e_sd = _rel(sd.p, ref.p)
        row = {"sdeint_wall_s": w_sd, "sdeint_cpu_s": c_sd, "sdeint_error": e_sd, "ours": []}
        out["runs"] += [record(f"{pair}: reference heun", sc, "heun", ref, why=why),
                        record(f"{pair}: sdeint_strat", sc, "sdeint_strat", project=False,
                               fixman=bool(sd.info["fixman"]), why=why)]  # fmt: skip
        for name, kw in opt["ours"].items():
            n = 10
            while n <= fine:
                if fine % n == 0:
                    xc = coarse(n)
                    r, w, c = _timed(lambda n=n, name=name, xc=xc, kw=kw: modes.simulate(
                        sc, name, t_end / n, save_every=n // 10, xi=xc, **kw))  # fmt: skip
                    e = _rel(r.p, ref.p) if r.success else math.inf
                    if e <= e_sd:
                        row["ours"].append({"method": name, "steps": n, "wall_s": w, "cpu_s": c,
                                            "error": e, "speedup_vs_sdeint": c_sd / c,
                                            "speedup_vs_sdeint_wall": w_sd / w})  # fmt: skip
                        out["runs"].append(record(f"{pair}: {name}", sc, name, r, why=why))
                        break
                n *= 2
        out["pairs"][pair] = row
    return out


def bdf_vs_ours() -> list[dict]:
    path = RES / "work_precision.json"
    if not path.exists():
        return []
    det = json.loads(path.read_text())["deterministic"]["schemes"]
    ours = [(r["wall_s"], r["error"], k) for k in ("euler", "rk2", "rk4", "etd2")
            for r in det[k] if r["error"] is not None]  # fmt: skip
    rows = []
    for r in det["bdf"]:
        if r["error"] is None:
            continue
        ok = [(w, e, k) for w, e, k in ours if e <= r["error"]]
        if ok:
            w, e, k = min(ok)
            rows.append({"bdf_rtol": r["rtol"], "bdf_error": r["error"], "bdf_wall_s": r["wall_s"],
                         "ours": k, "ours_error": e, "ours_wall_s": w,
                         "speedup": r["wall_s"] / w})  # fmt: skip
    return rows


def cost_vs_M() -> dict:
    rows, runs = [], []
    for M in (16, 32, 64, 128, 256, 512):
        sc = modes.Scene(params=modes.ModelParams(tension=5.0),
                         shape=modes.FromArray(values=tuple(np.full(M - 1, 1e-3 + 0j))),
                         M=M, t_end=1.0)  # fmt: skip
        n = 20000
        dt = 0.5 * modes.stable_dt(sc, "rk2", 5.0)
        row = {"M": M}
        for name in ("rk2", "etd2"):
            r, w, c = _timed(lambda name=name, dt=dt, sc=sc, n=n: modes.simulate(
                sc.replace(t_end=n * dt), name, dt, save_every=n))  # fmt: skip
            row[name + "_us_per_step"] = 1e6 * w / n
            row[name + "_cpu_us_per_step"] = 1e6 * c / n
            if M == 16:
                runs.append(record(f"cost_vs_M {name}", sc, name, r))
        rows.append(row)
    Ms = np.array([r["M"] for r in rows], float)
    slopes = {k: float(np.polyfit(np.log(Ms[2:]), np.log([r[k] for r in rows][2:]), 1)[0])
              for k in ("rk2_us_per_step", "etd2_us_per_step")}  # fmt: skip
    return {"rows": rows, "loglog_slope_M>=64": slopes, "runs": runs}


def main() -> None:
    RES.mkdir(exist_ok=True)
    load0 = os.getloadavg()
    out = {"command": "python benchmarks/bench_peers.py", "machine": machine_info(),
           "modes_file": modes.__file__,
           "load_average_start": load0, "m256_vs_sdeint": m256(), "bdf_vs_ours": bdf_vs_ours(),
           "cost_vs_M": cost_vs_M()}  # fmt: skip
    out["load_average_end"] = os.getloadavg()
    # bdf_vs_ours reads results/work_precision.json: the deterministic schemes and scipy BDF on
    # modes.bench.reversal_scene(48), each with simulate's defaults (no projection, no drift)
    wp = [
        record(
            f"bdf_vs_ours {k} (work_precision.json)",
            reversal_scene(48),
            k,
            project=False,
            fixman=False,
        )
        for k in ("euler", "rk2", "rk4", "etd2", "bdf")
    ]
    out["runs"] = out["m256_vs_sdeint"]["runs"] + out["cost_vs_M"]["runs"] + wp
    (RES / "bench_peers.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: v for k, v in out.items() if k != "machine"}, indent=1))


if __name__ == "__main__":
    main()
