"""The thesis's chapter 3 and 4 studies (Wang 2019), one subcommand each (docs/studies.md).

    python benchmarks/studies.py reversal      [--full] [--ib] [--ib-resolved]  # Figs 3.3-3.5
    python benchmarks/studies.py threshold     [--full] [--rule R] [--ch-unit U]  # Figs 3.6-3.25
    python benchmarks/studies.py mstar-vs-chi  [--full] [--rule R] [--ch-unit U]  # Fig 4.5
    python benchmarks/studies.py period-vs-ch  [--full] [--rule R] [--ch-unit U]  # Fig 4.10
    python benchmarks/studies.py rule-unit     [--full]          # every (rule, unit) pair

Each study is one file (benchmarks/study_<name>.py) with the shared pieces in
benchmarks/_studies_common.py. Each writes CSV + PNG + JSON (with runtimes) to
benchmarks/results/studies/ (or --out). The default sizes run in under 2 minutes each on the
project's 2-core machine with the linear mode model (`modes`) (rule-unit: 101 s CPU, it
runs every pair); `--full` is a bigger size for a bigger machine; `--ib` adds a small
immersed-boundary run (ibcheck, n = 64, N = 128, box 6) where it is affordable (only the single
reversal: the periodic studies would need millions of IB steps); `--ib-resolved` then runs the
IB at the grids that resolve the wrinkles (n = 256 and 512, semi-implicit steps,
benchmarks/ib_flagship.py: about 1.5 h on 2 cores, resumable; docs/studies.md 1b).

Scenes (thesis sections 3.2-3.3 and chapter 4): kappa = 1e-19 J, eta = 1e-3 Pa s (lambda = 1),
T = 293 K, L_d = 4e-4 m; quasi-circular: axis ratio 0.8, A = 1.0053e-9 m^2; elongated: a = 2e-5 m,
b = 0.8e-5 m (R = sqrt(a b), axis ratio 0.4; the mode model conserves the quadratic Delta of the
exact ellipse spectrum, 1.425, not the exact 0.994 -- far outside its quasi-circular range).
Time is reported as t' = S t (S the strain rate in 1/s, t in s). The thesis's thresholds
C_h = 20, 50, 100, 200 are in a unit it never states: --ch-unit picks a reading
(modes.flows.THRESHOLD_UNITS, the "ch-*" names) and --rule the reversal rule (modes.flows.RULES);
the defaults (_studies_common.DEFAULT_RULE, DEFAULT_UNIT) are the pair best supported by the
rule-unit study (docs/studies.md 5), a reading, not a reconstruction.

Deterministic runs (no noise) of the linear model from the exact ellipse have nothing to amplify
(the ellipse holds even modes only, and the steady flow before the reversal damps them), so every
deterministic run here is seeded **at the first reversal**: the state reached under the steady
flow gets SEED = 1e-6 added to every even mode, real with random signs (the shape keeps both
mirror symmetries, as the thesis's deterministic IB shapes do), then rescaled to keep Delta.
Stochastic runs start from the exact ellipse at t = 0 with thermal noise on.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the study_*.py files beside this one

from _studies_common import (  # noqa: E402
    CH_THESIS,
    DEFAULT_RULE,
    DEFAULT_UNIT,
    OUT,
    SIZES,
    STRAINS,
    ThresholdChoice,
    elong,
    quasi,
    write_json,
)
from study_mstar_vs_chi import study_mstar  # noqa: E402
from study_period_vs_ch import study_period  # noqa: E402
from study_reversal import study_reversal  # noqa: E402
from study_rule_unit import study_rule_unit  # noqa: E402
from study_threshold import study_threshold  # noqa: E402

import modes  # noqa: E402

# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------
STUDIES: dict[str, Callable[..., dict[str, Any]]] = {
    "reversal": study_reversal,
    "threshold": study_threshold,
    "mstar-vs-chi": study_mstar,
    "period-vs-ch": study_period,
    "rule-unit": study_rule_unit,
}
__all__ = ["CH_THESIS", "DEFAULT_RULE", "DEFAULT_UNIT", "SIZES", "STRAINS", "STUDIES", "main"]
THRESHOLD_STUDIES = ("threshold", "mstar-vs-chi", "period-vs-ch", "rule-unit")


def _choice(a: argparse.Namespace) -> ThresholdChoice:
    """The threshold reading of the command line, checked against every vesicle and C_h the
    study runs (ValueError naming the option and the admissible range)."""
    try:
        modes.flows.check_rule(a.rule)
    except ValueError as e:
        raise ValueError(f"--rule: {e}") from None
    try:
        modes.flows.check_unit(a.ch_unit)
    except ValueError as e:
        raise ValueError(f"--ch-unit: {e}") from None
    try:
        c = ThresholdChoice(rule=a.rule, unit=a.ch_unit, dwell_prime=a.dwell)
    except ValueError as e:
        raise ValueError(f"--dwell: {e}") from None
    uses = {"threshold": [(quasi(), 100), (elong(), 100)], "mstar-vs-chi": [(elong(), 100)],
            "period-vs-ch": [(elong(), ch) for ch in CH_THESIS]}.get(a.study, [])  # fmt: skip
    size = a.size or ("full" if a.full else "default")
    M = SIZES[a.study][size].get("M", 32)
    for case, ch in uses:
        try:
            c.p2(case, ch, M)
        except ValueError as e:
            raise ValueError(f"--ch-unit: C_h = {ch} for the {case.name} vesicle: {e}") from None
    return c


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
    ap.add_argument(
        "--ib-resolved",
        action="store_true",
        help="reversal: also the IB at n = 256 and 512 (benchmarks/ib_flagship.py)",
    )
    ap.add_argument("--out", type=Path, default=OUT, help=f"output folder (default {OUT})")
    ap.add_argument("--rule", default=DEFAULT_RULE,
                    help=f"threshold rule, one of {', '.join(modes.flows.RULES)} "
                    f"(default {DEFAULT_RULE})")  # fmt: skip
    ap.add_argument("--ch-unit", default=DEFAULT_UNIT,
                    help="unit of the thesis's C_h, one of "
                    f"{', '.join(u for u in modes.flows.THRESHOLD_UNITS if u.startswith('ch-'))} "
                    f"(default {DEFAULT_UNIT})")  # fmt: skip
    ap.add_argument(
        "--dwell",
        type=float,
        default=0.0,
        help="refractory time between threshold reversals, in t' (default 0)",
    )
    a = ap.parse_args(argv)
    choice = None
    if a.study in THRESHOLD_STUDIES:
        try:
            choice = _choice(a)
        except ValueError as e:
            print(f"studies.py: error: {e}", file=sys.stderr)
            return 2
    a.out.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    cpu = time.process_time()
    fn = STUDIES[a.study]
    size = a.size or ("full" if a.full else "default")
    kw: dict[str, Any] = {"out": a.out, "size": size}
    if a.study == "reversal":
        kw["ib"] = a.ib
    elif a.ib:
        print(f"--ib: skipped for {a.study} (periodic reversals need ~1e6-1e7 IB steps)")
    if choice is not None:
        kw["choice"] = choice
    payload = fn(**kw)
    if a.study == "reversal" and a.ib_resolved:
        import ib_flagship

        ib_flagship.main(["run", "--jobs", "2"])
        payload["ib_resolved"] = "benchmarks/results/ib_flagship.json"
    payload["wall_time_s"] = time.perf_counter() - t
    payload["cpu_time_s"] = time.process_time() - cpu  # this process only (the box is shared)
    payload["load_average"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    payload["size"] = size
    payload["ib_skipped"] = a.ib and a.study != "reversal"
    if choice is not None:
        payload["threshold_reading"] = choice.describe()
    path = write_json(a.out, a.study, payload)
    reading = f" [rule {choice.rule}, C_h unit {choice.unit}]" if choice is not None else ""
    print(f"{a.study}{reading}: {payload['wall_time_s']:.1f} s wall, "
          f"{payload['cpu_time_s']:.1f} s CPU -> {path}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
