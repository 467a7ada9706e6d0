"""The thesis's chapter 3 and 4 studies (Wang 2019), one subcommand each (docs/studies.md).

    python benchmarks/studies.py reversal      [--full] [--ib] [--ib-resolved]  # Figs 3.3-3.5
    python benchmarks/studies.py threshold     [--full] [--rule R] [--ch-unit U]  # Figs 3.6-3.25
    python benchmarks/studies.py mstar-vs-chi  [--full] [--rule R] [--ch-unit U]  # Fig 4.5
    python benchmarks/studies.py period-vs-ch  [--full] [--rule R] [--ch-unit U]  # Fig 4.10
    python benchmarks/studies.py rule-unit     [--full]          # every (rule, unit) pair
    python benchmarks/studies.py side-by-side  # the thesis, linear, bicheck, IB on one page

The periodic studies take --solver linear|bi|ib (default linear) and --setting KEY=VALUE for
the solver, run on the run engine (benchmarks/_studies_engine.py: a process pool of --workers,
or --scheduler ADDRESS for dask; every run stored under --store, so a rerun resumes), and print
the cost plan (the solvers' plan() summed, CPU and wall on the workers) before they start: more
than a minute asks for --yes or a --max-minutes budget; --plan prints it and stops.

Each study is one file (benchmarks/study_<name>.py) with the shared pieces in
benchmarks/_studies_common.py. Each writes CSV + PNG + JSON (with runtimes) to
benchmarks/results/studies/ (or --out). The default sizes run in under 2 minutes each on the
project's 2-core machine with the linear mode model (`modes`) (rule-unit: 101 s CPU, it
runs every pair); `--full` is a bigger size for a bigger machine; `--ib` adds a small
immersed-boundary run (ibcheck, n = 64, N = 128, box 6) to the single reversal (the periodic
studies run the IB with --solver ib instead: docs/studies.md 0); `--ib-resolved` then runs the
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
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the study_*.py files beside this one
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's packages first

from _studies_common import (  # noqa: E402
    CH_THESIS,
    DEFAULT_RULE,
    DEFAULT_UNIT,
    OUT,
    SIZES,
    STRAINS,
    ThresholdChoice,
    elong,
    fname,
    quasi,
    sizes_for,
    write_json,
)
from _studies_engine import STORE, Context, PlanOnly  # noqa: E402
from study_mstar_vs_chi import study_mstar  # noqa: E402
from study_period_vs_ch import study_period  # noqa: E402
from study_reversal import study_reversal  # noqa: E402
from study_rule_unit import study_rule_unit  # noqa: E402
from study_side_by_side import study_side_by_side  # noqa: E402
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
    "side-by-side": lambda out, size: study_side_by_side(out),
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
        if a.ch_delta is None:
            a.ch_delta = "run" if getattr(a, "solver", "linear") in ("linear", "modes") else "exact"
        c = ThresholdChoice(rule=a.rule, unit=a.ch_unit, dwell_prime=a.dwell,
                            ch_delta=a.ch_delta)  # fmt: skip
    except ValueError as e:
        raise ValueError(f"--dwell: {e}") from None
    uses = {"threshold": [(quasi(), 100), (elong(), 100)], "mstar-vs-chi": [(elong(), 100)],
            "period-vs-ch": [(elong(), ch) for ch in CH_THESIS]}.get(a.study, [])  # fmt: skip
    size = a.size or ("full" if a.full else "default")
    solver = getattr(a, "solver", "linear")
    M = (sizes_for(a.study, size, solver) if a.study in THRESHOLD_STUDIES
         else SIZES[a.study][size]).get("M", 32)  # fmt: skip
    for case, ch in uses:
        try:
            c.p2(case, ch, M)
        except ValueError as e:
            raise ValueError(f"--ch-unit: C_h = {ch} for the {case.name} vesicle: {e}") from None
    return c


def _settings(items: list[str]) -> dict[str, Any]:
    """--setting KEY=VALUE (repeatable) -> the solver's settings (values parsed as in
    `modes compare --setting`)."""
    from modes.cli import parse_value

    out: dict[str, Any] = {}
    for item in items:
        k, eq, v = item.partition("=")
        if not eq or not k.strip():
            raise ValueError(f"--setting takes KEY=VALUE, got {item!r}")
        out[k.strip()] = parse_value(v.strip())
    return out


def main(argv: list[str] | None = None) -> int:
    from modes.solvers import registry

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("study", choices=sorted(STUDIES))
    ap.add_argument("--full", action="store_true", help="bigger sizes (a bigger machine)")
    ap.add_argument(
        "--size",
        choices=["toy", "short", "grid", "grid-all", "default", "full"],
        default=None,
        help="explicit size (toy: the smoke test's; overrides --full)",
    )
    ap.add_argument("--ib", action="store_true", help="reversal: add small ibcheck runs")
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
    ap.add_argument("--ch-delta", choices=["run", "exact"], default=None,
                    help="the excess length converting C_h to |p_2|: each solver its own "
                    "(run; the linear model's default: its quadratic Delta) or the exact "
                    "ellipse's, the same |p_2| for every solver (exact; the nonlinear "
                    "solvers' default)")  # fmt: skip
    ap.add_argument("--solver", default="linear",
                    help="periodic studies: the solver that runs them, a registered name "
                    f"({', '.join(registry.names())}; default linear)")  # fmt: skip
    ap.add_argument(
        "--setting",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a setting of the solver (repeatable), e.g. n=256 N=512 for the IB",
    )
    ap.add_argument(
        "--workers",
        type=int,
        default=2,
        help="processes running the runs (default 2, the machine's cores)",
    )
    ap.add_argument(
        "--scheduler",
        default=None,
        help="a dask.distributed scheduler address to run the runs on instead",
    )
    ap.add_argument("--store", type=Path, default=None,
                    help=f"folder of the per-run results (default {STORE}); a rerun reuses "
                    "them and resumes interrupted runs from their checkpoints")  # fmt: skip
    ap.add_argument(
        "--yes",
        action="store_true",
        help="run without asking when the plan predicts more than a minute",
    )
    ap.add_argument(
        "--max-minutes",
        type=float,
        default=None,
        help="refuse to start if the plan predicts more wall time than this",
    )
    ap.add_argument("--plan", action="store_true", help="print the cost plan and stop")
    ap.add_argument("--only-kind", action="append", default=[], choices=["det", "det_asym", "sto"],
                    help="compute only the runs of this kind (repeatable); the others are "
                    "taken from the store or reported as NOT_RUN")  # fmt: skip
    ap.add_argument("--ch", type=int, action="append", default=[], choices=list(CH_THESIS),
                    help="period-vs-ch: only this C_h (repeatable; default all four)")  # fmt: skip
    ap.add_argument("--stored-only", action="store_true",
                    help="compute nothing: the tables of the runs already stored, the others "
                    "reported as NOT_RUN (an ensemble stopped at a deadline)")  # fmt: skip
    ap.add_argument(
        "--suffix",
        default="",
        help="appended to the output files' names (e.g. n256 for a second grid)",
    )
    a = ap.parse_args(argv)
    choice = None
    ctx = None
    if a.study in THRESHOLD_STUDIES:
        try:
            ctx = Context(solver=a.solver, settings=_settings(a.setting),
                          store=a.store or STORE, workers=a.workers, scheduler=a.scheduler,
                          yes=a.yes, max_minutes=a.max_minutes, plan_only=a.plan,
                          suffix=a.suffix, stored_only=a.stored_only,
                          only_kinds=tuple(a.only_kind), ch_subset=tuple(a.ch),
                          log=lambda m: print(m, flush=True))  # fmt: skip
            if a.workers < 1:
                raise ValueError(f"--workers must be >= 1, got {a.workers}")
            choice = _choice(a)
        except ValueError as e:
            print(f"studies.py: error: {e}", file=sys.stderr)
            return 2
    elif a.study == "reversal" and (a.size or "default") not in SIZES["reversal"]:
        print(f"studies.py: error: --size {a.size}: reversal has sizes "
              f"{sorted(SIZES['reversal'])}", file=sys.stderr)  # fmt: skip
        return 2
    elif a.solver != "linear" or a.setting:
        print(f"studies.py: error: --solver/--setting: {a.study} runs the linear model (and "
              "--ib); the solver choice is for the periodic studies", file=sys.stderr)  # fmt: skip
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
        print(f"--ib: ignored for {a.study} (use --solver ib)")
    if choice is not None:
        kw["choice"] = choice
        kw["ctx"] = ctx
    try:
        payload = fn(**kw)
    except PlanOnly:
        return 0
    except ValueError as e:  # the cost guard, or a solver refusing its settings
        print(f"studies.py: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        store = ctx.folder() if ctx is not None else None
        if ctx is not None and ctx.plans:  # the stopped session's wall time counts too
            _log_session(ctx, a.study, size, {
                "wall_time_s": time.perf_counter() - t,
                "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
            }, interrupted=True)  # fmt: skip
        print(f"interrupted: finished runs are stored under {store}, interrupted ones keep "
              "their checkpoints; rerun the same command to continue", file=sys.stderr)  # fmt: skip
        return 130
    if a.study == "reversal" and a.ib_resolved:
        import ib_flagship

        ib_flagship.main(["run", "--jobs", "2"])
        payload["ib_resolved"] = "benchmarks/results/ib_flagship.json"
    payload["wall_time_s"] = time.perf_counter() - t
    payload["cpu_time_s"] = time.process_time() - cpu  # this process only (the box is shared)
    payload["load_average"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    payload["size"] = size
    payload["ib_skipped"] = False
    name = a.study
    if ctx is not None:
        payload.update(_run_accounting(ctx))
        payload["sessions"] = _log_session(ctx, a.study, size, payload)
        name = fname(ctx, f"{a.study}.json").removesuffix(".json")
    if choice is not None:
        payload["threshold_reading"] = choice.describe()
    path = write_json(a.out, name, payload)
    reading = f" [rule {choice.rule}, C_h unit {choice.unit}]" if choice is not None else ""
    extra = ""
    if ctx is not None:
        extra = (f"; runs: {payload['runs']['n']} ({payload['runs']['statuses']}), "
                 f"{payload['runs']['cpu_s']:.1f} s CPU in the workers")  # fmt: skip
    print(f"{a.study}{reading}: {payload['wall_time_s']:.1f} s wall, "
          f"{payload['cpu_time_s']:.1f} s CPU in this process{extra} -> {path}")  # fmt: skip
    return 0


def _log_session(ctx: Context, study: str, size: str, payload: dict[str, Any],
                 interrupted: bool = False) -> dict[str, Any]:  # fmt: skip
    """Append this invocation to STORE/SOLVER/sessions.jsonl and sum the invocations of the
    same study, size and suffix that computed runs or were stopped while computing: an
    ensemble run over several sessions (interrupted, resumed) reports the wall time of all of
    them. A --stored-only session computes nothing."""
    path = ctx.folder() / "sessions.jsonl"
    n_before = sum(p.n_stored for p in ctx.plans)
    n_asked = sum(p.n_runs for p in ctx.plans)
    if ctx.stored_only:
        computed = 0
    elif interrupted:
        computed = max(0, ctx.n_stored_now() - n_before)
    else:
        computed = n_asked - n_before
    this = {"study": study, "size": size, "suffix": ctx.suffix, "wall_s": payload["wall_time_s"],
            "n_computed": computed, "interrupted": interrupted,
            "load_average": payload["load_average"], "time": time.time()}  # fmt: skip
    ctx.folder().mkdir(parents=True, exist_ok=True)
    with open(path, "a") as fh:
        fh.write(json.dumps(this) + "\n")
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    same = [r for r in rows if (r["study"], r["size"], r.get("suffix", "")) ==
            (study, size, ctx.suffix)]  # fmt: skip
    mine = [r for r in same if r["n_computed"] > 0 or r.get("interrupted")]
    return {
        "n": len(mine),
        "n_interrupted": sum(1 for r in mine if r.get("interrupted")),
        "wall_s_total": float(sum(r["wall_s"] for r in mine)),
        "runs_computed": int(sum(r["n_computed"] for r in mine)),
    }


def _run_accounting(ctx: Context) -> dict[str, Any]:
    """What the JSON of a periodic study records of its runs: the solver, the cost plan that
    was printed, the runs' statuses, their CPU seconds (summed over the workers, every attempt
    of an interrupted and resumed run included) and integration wall times."""
    from collections import Counter

    recs = ctx.records
    st = Counter(str(r.get("status") or ("ERROR" if r.get("error") else "NOT_RUN"))
                 for r in recs.values())  # fmt: skip
    p = ctx.plans[-1] if ctx.plans else None
    return {
        "solver": ctx.solver,
        "solver_settings": ctx.settings,
        "workers": ctx.workers,
        "store": str(ctx.folder()),
        "plan": None if p is None else {
            "n_runs": p.n_runs, "n_stored": p.n_stored, "predicted_cpu_s": p.cpu_s,
            "predicted_wall_s": p.wall_s, "workers": p.workers, "unknown": p.unknown,
            "text": p.text(),
        },
        "runs": {"n": len(recs), "statuses": dict(st), "cpu_s": ctx.cpu_seconds(),
                 "errors": {r["label"]: r["error"] for r in recs.values() if r.get("error")}},
    }  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(main())
