"""Parameter sweeps: many runs of one base scene, one tidy row of diagnostics per run.

A sweep is a base scene (the format of `modes.Scene.from_toml`) plus a `[sweep]` table that
maps dotted paths into the scene ("flow.chi", "params.lam", "shape.delta", "M", ...) or into the
numerical settings ("method", "dt", "seed", "save_every", "project", "fixman") to lists of
values, and `mode = "grid"` (Cartesian product) or `"zip"` (the lists side by side). `seeds`
replicates every point. Each point runs `modes.simulate` and `modes.diagnostics.summarize`;
the returned DataFrame has one row per point: the swept values, the seed, the status and
error, and the summary's columns. Docs and the SWEEP.toml format: docs/sweeps.md.

Execution: in this process (workers=1), a local process pool (workers=n,
concurrent.futures.ProcessPoolExecutor with spawned processes) or a dask.distributed cluster
(scheduler=ADDRESS or a Client; optional extra [dask]). Every point has its own explicit seed,
so the numbers do not depend on where or in which order points run.

Resumable: with `out`, each finished point is appended as one JSON line to OUT/points.jsonl,
keyed by a stable hash of the point (the resolved scene dict, the numerical settings and the
seed); a rerun skips the keys already there. A point that raises (e.g. an invalid parameter)
is recorded with its error and the sweep goes on; an explicit scheme blowing up is a result
(status UNSTABLE), not an error.

Solvers: every point runs a solver of the registry (modes.solvers.registry, found by entry
points; docs/architecture.md "Solvers"): `solver = "modes"` (the default; also "linear") runs the
linear model with the settings of [run]; any other registered solver (`solver = "ib"` or
"ibcheck", a third-party plugin) runs with the settings of a table named like the `solver`
value ([ibcheck]), whose keys are the solver's `settings_keys()` (docs/sweeps.md 7). Every
point's result is the shared `modes.solvers.SolverResult` (stored as OUT/results/KEY.npz/.json
with save_results), its row the same diagnostics (modes.diagnostics.summarize).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import os
import time
import traceback
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from modes.diagnostics import Summary
from modes.scene import PATH_ALIASES
from modes.status import Status

POINTS_FILE = "points.jsonl"
RECORD_VERSION = 2  # 2: status stored by name (1: integer codes)

#: numerical settings a point may set (arguments of modes.simulate)
RUN_KEYS = ("method", "dt", "seed", "save_every", "project", "fixman")
#: top-level scene keys (modes.Scene.from_dict)
SCENE_KEYS = ("name", "M", "t_end", "noise")
#: short names accepted in [sweep]; the column keeps the name as written: the aliases of
#: Scene.replace (modes.scene.PATH_ALIASES), except Pi0, which a sweep refuses as params.Pi0
#: (docs/sweeps.md: osmotic laws are not a sweep axis)
ALIASES = {**PATH_ALIASES, "Pi0": "params.Pi0"}
_SUMMARY_FIELDS = [f.name for f in dataclasses.fields(Summary)]
#: diagnostics a sweep records beside modes.diagnostics.Summary: sigma_period, the median
#: interval between peaks of the tension sigma(t) (modes.diagnostics.tension_peak_periods; NaN
#: with fewer than two peaks)
EXTRA_FIELDS = ("sigma_period",)
_WALL_COLUMNS = ("wall_time_s", "point_wall_s")


def solver_names() -> list[str]:
    """The values `solver = ...` accepts: "modes" (the linear model, settings in [run]) and
    every registered solver with its aliases (modes.solvers.registry)."""
    from modes.solvers import registry

    names = set(registry.names()) | {a for a, c in registry.ALIASES.items()
                                     if c in registry.names()}  # fmt: skip
    return ["modes", *sorted(names - {"modes"})]


def is_linear(name: str) -> bool:
    """Whether `solver = name` is the linear model (its settings are the [run] table)."""
    from modes.solvers import registry

    return isinstance(name, str) and registry.canonical(name) == "linear"


def get_solver(name: str) -> Any:
    """The registered solver (modes.solvers.Solver) of `solver = name` (ValueError listing
    solver_names() for an unknown one)."""
    from modes.solvers import registry

    if not isinstance(name, str) or name not in solver_names():
        raise ValueError(f"unknown solver {name!r}; choose from {solver_names()}")
    return registry.get(name)


# --------------------------------------------------------------------------------------------
# spec
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Point:
    """One run of a sweep: the swept values (by column name), the resolved scene dict (input of
    modes.Scene.from_dict), the numerical settings, the stable key and the solver."""

    index: int
    values: dict[str, Any]
    scene: dict[str, Any]
    run: dict[str, Any]
    key: str
    solver: str = "modes"


@dataclass(frozen=True)
class SweepSpec:
    """A base scene (a dict in the format of modes.Scene.from_dict), default numerical settings
    (`run`: method, dt, seed, save_every, project, fixman), the swept axes (column name -> list of
    values, in the order given) and how they combine (`mode`: grid or zip); `seeds` (optional)
    replicates every point with each seed. `save_results` writes OUT/results/KEY.* (default:
    off for modes, on for another solver). `solver`: "modes" or a name of `solver_names()`,
    whose numerical settings are `settings` (the [ibcheck] table; then `run` must be empty)."""

    base: dict[str, Any]
    axes: dict[str, list[Any]]
    mode: str = "grid"
    seeds: list[int] | None = None
    run: dict[str, Any] = field(default_factory=dict)
    name: str = "sweep"
    save_results: bool | None = None
    solver: str = "modes"
    settings: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.mode not in ("grid", "zip"):
            raise ValueError(f"sweep mode must be 'grid' or 'zip', got {self.mode!r}")
        plugin = None if is_linear(self.solver) else get_solver(self.solver)
        if self.save_results is None:
            object.__setattr__(self, "save_results", plugin is not None)
        unknown = set(self.run) - set(RUN_KEYS)
        if unknown:
            raise ValueError(f"unknown [run] keys {sorted(unknown)}; known: {list(RUN_KEYS)}")
        if plugin is None and self.settings:
            raise ValueError(f"settings {sorted(self.settings)} need a solver other than "
                             f"'modes' (solver = one of {solver_names()[1:]})")  # fmt: skip
        if plugin is not None:
            if self.run:
                raise ValueError(
                    f"[run] keys {sorted(self.run)} are settings of solver 'modes'; solver "
                    f"{self.solver!r} takes its settings from [{self.solver}] (keys: "
                    f"{list(plugin.settings_keys())})"
                )
            plugin.resolve(self.settings)  # unknown keys and bad values fail fast
        paths = {}
        for col, values in self.axes.items():
            path = canonical_path(col)
            if path in paths.values():
                raise ValueError(f"sweep key {col!r} names the same parameter ({path}) twice")
            paths[col] = path
            if not isinstance(values, list) or not values:
                raise ValueError(f"sweep key {col!r} must map to a non-empty list of values")
        if plugin is not None:
            paths = _check_solver_paths(self.solver, plugin, paths)
        if self.seeds is not None:
            if "seed" in paths.values():
                raise ValueError("give seeds either as [sweep] seeds = ... or as a seed axis")
            if not self.seeds or any(not _is_int(s) for s in self.seeds):
                raise ValueError(f"seeds must be a non-empty list of integers, got {self.seeds}")
        if self.mode == "zip":
            lengths = {col: len(v) for col, v in self.axes.items()}
            if len(set(lengths.values())) > 1:
                raise ValueError(f"zip mode needs lists of equal length, got {lengths}")
        _check_paths(self.base, paths, self.axes)

    # ---- construction -------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SweepSpec:
        """From the parsed SWEEP.toml: the base scene at the top level (or under [scene]),
        [run] numerical defaults and [sweep] (axes, mode, seeds)."""
        from modes.scene import resolve_si

        d = copy.deepcopy(dict(d))
        sweep = d.pop("sweep", None)
        if not isinstance(sweep, dict) or not sweep:
            raise ValueError("a sweep needs a [sweep] table of parameter lists")
        solver = d.pop("solver", "modes")
        if not is_linear(solver):
            get_solver(solver)  # an unknown name fails here, before its table is looked at
        settings = {}
        for other in solver_names():
            if is_linear(other):
                continue
            if other in d:
                table = d.pop(other)
                if other != solver:
                    raise ValueError(f"an [{other}] table needs solver = {other!r} (got solver "
                                     f"= {solver!r}; the solver key goes at the top of the file, "
                                     "before any table)")  # fmt: skip
                if not isinstance(table, dict):
                    raise ValueError(f"[{other}] must be a table of settings, got {table!r}")
                settings = table
        run = d.pop("run", {})
        save_results = run.pop("save_results", None) if isinstance(run, dict) else None
        save_results = None if save_results is None else bool(save_results)
        base = d.pop("scene", None)
        if base is None:
            base = d
        elif d:
            raise ValueError(f"keys {sorted(d)} next to [scene]; put the scene in one place")
        base = resolve_si(dict(base))  # the one [si] conversion, modes.scene
        mode = sweep.pop("mode", "grid")
        seeds = sweep.pop("seeds", None)
        if _is_int(seeds):
            if seeds < 1:
                raise ValueError(f"seeds = N needs N >= 1, got {seeds}")
            seeds = list(range(int(seeds)))
        axes = {k: _expand_values(k, v) for k, v in _flatten(sweep).items()}
        name = str(base.get("name", "sweep"))
        return cls(base=base, axes=axes, mode=mode, seeds=seeds, run=run, name=name,
                   save_results=save_results, solver=solver, settings=settings)  # fmt: skip

    @classmethod
    def from_toml(cls, path: str | Path) -> SweepSpec:
        from modes.scene import read_toml

        return cls.from_dict(read_toml(path, "sweep file"))

    # ---- points -------------------------------------------------------------------------
    def points(self) -> list[Point]:
        """All points in sweep order: grid = product (last axis fastest), zip = side by side;
        each repeated for every seed (fastest)."""
        cols = list(self.axes)
        lists = [self.axes[c] for c in cols]
        combos = itertools.product(*lists) if self.mode == "grid" else zip(*lists, strict=True)
        seeds: list[int | None] = list(self.seeds) if self.seeds is not None else [None]
        out: list[Point] = []
        seen: dict[str, int] = {}
        plugin = None if is_linear(self.solver) else get_solver(self.solver)
        prefix = f"{self.solver}."
        for combo in combos:
            for seed in seeds:
                values = dict(zip(cols, combo, strict=True))
                scene = copy.deepcopy(self.base)
                if plugin is None:
                    # project / fixman None: modes.simulate's defaults (projection on for
                    # em/heun with noise; the Fixman drift on for heun/sdeint_strat with noise).
                    # fixman is in every key, so points run before the Fixman default are not
                    # reused.
                    run = {"method": None, "dt": None, "seed": 0, "save_every": 1,
                           "project": None, "fixman": None}  # fmt: skip
                    run.update(self.run)
                else:  # the solver's name is part of the key: never the key of a modes point
                    run = {"solver": plugin.name, "seed": 0, **plugin.resolve(self.settings)}
                for col, v in values.items():
                    path = canonical_path(col)
                    if plugin is not None and path.startswith(prefix):
                        run[path[len(prefix) :]] = v
                    elif path in RUN_KEYS:
                        run[path] = v
                    else:
                        _set_path(scene, path, v)
                if seed is not None:
                    run["seed"] = int(seed)
                    values["seed"] = int(seed)
                if plugin is None and run["method"] is None:
                    run["method"] = "heun" if scene.get("noise", False) else "rk2"
                key = point_key(scene, run)
                if key in seen:
                    raise ValueError(
                        f"points {seen[key]} and {len(out)} of the sweep are the same run "
                        f"({values}); remove the duplicate values"
                    )
                seen[key] = len(out)
                out.append(Point(len(out), values, scene, run, key, self.solver))
        return out

    def label(self) -> str:
        """What each point runs, for the CLI: "modes.simulate (heun)", "ibcheck.simulate
        (midpoint, n = 32, ...)"."""
        p = self.points()[0]
        if is_linear(self.solver):
            return f"modes.simulate ({p.run['method']})"
        return get_solver(self.solver).describe(p.run)

    def to_dict(self) -> dict[str, Any]:
        d = {
            "name": self.name,
            "mode": self.mode,
            "axes": self.axes,
            "seeds": self.seeds,
            "run": self.run,
            "base": self.base,
            "save_results": self.save_results,
            "solver": self.solver,
        }
        if not is_linear(self.solver):
            d[self.solver] = self.settings
        return d


