"""One scene through two solvers, side by side (docs/architecture.md "Solvers"; `modes compare`).

The solvers come from the registry (`modes.solvers.registry`, found by entry points), so this
module names none of them: any pair runs through the same code, figures and tables. The pair
is `solver` (default: the best registered nonlinear solver that accepts the scene) against a
reference `against` (default: the linear model). All solvers share the scene, the units (R0,
tau) and the p_m normalization (docs/model.md "Shape"), so their modes are compared directly.

A deterministic scene gives one `Comparison` (run vs run, per-mode differences); a noisy scene
an `EnsembleComparison` of K realizations per solver (the mean and spread of |p_m| over the
realizations: the difference of two single noisy runs is not a meaningful number). Alignment:
the reference runs on the other's mode count and end time, and, when the other ran at a fixed
step and the reference takes a step `dt` and `save_every`, with a step that divides the
other's and a save at each of the other's steps, so that every compared time is a saved state
of both; otherwise the reference is interpolated linearly in time onto the other's saved
times (info["alignment"] says which).

Runs: `run_pair` plans both solvers first (`Solver.plan`: settings, predicted cost and
accuracy), then runs realization by realization; with `out` every finished run is stored as
OUT/runs/SOLVER_seedS.npz/.json and an interrupted one leaves its checkpoint beside it, so
`run_pair(..., out=OUT, resume=True)` continues where it stopped. A Ctrl-C stops the whole
comparison (status INTERRUPTED in its info), not one realization.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from modes.diagnostics import dominant_mode, t_star, t_star_warning, tension_peak_periods
from modes.scene import Scene
from modes.solvers import registry
from modes.solvers.protocol import Plan, Solver
from modes.solvers.result import SolverResult, jsonable
from modes.status import Status

RUNS_DIR = "runs"


# ---------------------------------------------------------------------------------------------
# one pair of runs
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Comparison:
    """Two runs of one scene, aligned: `t` = the other run's saved times (those the reference
    covers), `p_ref` and `p_other` of shape (len(t), M - 1) for the shared modes m = 2..M,
    `sigma_ref` and `sigma_other`. `ref` and `other` are the two SolverResults, `names`
    their solvers' names (a legend's labels: `ref.label()`, `other.label()`)."""

    scene: Scene
    ref: SolverResult
    other: SolverResult
    t: np.ndarray
    m: np.ndarray
    p_ref: np.ndarray
    p_other: np.ndarray
    sigma_ref: np.ndarray
    sigma_other: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def names(self) -> tuple[str, str]:
        return self.ref.solver, self.other.solver

    @property
    def status(self) -> Status:
        """The worse of the two runs' statuses (OK only when both are)."""
        return _worst([self.ref.status, self.other.status])

    def relative_difference(self) -> np.ndarray:
        """|p_other - p_ref| / max_t |p_ref| per mode and time, shape (len(t), M - 1)."""
        scale = np.max(np.abs(self.p_ref), axis=0)
        return np.abs(self.p_other - self.p_ref) / np.where(scale > 0, scale, 1.0)

    def summary(self) -> pd.DataFrame:
        """Per solver (reference first): t*, m* at t*, min sigma over the run and after the
        start-up transient (`startup_time`), the mean tension-peak period, the reversal times;
        each from that solver's own saved states. `warnings()` lists the numbers that mean
        nothing."""
        t_su = self.startup_time()
        rows = []
        for res, t, p, sig in ((self.ref, self.t, self.p_ref, self.sigma_ref),
                               (self.other, self.t, self.p_other, self.sigma_other)):  # fmt: skip
            row: dict[str, Any] = {"solver": res.solver, "method": res.method,
                                   "status": res.status.name}  # fmt: skip
            rev = res.reversal_times
            if len(rev) and t[-1] >= rev[0]:
                ts, i = t_star(t, p, float(rev[0]))
                row.update(t_star=ts, m_star=float(dominant_mode(p[i])))
            else:
                row.update(t_star=np.nan, m_star=np.nan)
            row["min_sigma"] = float(np.min(sig))
            after = sig[t >= t_su]
            row["min_sigma_after_startup"] = float(np.min(after)) if after.size else np.nan
            per = tension_peak_periods(t, sig)
            row["mean_tension_period"] = float(np.mean(per)) if per.size else np.nan
            row["reversal_times"] = [float(x) for x in np.round(rev, 10)]
            rows.append(row)
        return pd.DataFrame(rows)

    def startup_time(self, tol: float = 0.1) -> float:
        """The first compared time at which the other run's tension is within tol x max_t
        |sigma_ref| of the reference's (t[-1] if never): a solver whose tension builds up from
        rest (the IB's springs start unstretched) disagrees before it, while the linear
        model's tension is set at every instant by the length constraint (docs/model.md 4)."""
        return startup_time(self.t, self.sigma_other, self.sigma_ref, tol)

    def warnings(self, tol: float = 0.1) -> list[str]:
        """Numbers of `summary()` that mean nothing: the other's min sigma taken inside the
        start-up transient; t* where |p_2| never dipped (modes.diagnostics.t_star_warning)."""
        out = []
        a, b = self.names
        t_su = self.startup_time(tol)
        j = int(np.argmin(self.sigma_other))
        if self.t[j] < t_su or t_su >= self.t[-1]:
            after = self.sigma_other[self.t >= t_su]
            rest = (f"the smallest after it is {float(np.min(after)):.4g}" if after.size > 1
                    else f"no {b} tension after it")  # fmt: skip
            out.append(f"{b} min_sigma = {self.sigma_other[j]:.4g} at t = {self.t[j]:.4g} is "
                       f"from the start-up transient (its tension comes within {tol:.0%} of "
                       f"{a}'s only at t = {t_su:.4g}); {rest}")  # fmt: skip
        rev = self.ref.reversal_times
        if len(rev) and self.t[-1] >= rev[0]:
            for name, p in ((a, self.p_ref), (b, self.p_other)):
                w = t_star_warning(self.t, p, float(rev[0]))
                if w:
                    out.append(f"{name}: {w}")
        for res in (self.ref, self.other):
            if res.status is not Status.OK:
                out.append(f"{res.solver} status {res.status.name}: {res.message}")
        return out

    def summary_dict(self) -> dict[str, Any]:
        rd = self.relative_difference()
        a, b = self.names
        return {
            "comparison": "deterministic",
            "solvers": [a, b],
            "description": (f"deterministic scene: one run per solver, compared run vs run; "
                            f"rel_diff = |p_{b} - p_{a}| / max_t |p_{a}| per mode and time"),
            "realizations": 1,
            "modes": {"m": [int(m) for m in self.m],
                      "max_rel_diff": [float(v) for v in rd.max(axis=0)]},
            "summary": self.summary().to_dict(orient="records"),
        }  # fmt: skip

    def to_frame(self) -> pd.DataFrame:
        """One row per (t, m): |p_m| of both (abs_ref, abs_other) and rel_diff."""
        nt, nm = self.p_ref.shape
        rd = self.relative_difference()
        return pd.DataFrame({
            "t": np.repeat(self.t, nm), "m": np.tile(self.m, nt),
            "abs_ref": np.abs(self.p_ref).ravel(), "abs_other": np.abs(self.p_other).ravel(),
            "rel_diff": rd.ravel(),
        })  # fmt: skip


