"""Which constrained law the noisy schemes sample, with and without the Fixman drift
(docs/stochastic.md 1): the protocol of tests/test_fixman.py (M = 20, Theta = 0.25,
Delta = 0.05, 160 realizations of 0.15 tau from exact draws of the plain law, dt = 2e-6),
pooled <|p_m|^2> E_m / Theta over m = 10..20, against the plain law and the metric-weighted one.

    python benchmarks/fixman_check.py [--cases heun,heun_fixman,heunproj,heunproj_fixman,expou]
                                      # writes benchmarks/results/fixman_check.json

Cases: "heun" is stochastic Heun without projection, "heunproj" with the projection onto the
length constraint after each step (the default of modes.simulate for heun with noise),
"_fixman" adds the metric drift; "expou" always projects. Every case passes fixman explicitly
(True or False), so the results do not depend on simulate's default; "heunproj_fixman" is what
the default `modes.simulate(scene, "heun", dt)` runs since issue 10 (tests/test_fixman.py
test_default_heun_samples_the_plain_constrained_law reproduces its number).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import modes  # noqa: E402

spec = importlib.util.spec_from_file_location("tf", ROOT / "tests" / "test_fixman.py")
assert spec is not None and spec.loader is not None
T = importlib.util.module_from_spec(spec)
spec.loader.exec_module(T)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="heun,heun_fixman,heunproj,heunproj_fixman,expou")
    a = ap.parse_args()
    rng = np.random.default_rng(2024)
    a2 = T.cb_draws(rng, T.N_CB)
    sbar = T.sigma_mf(T.DELTA)
    cb = (a2 * T.E(sbar) / T.THETA)[:, 8:].mean(1)
    wgt = np.sqrt(a2 @ (T.W * T.A))
    surf = cb * wgt / wgt.mean()
    ph = rng.uniform(0, 2 * np.pi, (T.R, T.M - 1))
    p0 = np.sqrt(a2[-T.R :]) * np.exp(1j * ph)
    p0 *= np.sqrt(T.DELTA / (np.abs(p0) ** 2 @ T.W))[:, None]
    grid = np.linspace(0.95 * T.DELTA, 1.1 * T.DELTA, 40)
    sg = np.array([T.sigma_mf(g) for g in grid])
    se_cb, se_surf = cb.std() / math.sqrt(cb.size), surf.std() / math.sqrt(surf.size)
    out = {"command": "python benchmarks/fixman_check.py --cases " + a.cases,
           "plain": [float(cb.mean()), se_cb], "weighted": [float(surf.mean()), se_surf],
           "cases": {}}  # fmt: skip
    for case in a.cases.split(","):
        method, fx = case.split("_")[0], case.endswith("_fixman")
        proj = method in ("heunproj", "expou")
        method = "heun" if method == "heunproj" else method
        pooled = []
        for i in range(T.R):
            sc = modes.Scene(params=modes.ModelParams(lam=T.LAM, theta=T.THETA),
                             shape=modes.FromArray(values=tuple(p0[i])),
                             flow=modes.Steady(chi=0.0), M=T.M, t_end=T.T_END,
                             noise=True)  # fmt: skip
            r = modes.simulate(sc, method, T.DT, save_every=T.SAVE, project=proj,
                               drift_tol=None, seed=np.random.SeedSequence([99, i]),
                               fixman=fx)  # fmt: skip
            keep = r.t > T.BURN
            e = T.E(np.interp(r.delta[keep], grid, sg))
            pooled.append(np.mean((np.abs(r.p[keep]) ** 2 * e / T.THETA)[:, 8:]))
        p = np.array(pooled)
        mu, se = float(p.mean()), float(p.std(ddof=1) / math.sqrt(p.size))
        z_cb = (mu - cb.mean()) / math.hypot(se, se_cb)
        z_w = (mu - surf.mean()) / math.hypot(se, se_surf)
        out["cases"][case] = {"pooled": mu, "se": se, "z_vs_plain": z_cb, "z_vs_weighted": z_w}
        print(f"{case:12s} {mu:.4f} +- {se:.4f}  z vs plain {z_cb:+.1f}, vs weighted {z_w:+.1f}"
              f"  (plain {cb.mean():.4f}, weighted {surf.mean():.4f})", flush=True)  # fmt: skip
    path = ROOT / "benchmarks" / "results" / "fixman_check.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