def canonical_path(col: str) -> str:
    """The dotted path a [sweep] key stands for (aliases such as chi -> flow.chi)."""
    return ALIASES.get(col, col)


def point_key(scene: Mapping[str, Any], run: Mapping[str, Any]) -> str:
    """Stable 16-hex-digit key of a point: sha256 of the canonical JSON (sorted keys) of the
    resolved scene dict (without its cosmetic `name`) and the numerical settings, seed
    included."""
    physics = {k: v for k, v in scene.items() if k != "name"}
    blob = json.dumps({"scene": physics, "run": run}, sort_keys=True, default=_json_default)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


# --------------------------------------------------------------------------------------------
# running one point (in a worker)
# --------------------------------------------------------------------------------------------
def _run_point(point: Point, keep_result: bool = False) -> tuple[dict[str, Any], Any]:
    """Run one point; never raises for the point's own errors (they go in the record), but
    KeyboardInterrupt when its run was interrupted (status INTERRUPTED: the point is not
    recorded, a rerun computes it). Returns (record, the SolverResult to store or None). The
    diagnostics are the same functions for every solver: modes.diagnostics.summarize and
    tension_peak_periods of the shared result."""
    from modes.diagnostics import summarize, tension_peak_periods

    t0 = time.perf_counter()
    rec: dict[str, Any] = {
        "version": RECORD_VERSION,
        "key": point.key,
        "values": point.values,
        "seed": point.run["seed"],
        "status": None,
        "summary": None,
        "error": None,
        "traceback": None,
    }
    stored = None
    try:
        res = stored = _run_solver(point)
        rec["summary"] = summarize(res).to_dict()
        periods = tension_peak_periods(res.t, res.sigma)
        rec["summary"]["sigma_period"] = float(np.median(periods)) if len(periods) else None
        rec["status"] = res.status.name
    except Exception as e:  # a failing point is a recorded result of the sweep
        rec["error"] = f"{type(e).__name__}: {e}"
        rec["traceback"] = traceback.format_exc()
        stored = None
    rec["point_wall_s"] = time.perf_counter() - t0
    return rec, (stored if keep_result else None)


