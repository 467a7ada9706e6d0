"""Command line: `modes demo`, `modes run [SCENE.toml] [flags]`, `modes sweep`, `modes compare`,
`modes bench`, `modes table31`. `modes` with no arguments prints this help.

Environment: MODES_T_END_FACTOR=f (0 < f <= 1) shortens the run length t_end of every scene that
`modes demo`, `run`, `compare` and `sweep` run by the factor f, and says so; the README test
(tests/test_readme.py) uses it to run the README's commands as written, fast.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from modes.status import Status

if TYPE_CHECKING:  # the heavy modules are imported by the commands that need them
    from modes.result import Result
    from modes.scene import Scene

#: modes.integrators.SCHEMES and modes.flows.FLOWS, spelled out so that building the parser
#: imports neither numba nor numpy (tests/test_cli_fast.py checks they match the registries)
SCHEME_NAMES = ("bdf", "em", "etd2", "euler", "expou", "heun", "radau", "rk2", "rk4",
                "sdeint_ito", "sdeint_strat")  # fmt: skip
FLOW_KINDS = ("periodic", "reversal", "steady", "threshold")
T_END_ENV = "MODES_T_END_FACTOR"
CSV_TIMES = 200  # modes.csv keeps about this many saved times unless --full


def t_end_factor() -> float:
    """The factor of MODES_T_END_FACTOR (1 when unset); ValueError outside (0, 1]."""
    raw = os.environ.get(T_END_ENV, "").strip()
    if not raw:
        return 1.0
    try:
        f = float(raw)
    except ValueError:
        raise ValueError(f"{T_END_ENV} must be a number in (0, 1], got {raw!r}") from None
    if not (math.isfinite(f) and 0.0 < f <= 1.0):
        raise ValueError(f"{T_END_ENV} must be a number in (0, 1], got {raw!r}")
    return f


def _shorten(sc: Scene) -> Scene:
    f = t_end_factor()
    if f == 1.0:
        return sc
    print(f"{T_END_ENV}={f:g}: t_end shortened from {sc.t_end:.4g} to {sc.t_end * f:.4g} tau")
    return sc.replace(t_end=sc.t_end * f, name=f"{sc.name} (t_end x {f:g})")


def parse_value(text: str) -> Any:
    """A --set / --vary value as a TOML value (300, 1e-3, true, "x"); a bare word is a
    string (--set flow.kind=steady)."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_set(items: list[str] | None) -> dict[str, Any]:
    """--set KEY=VALUE pairs -> {"flow.chi": 300.0, ...} (keys as in Scene.replace)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise ValueError(f"--set takes KEY=VALUE (e.g. flow.chi=300), got {item!r}")
        out[key.strip()] = parse_value(value.strip())
    return out


def describe(sc: Scene) -> str:
    """A name for a scene built from command-line overrides: what is actually run."""
    f = sc.flow
    kind = type(f).__name__
    flow = {
        "Steady": f"steady chi = {f.chi:.4g}",
        "Reversal": f"chi = {f.chi:.4g} reversed at t = {getattr(f, 't0', 0):.4g}",
        "ThresholdReversal": (f"chi = {f.chi:.4g} reversed at C_h = "
                              f"{getattr(f, 'threshold', 0):g}"
                              + (" sqrt(Delta/3)" if getattr(f, "relative", False) else "")),
        "Periodic": (f"{getattr(f, 'waveform', '')} chi = {f.chi:.4g}, period "
                     f"{getattr(f, 'period', 0):.4g}"),
    }.get(kind, f"{kind} flow")  # fmt: skip
    shp = sc.shape
    shape = {
        "Ellipse": f"ellipse b/a = {getattr(shp, 'axis_ratio', 0):g}",
        "ExcessInP2": f"Delta = {getattr(shp, 'delta', 0):g} in p_2",
        "Equilibrium": f"thermal sample, Delta = {getattr(shp, 'delta', 0):g}",
    }.get(type(shp).__name__, type(shp).__name__)
    if shp.seed_amplitude > 0:
        shape += f" + seed {shp.seed_amplitude:g}"
    noise = f", noise Theta = {sc.params.theta:.3g}" if sc.noise else ""
    return f"{flow}; {shape}; lambda = {sc.params.lam:g}, M = {sc.M}{noise}"


def csv_indices(n: int, every: int | None, keep: tuple[int, ...] | list[int] = ()) -> Any:
    """Saved-time rows that modes.csv keeps: every `every`-th (default: enough for about
    CSV_TIMES rows), the last, and the rows in `keep` (t*, reversals)."""
    import numpy as np

    if every is not None and (int(every) != every or every < 1):
        raise ValueError(f"--csv-every must be an integer >= 1, got {every!r}")

    step = every if every is not None else max(1, math.ceil(n / CSV_TIMES))
    idx = set(range(0, n, step)) | {n - 1} | {i for i in keep if 0 <= i < n}
    return np.array(sorted(idx), dtype=int)


def write_outputs(
    result: Result, out: str | Path, *, csv_every: int | None = None, full: bool = False
) -> dict:
    """summary.json, modes.csv (t, m, re, im), series.csv (t, sigma, chi at t, chi_step the
    value over the step ending at t, Delta), result.npz/json (every saved step) and the
    figures. modes.csv keeps about CSV_TIMES saved times (every k-th, plus the last, t* and
    the reversals) unless `full`; `csv_every` sets k. Each file is written to a temporary name
    and renamed; summary.json, which states the status, is removed first and written last, and
    Ctrl-C is held until the files are complete, so a summary never sits beside a truncated
    file."""
    import numpy as np
    import pandas as pd

    from modes.checkpoint import Interrupt
    from modes.plotting import write_figures
    from modes.result import atomic_path, write_text_atomic

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with Interrupt() as intr:  # a Ctrl-C during the writing is acted on after it
        (out / "summary.json").unlink(missing_ok=True)
        summary = result.summary().to_dict()
        summary["status_name"] = Status.coerce(result.status).label
        from modes.diagnostics import summary_warnings  # numbers that mean nothing (t* w/o a dip)

        summary["warnings"] = summary_warnings(result)
        fl = result.scene.flow if result.scene is not None else None
        if fl is not None and hasattr(fl, "rule") and hasattr(fl, "unit"):
            # the threshold reading of the run (docs/studies.md 5)
            summary["threshold_rule"], summary["threshold_unit"] = fl.rule, fl.unit
        rows = csv_rows(result, csv_every, full)
        nm = result.p.shape[1]
        p = result.p[rows]
        frame = pd.DataFrame(
            {
                "t": np.repeat(result.t[rows], nm),
                "m": np.tile(result.m, len(rows)),
                "re": p.real.ravel(),
                "im": p.imag.ravel(),
            }
        )
        with atomic_path(out / "modes.csv") as tmp:
            frame.to_csv(tmp, index=False)
        with atomic_path(out / "series.csv") as tmp:
            cols = ["t", "sigma", "chi", "chi_step", "delta"]
            result.series_frame()[cols].to_csv(tmp, index=False)
        result.save(out / "result")
        if result.t.size > 1:
            write_figures(result, out)
        write_text_atomic(out / "summary.json", json.dumps(summary, indent=2))
    if intr.requested:
        raise KeyboardInterrupt  # the files are complete; now stop
    return summary


def check_out_dir(out: str | Path, what: str = "--out") -> Path:
    """Create the output folder now and prove it writable, before any simulation: an existing
    file, a path under a file or a read-only place is a ValueError naming it."""
    import tempfile

    p = Path(out)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{what} {str(out)!r} exists and is not a directory")
    for parent in p.parents:
        if parent.exists() and not parent.is_dir():
            raise ValueError(f"{what} {str(out)!r} lies under {str(parent)!r}, which is a file")
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=p, prefix=".write-test-"):
            pass
    except OSError as e:
        raise ValueError(f"{what} {str(out)!r} is not writable: {e.strerror or e}") from None
    return p


def csv_rows(result: Result, csv_every: int | None = None, full: bool = False) -> Any:
    """The saved-time rows written to modes.csv (csv_indices with t* and the reversals)."""
    import numpy as np

    from modes.diagnostics import t_star

    nt = len(result.t)
    if full:
        return np.arange(nt)
    keep = [int(np.searchsorted(result.t, tr)) for tr in result.reversal_times]
    if len(result.reversal_times) and result.t[-1] >= result.reversal_times[0]:
        keep.append(t_star(result.t, result.p, float(result.reversal_times[0]))[1])
    return csv_indices(nt, csv_every, keep)


def _scene_from_flags(a: argparse.Namespace) -> Scene:
    from modes import flows
    from modes.scene import Ellipse, ExcessInP2, ModelParams, Scene, default_scene

    if a.scene:
        sc = Scene.from_toml(a.scene)
    else:
        sc = default_scene()
    changes: dict = {}
    params = sc.params
    if a.lam is not None or a.theta is not None:
        params = ModelParams(
            lam=a.lam if a.lam is not None else params.lam,
            theta=a.theta if a.theta is not None else params.theta,
            tension=params.tension,
            psi=params.psi,
            mobility=params.mobility,
        )
        changes["params"] = params
    if a.M is not None:
        changes["M"] = a.M
    if a.t_end is not None:
        changes["t_end"] = a.t_end
    if a.noise is not None:
        changes["noise"] = a.noise
    if a.axis_ratio is not None:
        changes["shape"] = Ellipse(axis_ratio=a.axis_ratio, seed_amplitude=a.seed_amplitude or 0.0)
    elif a.delta is not None:
        changes["shape"] = ExcessInP2(delta=a.delta, seed_amplitude=a.seed_amplitude or 0.0)
    elif a.seed_amplitude is not None:  # on the scene's own shape
        changes["shape.seed_amplitude"] = a.seed_amplitude
    if a.flow is not None or a.chi is not None:
        chi = a.chi if a.chi is not None else sc.flow.chi
        kind = a.flow or {v: k for k, v in flows.FLOWS.items()}.get(type(sc.flow), "steady")
        if kind == "steady":
            changes["flow"] = flows.Steady(chi=chi)
        elif kind == "reversal":
            t0 = a.t0 if a.t0 is not None else getattr(sc.flow, "t0", 0.0)
            changes["flow"] = flows.Reversal(chi=chi, t0=t0)
        elif kind == "threshold":
            changes["flow"] = flows.ThresholdReversal(
                chi=chi, threshold=a.threshold, relative=not a.absolute,
                t_first=a.t0 if a.t0 is not None else 0.0, rule=a.rule,
                unit=a.ch_unit or ("p2" if a.absolute else "fraction"), dwell=a.dwell)  # fmt: skip
        elif kind == "periodic":
            changes["flow"] = flows.Periodic(chi=chi, period=a.period, waveform=a.waveform)
    sets = parse_set(a.set)
    if changes:
        sc = sc.replace(**changes)
    if sets:  # after the named flags, so --set can refine what they built
        sc = sc.replace(**sets)
    if (changes or sets) and "name" not in sets:  # say what is run, not the base scene's name
        sc = sc.replace(name=describe(sc))
    return _shorten(sc)


def _run(a: argparse.Namespace) -> int:

    from modes.checks import check_dt, check_scene
    from modes.integrators import get_scheme
    from modes.solve import (
        check_resources,
        default_fixman,
        outside_model,
        preflight,
        read_checkpoint_meta,
        simulate,
        suggest_dt,
    )
    from modes.warmup import warm_up

    csv_indices(1, a.csv_every)  # a bad --csv-every fails before the run, not after
    if a.seed < 0:  # numpy's SeedSequence would refuse it only after the warm-up
        raise ValueError(f"--seed must be an integer >= 0, got {a.seed}")
    sc = _scene_from_flags(a)
    method = a.method or ("heun" if sc.noise else "rk2")
    scheme = get_scheme(method)
    check_dt(a.dt, "--dt")
    for name in ("save_every", "checkpoint_every"):
        v = getattr(a, name)
        if v is not None and v < (1 if name == "save_every" else 0):
            raise ValueError(f"--{name.replace('_', '-')} must be >= "
                             f"{1 if name == 'save_every' else 0}, got {v}")  # fmt: skip
    for name in ("drift_tol", "max_memory", "max_output", "max_hours"):
        v = getattr(a, name)
        if v is not None and not v > 0:
            raise ValueError(f"--{name.replace('_', '-')} must be > 0, got {v!r}")
    if a.fixman and not default_fixman(sc, method):  # refused before any work
        raise ValueError("--fixman needs method heun or sdeint_strat on an impermeable scene "
                         f"with noise and the length constraint (got {method!r})")  # fmt: skip
    t0 = getattr(sc.flow, "t0", None)
    if type(sc.flow).__name__ == "Reversal" and t0 is not None and t0 >= sc.t_end:
        raise ValueError(
            f"t_end = {sc.t_end:.4g} ends before the flow's reversal at t0 = {t0:.4g}: the run "
            "would never reverse, so t* and m* would be undefined; raise --t-end above t0 or "
            "use --flow steady"
        )
    gib = 2.0**30
    # sizes from M, t_end, dt alone, before the shape or any array is made
    preflight(sc, method, a.dt, a.save_every, a.max_memory * gib, a.max_hours)
    check_scene(sc, scheme)
    why = outside_model(sc)
    if why is not None and not a.allow_outside_model:
        raise ValueError(f"{why} (--allow-outside-model runs it anyway)")
    out = check_out_dir(a.out)
    ck = None
    if scheme.code is not None and not sc.permeable:
        ck = out / "checkpoint.npz"  # written every --checkpoint-every steps and on Ctrl-C
    if a.resume is not None:
        read_checkpoint_meta(a.resume)  # refuses a file that is not a modes checkpoint
        if ck is None:
            raise ValueError(f"--resume: method {method!r} / this scene has no checkpoints")
    print(f"scene: {sc.name}")
    print(f"  M = {sc.M}, t_end = {sc.t_end:.4g} tau, noise = {sc.noise}, chi = {sc.flow.chi:.4g}")
    print(f"  lambda = {sc.params.lam}, Theta = {sc.params.theta:.3g}", flush=True)
    dt = a.dt if a.dt is not None else None
    if dt is None:
        dt = (
            suggest_dt(sc, method)
            if not (a.cmd == "demo" and sc.noise and method == "heun")
            else 1e-6
        )  # the demo's step: Heun's drift off Delta is 0.5 % here (docs/stochastic.md)
    check_resources(sc, method, dt, a.save_every, a.max_memory * gib, a.max_output * gib)
    warm_up(sc, method, dt, fixman=a.fixman)  # compile before the timed run
    print(f"  method = {method}, dt = {dt:.3g} tau ({max(1, round(sc.t_end / dt))} steps)")
    if a.fixman is None and default_fixman(sc, method):
        print("  Fixman (metric) drift on: samples the plain constrained law "
              "(docs/stochastic.md 1; --no-fixman for the uncorrected scheme)")  # fmt: skip
    res = simulate(sc, method, dt, save_every=a.save_every, seed=a.seed, project=a.project,
                   progress=True, drift_tol=a.drift_tol, max_memory=a.max_memory * gib,
                   max_hours=a.max_hours,
                   checkpoint=ck, checkpoint_every=a.checkpoint_every,
                   resume_from=a.resume, fixman=a.fixman)  # fmt: skip
    print("writing outputs and figures ...", flush=True)
    t_out = time.perf_counter()
    summary = write_outputs(res, a.out, csv_every=a.csv_every, full=a.full)
    print(f"  written in {time.perf_counter() - t_out:.1f} s")
    kept, nt = len(csv_rows(res, a.csv_every, a.full)), len(res.t)
    print(f"status {int(res.status)} ({res.status.name}): {res.message}")
    for k in ("t_star", "m_star_at_t_star", "min_sigma", "delta_drift", "wall_time_s"):
        v = summary[k]
        print(f"  {k:18s} {v:.4g}" if isinstance(v, float) else f"  {k:18s} {v}")
    for w in summary["warnings"]:
        print(f"warning: {w}")
    print(
        f"wrote {a.out}/: summary.json modes.csv ({kept} of {nt} saved times; --full for all) "
        "series.csv result.npz/json (all saved times) modes.png spectrum.png tension.png "
        "shapes.png"
    )
    if res.status is Status.INTERRUPTED and ck is not None:
        print(f"checkpoint {ck}: continue with the same command plus --resume {ck}")
    return res.status.exit_code


def _table31(a: argparse.Namespace) -> int:
    from modes.studies import table31

    if not (math.isfinite(a.h_factor) and a.h_factor > 0):
        raise ValueError(f"--h-factor must be a finite number > 0, got {a.h_factor!r}")
    if a.M < 3:
        raise ValueError(f"--M must be an integer >= 3, got {a.M}")
    h = a.h_factor * 1.746953e-7  # the thesis's h = 1e-5 s in tau (docs/model.md 1)
    df = table31(M=a.M, h=h)
    print(f"Table 3.1: M = {a.M}, h = {a.h_factor:g} x 1e-5 s = {h:.4g} tau")
    show = df.drop(columns=["at_floor"])
    print(show.to_string(index=False, float_format=lambda v: f"{v:.4g}", na_rep="-"))
    low = df[df.at_floor]
    if len(low):
        meths = ", ".join(sorted(set(low.method)))
        print(
            f"r_C '-' for {meths} at {', '.join(low['dt/h'])}: Err is within 10x of its "
            "round-off floor (floor = n_steps x 2.2e-16), so a ratio there measures "
            "rounding, not the scheme's order; a larger --h-factor (e.g. 64) lifts it above "
            "the floor (docs/numerics.md)"
        )
    return 0


def _bench(a: argparse.Namespace) -> int:
    """Speed-accuracy charts (docs/speed_accuracy.md); JSON + PNG into --out."""
    from modes import bench

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.what == "work-precision":
        nd, ns, npath, rep = (4, 3, 2, 1) if a.quick else (6, 5, 8, 3)
        print(f"work-precision 1/2, deterministic: euler, rk2, rk4, etd2 at {nd} step sizes "
              f"and bdf, radau at {nd} tolerances (best of {rep} timings) on the M = 48 "
              "reversal scene, error against an RK4 reference ...", flush=True)  # fmt: skip
        det = bench.work_precision_deterministic(n_levels=nd, repeat=rep)
        print(f"work-precision 2/2, stochastic: em, heun, expou, sdeint_ito, sdeint_strat at "
              f"{ns} step sizes on {npath} Brownian paths (strong error against fine-step Heun "
              "on the same path) and the weak error of the stationary variance ...",
              flush=True)  # fmt: skip
        sto = bench.work_precision_stochastic(n_levels=ns, n_paths=npath, repeat=rep)
        data = {"deterministic": det, "stochastic": sto}
        (out / "work_precision.json").write_text(json.dumps(data, indent=1))
        bench.plot_work_precision(det, sto, str(out / "work_precision.png"))
        for line in bench.not_shown(det, sto):
            print(f"  {line}")
    else:
        print("stability map: largest stable dt of the explicit schemes (bisection) against the "
              "predicted limit, for M = 8..256 and tension 0..1e4 ...", flush=True)  # fmt: skip
        data = bench.stability_map()
        (out / "stability_map.json").write_text(json.dumps(data, indent=1))
        bench.plot_stability_map(data, str(out / "stability_map.png"))
    print(f"wrote {out}/{a.what.replace('-', '_')}.json and .png")
    return 0


def _compare(a: argparse.Namespace) -> int:
    """One scene through two registered solvers (modes/compare.py, docs/architecture.md
    "Solvers"): --solver (default: the best registered nonlinear solver that accepts the
    scene) against --against (default: the linear model). The plans (settings, predicted cost
    and accuracy) are printed first; a comparison predicted to take more than a minute asks
    for --yes (or fits a --max-minutes budget) when not on a terminal, and asks on one. A
    noisy scene is compared by ensemble statistics over --realizations runs per solver. Every
    run is stored under OUT/runs; Ctrl-C stops the whole command (outputs marked INTERRUPTED,
    checkpoints kept) and `modes compare --resume OUT` continues it."""
    import numpy as np

    from modes import compare as cmp
    from modes.scene import Scene, default_scene

    out = Path(a.resume) if a.resume else Path(a.out)
    if a.tolerance is not None and a.rate_tol is not None:
        raise ValueError("give --tolerance or its older name --rate-tol, not both")
    tol = a.tolerance if a.tolerance is not None else a.rate_tol
    if tol is not None and not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"--tolerance must be a finite number > 0, got {tol}")
    if isinstance(a.realizations, int) and a.realizations < 1:
        raise ValueError(f"--realizations must be an integer >= 1, got {a.realizations}")
    if a.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {a.seed}")
    for name in ("n", "N", "box"):  # 0 is a value, not "pick one" (that is leaving it out)
        v = getattr(a, name)
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ValueError(f"--{name} must be > 0 (leave it out to pick the grid), got {v!r}")
    settings = parse_set(a.setting)
    for k in ("n", "N", "box", "scheme", "save_every"):  # shorthands of --setting KEY=VALUE
        v = getattr(a, k)
        if v is not None:
            if k in settings:
                raise ValueError(f"--{k.replace('_', '-')} and --setting {k}=... both given")
            settings[k] = v
    against_settings = parse_set(a.against_setting)
    record = out / "compare.json"
    if a.resume:
        if not record.exists():
            raise ValueError(f"--resume {a.resume}: no compare.json there (not a `modes "
                             "compare` output folder)")  # fmt: skip
        saved = json.loads(record.read_text())
        sc = Scene.from_dict(saved["scene"])
        if a.scene and Scene.from_toml(a.scene).to_dict() != saved["scene"]:
            raise ValueError(f"--resume {a.resume}: the scene differs from the one that "
                             "comparison ran; drop the scene argument to continue it")  # fmt: skip
        args = saved["args"]
    else:
        sc = Scene.from_toml(a.scene) if a.scene else default_scene()
        if a.t_end is not None:
            sc = sc.replace(t_end=a.t_end)
        sc = _shorten(sc)
        args = {"solver": a.solver, "against": a.against, "tolerance": tol,
                "settings": settings, "against_settings": against_settings,
                "realizations": a.realizations, "seed": a.seed}  # fmt: skip
    ref, other = cmp.resolve_pair(sc, args["solver"], args["against"])
    print(f"scene: {sc.name}")
    print(f"solvers: {other.name} ({other.description}) against {ref.name}")
    if sc.noise:
        K = args["realizations"]
        print(f"  noisy scene: ensemble comparison, {K} realizations per solver (mean and "
              "spread of |p_m|; z = difference of the means in standard errors)")  # fmt: skip
    else:
        print("  deterministic scene: one run per solver, compared run vs run")
    if sc.noise and args["realizations"] < 2:
        raise ValueError(f"--realizations must be >= 2 for a noisy scene (an ensemble spread "
                         f"needs two), got {args['realizations']}")  # fmt: skip
    print("planning (a plan may run the linear model first: its m* sizes a grid) ...",
          flush=True)  # fmt: skip
    plan = cmp.plan_pair(sc, args["solver"], args["against"], tolerance=args["tolerance"],
                         settings=args["settings"], against_settings=args["against_settings"],
                         realizations=args["realizations"], seed=args["seed"])  # fmt: skip
    for line in plan.lines():
        print(line)
    for p in (plan.other, plan.ref):
        if p.within_tolerance is False:
            print(f"warning: {p.solver}: predicted error {p.predicted_error:.3g} exceeds its "
                  f"tolerance {p.tolerance:g} ({p.accuracy})")  # fmt: skip
    _confirm_cost(plan.wall_s, a.yes, a.max_minutes)
    check_out_dir(out)
    for s in (ref, other):
        warm = getattr(s, "warm_up", None)
        if warm is not None:
            warm(sc)
    out.mkdir(parents=True, exist_ok=True)
    from modes.solvers.result import jsonable

    record.write_text(json.dumps(jsonable({"scene": sc.to_dict(), "args": args}), indent=1))
    try:
        c = cmp.run_pair(plan, out=out, resume=bool(a.resume), progress=True,
                         refine=a.refine_dt, log=lambda m: print(m, flush=True))  # fmt: skip
    except KeyboardInterrupt:
        print(f"interrupted before a pair of runs finished; the runs and checkpoints are under "
              f"{out / cmp.RUNS_DIR}: continue with `modes compare --resume {out}`",
              file=sys.stderr)  # fmt: skip
        return Status.INTERRUPTED.exit_code
    cmp.write_outputs(c, out)
    status = Status.coerce(c.info.get("status", c.status.name))
    summ = c.info.get("summary") or {}
    if summ:
        print(f"comparison: {summ['description']}")
        print(c.summary().to_string(index=False))
    if summ.get("comparison") == "ensemble":
        st = summ["modes"]

        def fmt(v: list[float]) -> str:
            return " ".join(f"{x:.3g}" for x in v)

        print(f"max |z| over t > 0 per mode m = 2..{st['m'][-1]}: {fmt(st['max_abs_z'])}")
        print(f"median |z| over t > 0 per mode: {fmt(st['median_abs_z'])}")
        print(f"gap of the ensemble means per mode: {fmt(st['max_mean_gap'])}")
        print(f"z of t*: {summ['t_star_z']:.3g}, z of m*: {summ['m_star_z']:.3g}")
    elif summ:
        print("max relative difference per mode:", np.round(summ["modes"]["max_rel_diff"], 4))
    for w in c.warnings():
        print(f"warning: {w}")
    if status is Status.INTERRUPTED:
        print(f"interrupted: outputs of the runs that finished are marked INTERRUPTED; "
              f"continue with `modes compare --resume {out}`")  # fmt: skip
    print(f"wrote {out}/compare_*.png summary.csv summary.json modes.csv info.json runs/")
    return status.exit_code


#: a comparison predicted to take longer than this asks for --yes (docs/choosing.md)
CONFIRM_SECONDS = 60.0


def _confirm_cost(wall_s: float | None, yes: bool, max_minutes: float | None) -> None:
    """Go on, or raise ValueError (exit 2) naming --yes / --max-minutes: a predicted wall time
    above a minute needs --yes, a budget --max-minutes that covers it, or a yes typed at the
    terminal's prompt."""
    if max_minutes is not None:
        if not (math.isfinite(max_minutes) and max_minutes > 0):
            raise ValueError(f"--max-minutes must be a finite number > 0, got {max_minutes}")
        if wall_s is not None and wall_s > 60.0 * max_minutes:
            raise ValueError(
                f"the plan predicts {wall_s / 60:.3g} min > --max-minutes "
                f"{max_minutes:g}; coarsen the settings or raise the budget"
            )
        return
    if yes or wall_s is None or wall_s <= CONFIRM_SECONDS:
        return
    if sys.stdin is not None and sys.stdin.isatty():
        ans = input(f"the plan predicts {wall_s / 60:.3g} min; run it? [y/N] ")
        if ans.strip().lower() in ("y", "yes"):
            return
        raise ValueError("not run (answered no)")
    raise ValueError(f"the plan predicts {wall_s / 60:.3g} min (> {CONFIRM_SECONDS:.0f} s): "
                     "rerun with --yes, or with --max-minutes M for a budget")  # fmt: skip


