"""The run engine of the thesis studies (benchmarks/studies.py, docs/studies.md "How the studies
run"): every run of a study is a `StudyRun` (which vesicle, strain rate, threshold, kind of run,
seed, length, and the solver with its settings), executed through the solver registry
(`modes.solvers.registry`, any registered solver: "linear", "ib", "bi") in a process pool or on
a dask cluster, each finished run stored as a `modes.solvers.SolverResult` under the store
folder (KEY.npz + KEY.json, KEY a hash of everything that sets the result). A rerun finds the
stored runs and computes only the missing ones, so an interrupted or stopped ensemble resumes;
a run stopped by Ctrl-C or SIGTERM leaves its solver's checkpoint (KEY.ck.npz) where the solver
writes one (the IB), and the rerun continues it with the solver's `resume`.

Kinds of run (docs/studies.md "Common choices"):
- "sto": one run of the scene with thermal noise from the exact ellipse at t = 0, the threshold
  protocol's first reversal at t' = S t = 1;
- "det" / "det_asym": steady flow to t' = 1 (phase "pre", stored as KEY-pre), then the state
  reached there gets SEED added to every even mode, real with random signs (mirror-symmetric,
  `seed_even`) or to every mode with random phases ("det_asym", `seed_all`), and the threshold
  protocol starts from it (phase "post", reversed flow at its t = 0); the stored result is the
  two phases stitched on one time axis. For the IB the "post" phase starts with its springs
  pre-stretched to the tension reached at t' = 1 (IBSettings.pretension), so that the restart
  keeps the membrane's tension state.

Before anything runs, `plan_runs` sums the solvers' own predictions (`Solver.plan`) over the runs
still to do: CPU seconds, and the wall time on `workers` processes (longest-first schedule).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import signal
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # the checkout's packages, not an installed copy
    sys.path.insert(0, str(ROOT))

import modes  # noqa: E402
from modes.solvers import registry  # noqa: E402
from modes.solvers.result import SolverResult  # noqa: E402
from modes.status import Status  # noqa: E402

RECORDS = "runs.jsonl"
#: the default store of per-run results (out/ is not committed: the runs are large; the
#: committed tables hold what the docs quote)
STORE = ROOT / "out" / "studies"
#: solvers whose runs the engine knows how to set up (others: settings passed as given)
NONLINEAR_DEFAULTS: dict[str, dict[str, dict[str, Any]]] = {
    # IB: ROS2 without noise, trap with (docs/ibcheck.md 3b-3c); box 6 R (docs/studies.md 1b)
    "ib": {"det": {"scheme": "ros2", "box": 6.0}, "sto": {"scheme": "trap", "box": 6.0}},
    "bi": {"det": {}, "sto": {}},
}


def _case(name: str, S: float) -> Any:
    from _studies_common import elong, quasi

    return {"quasi": quasi, "elong": elong}[name](S)


@dataclass(frozen=True)
class StudyRun:
    """One run of a study. case: "quasi" or "elong" (benchmarks/_studies_common.py); S: strain
    rate (1/s); C_h: the thesis's threshold, read by (rule, unit, dwell_prime) as
    `ThresholdChoice`; kind: "det", "det_asym" or "sto"; seed: the noise seed ("sto") or the
    seed's random signs/phases ("det", "det_asym"); tp_end: end of the run in t' = S t; M: modes
    of the scene; n_frames: saves the linear model keeps over the run (its save_every);
    settings: the solver's settings given (sorted (key, value) pairs; the rest from the solver's
    defaults and `solver_settings`); study, realization, tag: labels (not in the key, so that
    two studies share a run)."""

    solver: str
    case: str
    S: float
    C_h: float
    kind: str
    seed: int
    tp_end: float
    M: int
    rule: str
    unit: str
    dwell_prime: float = 0.0
    ch_delta: str = "run"
    n_frames: int = 20_000
    settings: tuple[tuple[str, Any], ...] = ()
    study: str = ""
    realization: int = 0
    tag: str = ""

    def __post_init__(self) -> None:
        if self.kind not in ("det", "det_asym", "sto"):
            raise ValueError(f"kind must be det, det_asym or sto, got {self.kind!r}")
        object.__setattr__(self, "solver", registry.canonical(self.solver))

    # ---- identity --------------------------------------------------------------------------
    @property
    def key(self) -> str:
        d = dataclasses.asdict(self)
        for k in ("study", "realization", "tag"):
            d.pop(k)
        if d["ch_delta"] == "run":  # the default, absent from the keys of the first runs
            d.pop("ch_delta")
        blob = json.dumps(d, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def label(self) -> str:
        return (f"{self.solver} {self.case} S={self.S:g} C_h={self.C_h:g} {self.kind}"
                f"#{self.realization} (seed {self.seed}, t' <= {self.tp_end:g})")  # fmt: skip

    # ---- physics ---------------------------------------------------------------------------
    @property
    def case_obj(self) -> Any:
        return _case(self.case, self.S)

    def choice(self) -> Any:
        from _studies_common import ThresholdChoice

        return ThresholdChoice(rule=self.rule, unit=self.unit, dwell_prime=self.dwell_prime,
                               ch_delta=self.ch_delta)  # fmt: skip

    @property
    def noise(self) -> bool:
        return self.kind == "sto"

    def full_scene(self) -> modes.Scene:
        """The scene of a "sto" run (and the stand-in for planning a "det" one)."""
        c = self.case_obj
        flow = self.choice().flow(c, self.C_h, c.t0)
        return c.scene(flow, self.M, c.that(self.tp_end), self.noise)

    def pre_scene(self) -> modes.Scene:
        c = self.case_obj
        return c.scene(modes.Steady(chi=c.si.chi), self.M, c.t0, False)

    def post_scene(self, p0: np.ndarray | None) -> modes.Scene:
        """The threshold protocol from the seeded state p0 (reversed flow at its t = 0); with
        p0 None, the exact ellipse stands in (planning)."""
        c = self.case_obj
        shape = None if p0 is None else modes.FromArray(values=tuple(p0))
        flow = self.choice().flow(c, self.C_h, 0.0)
        return c.scene(flow, self.M, c.that(self.tp_end) - c.t0, False, shape)

    # ---- settings --------------------------------------------------------------------------
    def solver_settings(self, phase: str) -> dict[str, Any]:
        """The settings of one phase ("pre", "post", "full"): for the linear model the
        studies' own (rk2 deterministic, projected heun without the Fixman drift with noise,
        dt = 0.1 x the explicit limit, save_every from n_frames: _studies_common); for the
        others NONLINEAR_DEFAULTS, then the run's `settings`."""
        from _studies_common import _save_every

        given = dict(self.settings)
        if self.solver == "linear":
            c = self.case_obj
            method = "heun" if self.noise else "rk2"
            t_end = c.that(self.tp_end)
            s: dict[str, Any] = {"method": method, "dt": c.dt(self.M, method),
                                 "save_every": _save_every(c, self.M, method, t_end,
                                                           self.n_frames)}  # fmt: skip
            if self.noise:
                # fixman=False: the plain projected heun behind the committed study results
                # (docs/studies.md "Schemes and steps")
                s.update(project=True, fixman=False)
            s.update(given)
            return s
        base = NONLINEAR_DEFAULTS.get(self.solver, {}).get("sto" if self.noise else "det", {})
        s = {**base, **given}
        if "save_dt_prime" in s:  # a save grid given in t' (the case's tau and S set it)
            s["save_dt"] = self.case_obj.that(float(s.pop("save_dt_prime")))
        return s