def _run_solver(point: Point) -> Any:
    """The point's run: its solver's `run(scene, settings, seed=...)` (the linear model's
    settings are the [run] keys but seed)."""
    from modes.scene import Scene

    scene = Scene.from_dict(copy.deepcopy(point.scene))
    solver = get_solver(point.solver)
    settings = {k: v for k, v in point.run.items() if k not in ("solver", "seed")}
    res = solver.run(scene, settings, seed=point.run["seed"])
    if res.status is Status.INTERRUPTED:
        raise KeyboardInterrupt(res.message)
    return res


# --------------------------------------------------------------------------------------------
# executors: yield (point, record, result, persist) as points finish
# --------------------------------------------------------------------------------------------
def _not_run(point: Point, err: BaseException) -> dict[str, Any]:
    return {
        "version": RECORD_VERSION,
        "key": point.key,
        "values": point.values,
        "seed": point.run["seed"],
        "status": None,
        "summary": None,
        "error": f"not run: {type(err).__name__}: {err}",
        "traceback": None,
        "point_wall_s": None,
    }


def _serial(points: list[Point], keep: bool) -> Iterator[tuple[Point, dict, Any, bool]]:
    for p in points:
        rec, res = _run_point(p, keep)
        yield p, rec, res, True


def _pool(points: list[Point], keep: bool, workers: int) -> Iterator[tuple[Point, dict, Any, bool]]:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_exit_with_parent,
                             initargs=(os.getpid(),)) as ex:  # fmt: skip
        futs = {ex.submit(_run_point, p, keep): p for p in points}
        try:
            for f in as_completed(futs):
                p = futs[f]
                try:
                    rec, res = f.result()
                except Exception as e:  # the pool broke (a worker died): not the point's fault
                    yield p, _not_run(p, e), None, False
                else:
                    yield p, rec, res, True
        finally:
            for f in futs:
                f.cancel()