def startup_time(t: np.ndarray, sigma: np.ndarray, sigma_ref: np.ndarray,
                 tol: float = 0.1) -> float:  # fmt: skip
    """First t at which |sigma - sigma_ref| <= tol * max|sigma_ref| (t[-1] if never)."""
    if not 0 < tol < 1:
        raise ValueError(f"tol must be in (0, 1), got {tol}")
    t, a, b = np.asarray(t), np.asarray(sigma), np.asarray(sigma_ref)
    scale = float(np.max(np.abs(b))) or 1.0
    ok = np.nonzero(np.abs(a - b) <= tol * scale)[0]
    return float(t[ok[0]]) if ok.size else float(t[-1])


def align(ref: SolverResult, other: SolverResult, scene: Scene) -> Comparison:
    """The two runs on the other's saved times within the reference's span, modes 2..M of the
    smaller M. Exact where the reference saved at those times (to 1e-9 of its step), else
    linear interpolation in time (info["alignment"] says which, with the largest offset)."""
    M = min(ref.M, other.M)
    nm = M - 1
    keep = other.t <= ref.t[-1] * (1 + 1e-12) + 1e-300
    t = other.t[keep]
    idx = np.clip(np.searchsorted(ref.t, t), 0, len(ref.t) - 1)
    lo = np.clip(idx - 1, 0, len(ref.t) - 1)
    near = np.where(np.abs(ref.t[lo] - t) < np.abs(ref.t[idx] - t), lo, idx)
    offset = float(np.max(np.abs(ref.t[near] - t))) if t.size else 0.0
    step = float(np.min(np.diff(ref.t))) if len(ref.t) > 1 else 1.0
    if offset <= 1e-9 * step:
        p_ref, s_ref, how = ref.p[near, :nm], ref.sigma[near], "exact"
    else:
        p_ref = np.stack([np.interp(t, ref.t, ref.p[:, k].real)
                          + 1j * np.interp(t, ref.t, ref.p[:, k].imag) for k in range(nm)],
                         axis=1)  # fmt: skip
        s_ref, how = np.interp(t, ref.t, ref.sigma), "linear interpolation"
    return Comparison(
        scene=scene, ref=ref, other=other, t=t, m=np.arange(2, M + 1), p_ref=p_ref,
        p_other=other.p[keep, :nm], sigma_ref=s_ref, sigma_other=other.sigma[keep],
        info={"alignment": how, "max_time_offset": offset, "ref_status": ref.status.name,
              "other_status": other.status.name, "ref_message": ref.message,
              "other_message": other.message},
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# ensembles of a noisy scene
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class EnsembleComparison:
    """K realizations of a noisy scene through both solvers (`runs`, one `Comparison` per seed,
    realization k on seed seeds[k] in both), aligned on the common saved times `t`;
    `abs_ref` and `abs_other` of shape (K, len(t), M - 1) hold |p_m|. Compared are ensemble
    statistics: the mean and the spread (standard deviation, ddof = 1) of |p_m| over the
    realizations and the difference of the means in units of its standard error."""

    scene: Scene
    runs: tuple[Comparison, ...]
    seeds: tuple[int, ...]
    t: np.ndarray
    m: np.ndarray
    abs_ref: np.ndarray
    abs_other: np.ndarray
    sigma_ref: np.ndarray
    sigma_other: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        a, b = self.names
        return (f"<modes.compare.EnsembleComparison {self.scene.name!r} {b} vs {a}: {self.K} "
                f"realizations (seeds {list(self.seeds)}), {len(self.t)} times, "
                f"m = 2..{self.m[-1]}>")  # fmt: skip

    @property
    def names(self) -> tuple[str, str]:
        return self.runs[0].names

    @property
    def K(self) -> int:
        return len(self.runs)

    @property
    def status(self) -> Status:
        return _worst([c.status for c in self.runs])

    def stats(self) -> dict[str, np.ndarray]:
        """mean_ref, std_ref, mean_other, std_other of |p_m| over the realizations, shape
        (len(t), M - 1)."""
        return {
            "mean_ref": self.abs_ref.mean(axis=0),
            "std_ref": self.abs_ref.std(axis=0, ddof=1),
            "mean_other": self.abs_other.mean(axis=0),
            "std_other": self.abs_other.std(axis=0, ddof=1),
        }

    def z_score(self) -> np.ndarray:
        """(mean_other - mean_ref) / sqrt(std_other^2 / K + std_ref^2 / K) per time and mode:
        the difference of the ensemble means of |p_m| in standard errors (Welch's t; with K
        realizations each it has ~K - 1 to 2 (K - 1) degrees of freedom, so |z| of 2-4 is
        chance at K = 2-4). NaN where both spreads vanish (the deterministic t = 0)."""
        s = self.stats()
        se = np.sqrt((s["std_other"] ** 2 + s["std_ref"] ** 2) / self.K)
        d = s["mean_other"] - s["mean_ref"]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(se > 0, d / np.where(se > 0, se, 1.0), np.nan)

    def startup_time(self, tol: float = 0.1) -> float:
        """`startup_time` of the ensemble-mean tensions (Comparison.startup_time)."""
        return startup_time(self.t, self.sigma_other.mean(axis=0), self.sigma_ref.mean(axis=0),
                            tol)  # fmt: skip

    def summary(self) -> pd.DataFrame:
        """Per solver: mean and spread over the realizations of t*, m* at t*, min sigma and min
        sigma after the start-up transient (each realization's `Comparison.summary`), with K."""
        rows = []
        per = [c.summary() for c in self.runs]
        for j, name in enumerate(self.names):
            row: dict[str, Any] = {"solver": name, "realizations": self.K}
            for col in ("t_star", "m_star", "min_sigma", "min_sigma_after_startup"):
                v = np.array([float(p[col].iloc[j]) for p in per])
                ok = v[np.isfinite(v)]
                row[f"{col}_mean"] = float(ok.mean()) if ok.size else np.nan
                row[f"{col}_std"] = float(ok.std(ddof=1)) if ok.size > 1 else np.nan
            rows.append(row)
        return pd.DataFrame(rows)

    def warnings(self, tol: float = 0.1) -> list[str]:
        out = []
        for sd, c in zip(self.seeds, self.runs, strict=True):
            out += [f"seed {sd}: {w}" for w in c.warnings(tol)]
        return out

    def mode_statistics(self) -> dict[str, list[float]]:
        """Per mode m = 2..M over the compared times t > 0: the largest and the median |z|;
        the size of the difference of the means, max_mean_gap = max_t |mean_other - mean_ref|
        / max_t mean_ref (z says whether a gap is beyond chance, not how large it is: a mode
        driven by the flow, such as p_2, has a tiny spread and a huge z for a 1 % gap); the
        largest ensemble means and spreads of |p_m| of both solvers."""
        z = np.abs(self.z_score()[self.t > 0])
        s = self.stats()
        nm = len(self.m)
        if z.shape[0]:
            empty = np.all(np.isnan(z), axis=0)
            zmax = np.where(empty, np.nan, np.where(np.isnan(z), -1.0, z).max(axis=0))
            with np.errstate(all="ignore"):
                zmed = np.array([np.median(col[~np.isnan(col)]) if (~np.isnan(col)).any()
                                 else np.nan for col in z.T])  # fmt: skip
        else:
            zmax = zmed = np.full(nm, np.nan)
        out: dict[str, list[Any]] = {"m": [int(m) for m in self.m]}
        out["max_abs_z"] = [float(v) for v in zmax]
        out["median_abs_z"] = [float(v) for v in zmed]
        gap = np.max(np.abs(s["mean_other"] - s["mean_ref"]), axis=0)
        scale = np.max(s["mean_ref"], axis=0)
        out["max_mean_gap"] = [float(v) for v in gap / np.where(scale > 0, scale, 1.0)]
        for k, a in s.items():
            out[f"max_{k}"] = [float(v) for v in np.max(a, axis=0)]
        return out

    def summary_dict(self) -> dict[str, Any]:
        sm = self.summary()
        a, b = self.names
        out: dict[str, Any] = {
            "comparison": "ensemble",
            "solvers": [a, b],
            "description": (f"ensemble statistics over K = {self.K} realizations per solver "
                            f"(seeds {list(self.seeds)}): mean and spread (std) of |p_m|; "
                            "z = difference of the means / its standard error; max_mean_gap = "
                            f"max_t |difference of the means| / max_t mean_{a}"),
            "realizations": self.K, "seeds": list(self.seeds),
            "modes": self.mode_statistics(), "summary": sm.to_dict(orient="records"),
        }  # fmt: skip
        for col in ("t_star", "m_star"):
            mu, sd = sm[f"{col}_mean"], sm[f"{col}_std"]
            se = math.sqrt((float(sd.iloc[0]) ** 2 + float(sd.iloc[1]) ** 2) / self.K)
            d = float(mu.iloc[1] - mu.iloc[0])
            out[f"{col}_z"] = d / se if se > 0 else math.nan
        return out

    def to_frame(self) -> pd.DataFrame:
        nt, nm = len(self.t), len(self.m)
        s = self.stats()
        cols = {"t": np.repeat(self.t, nm), "m": np.tile(self.m, nt)}
        cols.update({k: v.ravel() for k, v in s.items()})
        cols["z"] = self.z_score().ravel()
        return pd.DataFrame(cols)


def ensemble(runs: list[Comparison], seeds: tuple[int, ...]) -> EnsembleComparison:
    """The realizations `runs` (one Comparison per seed) on their common saved times."""
    nt = min(len(c.t) for c in runs)
    t = runs[0].t[:nt]
    for c in runs[1:]:
        if not np.allclose(c.t[:nt], t, rtol=1e-12, atol=0.0):
            raise RuntimeError("the realizations' saved times differ; cannot align them")
    nm = min(len(c.m) for c in runs)
    return EnsembleComparison(
        scene=runs[0].scene, runs=tuple(runs), seeds=tuple(seeds), t=t, m=runs[0].m[:nm],
        abs_ref=np.stack([np.abs(c.p_ref[:nt, :nm]) for c in runs]),
        abs_other=np.stack([np.abs(c.p_other[:nt, :nm]) for c in runs]),
        sigma_ref=np.stack([c.sigma_ref[:nt] for c in runs]),
        sigma_other=np.stack([c.sigma_other[:nt] for c in runs]),
        info={"compared_times": int(nt)},
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# planning and running a pair
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PairPlan:
    """What `run_pair` will run: the two solvers' plans (other first: the reference's settings
    are aligned to its saves when it runs), the seeds (one per realization) and the predicted
    total wall time."""

    scene: Scene
    other: Plan
    ref: Plan
    seeds: tuple[int, ...]

    @property
    def wall_s(self) -> float | None:
        """Predicted wall time of the whole comparison (None where a plan has no cost model)."""
        if self.other.wall_s is None or self.ref.wall_s is None:
            return None
        return len(self.seeds) * (self.other.wall_s + self.ref.wall_s)

    def lines(self) -> list[str]:
        k = len(self.seeds)
        head = f"plan ({k} realization{'s' if k > 1 else ''} per solver, seeds {list(self.seeds)}):"
        out = [head, f"  {self.other.line()}", f"  {self.ref.line()}"]
        out += [f"    {n}" for n in (*self.other.notes, *self.ref.notes)]
        w = self.wall_s
        out.append(f"  predicted total: {'unknown' if w is None else _minutes(w)}")
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"other": self.other.to_dict(), "ref": self.ref.to_dict(),
                "seeds": list(self.seeds), "wall_s": self.wall_s}  # fmt: skip


def _minutes(s: float) -> str:
    return f"{s:.3g} s" if s < 120 else f"{s / 60:.3g} min"


def resolve_pair(scene: Scene, solver: str | None = None,
                 against: str = "linear") -> tuple[Solver, Solver]:  # fmt: skip
    """(reference, other) from the registry; `solver` None: the best registered nonlinear
    solver that accepts the scene (other than the reference). ValueError (one line) naming
    the refusal when a chosen solver does not accept the scene, or when they are the same."""
    ref = registry.get(against)
    other = (registry.default_for(scene, "nonlinear", exclude=(ref.name,)) if solver is None
             else registry.get(solver))  # fmt: skip
    if other.name == ref.name:
        raise ValueError(f"--solver and --against are the same solver ({ref.name!r})")
    for s in (other, ref):
        why = s.refusal(scene)
        if why is not None:
            raise ValueError(why)
    return ref, other


def plan_pair(
    scene: Scene,
    solver: str | None = None,
    against: str = "linear",
    *,
    tolerance: float | None = None,
    settings: Mapping[str, Any] | None = None,
    against_settings: Mapping[str, Any] | None = None,
    realizations: int = 4,
    seed: int = 0,
) -> PairPlan:
    """Plan both solvers (`Solver.plan`): `tolerance` is the other solver's (its own measure,
    e.g. the IB's rate tolerance); a noisy scene runs `realizations` >= 2 seeds seed, seed+1,
    ...; a deterministic one a single seed."""
    ref, other = resolve_pair(scene, solver, against)
    if isinstance(realizations, bool) or int(realizations) != realizations or realizations < 1:
        raise ValueError(f"realizations must be an integer >= 1, got {realizations!r}")
    if scene.noise and realizations < 2:
        raise ValueError(f"realizations must be >= 2 for a noisy scene (an ensemble spread "
                         f"needs two), got {realizations}")  # fmt: skip
    seeds = tuple(seed + k for k in range(realizations)) if scene.noise else (int(seed),)
    po = other.plan(scene, tolerance, seeds=seeds, **dict(settings or {}))
    pr = ref.plan(scene, None, seeds=seeds, **dict(against_settings or {}))
    return PairPlan(scene=scene, other=po, ref=pr, seeds=seeds)


def _aligned_settings(ref_settings: Mapping[str, Any], other: SolverResult) -> dict[str, Any]:
    """The reference's settings with a step that divides the other's step and a save at every
    one of the other's steps, when the reference takes `dt` and `save_every` and the other ran
    at a fixed step `dt` whose multiples its saved times are, or saved at evenly spaced times
    (then every compared time is a saved state of both, to round-off); else unchanged (the
    comparison interpolates)."""
    s = dict(ref_settings)
    if "dt" not in s or "save_every" not in s:
        return s
    t = np.asarray(other.t)
    dt_o = other.dt
    if dt_o is None or not dt_o > 0 or not np.allclose(t / dt_o, np.round(t / dt_o), rtol=0.0,
                                                       atol=1e-6):  # fmt: skip
        d = np.diff(t)  # no fixed step: evenly spaced saves serve as well
        if len(d) < 1 or not np.allclose(d, d[0], rtol=1e-9, atol=0.0):
            return s
        dt_o = float(d[0])
    dt = s["dt"]
    if dt is None or not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        return s
    k = max(1, math.ceil(dt_o / float(dt) - 1e-9))
    s.update(dt=dt_o / k, save_every=k)
    return s


def _run_file(out: Path, solver: str, seed: int) -> Path:
    return out / RUNS_DIR / f"{solver}_seed{seed}"


def _run_one(
    solver: Solver,
    scene: Scene,
    settings: Mapping[str, Any],
    seed: int,
    out: Path | None,
    resume: bool,
    progress: bool,
    log: Callable[[str], None],
) -> SolverResult:
    """One run, stored under out/runs when out is given; with resume, a stored OK-or-finished
    run is loaded and a checkpoint is continued."""
    if out is None:
        return solver.run(scene, settings, seed=seed, progress=progress)
    stem = _run_file(out, solver.name, seed)
    ck = stem.with_name(stem.name + ".checkpoint.npz")
    if resume and stem.with_suffix(".json").exists():
        res = SolverResult.load(stem)
        if res.status is not Status.INTERRUPTED:
            log(f"  {solver.name} seed {seed}: loaded {stem}.npz ({res.status.name})")
            return res
    stem.parent.mkdir(parents=True, exist_ok=True)
    if resume and ck.exists() and hasattr(solver, "resume"):
        log(f"  {solver.name} seed {seed}: resuming {ck}")
        res = solver.resume(ck, progress=progress)
    else:
        res = solver.run(scene, settings, seed=seed, progress=progress, checkpoint=ck)
    res.save(stem)
    if res.status is not Status.INTERRUPTED and ck.exists():
        ck.unlink()
    return res


def run_pair(
    plan: PairPlan,
    *,
    out: str | Path | None = None,
    resume: bool = False,
    progress: bool = False,
    refine: bool = True,
    log: Callable[[str], None] | None = None,
) -> Comparison | EnsembleComparison:
    """Run a planned pair (`plan_pair`), realization by realization: the other solver first,
    then the reference on the other's M and end time, its step aligned to the other's saves.
    refine: a deterministic run of the other solver that ends INACCURATE is run once more at
    the settings its solver's `refined(result)` names (info["other_first_message"] keeps the
    first run's message). out/resume: store every run (and an interrupted run's checkpoint)
    under OUT/runs and continue from them. A Ctrl-C (a run that ends INTERRUPTED) stops the
    comparison at once: the result holds the runs made so far, info["status"] INTERRUPTED."""
    say = log or (lambda s: None)
    scene = plan.scene
    ref = registry.get(plan.ref.solver)
    other = registry.get(plan.other.solver)
    base = Path(out) if out is not None else None
    runs: list[Comparison] = []
    interrupted = False
    first_msg = None
    for k, sd in enumerate(plan.seeds):
        if scene.noise:
            say(f"realization {k + 1}/{len(plan.seeds)} (seed {sd}): {other.name} and "
                f"{ref.name}")  # fmt: skip
        try:  # a Ctrl-C between two runs' own handlers stops the comparison here too
            pair = _run_realization(plan, ref, other, sd, base, resume, progress, refine, say)
        except KeyboardInterrupt:
            pair = None
        if pair is None:
            interrupted = True
            break
        c, msg = pair
        first_msg = msg if msg is not None else first_msg
        runs.append(c)
    info: dict[str, Any] = {"plan": plan.to_dict(), "seeds": list(plan.seeds),
                            "solvers": [ref.name, other.name]}  # fmt: skip
    if first_msg is not None:
        info["other_first_message"] = first_msg
    if not runs:
        raise KeyboardInterrupt("interrupted before the first pair of runs finished"
                                + (f"; the runs so far are under {base / RUNS_DIR}"
                                   if base is not None else ""))  # fmt: skip
    if not scene.noise:
        c = runs[0]
        c.info.update(info, status=Status.INTERRUPTED.name if interrupted else c.status.name)
        c.info["summary"] = c.summary_dict()
        return c
    e = ensemble(runs, plan.seeds[: len(runs)])
    st = Status.INTERRUPTED if interrupted else e.status
    e.info.update(info, status=st.name, statuses=[[c.ref.status.name, c.other.status.name]
                                                  for c in runs])  # fmt: skip
    if interrupted:
        e.info["interrupted_after"] = len(runs)
    e.info["summary"] = e.summary_dict() if len(runs) > 1 else {}
    return e


def _run_realization(
    plan: PairPlan,
    ref: Solver,
    other: Solver,
    sd: int,
    base: Path | None,
    resume: bool,
    progress: bool,
    refine: bool,
    say: Callable[[str], None],
) -> tuple[Comparison, str | None] | None:
    """One realization of `run_pair`: (the aligned pair, the first message of a refined run
    or None), or None when a run of it ended INTERRUPTED."""
    scene = plan.scene
    o = _run_one(other, scene, plan.other.settings, sd, base, resume, progress, say)
    if o.status is Status.INTERRUPTED:
        return None
    first_msg = None
    rerun = getattr(other, "refined", None)
    new = rerun(o) if (refine and not scene.noise and rerun is not None) else None
    if new is not None:
        say(
            f"{other.name} status {o.status.name} at dt = {o.dt:.4g} (time-step error "
            f"above its tolerance): rerun at dt = {new['dt']:.4g}, the step it names "
            "(--no-refine-dt: keep the first run)"
        )
        first_msg = o.message
        if base is not None:
            _run_file(base, other.name, sd).with_suffix(".json").unlink(missing_ok=True)
        o = _run_one(other, scene, new, sd, base, False, progress, say)
        if o.status is Status.INTERRUPTED:
            return None
    sc_ref = scene.replace(t_end=float(o.t[-1]), M=max(min(scene.M, o.M), 3))
    rs = _aligned_settings(plan.ref.settings, o)
    r = _run_one(ref, sc_ref, rs, sd, base, resume, progress, say)
    if r.status is Status.INTERRUPTED:
        return None
    return align(r, o, scene), first_msg


def _worst(statuses: list[Status]) -> Status:
    bad = [s for s in statuses if s is not Status.OK]
    return max(bad) if bad else Status.OK


# ---------------------------------------------------------------------------------------------
# figures and files
# ---------------------------------------------------------------------------------------------
def _finish_tension(ax: Any, t0: float, t_startup: float, other: str) -> None:
    """The tension panel's start-up band, time axis, label and legend (one pair or an ensemble)."""
    ax.axvspan(t0, t_startup, color="0.85", zorder=0, label=f"start-up transient of {other}")
    _time_axis(ax)
    ax.set_ylabel(r"$\hat\sigma$")
    ax.legend(fontsize=7, **_OUTSIDE)


def _time_axis(ax) -> None:  # noqa: ANN001
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(nbins=5, min_n_ticks=3))
    ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useMathText=True)
    ax.set_xlabel(r"$t/\tau$")