# --------------------------------------------------------------------------------------------
# one run (in a worker)
# --------------------------------------------------------------------------------------------
class _Stopped(Exception):
    """A run came back INTERRUPTED (Ctrl-C / SIGTERM): not stored, resumed by a rerun."""


def _solve(solver: Any, scene: modes.Scene, settings: dict[str, Any], seed: int | None,
           ck: Path) -> SolverResult:  # fmt: skip
    """One solver run; the linear model's explicit steps are halved (up to 4 times) if a run
    reports a blow-up or drift (as the studies always did); the IB continues from `ck` when a
    checkpoint of an interrupted run is there."""
    if solver.name == "linear":
        s = dict(settings)
        for _ in range(5):
            r = solver.run(scene, s, seed=seed)
            if r.status is Status.OK or r.status is Status.INTERRUPTED:
                return r
            s["dt"] = s["dt"] / 2
        return r
    resume = getattr(solver, "resume", None)
    if ck.exists() and resume is not None:
        r = resume(ck)
    else:
        r = solver.run(scene, settings, seed=seed, checkpoint=ck)
    if r.status is not Status.INTERRUPTED and ck.exists():
        ck.unlink()
    return r


def stitch(pre: SolverResult, post: SolverResult, t0: float) -> SolverResult:
    """The two phases of a deterministic run on one time axis (the last save of `pre` is the
    first of `post`, dropped); status: the first non-OK one."""

    def cat(a: Any, b: Any) -> Any:
        if a is None or b is None:
            return None
        a, b = np.asarray(a), np.asarray(b)
        if a.ndim == 2 and b.ndim == 2 and a.shape[1] != b.shape[1]:
            return None
        return np.concatenate([a[:-1], b])

    extras: dict[str, Any] = {}
    for k, v in post.extras.items():
        if isinstance(v, np.ndarray) and v.ndim >= 1 and len(v) == len(post.t):
            w = pre.extras.get(k)
            if isinstance(w, np.ndarray) and len(w) == len(pre.t):
                c = cat(w, v)
                if c is not None:
                    extras[k] = c
        elif not isinstance(v, np.ndarray):
            extras[k] = v
    extras.update(t0=t0, pre_status=pre.status.name, pre_n_steps=pre.n_steps,
                  pre_wall_time_s=pre.wall_time_s)  # fmt: skip
    status, message = post.status, post.message
    if pre.status is not Status.OK:
        status, message = pre.status, f"steady phase: {pre.message}"
    rev = np.asarray(post.reversal_times, dtype=float) + t0
    if not np.any(np.abs(rev - t0) <= 1e-12 * max(t0, 1.0)):
        # the post phase starts with the flow reversed: a reversal at t0 (the linear model
        # records it, a solver that records sign changes of chi within a run does not)
        rev = np.r_[t0, rev]
    if pre.p.shape[1] != post.p.shape[1]:
        raise ValueError(f"pre and post phases hold {pre.p.shape[1]} and {post.p.shape[1]} modes")
    return SolverResult(
        solver=post.solver, scene=post.scene, t=np.r_[pre.t[:-1], post.t + t0], m=post.m,
        p=np.vstack([pre.p[:-1], post.p]), sigma=np.r_[pre.sigma[:-1], post.sigma],
        chi=np.r_[pre.chi[:-1], post.chi], delta=np.r_[pre.delta[:-1], post.delta],
        reversal_times=rev, status=status, message=message,
        method=post.method, settings=post.settings, seed=post.seed,
        wall_time_s=(pre.wall_time_s or 0.0) + (post.wall_time_s or 0.0),
        n_steps=(pre.n_steps or 0) + (post.n_steps or 0),
        x=cat(pre.x, post.x), y=cat(pre.y, post.y), extras=extras,
    )  # fmt: skip