def parse_vary(item: str) -> tuple[str, Any]:
    """--vary KEY=START:STOP:N (N values, evenly spaced, both ends included), KEY=START:STOP:N:log
    (geometric), KEY=V1,V2,... or KEY=V -> (key, a [sweep] value: a list or {linspace = ...})."""
    key, eq, spec = item.partition("=")
    key, spec = key.strip(), spec.strip()
    if not eq or not key or not spec:
        raise ValueError(f"--vary takes KEY=START:STOP:N or KEY=V1,V2,..., got {item!r}")
    if ":" in spec:
        parts = spec.split(":")
        log = len(parts) == 4 and parts[3] == "log"
        if len(parts) not in (3, 4) or (len(parts) == 4 and not log):
            raise ValueError(f"--vary {key}: use START:STOP:N or START:STOP:N:log, got {spec!r}")
        try:
            start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise ValueError(
                f"--vary {key}: START, STOP numbers, N an integer, got {spec!r}"
            ) from None
        if n < 1:
            raise ValueError(f"--vary {key}: N must be >= 1, got {n}")
        return key, {"geomspace" if log else "linspace": [start, stop, n]}
    return key, [parse_value(v.strip()) for v in spec.split(",")]


def _sweep_spec(a: argparse.Namespace) -> Any:
    """The SweepSpec of `modes sweep`: a SWEEP.toml, or SCENE.toml (or the demo) + --vary."""
    import dataclasses
    import tomllib

    from modes.scene import default_scene
    from modes.sweep import SweepSpec

    if not a.vary:
        if a.spec is None:
            raise ValueError("modes sweep needs SWEEP.toml, or SCENE.toml with --vary KEY=...")
        if a.seeds is not None or a.method or a.dt is not None:
            raise ValueError("--seeds, --method and --dt go with --vary; a SWEEP.toml sets "
                             "them in [sweep] and [run]")  # fmt: skip
        spec = SweepSpec.from_toml(a.spec)
    else:
        if a.spec is None:
            base = default_scene().to_dict()
        else:
            with open(a.spec, "rb") as fh:
                base = tomllib.load(fh)
            if "sweep" in base:
                raise ValueError(f"{a.spec} has a [sweep] table: run it without --vary, or "
                                 "give a scene file")  # fmt: skip
        run = dict(base.pop("run", {}))
        for k in ("method", "dt", "save_every"):
            if getattr(a, k) is not None:
                run[k] = getattr(a, k)
        table: dict[str, Any] = dict(parse_vary(v) for v in a.vary)
        if a.seeds is not None:
            table["seeds"] = a.seeds
        spec = SweepSpec.from_dict({**base, "run": run, "sweep": table})
    f = t_end_factor()
    if f != 1.0:
        t_end = float(spec.base.get("t_end", 1.0))
        print(f"{T_END_ENV}={f:g}: t_end shortened from {t_end:.4g} to {t_end * f:.4g} tau")
        spec = dataclasses.replace(spec, base={**spec.base, "t_end": t_end * f})
    return spec