def _exit_with_parent(parent_pid: int, poll_s: float = 0.5) -> None:
    """Pool-worker initializer: a daemon thread ends the worker as soon as the process that
    started the sweep is gone (killed, even by SIGKILL), so no worker outlives its parent by
    more than `poll_s` seconds (tests/test_interrupts.py::test_sweep_workers_exit_with_parent).
    The multiprocessing resource tracker then exits too, its last writer gone."""
    import threading

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(poll_s)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _dask(
    points: list[Point], keep: bool, scheduler: Any
) -> Iterator[tuple[Point, dict, Any, bool]]:
    try:
        from distributed import Client, as_completed
    except ImportError as e:  # pragma: no cover - depends on the optional extra
        raise ImportError(
            "--scheduler needs dask.distributed: pip install 'vesicle-modes[dask]'"
        ) from e
    own = not isinstance(scheduler, Client)
    client = Client(scheduler, set_as_default=False) if own else scheduler
    try:
        futs = {client.submit(_run_point, p, keep, pure=False): p for p in points}
        try:
            for f in as_completed(list(futs)):
                p = futs[f]
                try:
                    rec, res = f.result()
                except Exception as e:  # worker lost, task cancelled: the point is missing
                    yield p, _not_run(p, e), None, False
                else:
                    yield p, rec, res, True
        finally:
            client.cancel(list(futs))
    finally:
        if own:
            client.close()