def _install_stop_handler() -> None:
    """SIGTERM behaves as Ctrl-C (KeyboardInterrupt): a solver writes its checkpoint."""

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    try:
        signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (a dask worker thread): leave it
        pass


def _worker_init(parent: int) -> None:
    import threading

    _install_stop_handler()

    def watch() -> None:  # end with the process that started the study (as modes.sweep does)
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(0.5)

    threading.Thread(target=watch, daemon=True).start()


def limit_blas_threads(n: int = 1) -> int:
    """One BLAS thread per run (bicheck's dense LU and products): the workers already fill the
    cores, and OpenBLAS threads that wait for a descheduled sibling spin, which on this
    shared box made a toy bicheck run ~50 times slower in CPU. Sets the thread count of every
    OpenBLAS library loaded in this process (numpy's and scipy's), found in /proc/self/maps
    (Linux; elsewhere nothing is done: set OPENBLAS_NUM_THREADS=1 before starting). Returns
    how many libraries it set."""
    import ctypes

    import scipy.linalg  # noqa: F401  (loads scipy's OpenBLAS, so that it is limited too)

    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        return 0
    libs = sorted({ln.split()[-1] for ln in maps.splitlines()
                   if "openblas" in ln.lower() and ".so" in ln.split()[-1]})  # fmt: skip
    done = 0
    for path in libs:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
                     "openblas_set_num_threads64_", "openblas_set_num_threads"):  # fmt: skip
            f = getattr(lib, name, None)
            if f is not None:
                f(ctypes.c_int(n))
                done += 1
                break
    return done