_OUTSIDE = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)


def make_figures(c: Comparison | EnsembleComparison, modes_to_show: tuple[int, ...] = (2, 3, 4)
                 ) -> dict:  # fmt: skip
    """The comparison's figures, by file name (matplotlib Figures, not yet saved): |p_m|(t)
    overlaid, the two spectra side by side, shapes at five times, the tensions (with the
    start-up transient shaded), the per-mode relative difference. Legends sit outside the
    data; time axes carry at most 6 ticks. An EnsembleComparison: mean +- spread side by side,
    compare_zscore.png in place of compare_reldiff.png."""
    if isinstance(c, EnsembleComparison):
        return _ensemble_figures(c, modes_to_show)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, b = c.names
    la, lb = c.ref.label(), c.other.label()
    figs = {}
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    i_dom = int(np.argmax(np.max(np.abs(c.p_ref[:, 2:]), axis=0))) + 4 if len(c.m) > 2 else 2
    show = list(dict.fromkeys([m for m in (*modes_to_show, i_dom) if m <= c.m[-1]]))
    for k, m in enumerate(show):
        ax.semilogy(c.t, np.abs(c.p_ref[:, m - 2]) + 1e-300, color=f"C{k}", label=f"m={m} {a}")
        ax.semilogy(c.t, np.abs(c.p_other[:, m - 2]) + 1e-300, "--", color=f"C{k}",
                    label=f"m={m} {b}")  # fmt: skip
    _time_axis(ax)
    ax.set_ylabel(r"$|p_m|$")
    ax.set_ylim(1e-7, 1.0)
    ax.legend(fontsize=7, **_OUTSIDE)
    ax.set_title(f"{la} (solid) vs {lb} (dashed)", fontsize=9)
    figs["compare_modes.png"] = fig
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    zs = [np.log10(np.abs(p).T + 1e-12) for p in (c.p_ref, c.p_other)]
    lo, hi = max(min(z.min() for z in zs), -8), max(z.max() for z in zs)
    for ax, z, title in zip(axes, zs, (la, lb), strict=True):
        im = ax.pcolormesh(c.t, c.m, z, shading="nearest", vmin=lo, vmax=hi)
        ax.set_title(title, fontsize=9)
        _time_axis(ax)
    axes[0].set_ylabel("m")
    fig.colorbar(im, ax=axes, label=r"$\log_{10}|p_m|$")
    figs["compare_spectra.png"] = fig
    # shapes at labelled times: each solver's own curve where it has one, else from its modes
    fig, ax = plt.subplots(figsize=(9, 2.8))
    idx = np.linspace(0, len(c.t) - 1, 5).astype(int)
    for k, j in enumerate(idx):
        for res, p, style, name in ((c.ref, c.p_ref, "C0", a), (c.other, c.p_other, "C3--", b)):
            x, y = _curve(res, p[j], c.t[j])
            ax.plot(x + 2.6 * k, y, style, lw=1, label=name if k == 0 else None)
        ax.text(2.6 * k, -1.5, f"$t = {c.t[j]:.3g}\\,\\tau$", ha="center", va="top", fontsize=7)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    figs["compare_shapes.png"] = fig
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    ax.plot(c.t, c.sigma_ref, label=la)
    ax.plot(c.t, c.sigma_other, "--", label=lb)
    _finish_tension(ax, c.t[0], c.startup_time(), b)
    figs["compare_tension.png"] = fig
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    rd = c.relative_difference()
    for k, m in enumerate(show):
        ax.semilogy(c.t, rd[:, m - 2] + 1e-16, color=f"C{k}", label=f"m={m}")
    top = float(np.max(rd[:, [m - 2 for m in show]]))
    if top > 0:
        ax.set_ylim(max(1e-16, 1e-5 * top), 2 * top)  # the t = 0 zeros would squash the rest
    _time_axis(ax)
    ax.set_ylabel(f"$|p^{{{b}}}_m - p^{{{a}}}_m|\\ /\\ \\max_t |p^{{{a}}}_m|$")
    ax.legend(fontsize=7, **_OUTSIDE)
    figs["compare_reldiff.png"] = fig
    return figs