# --------------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------------
def run_sweep(
    spec: SweepSpec | Mapping[str, Any] | str | Path,
    out: str | Path | None = None,
    workers: int = 1,
    scheduler: Any = None,
    progress: bool = True,
    *,
    max_points: int | None = None,
    retry_failed: bool = False,
    save_results: bool | None = None,
) -> pd.DataFrame:
    """Run every point of `spec` (a SweepSpec, the dict of a SWEEP.toml, or its path) and return
    one row per point, in sweep order.

    out: folder for points.jsonl (resume), sweep.csv, sweep.json and, with save_results,
    results/KEY.npz/.json; None keeps nothing on disk (and nothing to resume). workers: 1 runs
    in this process, n > 1 a pool of n spawned processes. scheduler: a dask.distributed
    scheduler address or Client (then `workers` is ignored). max_points: compute at most this
    many new points in this call (the rest stay missing for a later call). retry_failed: rerun
    the points recorded with an error. save_results: default from the spec's [run] table.

    Columns: point, key, solver, the swept values (named as in [sweep]), seed, status (the
    name of the run's modes.status.Status, "OK", "UNSTABLE", ...; empty where the point
    raised), error,
    the fields of modes.diagnostics.Summary (dt as dt_used: the step the run used), and
    point_wall_s. df.attrs holds the counts n_points, computed, reused, failed, missing.
    """
    if not isinstance(spec, SweepSpec):
        spec = SweepSpec.from_toml(spec) if isinstance(spec, str | Path) else (
            SweepSpec.from_dict(spec))  # fmt: skip
    if int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if max_points is not None and (int(max_points) != max_points or max_points < 0):
        raise ValueError(f"max_points must be an integer >= 0, got {max_points!r}")
    keep = spec.save_results if save_results is None else bool(save_results)
    points = spec.points()
    outdir = Path(out) if out is not None else None
    done: dict[str, dict[str, Any]] = {}
    if outdir is not None:
        outdir.mkdir(parents=True, exist_ok=True)
        (outdir / "sweep.json").write_text(
            json.dumps(spec.to_dict(), indent=2, default=_json_default)
        )
        done = read_points(outdir / POINTS_FILE)
        if keep:
            (outdir / "results").mkdir(exist_ok=True)
    keep = keep and outdir is not None
    wanted = {p.key for p in points}
    records: dict[str, dict[str, Any]] = {k: v for k, v in done.items() if k in wanted}
    if retry_failed:
        records = {k: v for k, v in records.items() if v.get("error") is None}
    todo = [p for p in points if p.key not in records]
    if max_points is not None:
        todo = todo[: int(max_points)]
    reused = len(points) - len([p for p in points if p.key not in records])

    if not todo:
        it: Iterator = iter(())
    elif scheduler is not None:
        it = _dask(todo, keep, scheduler)
    elif workers == 1:
        it = _serial(todo, keep)
    else:
        it = _pool(todo, keep, int(workers))

    if progress:
        from tqdm.auto import tqdm
    else:  # tqdm.auto warns in a notebook without ipywidgets, even for a disabled bar
        from tqdm import tqdm

    bar = tqdm(total=len(points), initial=reused, desc=spec.name, unit="pt",
               disable=not progress)  # fmt: skip
    computed = failed = 0
    fh = _open_append(outdir / POINTS_FILE) if outdir is not None else None
    try:
        for p, rec, res, persist in it:
            if res is not None and outdir is not None:
                res.save(outdir / "results" / p.key)  # SolverResult: KEY.npz + KEY.json
                rec["result_file"] = f"results/{p.key}.npz"
            if persist:
                computed += 1
                if fh is not None:
                    fh.write(json.dumps(rec, default=_json_default) + "\n")
                    fh.flush()
            failed += rec["error"] is not None
            records[p.key] = rec
            bar.update(1)
            if failed:
                bar.set_postfix(failed=failed)
    finally:
        if fh is not None:
            fh.close()
        bar.close()

    df = _frame(points, records, spec)
    df.attrs.update(
        n_points=len(points),
        computed=computed,
        reused=reused,
        failed=int((df["error"].notna()).sum()) if len(df) else 0,
        missing=len(points) - len(df),
    )
    if outdir is not None:
        df.to_csv(outdir / "sweep.csv", index=False)
    return df