def execute_one(run: StudyRun, store: str | Path) -> dict[str, Any]:
    """Run `run` (unless stored) and store its SolverResult as STORE/KEY; return its record
    (key, status, message, wall, steps, CPU seconds of this process). Never raises for the
    run's own errors (recorded with their traceback); an INTERRUPTED run is recorded as such
    and not stored."""
    store = Path(store)
    store.mkdir(parents=True, exist_ok=True)
    base = store / run.key
    rec: dict[str, Any] = {"key": run.key, "label": run.label(), "status": None,
                           "message": "", "error": None}  # fmt: skip
    if base.with_suffix(".json").exists():
        meta = json.loads(base.with_suffix(".json").read_text())
        rec.update(status=meta["status"], message=meta["message"], stored=True)
        return rec
    limit_blas_threads(1)
    cpu0, t0w = time.process_time(), time.perf_counter()
    try:
        solver = registry.get(run.solver)
        if run.noise:
            res = _solve(solver, run.full_scene(), run.solver_settings("full"), run.seed,
                         base.with_suffix(".ck.npz"))  # fmt: skip
        else:
            res = _deterministic(solver, run, base)
        if res.status is Status.INTERRUPTED:
            raise _Stopped(res.message)
        res.save(base)
        rec.update(status=res.status.name, message=res.message, wall_time_s=res.wall_time_s,
                   n_steps=res.n_steps)  # fmt: skip
    except (_Stopped, KeyboardInterrupt) as e:
        rec.update(status=Status.INTERRUPTED.name, message=str(e))
    except Exception as e:  # a failing run is a recorded result of the study
        rec.update(error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc())
    rec["cpu_s"] = time.process_time() - cpu0
    rec["job_wall_s"] = time.perf_counter() - t0w
    return rec


def _deterministic(solver: Any, run: StudyRun, base: Path) -> SolverResult:
    from _studies_common import seed_all, seed_even

    c = run.case_obj
    pre_base = base.with_name(base.name + "-pre")  # not a suffix: KEY.json is the result
    if pre_base.with_suffix(".json").exists():
        pre = SolverResult.load(pre_base)
    else:
        pre = _solve(solver, run.pre_scene(), run.solver_settings("pre"), None,
                     pre_base.with_suffix(".ck.npz"))  # fmt: skip
        if pre.status is Status.INTERRUPTED:
            raise _Stopped(pre.message)
        pre.save(pre_base)
    if pre.status is not Status.OK:  # the steady phase failed: the run is that phase
        return dataclasses.replace(
            pre,
            message=f"steady phase: {pre.message}",
            extras={**pre.extras, "t0": c.t0, "phase": "pre only"},
        )
    seed = seed_even if run.kind == "det" else seed_all
    p0 = seed(pre.p[-1], rng=run.seed)
    if p0.size != run.M - 1:  # a solver that records fewer modes than the scene: pad
        p0 = np.r_[p0, np.zeros(run.M - 1 - p0.size)]
    settings = run.solver_settings("post")
    if solver.name == "ib" and "pretension" not in settings:
        settings["pretension"] = float(pre.sigma[-1])  # the springs keep the tension reached
    post = _solve(solver, run.post_scene(p0), settings, None, base.with_suffix(".ck.npz"))
    if post.status is Status.INTERRUPTED:
        raise _Stopped(post.message)
    return stitch(pre, post, c.t0)