def _sweep(a: argparse.Namespace) -> int:
    from modes.sweep import plot_sweep, run_sweep

    if a.workers < 1:
        raise ValueError(f"--workers must be an integer >= 1, got {a.workers}")
    if a.max_points is not None and a.max_points < 0:
        raise ValueError(f"--max-points must be >= 0, got {a.max_points}")
    spec = _sweep_spec(a)
    check_out_dir(a.out)
    if a.plot != "none":  # a typo fails before the sweep runs, not after
        from modes.sweep import plottable_columns

        if a.plot not in plottable_columns(spec):
            raise ValueError(f"--plot {a.plot!r} is not a sweep.csv diagnostic; choose from "
                             f"{plottable_columns(spec)} or 'none'")  # fmt: skip
    pts = spec.points()
    axes = ", ".join(f"{k} ({len(v)} values)" for k, v in spec.axes.items())
    seeds = f" x {len(spec.seeds)} seeds" if spec.seeds else ""
    print(f"sweep {spec.name!r}: {axes}{seeds} = {len(pts)} runs of {spec.label()}, "
          f"diagnostics per run into {a.out}/")  # fmt: skip
    df = run_sweep(spec, out=a.out, workers=a.workers, scheduler=a.scheduler,
                   progress=not a.no_progress, max_points=a.max_points,
                   retry_failed=a.retry_failed, save_results=a.save_results)  # fmt: skip
    n = df.attrs
    print(f"{n['n_points']} points: {n['computed']} computed, {n['reused']} reused from "
          f"{a.out}/points.jsonl, {n['failed']} failed, {n['missing']} missing")  # fmt: skip
    for _, row in df[df["error"].notna()].iterrows():
        print(f"  point {row['point']} ({row['key']}): {row['error']}")
    print(f"wrote {a.out}/sweep.csv")
    if a.plot != "none":
        x = next((c for c in spec.axes if c != "seed"), None)
        if x is not None and len(df):
            png = plot_sweep(df, x, a.plot, Path(a.out) / f"sweep_{a.plot}.png")
            print(f"wrote {png} and {png.with_suffix('.csv')} ({a.plot} against {x}, "
                  "mean and standard error over seeds)")  # fmt: skip
    return 0 if n["failed"] == 0 and n["missing"] == 0 else 1