def read_points(path: str | Path) -> dict[str, dict[str, Any]]:
    """The records of a points.jsonl by key (a later line for the same key wins). A line cut
    short by a killed sweep is ignored (that point is simply missing)."""
    path = Path(path)
    out: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return out
    for line in path.read_text().splitlines():
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(rec, dict) and "key" in rec:
            out[rec["key"]] = rec
    return out


def numeric_columns(df: pd.DataFrame) -> list[str]:
    """The numeric columns of a sweep frame that do not depend on timing (for comparisons)."""
    return [
        c for c in df.columns if c not in _WALL_COLUMNS and pd.api.types.is_numeric_dtype(df[c])
    ]


def plottable_columns(spec: SweepSpec) -> list[str]:
    """The numeric diagnostics of a sweep's table that `plot_sweep` can draw."""
    skip = {"chi", "lam", "theta", "noise", "M", "method", "message", "status", "dt", "fixman"}
    cols = [c for c in [*_SUMMARY_FIELDS, *EXTRA_FIELDS] if c not in skip]
    return [*cols, "dt_used", "point_wall_s"]


def aggregate(df: pd.DataFrame, x: str, y: str) -> pd.DataFrame:
    """Statistics over seeds of diagnostic `y` at each value of the swept `x` (and of the other
    swept columns, if any): mean, std (ddof = 1), n (runs with status OK and a finite y), sem =
    std / sqrt(n), and n_dropped (runs at that point without a usable y: failed, blown up, or
    the diagnostic undefined, e.g. no reversal)."""
    if x not in df.columns or y not in df.columns:
        raise ValueError(f"sweep frame has no column {x if x not in df.columns else y!r}; "
                         f"columns: {list(df.columns)}")  # fmt: skip
    fixed = {"point", "key", "solver", "seed", "status", "error", "result_file", "point_wall_s",
             x, y}  # fmt: skip
    others = [c for c in df.columns[: list(df.columns).index("status")] if c not in fixed]
    keys = [*others, x]
    vals = pd.to_numeric(df[y], errors="coerce")
    good = (df["status"] == Status.OK.name) & np.isfinite(vals)
    d = df.assign(_y=vals.where(good))
    g = d.groupby(keys, sort=True)["_y"]
    out = pd.DataFrame({"mean": g.mean(), "std": g.std(ddof=1), "n": g.count()})
    out["sem"] = out["std"] / np.sqrt(out["n"])
    out["n_dropped"] = g.size() - out["n"]
    return out.reset_index()


_LABELS = {
    "m_star_at_t_star": "m* at t* (dominant mode)",
    "t_star": r"t* [$\tau$]",
    "min_sigma": r"min $\sigma$ [$\kappa/R^2$]",
    "sigma_period": r"tension period [$\tau$]",
    "delta_drift": r"$\Delta$ drift",
}