# --------------------------------------------------------------------------------------------
# planning
# --------------------------------------------------------------------------------------------
@dataclass
class CostPlan:
    """The predicted cost of the runs still to do (the solvers' plan() summed)."""

    n_runs: int
    n_stored: int
    cpu_s: float
    wall_s: float
    workers: int
    unknown: int = 0
    lines: list[str] = field(default_factory=list)
    per_run: dict[str, float] = field(default_factory=dict)
    measured_cpu_s: float = 0.0
    n_measured: int = 0
    guard_wall_s: float = 0.0
    n_unknown_both: int = 0

    def text(self) -> str:
        todo = self.n_runs - self.n_stored
        unk = f"; {self.unknown} runs without a cost model" if self.unknown else ""
        w = "s" if self.workers > 1 else ""
        head = (f"plan: {self.n_runs} runs ({self.n_stored} stored, {todo} to run): predicted "
                f"CPU {_dur(self.cpu_s)}, wall {_dur(self.wall_s)} on {self.workers} worker{w}"
                f"{unk} (the solvers' plan(); this box is shared: under load a run can take "
                "several times its prediction)")  # fmt: skip
        lines = [head]
        if self.n_measured:
            lines.append(f"  measured on the stored runs of the same kinds: CPU "
                         f"{_dur(self.measured_cpu_s)} for {self.n_measured} of the {todo} "
                         f"runs; with the plans for the rest, wall {_dur(self.guard_wall_s)} "
                         f"on {self.workers} worker{w}")  # fmt: skip
        return "\n".join([*lines, *self.lines])


def _dur(s: float) -> str:
    if s < 90:
        return f"{s:.3g} s"
    if s < 5400:
        return f"{s / 60:.3g} min"
    return f"{s / 3600:.3g} h"


def makespan(times: Iterable[float], workers: int) -> float:
    """Wall time of independent jobs on `workers` processes, longest first to the least
    loaded."""
    load = [0.0] * max(1, int(workers))
    for t in sorted(times, reverse=True):
        i = load.index(min(load))
        load[i] += t
    return max(load)


def _phase_plans(run: StudyRun) -> list[tuple[modes.Scene, dict[str, Any], int | None]]:
    if run.noise:
        return [(run.full_scene(), run.solver_settings("full"), run.seed)]
    return [(run.pre_scene(), run.solver_settings("pre"), None),
            (run.post_scene(None), run.solver_settings("post"), None)]  # fmt: skip


def predicted_seconds(run: StudyRun, cache: dict[str, float | None] | None = None) -> float | None:
    """The solver's predicted wall time of `run` (its phases' plans summed; None without a cost
    model). Plans are cached by scene and settings (the seed does not set the cost)."""
    solver = registry.get(run.solver)
    total = 0.0
    for scene, settings, seed in _phase_plans(run):
        ck = json.dumps([solver.name, scene.to_dict(), settings], sort_keys=True, default=str)
        if cache is not None and ck in cache:
            w = cache[ck]
        else:
            plan = solver.plan(scene, seeds=(seed or 0,), **settings)
            w = plan.wall_s
            if cache is not None:
                cache[ck] = w
        if w is None or not math.isfinite(w):
            return None
        total += w
    return total


def _group(r: StudyRun) -> str:
    """Runs that cost alike per unit t': solver, vesicle, strain rate, det or sto, M, settings."""
    return json.dumps([r.solver, r.case, r.S, r.kind == "sto", r.M, list(r.settings)],
                      default=str)  # fmt: skip


def measured_rates(store: str | Path) -> dict[str, float]:
    """CPU seconds per unit t' of the stored runs of each `_group` (their records' CPU, every
    attempt included, over their t' windows): a second estimate beside the solvers' plans."""
    acc: dict[str, list[float]] = {}
    for rec in read_records(store).values():
        if rec.get("status") in (None, Status.INTERRUPTED.name) or not rec.get("tp_end"):
            continue
        if rec.get("group") and rec.get("cpu_s_all"):
            acc.setdefault(rec["group"], []).append(rec["cpu_s_all"] / rec["tp_end"])
    return {g: float(np.mean(v)) for g, v in acc.items()}