def _curve(res: SolverResult, p: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The membrane curve of `res` at saved time t, scaled to its equal-area radius: the
    solver's own nodes where it stored them, else the shape of its modes."""
    from modes.geometry import shape_from_modes

    if res.x is not None and res.y is not None:
        j = int(np.argmin(np.abs(res.t - t)))
        R = float(res.extras["R"][j]) if "R" in res.extras else 1.0
        return np.asarray(res.x[j]) / R, np.asarray(res.y[j]) / R
    return shape_from_modes(p, 512)


def _ensemble_figures(e: EnsembleComparison, modes_to_show: tuple[int, ...]) -> dict:
    """Mean +- spread of |p_m| side by side (a band's lower edge stops at mean / 10, where
    mean - std would be <= 0 on the log axis), the spectra of the means, the shapes of the
    first realization, the tensions (mean +- spread), the z score of the means per mode."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, b = e.names
    figs = {}
    s = e.stats()
    K = e.K
    i_dom = int(np.argmax(np.max(s["mean_ref"][:, 2:], axis=0))) + 4 if len(e.m) > 2 else 2
    show = list(dict.fromkeys([m for m in (*modes_to_show, i_dom) if m <= e.m[-1]]))
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.0), sharey=True)
    for ax, key, title in zip(axes, ("ref", "other"), (a, b), strict=True):
        mu, sd = s[f"mean_{key}"], s[f"std_{key}"]
        for k, m in enumerate(show):
            lo = np.maximum(mu[:, m - 2] - sd[:, m - 2], 0.1 * mu[:, m - 2])
            ax.fill_between(e.t, lo, mu[:, m - 2] + sd[:, m - 2], color=f"C{k}", alpha=0.25, lw=0)
            ax.semilogy(e.t, mu[:, m - 2] + 1e-300, color=f"C{k}",
                        label=f"m={m}" if key == "other" else None)  # fmt: skip
        ax.set_title(f"{title}: mean $\\pm$ std over {K} realizations", fontsize=9)
        _time_axis(ax)
    axes[0].set_ylabel(r"$|p_m|$")
    axes[0].set_ylim(1e-7, 1.0)
    axes[1].legend(fontsize=7, **_OUTSIDE)
    figs["compare_modes.png"] = fig
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    zs = [np.log10(s[k].T + 1e-12) for k in ("mean_ref", "mean_other")]
    lo, hi = max(min(z.min() for z in zs), -8), max(z.max() for z in zs)
    for ax, z, title in zip(axes, zs, (a, b), strict=True):
        im = ax.pcolormesh(e.t, e.m, z, shading="nearest", vmin=lo, vmax=hi)
        ax.set_title(f"{title}, mean of {K}", fontsize=9)
        _time_axis(ax)
    axes[0].set_ylabel("m")
    fig.colorbar(im, ax=axes, label=r"$\log_{10}\langle|p_m|\rangle$")
    figs["compare_spectra.png"] = fig
    first = make_figures(e.runs[0], modes_to_show)
    shapes = first.pop("compare_shapes.png")
    shapes.axes[0].set_title(f"realization 1 of {K} (seed {e.seeds[0]})", fontsize=8)
    figs["compare_shapes.png"] = shapes
    for f in first.values():
        plt.close(f)
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    for k, (sig, lab) in enumerate(((e.sigma_ref, a), (e.sigma_other, b))):
        mu, sd = sig.mean(axis=0), sig.std(axis=0, ddof=1)
        ax.fill_between(e.t, mu - sd, mu + sd, color=f"C{k}", alpha=0.25, lw=0)
        ax.plot(e.t, mu, "-" if k == 0 else "--", color=f"C{k}", label=f"{lab} mean $\\pm$ std")
    _finish_tension(ax, e.t[0], e.startup_time(), b)
    figs["compare_tension.png"] = fig
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    z = e.z_score()
    for k, m in enumerate(show):
        ax.plot(e.t, z[:, m - 2], color=f"C{k}", label=f"m={m}")
    for y in (-2.0, 2.0):
        ax.axhline(y, color="0.5", lw=0.8, ls=":")
    ax.set_yscale("symlog", linthresh=2.0)  # linear inside +-2 (chance), logarithmic beyond
    _time_axis(ax)
    ax.set_ylabel(f"$(\\langle|p^{{{b}}}_m|\\rangle - \\langle|p^{{{a}}}_m|\\rangle)\\ /\\ "
                  "\\mathrm{SE}$")  # fmt: skip
    ax.set_title(f"difference of the ensemble means in standard errors (K = {K})", fontsize=9)
    ax.legend(fontsize=7, **_OUTSIDE)
    figs["compare_zscore.png"] = fig
    return figs


def write_outputs(c: Comparison | EnsembleComparison, out: str | Path,
                  modes_to_show: tuple[int, ...] = (2, 3, 4)) -> list[Path]:  # fmt: skip
    """compare_modes.png, compare_spectra.png, compare_shapes.png, compare_tension.png,
    compare_reldiff.png (an ensemble: compare_zscore.png) (`make_figures`); summary.csv,
    modes.csv, info.json (with the warnings) and summary.json (what was compared, the plans,
    the statistics, the status: INTERRUPTED when the comparison was cut short); an ensemble
    also ensemble.npz (t, m, seeds, |p_m| and sigma of every realization). An interrupted
    ensemble of one realization has no statistics: only the files of that pair."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figs = make_figures(c, modes_to_show) if not (
        isinstance(c, EnsembleComparison) and c.K < 2) else {}  # fmt: skip
    paths = [_save(fig, out / name, tight=name != "compare_spectra.png")
             for name, fig in figs.items()]  # fmt: skip
    if not (isinstance(c, EnsembleComparison) and c.K < 2):
        c.summary().to_csv(out / "summary.csv", index=False)
        c.to_frame().to_csv(out / "modes.csv", index=False)
    summ = c.info.get("summary") or {}
    summ = dict(summ, status=c.info.get("status", c.status.name), plan=c.info.get("plan"),
                warnings=c.warnings())  # fmt: skip
    info = {k: v for k, v in c.info.items() if k != "summary"}
    info["warnings"] = summ["warnings"]
    (out / "info.json").write_text(json.dumps(jsonable(info), indent=2, default=str))
    (out / "summary.json").write_text(json.dumps(jsonable(summ), indent=2, default=str))
    if isinstance(c, EnsembleComparison):  # the realizations themselves, for re-analysis
        np.savez_compressed(out / "ensemble.npz", t=c.t, m=c.m, seeds=np.array(c.seeds),
                            abs_ref=c.abs_ref, abs_other=c.abs_other, sigma_ref=c.sigma_ref,
                            sigma_other=c.sigma_other,
                            solvers=np.array(list(c.names)))  # fmt: skip
    return paths


def _save(fig, path: Path, tight: bool = True) -> Path:  # noqa: ANN001
    import matplotlib.pyplot as plt

    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def compare(
    scene: Scene,
    solver: str | None = None,
    against: str = "linear",
    *,
    tolerance: float | None = None,
    seed: int = 0,
    realizations: int = 4,
    progress: bool = False,
    refine: bool = True,
    **settings: Any,
) -> Comparison | EnsembleComparison:
    """Plan and run one pair in one call (`plan_pair` + `run_pair`): `settings` are the other
    solver's (e.g. n=64, N=128, box=8.0, scheme="ros2" for the IB)."""
    plan = plan_pair(scene, solver, against, tolerance=tolerance, settings=settings,
                     realizations=realizations, seed=seed)  # fmt: skip
    return run_pair(plan, progress=progress, refine=refine)