def plot_sweep(df: pd.DataFrame, x: str, y: str, path: str | Path) -> Path:
    """Figure of diagnostic `y` against the swept `x`: mean over seeds with error bars of one
    standard error of the mean (one line per combination of the other swept columns). Writes
    `path` (PNG) and the plotted statistics (`aggregate`) beside it as a .csv."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    stats = aggregate(df, x, y)
    stats.to_csv(path.with_suffix(".csv"), index=False)
    others = [c for c in stats.columns[: list(stats.columns).index(x)]]
    fig, ax = plt.subplots(figsize=(6, 4))
    groups = stats.groupby(others, sort=True) if others else [((), stats)]
    for gkey, g in groups:
        gkey = gkey if isinstance(gkey, tuple) else (gkey,)
        lab = ", ".join(f"{c} = {v}" for c, v in zip(others, gkey, strict=True))
        nmax = int(g["n"].max()) if len(g) else 0
        lab = (lab + "; " if lab else "") + f"mean $\\pm$ s.e.m. over {nmax} seeds"
        ax.errorbar(g[x], g["mean"], yerr=g["sem"].fillna(0.0), marker="o", ms=4, capsize=3,
                    label=lab)  # fmt: skip
    dropped = int(stats["n_dropped"].sum())
    if dropped:
        ax.text(0.01, 0.01, f"{dropped} runs without a value (failed or undefined) left out",
                transform=ax.transAxes, fontsize=8, va="bottom")  # fmt: skip
    ax.set_xlabel(x)
    ax.set_ylabel(_LABELS.get(y, y))
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------------------------
# internals
# --------------------------------------------------------------------------------------------
def _frame(
    points: list[Point], records: dict[str, dict[str, Any]], spec: SweepSpec
) -> pd.DataFrame:
    value_cols = list(spec.axes) + ([] if "seed" in spec.axes else ["seed"])
    summary_cols = [c for c in [*_SUMMARY_FIELDS, *EXTRA_FIELDS]
                    if c not in value_cols and c != "status"]  # fmt: skip
    rows = []
    for p in points:
        rec = records.get(p.key)
        if rec is None:
            continue
        row: dict[str, Any] = {"point": p.index, "key": p.key, "solver": p.solver}
        for c in value_cols:
            row[c] = p.values[c] if c in p.values else p.run["seed"]
        row["status"] = _status_name(rec, p.solver)
        row["error"] = rec["error"]
        s = rec.get("summary") or {}
        for c in summary_cols:
            row["dt_used" if c == "dt" else c] = s.get(c)
        row["result_file"] = rec.get("result_file")
        row["point_wall_s"] = rec.get("point_wall_s")
        rows.append(row)
    cols = (["point", "key", "solver", *value_cols, "status", "error"]
            + ["dt_used" if c == "dt" else c for c in summary_cols]
            + ["result_file", "point_wall_s"])  # fmt: skip
    df = pd.DataFrame(rows, columns=cols)
    for c in (
        "t_reversal",
        "t_star",
        "m_star_at_t_star",
        "min_sigma",
        "t_min_sigma",
        "delta0",
        "delta_drift",
        "sigma_period",
        "dt_used",
        "wall_time_s",
        "point_wall_s",
        "chi",
        "lam",
        "theta",
    ):
        if c in df.columns:
            df[c] = pd.to_numeric(df[c], errors="coerce").astype(float)
    return df


def _status_name(rec: Mapping[str, Any], solver: str) -> str | None:
    """The status name of a record; records of version 1 stored integers: modes' codes for
    the linear model, ibcheck's old codes for "ibcheck" (modes.status.Status.from_legacy_ib)."""
    st = rec.get("status")
    if st is None or (isinstance(st, int) and st < 0):
        return None
    if isinstance(st, str):
        return Status.coerce(st).name
    legacy_ib = rec.get("version", 1) < 2 and not is_linear(solver)
    return (Status.from_legacy_ib(st) if legacy_ib else Status.coerce(st)).name


