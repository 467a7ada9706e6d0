"""Command line: `modes demo`, `modes run [SCENE.toml] [flags]`, `modes table31`.

`modes` with no arguments (or `python -m modes`) runs the demo scene.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from modes import flows
from modes.diagnostics import summarize
from modes.integrators import SCHEMES
from modes.result import Result
from modes.scene import Ellipse, ExcessInP2, ModelParams, Scene, default_scene
from modes.solve import simulate, suggest_dt


def write_outputs(result: Result, out: str | Path) -> dict:
    """summary.json, modes.csv (t, m, re, im), series.csv (t, sigma, chi, Delta), figures."""
    from modes.plotting import write_figures

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(result).to_dict()
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    result.to_frame()[["t", "m", "re", "im"]].to_csv(out / "modes.csv", index=False)
    result.series_frame()[["t", "sigma", "chi", "delta"]].to_csv(out / "series.csv", index=False)
    result.save(out / "result")
    write_figures(result, out)
    return summary


def _scene_from_flags(a: argparse.Namespace) -> Scene:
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
        )
        changes["params"] = params
    if a.M is not None:
        changes["M"] = a.M
    if a.t_end is not None:
        changes["t_end"] = a.t_end
    if a.noise is not None:
        changes["noise"] = a.noise
    if a.axis_ratio is not None:
        changes["shape"] = Ellipse(axis_ratio=a.axis_ratio, seed_amplitude=a.seed_amplitude)
    elif a.delta is not None:
        changes["shape"] = ExcessInP2(delta=a.delta, seed_amplitude=a.seed_amplitude)
    if a.flow is not None or a.chi is not None:
        chi = a.chi if a.chi is not None else sc.flow.chi
        kind = a.flow or {v: k for k, v in flows.FLOWS.items()}.get(type(sc.flow), "steady")
        if kind == "steady":
            changes["flow"] = flows.Steady(chi=chi)
        elif kind == "reversal":
            changes["flow"] = flows.Reversal(chi=chi, t0=a.t0 if a.t0 is not None else 0.0)
        elif kind == "threshold":
            changes["flow"] = flows.ThresholdReversal(
                chi=chi, threshold=a.threshold, relative=not a.absolute,
                t_first=a.t0 if a.t0 is not None else 0.0, rule=a.rule,
                unit=a.ch_unit or ("p2" if a.absolute else "fraction"), dwell=a.dwell)  # fmt: skip
        elif kind == "periodic":
            changes["flow"] = flows.Periodic(chi=chi, period=a.period, waveform=a.waveform)
    if changes:
        sc = sc.replace(**changes)
    return sc


def _run(a: argparse.Namespace) -> int:
    sc = _scene_from_flags(a)
    method = a.method or ("heun" if sc.noise else "rk2")
    dt = a.dt if a.dt is not None else suggest_dt(sc, method)
    if a.cmd == "demo" and a.dt is None and sc.noise and method == "heun":
        dt = 1e-6  # the demo's step: Heun's drift off Delta is 0.5 % here (docs/stochastic.md)
    print(f"scene: {sc.name}")
    print(f"  M = {sc.M}, t_end = {sc.t_end:.4g} tau, noise = {sc.noise}, chi = {sc.flow.chi:.4g}")
    print(f"  lambda = {sc.params.lam}, Theta = {sc.params.theta:.3g}")
    print(f"  method = {method}, dt = {dt:.3g} tau")
    res = simulate(sc, method, dt, save_every=a.save_every, seed=a.seed, project=a.project,
                   progress=True)  # fmt: skip
    summary = write_outputs(res, a.out)
    print(f"status {res.status}: {res.message}")
    for k in ("t_star", "m_star_at_t_star", "min_sigma", "delta_drift", "wall_time_s"):
        v = summary[k]
        print(f"  {k:18s} {v:.4g}" if isinstance(v, float) else f"  {k:18s} {v}")
    print(
        f"wrote {a.out}/: summary.json modes.csv series.csv result.npz/json "
        "modes.png spectrum.png tension.png shapes.png"
    )
    return 0 if res.status == 0 else 1


def _table31(a: argparse.Namespace) -> int:
    from modes.studies import table31

    h = a.h_factor * 1.746953e-7  # the thesis's h = 1e-5 s in tau (docs/model.md 1)
    df = table31(M=a.M, h=h)
    print(f"Table 3.1: M = {a.M}, h = {a.h_factor:g} x 1e-5 s = {h:.4g} tau")
    print(df.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    return 0


def _bench(a: argparse.Namespace) -> int:
    """Speed-accuracy charts (docs/speed_accuracy.md); JSON + PNG into --out."""
    from modes import bench

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.what == "work-precision":
        det = bench.work_precision_deterministic(n_levels=4 if a.quick else 6,
                                                 repeat=1 if a.quick else 3)  # fmt: skip
        sto = bench.work_precision_stochastic(n_levels=3 if a.quick else 5,
                                              n_paths=2 if a.quick else 8,
                                              repeat=1 if a.quick else 3)  # fmt: skip
        data = {"deterministic": det, "stochastic": sto}
        (out / "work_precision.json").write_text(json.dumps(data, indent=1))
        bench.plot_work_precision(det, sto, str(out / "work_precision.png"))
    else:
        data = bench.stability_map()
        (out / "stability_map.json").write_text(json.dumps(data, indent=1))
        bench.plot_stability_map(data, str(out / "stability_map.png"))
    print(f"wrote {out}/{a.what.replace('-', '_')}.json and .png")
    return 0


def _compare(a: argparse.Namespace) -> int:
    """Run one scene through modes and ibcheck; figures + summary into --out."""
    from modes.compare import compare, write_figures

    sc = Scene.from_toml(a.scene) if a.scene else default_scene()
    if a.t_end is not None:
        sc = sc.replace(t_end=a.t_end)
    c = compare(sc, n=a.n, N=a.N, box=a.box, save_every=a.save_every, seed=a.seed,
                progress=True)  # fmt: skip
    write_figures(c, a.out)
    print(c.summary().to_string(index=False))
    rd = c.relative_difference()
    print("max relative difference per mode:", np.round(rd.max(axis=0), 4))
    print(f"wrote {a.out}/compare_*.png summary.csv modes.csv info.json")
    return 0 if c.info["ib_status"] == 0 and c.info["modes_status"] == 0 else 1


def _sweep(a: argparse.Namespace) -> int:
    from modes.sweep import run_sweep

    df = run_sweep(a.spec, out=a.out, workers=a.workers, scheduler=a.scheduler,
                   progress=not a.no_progress, max_points=a.max_points,
                   retry_failed=a.retry_failed, save_results=a.save_results)  # fmt: skip
    n = df.attrs
    print(f"{n['n_points']} points: {n['computed']} computed, {n['reused']} reused from "
          f"{a.out}/points.jsonl, {n['failed']} failed, {n['missing']} missing")  # fmt: skip
    for _, row in df[df["error"].notna()].iterrows():
        print(f"  point {row['point']} ({row['key']}): {row['error']}")
    print(f"wrote {a.out}/sweep.csv")
    return 0 if n["failed"] == 0 and n["missing"] == 0 else 1


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="modes", description=__doc__)
    sub = ap.add_subparsers(dest="cmd")
    for name in ("run", "demo"):
        r = sub.add_parser(name, help="run a scene (demo: the embedded default scene)")
        if name == "run":
            r.add_argument("scene", nargs="?", help="scene TOML file (default: the demo scene)")
        g = r.add_argument_group("scene overrides (nondimensional, docs/model.md 1)")
        g.add_argument("--chi", type=float, help="flow strength chi")
        g.add_argument("--lam", type=float, help="viscosity ratio lambda")
        g.add_argument("--theta", type=float, help="thermal energy Theta = kT R / kappa")
        g.add_argument("--M", type=int, help="highest mode kept (>= 3)")
        g.add_argument("--t-end", dest="t_end", type=float, help="run length in tau")
        g.add_argument("--noise", action=argparse.BooleanOptionalAction, default=None,
                       help="thermal noise on/off")  # fmt: skip
        g.add_argument("--axis-ratio", type=float, help="initial ellipse axis ratio b/a")
        g.add_argument("--delta", type=float, help="initial excess length, all in p_2")
        g.add_argument("--seed-amplitude", type=float, default=0.0,
                       help="random-phase seed added to every mode (default 0)")  # fmt: skip
        g.add_argument("--flow", choices=sorted(flows.FLOWS), help="flow protocol")
        g.add_argument("--t0", type=float, help="reversal time (reversal, threshold)")
        g.add_argument("--threshold", type=float, default=0.5,
                       help="C_h, as a fraction of sqrt(Delta/3) unless --absolute")  # fmt: skip
        g.add_argument("--absolute", action="store_true", help="threshold given as |p_2|")
        g.add_argument("--rule", default="rearm",
                       help=f"threshold rule: {', '.join(flows.RULES)}")  # fmt: skip
        g.add_argument("--ch-unit", default=None,
                       help=f"unit of --threshold: {', '.join(flows.THRESHOLD_UNITS)} "
                       "(default fraction, or p2 with --absolute)")  # fmt: skip
        g.add_argument("--dwell", type=float, default=0.0,
                       help="least time between threshold reversals, tau")  # fmt: skip
        g.add_argument("--period", type=float, default=0.01, help="period (periodic flow)")
        g.add_argument("--waveform", choices=["square", "sine"], default="square")
        n = r.add_argument_group("numerics")
        n.add_argument("--method", choices=sorted(SCHEMES),
                       help="time stepper (default rk2, or heun with noise)")  # fmt: skip
        n.add_argument("--dt", type=float, help="step in tau (default: modes.suggest_dt)")
        n.add_argument("--save-every", type=int, default=4, help="save every k steps")
        n.add_argument("--seed", type=int, default=2019, help="noise seed")
        n.add_argument("--project", action="store_true",
                       help="project back onto the length constraint after each step")  # fmt: skip
        r.add_argument("--out", default="modes-out", help="output folder")
        r.set_defaults(func=_run, scene=None) if name == "demo" else r.set_defaults(func=_run)
    s = sub.add_parser("sweep", help="run a parameter sweep (docs/sweeps.md)")
    s.add_argument("spec", help="SWEEP.toml: a base scene plus a [sweep] table")
    s.add_argument("--out", default="sweep-out", help="output folder (points.jsonl, sweep.csv)")
    s.add_argument("--workers", type=int, default=1, help="local worker processes")
    s.add_argument("--scheduler", help="dask.distributed scheduler address (extra [dask])")
    s.add_argument("--max-points", type=int, help="compute at most this many new points")
    s.add_argument("--retry-failed", action="store_true", help="rerun points that raised")
    s.add_argument(
        "--save-results",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="write results/KEY.npz/.json per point (default: the spec's [run])",
    )
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=_sweep)
    c = sub.add_parser("compare", help="one scene through modes and ibcheck, side by side")
    c.add_argument("scene", nargs="?", help="scene TOML (default: the demo scene)")
    c.add_argument("--n", type=int, default=64, help="IB grid points per side")
    c.add_argument("--N", type=int, default=128, help="IB membrane nodes")
    c.add_argument("--box", type=float, default=8.0, help="IB box side L_C / R")
    c.add_argument("--save-every", type=int, default=20, help="IB steps between snapshots")
    c.add_argument("--t-end", dest="t_end", type=float, help="override the scene's t_end")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--out", default="compare-out")
    c.set_defaults(func=_compare)
    b = sub.add_parser("bench", help="work-precision chart or stability map (JSON + PNG)")
    b.add_argument("what", choices=["work-precision", "stability-map"])
    b.add_argument("--out", default="benchmarks/results", help="output folder")
    b.add_argument("--quick", action="store_true", help="fewer levels and paths")
    b.set_defaults(func=_bench)
    t = sub.add_parser("table31", help="print the thesis's Table 3.1 (constraint drift vs dt)")
    t.add_argument("--M", type=int, default=32)
    t.add_argument("--h-factor", type=float, default=1.0,
                   help="h in units of the thesis's 1e-5 s (default 1)")  # fmt: skip
    t.set_defaults(func=_table31)
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = build_parser()
    if not argv:
        argv = ["demo"]
    a = ap.parse_args(argv)
    if not getattr(a, "func", None):
        ap.print_help()
        return 2
    np.set_printoptions(precision=4)
    try:
        return a.func(a)
    except ValueError as e:
        print(f"modes: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