def _animate(a: argparse.Namespace) -> int:
    """Shape movie of a run (modes/animate.py); --with adds a second run side by side."""
    from modes.animate import animate, default_movie_path

    out = a.out or default_movie_path(a.run)
    srcs = [a.run, *([a.other] if a.other else [])]
    print(f"animating {' vs '.join(map(str, srcs))} (--frames {a.frames})")
    info: dict = {}
    path = animate(srcs, out, n_frames=a.frames, fps=a.fps, dpi=a.dpi, info=info)
    n = info.get("frames_written", info["frames"])
    why = ""
    if info["frames"] < a.frames:
        why = f"; the run{'s have' if len(srcs) > 1 else ' has'} {min(info['saves'])} saves"
    if n < info["frames"]:
        why += f"; {info['frames'] - n} identical consecutive frames merged by the GIF writer"
    print(f"wrote {path}: {n} frames ({a.frames} asked for{why})")
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors as one line (`modes: error: ...`) and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} -h)\n")


_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$", re.IGNORECASE)


def join_negative_values(argv: list[str]) -> list[str]:
    """`--dt -1e-5` -> `--dt=-1e-5`: argparse takes a negative number in exponent form for an
    option, so the value check (dt must be > 0) is what the user sees."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        arg = argv[i]
        if (arg.startswith("--") and "=" not in arg and i + 1 < len(argv)
                and _NUMBER.match(argv[i + 1])):  # fmt: skip
            out.append(f"{arg}={argv[i + 1]}")
            i += 2
            continue
        out.append(arg)
        i += 1
    return out


def _add_run_options(r: argparse.ArgumentParser, name: str) -> None:
    if name == "run":
        r.add_argument("scene", nargs="?", help="scene TOML file (default: the demo scene)")
    g = r.add_argument_group("scene overrides (nondimensional; keys: docs/scene_file.md)")
    g.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="set any scene key by its dotted path, e.g. --set flow.chi=300 --set "
                        "shape.seed_amplitude=1e-6 (repeatable; as Scene.replace)")  # fmt: skip
    g.add_argument("--chi", type=float, help="flow strength chi")
    g.add_argument("--lam", type=float, help="viscosity ratio lambda")
    g.add_argument("--theta", type=float, help="thermal energy Theta = kT R / kappa")
    g.add_argument("--M", type=int, help="highest mode kept (>= 3)")
    g.add_argument("--t-end", dest="t_end", type=float, help="run length in tau")
    g.add_argument("--noise", action=argparse.BooleanOptionalAction, default=None,
                   help="thermal noise on/off")  # fmt: skip
    g.add_argument("--axis-ratio", type=float, help="initial ellipse axis ratio b/a")
    g.add_argument("--delta", type=float, help="initial excess length, all in p_2")
    g.add_argument("--seed-amplitude", type=float, default=None,
                   help="random-phase seed added to every mode of the initial shape (default: "
                        "the scene's, 0 for the demo)")  # fmt: skip
    g.add_argument("--flow", choices=FLOW_KINDS, help="flow protocol")
    g.add_argument("--t0", type=float, help="reversal time (reversal, threshold)")
    g.add_argument("--threshold", type=float, default=0.5,
                   help="C_h, as a fraction of sqrt(Delta/3) unless --absolute")  # fmt: skip
    g.add_argument("--absolute", action="store_true", help="threshold given as |p_2|")
    g.add_argument("--rule", default="re",
                   help="threshold rule: re (default), rearm, rising")  # fmt: skip
    g.add_argument("--ch-unit", default=None,
                   help="unit of --threshold (modes.flows.THRESHOLD_UNITS; default fraction, "
                        "or p2 with --absolute)")  # fmt: skip
    g.add_argument("--dwell", type=float, default=0.0,
                   help="least time between threshold reversals, tau")  # fmt: skip
    g.add_argument("--period", type=float, default=0.01, help="period (periodic flow)")
    g.add_argument("--waveform", choices=["square", "sine"], default="square")
    n = r.add_argument_group("numerics")
    n.add_argument("--method", choices=SCHEME_NAMES,
                   help="time stepper (default rk2, or heun with noise)")  # fmt: skip
    n.add_argument("--dt", type=float, help="step in tau (default: modes.suggest_dt)")
    n.add_argument("--save-every", type=int, default=4,
                   help="keep every k-th step in result.npz (default 4)")  # fmt: skip
    n.add_argument("--seed", type=int, default=2019, help="noise seed")
    n.add_argument("--project", action=argparse.BooleanOptionalAction, default=None,
                   help="project back onto the length constraint after each step "
                        "(default: on for em/heun with noise)")  # fmt: skip
    n.add_argument("--fixman", action=argparse.BooleanOptionalAction, default=None,
                   help="add the metric (Fixman) drift so that heun/sdeint_strat with noise "
                        "sample the plain constrained law (default: on where it applies; "
                        "--no-fixman: the uncorrected scheme; docs/stochastic.md 1)")  # fmt: skip
    n.add_argument("--drift-tol", type=float, default=0.01,
                   help="tolerance on the relative drift of Delta (default 0.01)")  # fmt: skip
    n.add_argument("--max-memory", type=float, default=4.0,
                   help="refuse runs whose saved arrays exceed this many GiB")  # fmt: skip
    n.add_argument("--allow-outside-model", action="store_true",
                   help="run an initial shape outside the quasi-circular model (its quadratic "
                        "Delta off the curve's by > 20 %%), with a warning")  # fmt: skip
    n.add_argument(
        "--max-hours",
        type=float,
        default=48.0,
        help="refuse runs estimated to take longer (a lower bound; default 48)",
    )
    n.add_argument("--max-output", type=float, default=4.0,
                   help="refuse runs whose CSV output exceeds this many GiB")  # fmt: skip
    n.add_argument("--checkpoint-every", type=int, default=0,
                   help="write OUT/checkpoint.npz every N steps (Ctrl-C always does)")  # fmt: skip
    n.add_argument("--resume", metavar="CHECKPOINT",
                   help="continue the run stored in CHECKPOINT (same scene and flags)")  # fmt: skip
    o = r.add_argument_group("output")
    o.add_argument("--out", default="modes-out", help="output folder")
    o.add_argument("--csv-every", type=int, default=None, metavar="K",
                   help=f"modes.csv keeps every K-th saved time (default: about {CSV_TIMES} "
                        "times, plus t* and the reversals; result.npz keeps all)")  # fmt: skip
    o.add_argument(
        "--full",
        action="store_true",
        help="modes.csv with every saved time (the demo's is then 14 MB)",
    )


def build_parser() -> argparse.ArgumentParser:
    from modes import __version__

    ap = _Parser(prog="modes", description=__doc__,
                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--version", action="version", version=f"modes (vesicle-modes) {__version__}")
    sub = ap.add_subparsers(dest="cmd")
    for name in ("run", "demo"):
        r = sub.add_parser(name, help="run a scene (demo: the embedded default scene)")
        _add_run_options(r, name)
        r.set_defaults(func=_run, scene=None) if name == "demo" else r.set_defaults(func=_run)
    s = sub.add_parser("sweep", help="run a parameter sweep (docs/sweeps.md)")
    s.add_argument("spec", nargs="?",
                   help="SWEEP.toml (a base scene plus a [sweep] table), or with --vary a "
                        "SCENE.toml (default with --vary: the demo scene)")  # fmt: skip
    s.add_argument("--vary", action="append", metavar="KEY=START:STOP:N",
                   help="sweep a scene key (dotted path as in --set, or an alias such as chi): "
                        "START:STOP:N (N values, ends included), START:STOP:N:log, or "
                        "V1,V2,...; repeat for a grid")  # fmt: skip
    s.add_argument("--seeds", type=int, help="with --vary: replicate every point with seeds "
                   "0..N-1")  # fmt: skip
    s.add_argument("--method", choices=SCHEME_NAMES, help="with --vary: time stepper")
    s.add_argument("--dt", type=float, help="with --vary: step in tau")
    s.add_argument("--save-every", type=int, help="with --vary: keep every k-th step")
    s.add_argument("--plot", default="m_star_at_t_star",
                   help="diagnostic (a sweep.csv column: m_star_at_t_star, t_star, min_sigma, "
                        "sigma_period, ...) plotted against the first swept key, error bars "
                        "over seeds, into OUT/sweep_DIAG.png; 'none': no figure")  # fmt: skip
    s.add_argument("--out", default="sweep-out", help="output folder (points.jsonl, sweep.csv)")
    s.add_argument("--workers", type=int, default=1, help="local worker processes")
    s.add_argument("--scheduler", help="dask.distributed scheduler address (extra [dask])")
    s.add_argument("--max-points", type=int, help="compute at most this many new points")
    s.add_argument("--retry-failed", action="store_true", help="rerun points that raised")
    s.add_argument(
        "--save-results",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="write results/KEY.npz/.json per point (default: the spec's [run]; on for "
        "solver = 'ibcheck')",
    )
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=_sweep)
    c = sub.add_parser("compare", help="one scene through two solvers, side by side")
    c.add_argument("scene", nargs="?", help="scene TOML (default: the demo scene)")
    c.add_argument(
        "--solver",
        help="the solver to check (a registered name: linear, ib, bi, "
        "...; default: the best registered nonlinear solver that accepts the scene)",
    )
    c.add_argument("--against", default="linear", help="the reference solver (linear)")
    c.add_argument("--setting", action="append", metavar="KEY=VALUE",
                   help="a setting of --solver, e.g. --setting n=64 (repeat)")  # fmt: skip
    c.add_argument("--against-setting", dest="against_setting", action="append",
                   metavar="KEY=VALUE", help="a setting of --against (repeat)")  # fmt: skip
    c.add_argument(
        "--tolerance",
        type=float,
        help="the accuracy asked of --solver, in its own "
        "measure (ib: relative error of the rate of the mode to resolve, 0.1)",
    )
    c.add_argument("--rate-tol", dest="rate_tol", type=float, help=argparse.SUPPRESS)
    c.add_argument("--n", type=int, help="shorthand for --setting n=N (ib: grid points per "
                   "side; without n/N/box the plan picks the grid)")  # fmt: skip
    c.add_argument("--N", type=int, help="shorthand for --setting N=N (membrane nodes)")
    c.add_argument("--box", type=float, help="shorthand for --setting box=L (ib: L_C / R)")
    c.add_argument("--scheme", help="shorthand for --setting scheme=NAME (ib: midpoint, ros2, "
                   "trap; default auto)")  # fmt: skip
    c.add_argument(
        "--save-every",
        dest="save_every",
        type=int,
        help="shorthand for --setting save_every=K (steps between snapshots)",
    )
    c.add_argument("--realizations", type=int, default=4,
                   help="noisy scene: runs per solver, seeds SEED..SEED+K-1 (4)")  # fmt: skip
    c.add_argument("--refine-dt", dest="refine_dt", action=argparse.BooleanOptionalAction,
                   default=True, help="deterministic scene: rerun a run of status INACCURATE "
                   "(step too coarse) at the settings its solver names (default on)")  # fmt: skip
    c.add_argument("--t-end", dest="t_end", type=float, help="override the scene's t_end")
    c.add_argument("--seed", type=int, default=0, help="first seed (realization k: SEED + k)")
    c.add_argument("--yes", action="store_true", help="run even if the plan predicts > 1 min")
    c.add_argument("--max-minutes", dest="max_minutes", type=float,
                   help="run only if the plan predicts at most this many minutes")  # fmt: skip
    c.add_argument("--resume", metavar="DIR", help="continue the comparison stored in DIR "
                   "(its finished runs are loaded, interrupted ones resumed)")  # fmt: skip
    c.add_argument("--out", default="compare-out")
    c.set_defaults(func=_compare)
    b = sub.add_parser("bench", help="work-precision chart or stability map (JSON + PNG)")
    b.add_argument("what", choices=["work-precision", "stability-map"])
    b.add_argument("--out", default="benchmarks/results", help="output folder")
    b.add_argument("--quick", action="store_true", help="fewer levels and paths")
    b.set_defaults(func=_bench)
    # --- animate (modes/animate.py): self-contained block ---
    an = sub.add_parser("animate", help="movie of a run: shape, flow axis, |p_m| (GIF/MP4)")
    an.add_argument("run", help="`modes run` output folder, modes result .npz, or ibcheck .npz")
    an.add_argument("--with", dest="other", help="a second run shown side by side (e.g. IB)")
    an.add_argument("--out", help="movie path, .gif or .mp4 (default RUN/movie.mp4 with "
                    "ffmpeg, else RUN/movie.gif)")  # fmt: skip
    an.add_argument("--frames", type=int, default=60, help="number of frames")
    an.add_argument("--fps", type=int, default=12, help="frames per second")
    an.add_argument("--dpi", type=int, default=80, help="resolution")
    an.set_defaults(func=_animate)
    t = sub.add_parser("table31", help="print the thesis's Table 3.1 (constraint drift vs dt)")
    t.add_argument("--M", type=int, default=32)
    t.add_argument("--h-factor", type=float, default=1.0,
                   help="h in units of the thesis's 1e-5 s (default 1)")  # fmt: skip
    t.set_defaults(func=_table31)
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = build_parser()
    if not argv:  # no command: the help, not a 17 MB demo in the current folder
        ap.print_help()
        return 0
    a = ap.parse_args(join_negative_values(list(argv)))
    if not getattr(a, "func", None):
        ap.print_help()
        return 2
    try:
        return a.func(a)
    except (ValueError, TypeError, OSError) as e:  # bad input: one line, no traceback
        print(f"modes: error: {_one_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("modes: interrupted", file=sys.stderr)
        return 130


def _one_line(e: BaseException) -> str:
    msg = str(e) or type(e).__name__
    if isinstance(e, OSError) and e.filename is not None:
        msg = f"{e.strerror or msg}: {e.filename!r}"
    return " ".join(msg.split())


if __name__ == "__main__":
    raise SystemExit(main())