def _open_append(path: Path):  # noqa: ANN202
    """Open for appending, first ending a line cut short by a killed run."""
    if path.exists() and path.stat().st_size > 0:
        with open(path, "rb") as fh:
            fh.seek(-1, 2)
            last = fh.read(1)
        if last != b"\n":
            with open(path, "a") as fh:
                fh.write("\n")
    return open(path, "a")


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """[sweep] keys: "flow.chi" (quoted) and flow.chi (a TOML subtable) both give flow.chi;
    a table {linspace = [...]} / {geomspace = [...]} / {values = [...]} is a value list."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and not (set(v) and set(v) <= {"linspace", "geomspace", "values"}):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _expand_values(col: str, v: Any) -> list[Any]:
    if isinstance(v, dict):
        if len(v) != 1:
            raise ValueError(f"sweep key {col!r}: give one of linspace, geomspace, values")
        ((kind, args),) = v.items()
        if kind == "values":
            return _expand_values(col, args)
        if not (isinstance(args, list) and len(args) == 3 and _is_int(args[2])):
            raise ValueError(f"sweep key {col!r}: {kind} = [start, stop, n], got {args!r}")
        fn = np.linspace if kind == "linspace" else np.geomspace
        return [float(x) for x in fn(float(args[0]), float(args[1]), int(args[2]))]
    if isinstance(v, list):
        return list(v)
    raise ValueError(f"sweep key {col!r} must map to a list of values, got {v!r}")


def _set_path(d: dict[str, Any], path: str, value: Any) -> None:
    parts = path.split(".")
    for part in parts[:-1]:
        nxt = d.get(part)
        if not isinstance(nxt, dict):
            nxt = {}
            d[part] = nxt
        d = nxt
    d[parts[-1]] = value


def _init_fields(cls: type) -> set[str]:
    return {f.name for f in dataclasses.fields(cls) if f.init}


def _check_solver_paths(name: str, plugin: Any, paths: dict[str, str]) -> dict[str, str]:
    """The axes of a solver other than the linear model: NAME.KEY for KEY in its
    settings_keys() (checked here), seed, and the scene's paths (returned, for _check_paths);
    the settings of modes.simulate are not. NAME: the `solver` value as written."""
    prefix = f"{name}."
    known = list(plugin.settings_keys())
    scene_paths = {}
    for col, path in paths.items():
        if path.startswith(prefix):
            key = path[len(prefix) :]
            if key not in known:
                raise ValueError(f"sweep key {col!r}: [{name}] has no setting {key!r} "
                                 f"(settings: {known})")  # fmt: skip
        elif path in RUN_KEYS and path != "seed":
            raise ValueError(f"sweep key {col!r} is a setting of solver 'modes'; solver "
                             f"{name!r} sweeps {prefix}KEY, KEY in {known}")  # fmt: skip
        else:
            scene_paths[col] = path
    return scene_paths


def _check_paths(base: dict[str, Any], paths: dict[str, str], axes: dict[str, list]) -> None:
    """Fail fast on a path that names no parameter (a typo); bad values fail per point."""
    from modes.flows import FLOWS
    from modes.scene import SHAPES, ModelParams

    tables = {"shape": (SHAPES, "ellipse"), "flow": (FLOWS, "steady")}
    for col, path in paths.items():
        if path in RUN_KEYS or path in SCENE_KEYS:
            continue
        head, _, rest = path.partition(".")
        if not rest or "." in rest:
            raise ValueError(
                f"unknown sweep key {col!r}: use {list(RUN_KEYS) + list(SCENE_KEYS)}, "
                f"params.X, shape.X, flow.X or an alias {sorted(ALIASES)}"
            )
        if head == "params":
            known = _init_fields(ModelParams)
            if rest not in known:
                raise ValueError(f"sweep key {col!r}: ModelParams has no field {rest!r} "
                                 f"(fields: {sorted(known)})")  # fmt: skip
            continue
        if head not in tables:
            raise ValueError(f"unknown sweep key {col!r} (path {path!r})")
        if rest == "kind":
            continue
        table, default = tables[head]
        kind_col = next((c for c, q in paths.items() if q == f"{head}.kind"), None)
        kinds = axes[kind_col] if kind_col else [base.get(head, {}).get("kind", default)]
        for kind in kinds:
            if kind not in table:
                raise ValueError(f"unknown {head} kind {kind!r}; choose from {sorted(table)}")
            known = _init_fields(table[kind])
            if rest not in known:
                raise ValueError(f"sweep key {col!r}: {head} kind {kind!r} has no parameter "
                                 f"{rest!r} (it has {sorted(known)})")  # fmt: skip


def _is_int(x: Any) -> bool:
    return isinstance(x, int | np.integer) and not isinstance(x, bool)


def _json_default(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    raise TypeError(f"cannot store {type(x).__name__} in a sweep record")


__all__ = [
    "ALIASES",
    "Point",
    "SweepSpec",
    "aggregate",
    "canonical_path",
    "get_solver",
    "is_linear",
    "numeric_columns",
    "plot_sweep",
    "plottable_columns",
    "point_key",
    "read_points",
    "run_sweep",
    "solver_names",
]
