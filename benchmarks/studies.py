"""The thesis's chapter 3 and 4 studies (Wang 2019), one subcommand each (docs/studies.md).

    python benchmarks/studies.py reversal      [--full] [--ib]   # Figs 3.3-3.5
    python benchmarks/studies.py threshold     [--full]          # Figs 3.6-3.25
    python benchmarks/studies.py mstar-vs-chi  [--full]          # Fig 4.5
    python benchmarks/studies.py period-vs-ch  [--full]          # Fig 4.10

Each writes CSV + PNG + JSON (with runtimes) to benchmarks/results/studies/ (or --out). The
default sizes run in well under 2 minutes each on the project's 2-core machine with the linear
mode model (`modes`); `--full` is a bigger size for a bigger machine; `--ib` adds a small
immersed-boundary run (ibcheck, n = 64, N = 128, box 6) where it is affordable (only the single
reversal: the periodic studies would need millions of IB steps).

Scenes (thesis sections 3.2-3.3 and chapter 4): kappa = 1e-19 J, eta = 1e-3 Pa s (lambda = 1),
T = 293 K, L_d = 4e-4 m; quasi-circular: axis ratio 0.8, A = 1.0053e-9 m^2; elongated: a = 2e-5 m,
b = 0.8e-5 m (R = sqrt(a b), axis ratio 0.4; the mode model conserves the quadratic Delta of the
exact ellipse spectrum, 1.425, not the exact 0.994 -- far outside its quasi-circular range).
Time is reported as t' = S t (S the strain rate in 1/s, t in s). The thesis's thresholds
C_h = 20, 50, 100, 200 are in a unit it never states; here C_h is a fraction f of sqrt(Delta/3)
(the |p_2| holding all the excess length; modes.ThresholdReversal(relative=True)) with
f = F_MAX * C_h / 200, F_MAX = 0.9: the thesis's ratios are kept and the largest is just below the
largest reachable |p_2|. This mapping is a choice, not a reconstruction.

Deterministic runs (no noise) of the linear model from the exact ellipse have nothing to amplify
(the ellipse holds even modes only, and the steady flow before the reversal damps them), so every
deterministic run here is seeded **at the first reversal**: the state reached under the steady
flow gets SEED = 1e-6 added to every even mode, real with random signs (the shape keeps both
mirror symmetries, as the thesis's deterministic IB shapes do), then rescaled to keep Delta.
Stochastic runs start from the exact ellipse at t = 0 with thermal noise on.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the study_*.py files beside this one

from _studies_common import OUT, SIZES, write_json  # noqa: E402
from study_mstar_vs_chi import study_mstar  # noqa: E402
from study_period_vs_ch import study_period  # noqa: E402
from study_reversal import study_reversal  # noqa: E402
from study_threshold import study_threshold  # noqa: E402

# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------
STUDIES: dict[str, Callable[..., dict[str, Any]]] = {
    "reversal": study_reversal,
    "threshold": study_threshold,
    "mstar-vs-chi": study_mstar,
    "period-vs-ch": study_period,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("study", choices=sorted(STUDIES))
    ap.add_argument("--full", action="store_true", help="bigger sizes (a bigger machine)")
    ap.add_argument(
        "--size",
        choices=sorted(SIZES["reversal"]),
        default=None,
        help="explicit size (toy: the smoke test's; overrides --full)",
    )
    ap.add_argument("--ib", action="store_true", help="add small ibcheck runs where affordable")
    ap.add_argument("--out", type=Path, default=OUT, help=f"output folder (default {OUT})")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    fn = STUDIES[a.study]
    size = a.size or ("full" if a.full else "default")
    kw: dict[str, Any] = {"out": a.out, "size": size}
    if a.study == "reversal":
        kw["ib"] = a.ib
    elif a.ib:
        print(f"--ib: skipped for {a.study} (periodic reversals need ~1e6-1e7 IB steps)")
    payload = fn(**kw)
    payload["wall_time_s"] = time.perf_counter() - t
    payload["size"] = size
    payload["ib_skipped"] = a.ib and a.study != "reversal"
    path = write_json(a.out, a.study, payload)
    print(f"{a.study}: {payload['wall_time_s']:.1f} s -> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