def plan_runs(runs: list[StudyRun], store: str | Path, workers: int) -> CostPlan:
    """The cost of the runs not yet stored, with one line per group (solver, case, kind): the
    solvers' plan() predictions, and where stored runs of the same group exist, the CPU their
    records measured per unit t' times the windows to run."""
    store = Path(store)
    runs = list({r.key: r for r in runs}.values())
    cache: dict[str, float | None] = {}
    todo = [r for r in runs if not (store / r.key).with_suffix(".json").exists()]
    per: dict[str, float] = {}
    meas: dict[str, float] = {}
    unknown = 0
    groups: dict[str, list[float]] = {}
    mgroups: dict[str, list[float]] = {}
    rates = measured_rates(store) if todo else {}
    for r in todo:
        name = f"{r.solver} {r.case} S={r.S:g} {r.kind}"
        groups.setdefault(name, [])
        if _group(r) in rates:
            meas[r.key] = rates[_group(r)] * r.tp_end
            mgroups.setdefault(name, []).append(meas[r.key])
        w = predicted_seconds(r, cache)
        if w is None:
            unknown += 1
            continue
        per[r.key] = w
        groups[name].append(w)
    lines = []
    for g, v in groups.items():
        m = mgroups.get(g)
        seen = (f"; measured on stored runs of this kind: ~{_dur(sum(m))} CPU for {len(m)}"
                if m else "")  # fmt: skip
        pred = (f"~{_dur(sum(v))} CPU (~{_dur(max(v))} the longest)" if v
                else "no cost model")  # fmt: skip
        lines.append(f"  {g}: {len([r for r in todo if _name(r) == g])} runs, {pred}{seen}")
    cpu = float(sum(per.values()))
    # the guard's estimate: the measured rate where there is one, else the solver's plan
    best = {r.key: meas.get(r.key, per.get(r.key)) for r in todo}
    known = [v for v in best.values() if v is not None]
    return CostPlan(n_runs=len(runs), n_stored=len(runs) - len(todo), cpu_s=cpu,
                    wall_s=makespan(per.values(), workers), workers=workers, unknown=unknown,
                    lines=lines, per_run=per, measured_cpu_s=float(sum(meas.values())),
                    n_measured=len(meas), guard_wall_s=makespan(known, workers),
                    n_unknown_both=len(best) - len(known))  # fmt: skip


def _name(r: StudyRun) -> str:
    return f"{r.solver} {r.case} S={r.S:g} {r.kind}"


# --------------------------------------------------------------------------------------------
# executing
# --------------------------------------------------------------------------------------------
def _serial(todo: list[StudyRun], store: Path) -> Iterator[tuple[StudyRun, dict[str, Any]]]:
    for r in todo:
        yield r, execute_one(r, store)


def _pool(todo: list[StudyRun], store: Path, workers: int,
          per: Mapping[str, float]) -> Iterator[tuple[StudyRun, dict[str, Any]]]:  # fmt: skip
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")
    # one BLAS thread per worker (bicheck's dense solves): the workers already fill the cores
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    order = sorted(todo, key=lambda r: -per.get(r.key, 0.0))  # longest first
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                             initargs=(os.getpid(),)) as ex:  # fmt: skip
        futs = {ex.submit(execute_one, r, str(store)): r for r in order}
        try:
            for f in as_completed(futs):
                r = futs[f]
                try:
                    yield r, f.result()
                except Exception as e:  # the pool broke (a worker died)
                    yield r, {"key": r.key, "label": r.label(), "status": None,
                              "error": f"not run: {type(e).__name__}: {e}"}  # fmt: skip
        except KeyboardInterrupt:
            # Ctrl-C or SIGTERM here: stop the workers' runs the same way, so that each
            # writes its checkpoint, and wait for them to report
            for f in futs:
                f.cancel()
            for proc in list(getattr(ex, "_processes", {}).values()):
                try:
                    os.kill(proc.pid, signal.SIGINT)
                except OSError:
                    pass
            for f in futs:
                if f.running() or f.done():
                    try:
                        rec = f.result(timeout=120)
                    except Exception:  # noqa: S112
                        continue
                    yield futs[f], rec
            raise


def _dask(todo: list[StudyRun], store: Path,
          scheduler: Any) -> Iterator[tuple[StudyRun, dict[str, Any]]]:  # fmt: skip
    from distributed import Client, as_completed

    own = not isinstance(scheduler, Client)
    client = Client(scheduler, set_as_default=False) if own else scheduler
    try:
        futs = {client.submit(execute_one, r, str(store), pure=False): r for r in todo}
        try:
            for f in as_completed(list(futs)):
                try:
                    yield futs[f], f.result()
                except Exception as e:
                    r = futs[f]
                    yield r, {"key": r.key, "label": r.label(), "status": None,
                              "error": f"not run: {type(e).__name__}: {e}"}  # fmt: skip
        finally:
            client.cancel(list(futs))
    finally:
        if own:
            client.close()


