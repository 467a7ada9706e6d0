"""Peer comparisons in one run (docs/speed_accuracy.md). Usage:
    python benchmarks/bench_peers.py
(1) M = 256 stochastic scene: wall time of sdeint.stratHeun at its largest stable step vs our
    schemes at the same (or better) strong error on the same Brownian path;
(2) deterministic reversal scene: scipy BDF at rtol vs our cheapest scheme at equal error
    (from benchmarks/results/work_precision.json);
(3) per-step cost of the deterministic kernel vs M (log-log slope).
Writes benchmarks/results/bench_peers.json."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

import modes
from modes.bench import machine_info, thermal_scene

RES = Path(__file__).parent / "results"


def _rel(a, b):  # noqa: ANN001, ANN202
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _timed(fn, repeat=3):  # noqa: ANN001, ANN202
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return out, float(np.median(ts))


def m256(t_end: float = 4e-5) -> dict:
    M = 256
    sc = thermal_scene(M).replace(t_end=t_end)
    sig = float(modes.noise.mean_field_tension(M, 0.06, 1e-3))
    lim = modes.stable_dt(sc, "heun", sig + 50)
    n_s = 10 * max(1, math.ceil(t_end / (0.5 * lim) / 10))  # sdeint at half its limit
    fine = n_s * 32
    rng = np.random.default_rng(0)
    xi = rng.standard_normal((fine, M - 1, 2))
    # fixman=False in every run here: the peers (sdeint.stratHeun, expou) and our heun solve the
    # same SDE, the one without the metric drift that is the default for noisy heun since
    # issue 10 (docs/stochastic.md 1; results/bench_peers.json was measured so)
    ref = modes.simulate(sc, "heun", t_end / fine, save_every=fine // 10, xi=xi, fixman=False)

    def coarse(n, fine=fine, xi=xi):  # noqa: ANN001, ANN202
        r = fine // n
        return xi.reshape(n, r, M - 1, 2).sum(axis=1) / math.sqrt(r)

    xs = coarse(n_s)
    sd, w_sd = _timed(lambda: modes.simulate(sc, "sdeint_strat", t_end / n_s,
                                             save_every=n_s // 10, xi=xs, fixman=False),
                      1)  # fmt: skip
    e_sd = _rel(sd.p, ref.p)
    out = {"M": M, "t_end": t_end, "sdeint_steps": n_s, "sdeint_wall_s": w_sd,
           "sdeint_error": e_sd, "ours": []}  # fmt: skip
    for name in ("heun", "expou"):
        n = 10
        while n <= fine:
            if fine % n == 0:
                xc = coarse(n)
                r, w = _timed(lambda n=n, name=name, xc=xc: modes.simulate(
                    sc, name, t_end / n, save_every=n // 10, xi=xc, fixman=False))  # fmt: skip
                e = _rel(r.p, ref.p) if r.success else math.inf
                if e <= e_sd:
                    out["ours"].append({"method": name, "steps": n, "wall_s": w, "error": e,
                                        "speedup_vs_sdeint": w_sd / w})  # fmt: skip
                    break
            n *= 2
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
    rows = []
    for M in (16, 32, 64, 128, 256, 512):
        sc = modes.Scene(params=modes.ModelParams(tension=5.0),
                         shape=modes.FromArray(values=tuple(np.full(M - 1, 1e-3 + 0j))),
                         M=M, t_end=1.0)  # fmt: skip
        n = 20000
        dt = 0.5 * modes.stable_dt(sc, "rk2", 5.0)
        row = {"M": M}
        for name in ("rk2", "etd2"):
            _, w = _timed(lambda name=name, dt=dt, sc=sc, n=n: modes.simulate(
                sc.replace(t_end=n * dt), name, dt, save_every=n))  # fmt: skip
            row[name + "_us_per_step"] = 1e6 * w / n
        rows.append(row)
    Ms = np.array([r["M"] for r in rows], float)
    slopes = {k: float(np.polyfit(np.log(Ms[2:]), np.log([r[k] for r in rows][2:]), 1)[0])
              for k in ("rk2_us_per_step", "etd2_us_per_step")}  # fmt: skip
    return {"rows": rows, "loglog_slope_M>=64": slopes}


def main() -> None:
    RES.mkdir(exist_ok=True)
    out = {"machine": machine_info(), "m256_vs_sdeint": m256(), "bdf_vs_ours": bdf_vs_ours(),
           "cost_vs_M": cost_vs_M()}  # fmt: skip
    (RES / "bench_peers.json").write_text(json.dumps(out, indent=1))
    print(json.dumps({k: v for k, v in out.items() if k != "machine"}, indent=1))


if __name__ == "__main__":
    main()