def read_records(store: str | Path) -> dict[str, dict[str, Any]]:
    path = Path(store) / RECORDS
    out: dict[str, dict[str, Any]] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:  # a line cut short by a killed run
                continue
            prev = out.get(rec["key"], {})
            # CPU of every attempt (an interrupted one, then its resume)
            rec["cpu_s_all"] = (prev.get("cpu_s_all") or 0.0) + (rec.get("cpu_s") or 0.0)
            out[rec["key"]] = rec
    return out


def execute(runs: list[StudyRun], store: str | Path, workers: int = 1, scheduler: Any = None,
            log: Callable[[str], None] = print,
            per: Mapping[str, float] | None = None) -> dict[str, dict[str, Any]]:  # fmt: skip
    """Run every run not yet stored; records (key -> record) of all runs, the stored ones'
    from STORE/runs.jsonl (each finished run appends its record). KeyboardInterrupt (Ctrl-C,
    SIGTERM) propagates after the runs in flight have reported (INTERRUPTED, checkpoints
    kept)."""
    store = Path(store)
    store.mkdir(parents=True, exist_ok=True)
    runs = list({r.key: r for r in runs}.values())
    records = read_records(store)
    todo = [r for r in runs if not (store / r.key).with_suffix(".json").exists()]
    if scheduler is not None:
        it = _dask(todo, store, scheduler)
    elif workers > 1 and len(todo) > 1:
        it = _pool(todo, store, workers, per or {})
    else:
        it = _serial(todo, store)
    n = 0
    with open(store / RECORDS, "a") as fh:
        for r, rec in it:
            n += 1
            rec.update(study=r.study, solver=r.solver, seed=r.seed, kind=r.kind, case=r.case,
                       S=r.S, C_h=r.C_h, M=r.M, tp_end=r.tp_end, group=_group(r))  # fmt: skip
            fh.write(json.dumps(rec, default=str) + "\n")
            fh.flush()
            prev = records.get(r.key, {})
            rec["cpu_s_all"] = (prev.get("cpu_s_all") or 0.0) + (rec.get("cpu_s") or 0.0)
            records[r.key] = rec
            what = rec["status"] or rec.get("error", "")[:100]
            log(f"  [{n}/{len(todo)}] {r.label()}: {what} "
                f"({rec.get('job_wall_s', float('nan')):.1f} s)")  # fmt: skip
            if rec["status"] == Status.INTERRUPTED.name and scheduler is None and workers == 1:
                # a stop (Ctrl-C, SIGTERM) in this process: the run kept its checkpoint, the
                # ensemble stops here (in a pool the main process's KeyboardInterrupt does it)
                raise KeyboardInterrupt(rec["message"])
    return {r.key: records.get(r.key, {"key": r.key, "status": None}) for r in runs}


def load(run: StudyRun, store: str | Path) -> SolverResult | None:
    base = Path(store) / run.key
    return SolverResult.load(base) if base.with_suffix(".json").exists() else None


# --------------------------------------------------------------------------------------------
# the context a study runs in
# --------------------------------------------------------------------------------------------
@dataclass
class Context:
    """How a study runs its runs: the solver and its settings (the command's --solver and
    --setting), the store, the workers (or a dask scheduler), the cost guard (yes /
    max_minutes, as `modes compare`), and what happened (records of every run, the plans
    printed, the CPU seconds of the runs)."""

    solver: str = "linear"
    settings: dict[str, Any] = field(default_factory=dict)
    store: Path = STORE
    workers: int = 1
    scheduler: Any = None
    yes: bool = True
    max_minutes: float | None = None
    plan_only: bool = False
    suffix: str = ""
    stored_only: bool = False
    only_kinds: tuple[str, ...] = ()  # compute only runs of these kinds (others: stored or not)
    ch_subset: tuple[int, ...] = ()  # period-vs-ch: only these C_h
    log: Callable[[str], None] = print
    records: dict[str, dict[str, Any]] = field(default_factory=dict)
    plans: list[CostPlan] = field(default_factory=list)
    runs: list[StudyRun] = field(default_factory=list)  # every run asked for (all phases)

    def __post_init__(self) -> None:
        self.solver = registry.canonical(self.solver)
        registry.get(self.solver)  # ValueError listing the registered names
        self.store = Path(self.store)

    @property
    def solver_obj(self) -> Any:
        return registry.get(self.solver)

    @property
    def has_noise(self) -> bool:
        return bool(self.solver_obj.capabilities.noise)

    def folder(self) -> Path:
        return self.store / self.solver

    def settings_tuple(self, extra: Mapping[str, Any] | None = None) -> tuple[tuple[str, Any], ...]:
        d = {**(extra or {}), **self.settings}
        return tuple(sorted(d.items()))

    def run(self, runs: list[StudyRun]) -> dict[str, SolverResult | None]:
        """Plan (print the cost, apply the guard), execute what is not stored, load every
        run's result (None where it did not finish). ValueError from the guard; PlanOnly when
        plan_only."""
        from modes.cli import _confirm_cost

        folder = self.folder()
        todo = [r for r in runs if not self.only_kinds or r.kind in self.only_kinds]
        plan = plan_runs(todo, folder, 1 if self.scheduler is None and self.workers == 1
                         else self.workers)  # fmt: skip
        self.plans.append(plan)
        self.runs.extend(runs)
        self.log(plan.text())
        if self.plan_only:
            raise PlanOnly(plan)
        # the guard: the larger of the plans' and the measured estimate; runs without either
        # (a solver with no cost model, nothing measured yet) ask for --yes as a long run would
        guard = max(plan.wall_s, plan.guard_wall_s) if plan.n_runs > plan.n_stored else 0.0
        if plan.n_unknown_both and guard <= 60.0:
            guard = None if self.yes or self.max_minutes is None else float("inf")
        if self.stored_only:  # the tables of the stored runs; the others reported as NOT_RUN
            # (or INTERRUPTED: a run stopped with its checkpoint), with the CPU their attempts
            # took (records of runs.jsonl)
            stored = read_records(folder)
            rec = {}
            for r in runs:
                d = dict(stored.get(r.key, {"key": r.key, "label": r.label(), "status": None}))
                if not (folder / r.key).with_suffix(".json").exists() and d.get("status") != (
                        Status.INTERRUPTED.name):  # fmt: skip
                    d["status"] = None  # not stored: NOT_RUN, whatever a record says
                rec[r.key] = d
            self.log(f"--stored-only: {plan.n_stored} of {plan.n_runs} runs stored, "
                     f"{plan.n_runs - plan.n_stored} reported as NOT_RUN")  # fmt: skip
            self.records.update(rec)
            return {r.key: load(r, folder) for r in runs}
        _confirm_cost(guard, self.yes, self.max_minutes)
        _install_stop_handler()  # SIGTERM here too: the runs in flight write their checkpoints
        rec = execute(todo, folder, self.workers, self.scheduler, self.log, plan.per_run)
        if len(todo) < len(runs):  # the other kinds: their stored records, or NOT_RUN
            stored = read_records(folder)
            for r in runs:
                if r.key not in rec:
                    d = dict(stored.get(r.key, {"key": r.key, "label": r.label()}))
                    if not (folder / r.key).with_suffix(".json").exists():
                        d["status"] = None
                    rec[r.key] = d
        self.records.update(rec)
        return {r.key: load(r, folder) for r in runs}

    def n_stored_now(self) -> int:
        """How many of the runs asked for are stored now (after a stop: those that finished)."""
        keys = {r.key for r in self.runs}
        return sum((self.folder() / k).with_suffix(".json").exists() for k in keys)

    def cpu_seconds(self, keys: Iterable[str] | None = None) -> float:
        """CPU seconds of the runs (as recorded by their workers when they ran)."""
        ks = self.records if keys is None else keys
        return float(sum(self.records.get(k, {}).get("cpu_s_all") or 0.0 for k in ks))


class PlanOnly(Exception):
    """--plan: the cost was printed, nothing ran."""

    def __init__(self, plan: CostPlan) -> None:
        super().__init__(plan.text())
        self.plan = plan
