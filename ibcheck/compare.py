"""Linear vs nonlinear, side by side: one scene through `modes` and through `ibcheck`.

This module depends on both solvers, so it lives in the layer above both: `ibcheck` (which
exists to check `modes`) imports `modes`, never the reverse. The `modes compare` command
reaches it by importing `ibcheck.compare` inside its command function (modes/cli.py
`_compare`), so no module of `modes` imports `ibcheck` (tests/test_compare.py checks that).
Both solvers use the same scene, units (R0, tau) and p_m normalization (modes.geometry), so
their modes are compared directly, at the IB's saved times.

`compare` runs one pair (the grid given); `plan_comparison_grid` picks a resolving IB grid
for the linear model's m* (docs/ibcheck.md 11); `run_comparison` is what `modes compare`
calls: a deterministic scene gives one `Comparison` (run vs run, per-mode differences), a
noisy scene an `EnsembleComparison` of K realizations (mean and spread of |p_m|; the
difference of two single noisy runs is not a meaningful number).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ibcheck.setup import IBSettings
from ibcheck.solve import simulate as ib_simulate
from modes.diagnostics import dominant_mode, t_star, t_star_warning, tension_peak_periods
from modes.result import Result
from modes.scene import Scene
from modes.solve import simulate, suggest_dt
from modes.status import Status


@dataclass(frozen=True, eq=False)
class Comparison:
    """Both results, aligned: `t` = the IB's saved times, `p_modes` and `p_ib` of shape
    (len(t), M - 1) for the shared modes m = 2..M, `sigma_modes` and `sigma_ib`."""

    scene: Scene
    modes_result: Result
    ib_result: Any
    t: np.ndarray
    m: np.ndarray
    p_modes: np.ndarray
    p_ib: np.ndarray
    sigma_modes: np.ndarray
    sigma_ib: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    def relative_difference(self) -> np.ndarray:
        """|p_ib - p_modes| / max_t |p_modes| per mode and time, shape (len(t), M - 1)."""
        scale = np.max(np.abs(self.p_modes), axis=0)
        return np.abs(self.p_ib - self.p_modes) / np.where(scale > 0, scale, 1.0)

    def summary(self) -> pd.DataFrame:
        """t*, m* at t*, min sigma (over the run and after the IB's start-up transient,
        `startup_time`), reversal times and tension-peak periods from both; see `warnings()`
        for the numbers that mean nothing."""
        rows = []
        rev = self.modes_result.reversal_times
        t_su = self.startup_time()
        for name, p, sig in (("modes", self.p_modes, self.sigma_modes),
                             ("ibcheck", self.p_ib, self.sigma_ib)):  # fmt: skip
            row: dict[str, Any] = {"solver": name}
            if len(rev) and self.t[-1] >= rev[0]:
                ts, i = t_star(self.t, p, float(rev[0]))
                row.update(t_star=ts, m_star=float(dominant_mode(p[i])))
            else:
                row.update(t_star=np.nan, m_star=np.nan)
            row["min_sigma"] = float(np.min(sig))
            after = sig[self.t >= t_su]
            row["min_sigma_after_startup"] = float(np.min(after)) if after.size else np.nan
            per = tension_peak_periods(self.t, sig)
            row["mean_tension_period"] = float(np.mean(per)) if per.size else np.nan
            rows.append(row)
        rows[0]["reversal_times"] = list(np.round(rev, 10))
        chi = np.asarray(self.ib_result.chi)
        flips = self.t[1:][np.sign(chi[1:]) != np.sign(chi[:-1])]
        rows[1]["reversal_times"] = list(np.round(flips, 10))
        return pd.DataFrame(rows)

    def startup_time(self, tol: float = 0.1) -> float:
        """End of the IB's start-up transient: the first saved time at which the IB tension is
        within tol * max_t |sigma_modes| of the model's. The IB springs start unstretched and
        the fluid at rest, so its tension takes a while to build up, while the mode model's
        tension is set at every instant by the length constraint (docs/model.md 4). t[-1]
        when it never catches up (then every IB tension of the run is transient)."""
        return startup_time(self.t, self.sigma_ib, self.sigma_modes, tol)

    def warnings(self, tol: float = 0.1) -> list[str]:
        """Numbers of `summary()` that mean nothing: the IB's min sigma taken inside its
        start-up transient; t* where |p_2| never dipped (modes.diagnostics.t_star_warning)."""
        out = []
        t_su = self.startup_time(tol)
        j = int(np.argmin(self.sigma_ib))
        if self.t[j] < t_su or t_su >= self.t[-1]:
            after = self.sigma_ib[self.t >= t_su]
            rest = (f"the smallest after it is {float(np.min(after)):.4g}" if after.size > 1
                    else "no IB tension after it")  # fmt: skip
            out.append(f"ibcheck min_sigma = {self.sigma_ib[j]:.4g} at t = {self.t[j]:.4g} is "
                       f"from the start-up transient (the IB tension comes within {tol:.0%} of "
                       f"the model's only at t = {t_su:.4g}); {rest}")  # fmt: skip
        rev = self.modes_result.reversal_times
        if len(rev) and self.t[-1] >= rev[0]:
            for name, p in (("modes", self.p_modes), ("ibcheck", self.p_ib)):
                w = t_star_warning(self.t, p, float(rev[0]))
                if w:
                    out.append(f"{name}: {w}")
        return out

    def to_frame(self) -> pd.DataFrame:
        nt, nm = self.p_modes.shape
        rd = self.relative_difference()
        return pd.DataFrame({
            "t": np.repeat(self.t, nm), "m": np.tile(self.m, nt),
            "abs_modes": np.abs(self.p_modes).ravel(), "abs_ib": np.abs(self.p_ib).ravel(),
            "rel_diff": rd.ravel(),
        })  # fmt: skip


def startup_time(t: np.ndarray, sigma_ib: np.ndarray, sigma_ref: np.ndarray,
                 tol: float = 0.1) -> float:  # fmt: skip
    """First t at which |sigma_ib - sigma_ref| <= tol * max|sigma_ref| (t[-1] if never):
    the end of the IB's start-up transient (see Comparison.startup_time)."""
    if not 0 < tol < 1:
        raise ValueError(f"tol must be in (0, 1), got {tol}")
    t, a, b = np.asarray(t), np.asarray(sigma_ib), np.asarray(sigma_ref)
    scale = float(np.max(np.abs(b))) or 1.0
    ok = np.nonzero(np.abs(a - b) <= tol * scale)[0]
    return float(t[ok[0]]) if ok.size else float(t[-1])


def compare(
    scene: Scene,
    ib_settings: Any = None,
    *,
    method: str | None = None,
    dt: float | None = None,
    seed: int = 0,
    progress: bool = False,
    **ib_overrides: Any,
) -> Comparison:
    """Run `scene` through both solvers and align them in time and mode.

    ib_settings / ib_overrides: ibcheck.IBSettings (n, N, box, dt, save_every, ...).
    method/dt: for `modes` (default rk4, or heun with noise, at the suggested step). The same
    integer seed is given to both (their noise streams are different objects: the mode model's
    are per mode, the IB's per grid cell, so realizations are not the same path)."""
    if scene.params.tension is not None and "pretension" not in ib_overrides:
        # a fixed-tension scene: the IB springs are pre-stretched to carry that tension
        ib_overrides["pretension"] = float(scene.params.tension)
    if "adaptive" not in ib_overrides and getattr(ib_settings, "adaptive", None) is None:
        # the alignment below needs the IB's saves on the grid of one fixed step (and an
        # ensemble the same save times in every realization): the fixed step unless asked
        ib_overrides["adaptive"] = False
    ib = ib_simulate(scene, ib_settings, seed=seed, progress=progress, **ib_overrides)
    M = ib.modes.shape[1] + 1
    sc = scene.replace(M=max(M, 3)) if scene.M != M else scene
    meth = method or ("heun" if sc.noise else "rk4")
    step = dt if dt is not None else suggest_dt(sc, meth)
    # the modes grid refines the IB's save interval, so every IB snapshot is a modes step
    t_ib = np.asarray(ib.t)
    ib_dt = float(ib.info["dt"])
    k = max(1, int(np.ceil(ib_dt / step - 1e-9)))
    res = simulate(sc.replace(t_end=float(t_ib[-1])), meth, ib_dt / k, seed=seed,
                   save_every=k)  # fmt: skip
    idx = np.clip(np.searchsorted(res.t, t_ib - 0.25 * res.dt), 0, len(res.t) - 1)
    return Comparison(
        scene=sc, modes_result=res, ib_result=ib, t=np.asarray(ib.t), m=np.arange(2, M + 1),
        p_modes=res.p[idx], p_ib=np.asarray(ib.modes), sigma_modes=res.sigma[idx],
        sigma_ib=np.asarray(ib.tension),
        info={"modes_method": meth, "modes_dt": res.dt, "ib_status": ib.status,
              "ib_message": ib.message, "modes_status": res.status,
              "max_time_offset": float(np.max(np.abs(res.t[idx] - ib.t)))},
    )  # fmt: skip


# ---------------------------------------------------------------------------------------------
# A resolving grid for the comparison, and the ensembles of a noisy scene (docs/ibcheck.md 11)
# ---------------------------------------------------------------------------------------------
#: The measured cost of one ROS2 step in midpoint steps, by grid size n (thesis scene, M = 32,
#: N = 2n, box 6; midpoint at 0.5 x, ROS2 at 30 x the explicit limit): n = 256, 512 from
#: docs/ibcheck.md 3b "Cost" (benchmarks/results/ib_semi_implicit_cost.json, one run each);
#: n = 64, 128 from `python benchmarks/compare_grid.py --part cost --n 32 64 128 64 128 64 128
#: --steps 40` (benchmarks/results/compare_step_cost.json, fastest step of each scheme over
#: three repeats). A ROS2 step costs ~0.017 s up to n = 128 (node-side work), the midpoint's
#: grows with n^2 log n.
ROS2_STEP_COST: dict[int, float] = {64: 9.38, 128: 3.40, 256: 5.21, 512: 0.93}


def ros2_step_cost(n: int) -> float:
    """Cost of a ROS2 step in midpoint steps at grid size n, for the "auto" scheme rule: the
    conservative envelope of ROS2_STEP_COST (at each tabulated n the largest ratio measured at
    that n or above: the timings of this shared machine scatter by 2-10x, and 128's 3.40 below
    256's 5.21 is such scatter), interpolated in log-log, held constant outside 64..512 (above
    512 the grid dominates more and the ratio should fall further). "auto" takes ROS2 when its
    default step is at least this many times the midpoint's."""
    ns = sorted(ROS2_STEP_COST)
    env = np.maximum.accumulate([ROS2_STEP_COST[k] for k in ns][::-1])[::-1]
    x = min(max(math.log(n), math.log(ns[0])), math.log(ns[-1]))
    return float(np.exp(np.interp(x, np.log(ns), np.log(env))))


@dataclass(frozen=True)
class GridChoice:
    """The IB grid of a comparison and why (docs/ibcheck.md 11). source: "autogrid" (from
    `ibcheck.autogrid.grid_for_mode` for m_resolve), "autogrid.plan_grid" (the linear run has
    no t*: the modes carrying the excess length) or "user"; m_star_linear / t_star_linear: the
    linear model's m* and t* per seed (NaN without a reversal before t_end); m_resolve: the mode
    whose rate error is predicted (ceil of the largest m*); predicted_error: the predicted
    relative rate error of m_resolve on this grid (`ibcheck.autogrid.predicted_rate_error`),
    predicted_error_m2 that of m = 2 (periodic images included); scheme and scheme_reason:
    the IB time stepper and why; dt_midpoint / dt_ros2: the two schemes' default steps."""

    source: str
    n: int
    N: int
    box: float
    h: float
    scheme: str
    scheme_reason: str
    rate_tol: float
    m_resolve: int
    predicted_error: float
    predicted_error_m2: float
    seeds: tuple[int, ...]
    m_star_linear: tuple[float, ...]
    t_star_linear: tuple[float, ...]
    dt_midpoint: float = math.nan
    dt_ros2: float = math.nan

    @property
    def within_tol(self) -> bool:
        return bool(self.predicted_error <= self.rate_tol)

    def line(self) -> str:
        """The one line `modes compare` prints."""
        ms = [m for m in self.m_star_linear if math.isfinite(m)]
        why = (f"linear m* = {max(ms):.3g} at t*" if ms
               else "no t* in the linear run")  # fmt: skip
        return (f"IB grid ({self.source}, {why}; resolve m = {self.m_resolve}, rate tol "
                f"{self.rate_tol:g}): n = {self.n}, N = {self.N}, box = {self.box:.4g} R "
                f"(h = {self.h:.3g} R), scheme {self.scheme}; predicted rate error at "
                f"m = {self.m_resolve}: {self.predicted_error:.3g}")  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["within_tol"] = self.within_tol
        return d


def check_comparison_args(rate_tol: float, realizations: int) -> None:
    """ValueError naming the argument: rate_tol in (0, 0.5) (the range of
    `ibcheck.autogrid.grid_for_mode`), realizations an integer >= 1."""
    if isinstance(rate_tol, bool) or not isinstance(rate_tol, int | float):
        raise ValueError(f"rate_tol must be a number in (0, 0.5), got {rate_tol!r}")
    if not (math.isfinite(rate_tol) and 0 < rate_tol < 0.5):
        raise ValueError(f"rate_tol must be in (0, 0.5), got {rate_tol!r}")
    if isinstance(realizations, bool) or int(realizations) != realizations or realizations < 1:
        raise ValueError(f"realizations must be an integer >= 1, got {realizations!r}")


def _ib_overrides(scene: Scene) -> dict[str, Any]:
    # a fixed-tension scene: the IB springs are pre-stretched to carry that tension
    return {"pretension": float(scene.params.tension)} if scene.params.tension is not None else {}


def linear_m_star(
    scene: Scene, seeds: tuple[int, ...] = (0,), method: str | None = None, dt: float | None = None
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(m*, t*) of the linear model per seed (thesis eq. 3.2 at the t* of section 3.2.1,
    modes.diagnostics): rk4 (heun with noise) at `modes.suggest_dt`; NaN without a reversal
    before t_end and where |p_2| never dipped after it (`modes.diagnostics.t_star_warning`:
    then m* is not the wrinkles' mode). A deterministic scene is run once."""
    meth = method or ("heun" if scene.noise else "rk4")
    step = dt if dt is not None else suggest_dt(scene, meth)
    ms, ts = [], []
    for sd in seeds if scene.noise else seeds[:1]:
        r = simulate(scene, meth, step, seed=sd)
        rev = r.reversal_times
        if not r.success or not len(rev) or r.t[-1] < rev[0]:
            ms.append(math.nan)
            ts.append(math.nan)
            continue
        tt, i = t_star(r.t, r.p, float(rev[0]))
        if t_star_warning(r.t, r.p, float(rev[0])):  # |p_2| never dipped: no wrinkles' mode
            ms.append(math.nan)
            ts.append(math.nan)
            continue
        ms.append(float(dominant_mode(r.p[i])))
        ts.append(float(tt))
    return tuple(ms), tuple(ts)


def default_steps(scene: Scene, n: int, N: int, box: float) -> tuple[float, float]:
    """(midpoint, ros2) default time steps of an IB run of `scene` on this grid
    (`ibcheck.solve.default_dt`; the midpoint's from the power-iteration stable step)."""
    from ibcheck.setup import make_dynamics
    from ibcheck.solve import default_dt

    s = IBSettings(n=n, N=N, box=box, **_ib_overrides(scene))
    dyn, X, Y, (_, _, tscale), _ = make_dynamics(scene, s)
    dt_stable, _ = dyn.stable_dt(X, Y)
    return (
        default_dt(scene, s, dt_stable, tscale),
        default_dt(scene, replace(s, scheme="ros2"), dt_stable, tscale),
    )


def plan_comparison_grid(
    scene: Scene,
    rate_tol: float = 0.1,
    *,
    seeds: tuple[int, ...] = (0,),
    n: int | None = None,
    N: int | None = None,
    box: float | None = None,
    scheme: str = "auto",
    method: str | None = None,
    dt: float | None = None,
) -> GridChoice:
    """The IB grid and scheme of a comparison (docs/ibcheck.md 11).

    The linear model is run first (`linear_m_star`, one run per seed); the mode to resolve is
    m_resolve = ceil(max m*), and without n, N, box the grid is
    `ibcheck.autogrid.grid_for_mode(scene, m_resolve, rate_tol)` (m = 2 with its image error if
    m_resolve = 2), with N raised to 4 scene.M (a multiple of 8) so that the IB records every
    mode of the scene and the linear model of the comparison is the scene's (the IB extracts
    M = min(scene.M, N // 4), docs/ibcheck.md 5). Without a t* (no reversal before t_end) the
    grid is `ibcheck.autogrid.plan_grid(scene, rate_tol, pilot_M=scene.M)`'s (the pilot at the
    scene's own M, the M the comparison runs). Any of n, N, box given: the user's
    grid (the others from IBSettings' defaults 64, 128, 8), with its predicted error at
    m_resolve (without a t*: `autogrid.needed_modes`' m_top).
    scheme: "midpoint", "ros2" or "auto": ROS2 when its default step is >= `ros2_step_cost(n)`
    times the midpoint's (then it is the cheaper per tau, docs/ibcheck.md 3b "Cost")."""
    from ibcheck import autogrid
    from ibcheck.schemes import SCHEMES

    check_comparison_args(rate_tol, 1)
    if scheme != "auto" and scheme not in SCHEMES:
        raise ValueError(f"scheme must be 'auto' or one of {sorted(SCHEMES)}, got {scheme!r}")
    seeds = tuple(int(s) for s in seeds)
    ms, ts = linear_m_star(scene, seeds, method, dt)
    finite = [m for m in ms if math.isfinite(m)]
    if n is not None or N is not None or box is not None:
        source = "user"
        n_, N_, box_ = int(n or 64), int(N or 128), float(box or 8.0)
        if finite:
            m_res = max(2, math.ceil(max(finite) - 1e-9))
        else:  # as plan_grid would: the highest mode carrying the excess length
            m_res = autogrid.needed_modes(scene, rate_tol, pilot_M=scene.M)[0]
    elif finite:
        source = "autogrid"
        m_res = max(2, math.ceil(max(finite) - 1e-9))
        n_, N_, box_, _ = autogrid.grid_for_mode(scene, m_res, rate_tol, needs_m2=m_res == 2)
        N_ = max(N_, 8 * math.ceil(4 * scene.M / 8))
    else:
        source = "autogrid.plan_grid"
        plan = autogrid.plan_grid(scene, rate_tol, pilot_M=scene.M)
        m_res, (n_, N_, box_) = plan.m_top, plan.as_tuple()
        N_ = max(N_, 8 * math.ceil(4 * scene.M / 8))
    h = box_ / n_
    dt_mid = dt_ros = math.nan
    if scheme == "auto":
        dt_mid, dt_ros = default_steps(scene, n_, N_, box_)
        ratio, cost = dt_ros / dt_mid, ros2_step_cost(n_)
        implicit = "trap" if scene.noise else "ros2"
        scheme = implicit if ratio >= cost else "midpoint"
        reason = (f"auto: the semi-implicit default step is {ratio:.3g} x the midpoint's "
                  f"({'>=' if scheme != 'midpoint' else '<'} {cost:.3g}, the cost of a "
                  f"semi-implicit step in midpoint steps at n = {n_}, docs/ibcheck.md 3b); "
                  "noisy scenes take trap (equipartition at large steps, 3c), "
                  "deterministic ones ros2")  # fmt: skip
    else:
        reason = "given"
    return GridChoice(
        source=source, n=n_, N=N_, box=box_, h=h, scheme=scheme, scheme_reason=reason,
        rate_tol=float(rate_tol), m_resolve=int(m_res),
        predicted_error=autogrid.predicted_rate_error(m_res, h, box_),
        predicted_error_m2=autogrid.predicted_rate_error(2, h, box_), seeds=seeds,
        m_star_linear=ms, t_star_linear=ts, dt_midpoint=dt_mid, dt_ros2=dt_ros,
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class EnsembleComparison:
    """K realizations of a noisy scene through both solvers (`runs`, one `Comparison` per seed,
    realization k on seed seeds[k] in both), aligned on the common saved times `t`; `abs_modes`
    and `abs_ib` of shape (K, len(t), M - 1) hold |p_m|. Compared are ensemble statistics: the
    mean and the spread (standard deviation, ddof = 1) of |p_m| over the realizations, and the
    difference of the means in units of its standard error (`z_score`), never the difference of
    two single noisy runs (docs/ibcheck.md 11)."""

    scene: Scene
    runs: tuple[Comparison, ...]
    seeds: tuple[int, ...]
    t: np.ndarray
    m: np.ndarray
    abs_modes: np.ndarray
    abs_ib: np.ndarray
    sigma_modes: np.ndarray
    sigma_ib: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"<ibcheck.compare.EnsembleComparison {self.scene.name!r}: {self.K} realizations "
            f"(seeds {list(self.seeds)}), {len(self.t)} times, m = 2..{self.m[-1]}>"
        )

    @property
    def K(self) -> int:
        return len(self.runs)

    def stats(self) -> dict[str, np.ndarray]:
        """mean_modes, std_modes, mean_ib, std_ib of |p_m| over the realizations, shape
        (len(t), M - 1)."""
        return {
            "mean_modes": self.abs_modes.mean(axis=0),
            "std_modes": self.abs_modes.std(axis=0, ddof=1),
            "mean_ib": self.abs_ib.mean(axis=0),
            "std_ib": self.abs_ib.std(axis=0, ddof=1),
        }

    def z_score(self) -> np.ndarray:
        """(mean_ib - mean_modes) / sqrt(std_ib^2 / K + std_modes^2 / K) per time and mode: the
        difference of the ensemble means of |p_m| in units of its standard error (Welch's t;
        with K realizations each it has ~K - 1 to 2 (K - 1) degrees of freedom, so |z| of 2-4
        is chance at K = 2-4). NaN where both spreads vanish (the deterministic t = 0)."""
        s = self.stats()
        se = np.sqrt((s["std_ib"] ** 2 + s["std_modes"] ** 2) / self.K)
        d = s["mean_ib"] - s["mean_modes"]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(se > 0, d / np.where(se > 0, se, 1.0), np.nan)

    def startup_time(self, tol: float = 0.1) -> float:
        """`startup_time` of the ensemble-mean tensions (Comparison.startup_time)."""
        return startup_time(self.t, self.sigma_ib.mean(axis=0), self.sigma_modes.mean(axis=0), tol)

    def summary(self) -> pd.DataFrame:
        """Per solver: mean and spread over the realizations of t*, m* at t*, min sigma and min
        sigma after the IB's start-up transient (each realization's `Comparison.summary`),
        with K; the z of the t* and m* means in a row of their own is in `summary_dict`."""
        rows = []
        per = [c.summary() for c in self.runs]
        for j, name in enumerate(("modes", "ibcheck")):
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
        """Per mode m = 2..M over the compared times t > 0: the largest and the median |z|; the
        size of the difference of the means, max_mean_gap = max_t |mean_IB - mean_modes| /
        max_t mean_modes (z says whether a gap is beyond chance, not how large it is: a mode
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
        gap = np.max(np.abs(s["mean_ib"] - s["mean_modes"]), axis=0)
        scale = np.max(s["mean_modes"], axis=0)
        out["max_mean_gap"] = [float(v) for v in gap / np.where(scale > 0, scale, 1.0)]
        for k, a in s.items():
            out[f"max_{k}"] = [float(v) for v in np.max(a, axis=0)]
        return out

    def summary_dict(self) -> dict[str, Any]:
        sm = self.summary()
        out: dict[str, Any] = {
            "comparison": "ensemble",
            "description": (f"ensemble statistics over K = {self.K} realizations per solver "
                            f"(seeds {list(self.seeds)}): mean and spread (std) of |p_m|; "
                            "z = difference of the means / its standard error; max_mean_gap = "
                            "max_t |difference of the means| / max_t mean_modes"),
            "realizations": self.K, "seeds": list(self.seeds),
            "modes": self.mode_statistics(), "summary": sm.to_dict(orient="records"),
        }  # fmt: skip
        for col in ("t_star", "m_star"):
            a, b = sm[f"{col}_mean"], sm[f"{col}_std"]
            se = math.sqrt((float(b.iloc[0]) ** 2 + float(b.iloc[1]) ** 2) / self.K)
            d = float(a.iloc[1] - a.iloc[0])
            out[f"{col}_z"] = d / se if se > 0 else math.nan
        return out

    def to_frame(self) -> pd.DataFrame:
        nt, nm = len(self.t), len(self.m)
        s = self.stats()
        cols = {"t": np.repeat(self.t, nm), "m": np.tile(self.m, nt)}
        cols.update({k: v.ravel() for k, v in s.items()})
        cols["z"] = self.z_score().ravel()
        return pd.DataFrame(cols)


def _deterministic_summary(c: Comparison) -> dict[str, Any]:
    rd = c.relative_difference()
    return {
        "comparison": "deterministic",
        "description": ("deterministic scene: one run per solver, compared run vs run; "
                        "rel_diff = |p_IB - p_modes| / max_t |p_modes| per mode and time"),
        "realizations": 1,
        "modes": {"m": [int(m) for m in c.m],
                  "max_rel_diff": [float(v) for v in rd.max(axis=0)]},
        "summary": c.summary().to_dict(orient="records"),
    }  # fmt: skip


def run_comparison(
    scene: Scene,
    *,
    grid: GridChoice | None = None,
    rate_tol: float = 0.1,
    realizations: int = 4,
    seed: int = 0,
    n: int | None = None,
    N: int | None = None,
    box: float | None = None,
    scheme: str = "auto",
    save_every: int = 20,
    method: str | None = None,
    dt: float | None = None,
    progress: bool = False,
    refine_dt: bool = True,
    on_run: Any = None,
    on_refine: Any = None,
) -> Comparison | EnsembleComparison:
    """What `modes compare` runs (docs/ibcheck.md 11). The grid: `grid`, else
    `plan_comparison_grid(scene, rate_tol, seeds=..., n=..., N=..., box=..., scheme=...)`. A
    deterministic scene: one `Comparison` (run vs run; `realizations` is not used); with
    refine_dt, an IB run that ends INACCURATE (its local time-step error estimate above
    time_tol, docs/ibcheck.md 3b) is run once more at the step that status names,
    0.5 dt time_tol / max error (info["ib_dt_first"], info["ib_first_message"] keep the first
    run's). A noisy scene: an `EnsembleComparison` of `realizations` >= 2 pairs on seeds seed,
    seed + 1, ... (noisy runs are not judged by that estimate). Both carry info["grid"]
    (GridChoice.to_dict) and info["summary"] (what was compared, the statistics). on_run(k,
    seed): called before realization k; on_refine(dt, new_dt): before the rerun."""
    check_comparison_args(rate_tol, realizations)
    if scene.noise and realizations < 2:
        raise ValueError(
            f"realizations must be >= 2 for a noisy scene (an ensemble spread needs two), got "
            f"{realizations}"
        )
    seeds = tuple(seed + k for k in range(realizations)) if scene.noise else (seed,)
    if grid is None:
        grid = plan_comparison_grid(scene, rate_tol, seeds=seeds, n=n, N=N, box=box,
                                    scheme=scheme, method=method, dt=dt)  # fmt: skip
    kw = dict(n=grid.n, N=grid.N, box=grid.box, scheme=grid.scheme, save_every=save_every)
    runs = []
    for k, sd in enumerate(seeds):
        if on_run is not None:
            on_run(k, sd)
        runs.append(compare(scene, method=method, dt=dt, seed=sd, progress=progress, **kw))
    if not scene.noise:
        c = runs[0]
        ii = c.ib_result.info
        if (refine_dt and c.info["ib_status"] == Status.INACCURATE
                and math.isfinite(ii.get("local_error_max", 0))):  # fmt: skip
            new = 0.5 * ii["dt"] * ii["time_tol"] / ii["local_error_max"]
            if on_refine is not None:
                on_refine(ii["dt"], new)
            c2 = compare(scene, IBSettings(dt=new), method=method, dt=dt, seed=seed,
                         progress=progress, **kw)  # fmt: skip
            c2.info.update(ib_dt_first=ii["dt"], ib_first_message=c.info["ib_message"])
            c = c2
        c.info.update(grid=grid.to_dict(), seeds=list(seeds))
        c.info["summary"] = _deterministic_summary(c)
        return c
    nt = min(len(c.t) for c in runs)
    t = runs[0].t[:nt]
    for c in runs[1:]:
        if not np.allclose(c.t[:nt], t, rtol=1e-12, atol=0.0):
            raise RuntimeError("the realizations' IB save times differ; cannot align them")
    info = {
        "grid": grid.to_dict(), "seeds": list(seeds), "modes_method": runs[0].info["modes_method"],
        "modes_dt": runs[0].info["modes_dt"],
        "ib_status": max(c.info["ib_status"] for c in runs),
        "modes_status": max(c.info["modes_status"] for c in runs),
        "ib_statuses": [c.info["ib_status"] for c in runs],
        "ib_messages": [c.info["ib_message"] for c in runs],
        "modes_statuses": [c.info["modes_status"] for c in runs],
        "compared_times": int(nt),
    }  # fmt: skip
    e = EnsembleComparison(
        scene=runs[0].scene, runs=tuple(runs), seeds=seeds, t=t, m=runs[0].m,
        abs_modes=np.stack([np.abs(c.p_modes[:nt]) for c in runs]),
        abs_ib=np.stack([np.abs(c.p_ib[:nt]) for c in runs]),
        sigma_modes=np.stack([c.sigma_modes[:nt] for c in runs]),
        sigma_ib=np.stack([c.sigma_ib[:nt] for c in runs]), info=info,
    )  # fmt: skip
    info["summary"] = e.summary_dict()
    return e


def make_figures(c: Comparison | EnsembleComparison, modes_to_show: tuple[int, ...] = (2, 3, 4)
                 ) -> dict:  # fmt: skip
    """The comparison's figures, by file name (matplotlib Figures, not yet saved): |p_m|(t)
    overlaid, the two spectra side by side, shapes at five times, the tensions (with the IB's
    start-up transient shaded), the per-mode relative difference. Legends sit outside the
    data; time axes carry at most 6 ticks. An EnsembleComparison: `_ensemble_figures` (mean
    +- spread side by side, compare_zscore.png in place of compare_reldiff.png)."""
    if isinstance(c, EnsembleComparison):
        return _ensemble_figures(c, modes_to_show)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from modes.geometry import shape_from_modes

    def time_axis(ax) -> None:  # noqa: ANN001
        ax.xaxis.set_major_locator(MaxNLocator(nbins=5, min_n_ticks=3))
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useMathText=True)
        ax.set_xlabel(r"$t/\tau$")

    figs = {}
    outside = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    # |p_m|(t)
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    i_dom = int(np.argmax(np.max(np.abs(c.p_modes[:, 2:]), axis=0))) + 4
    show = list(dict.fromkeys([m for m in (*modes_to_show, i_dom) if m <= c.m[-1]]))
    for k, m in enumerate(show):
        ax.semilogy(c.t, np.abs(c.p_modes[:, m - 2]) + 1e-300, color=f"C{k}", label=f"m={m} modes")
        ax.semilogy(c.t, np.abs(c.p_ib[:, m - 2]) + 1e-300, "--", color=f"C{k}", label=f"m={m} IB")
    time_axis(ax)
    ax.set_ylabel(r"$|p_m|$")
    ax.set_ylim(1e-7, 1.0)
    ax.legend(fontsize=7, **outside)
    ax.set_title("linear (solid) vs immersed boundary (dashed)", fontsize=9)
    figs["compare_modes.png"] = fig
    # spectra
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    zs = [np.log10(np.abs(p).T + 1e-12) for p in (c.p_modes, c.p_ib)]
    lo, hi = max(min(z.min() for z in zs), -8), max(z.max() for z in zs)
    for ax, z, title in zip(axes, zs, ("modes (linear)", "ibcheck (nonlinear)"), strict=True):
        im = ax.pcolormesh(c.t, c.m, z, shading="nearest", vmin=lo, vmax=hi)
        ax.set_title(title, fontsize=9)
        time_axis(ax)
    axes[0].set_ylabel("m")
    fig.colorbar(im, ax=axes, label=r"$\log_{10}|p_m|$")
    figs["compare_spectra.png"] = fig
    # shapes at labelled times; the legend to the right of the last shape
    fig, ax = plt.subplots(figsize=(9, 2.8))
    idx = np.linspace(0, len(c.t) - 1, 5).astype(int)
    ib = c.ib_result
    for k, j in enumerate(idx):
        x, y = shape_from_modes(c.p_modes[j], 512)
        ax.plot(x + 2.6 * k, y, "C0", lw=1, label="modes" if k == 0 else None)
        R = float(ib.R[j])
        ax.plot((ib.X[j] - ib.cx[j]) / R + 2.6 * k, (ib.Y[j] - ib.cy[j]) / R, "C3--", lw=1,
                label="IB" if k == 0 else None)  # fmt: skip
        ax.text(2.6 * k, -1.5, f"$t = {c.t[j]:.3g}\\,\\tau$", ha="center", va="top", fontsize=7)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    figs["compare_shapes.png"] = fig
    # tension, with the IB's start-up transient shaded
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    ax.plot(c.t, c.sigma_modes, label="modes")
    ax.plot(c.t, c.sigma_ib, "--", label="IB (mean spring tension, A.12)")
    t_su = c.startup_time()
    ax.axvspan(c.t[0], t_su, color="0.85", zorder=0, label="IB start-up transient")
    time_axis(ax)
    ax.set_ylabel(r"$\hat\sigma$")
    ax.legend(fontsize=7, **outside)
    figs["compare_tension.png"] = fig
    # relative difference per mode
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    rd = c.relative_difference()
    for k, m in enumerate(show):
        ax.semilogy(c.t, rd[:, m - 2] + 1e-16, color=f"C{k}", label=f"m={m}")
    top = float(np.max(rd[:, [m - 2 for m in show]]))
    if top > 0:
        ax.set_ylim(max(1e-16, 1e-5 * top), 2 * top)  # the t = 0 zeros would squash the rest
    time_axis(ax)
    ax.set_ylabel(r"$|p^{IB}_m - p^{modes}_m|\ /\ \max_t |p^{modes}_m|$")
    ax.legend(fontsize=7, **outside)
    figs["compare_reldiff.png"] = fig
    return figs


def _ensemble_figures(e: EnsembleComparison, modes_to_show: tuple[int, ...]) -> dict:
    """The figures of an ensemble comparison: |p_m| ensemble mean +- spread of the linear model
    next to the IB's (two panels, shared axes; a band's lower edge stops at mean / 10, where
    mean - std would be <= 0 on the log axis), the spectra of the means, the shapes of the
    first realization, the tensions (mean +- spread), and the z score of the means per mode."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    def time_axis(ax) -> None:  # noqa: ANN001
        ax.xaxis.set_major_locator(MaxNLocator(nbins=5, min_n_ticks=3))
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useMathText=True)
        ax.set_xlabel(r"$t/\tau$")

    figs = {}
    outside = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    s = e.stats()
    K = e.K
    i_dom = int(np.argmax(np.max(s["mean_modes"][:, 2:], axis=0))) + 4 if len(e.m) > 2 else 2
    show = list(dict.fromkeys([m for m in (*modes_to_show, i_dom) if m <= e.m[-1]]))
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.0), sharey=True)
    for ax, key, title in zip(axes, ("modes", "ib"), ("linear model (modes)", "immersed boundary"),
                              strict=True):  # fmt: skip
        mu, sd = s[f"mean_{key}"], s[f"std_{key}"]
        for k, m in enumerate(show):
            # the log axis cannot show mean - std <= 0: the lower edge stops at mean / 10
            lo = np.maximum(mu[:, m - 2] - sd[:, m - 2], 0.1 * mu[:, m - 2])
            ax.fill_between(e.t, lo, mu[:, m - 2] + sd[:, m - 2], color=f"C{k}", alpha=0.25, lw=0)
            ax.semilogy(e.t, mu[:, m - 2] + 1e-300, color=f"C{k}",
                        label=f"m={m}" if key == "ib" else None)  # fmt: skip
        ax.set_title(f"{title}: mean $\\pm$ std over {K} realizations", fontsize=9)
        time_axis(ax)
    axes[0].set_ylabel(r"$|p_m|$")
    axes[0].set_ylim(1e-7, 1.0)
    axes[1].legend(fontsize=7, **outside)
    figs["compare_modes.png"] = fig
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    zs = [np.log10(s[k].T + 1e-12) for k in ("mean_modes", "mean_ib")]
    lo, hi = max(min(z.min() for z in zs), -8), max(z.max() for z in zs)
    for ax, z, title in zip(axes, zs, ("modes (linear)", "ibcheck (nonlinear)"), strict=True):
        im = ax.pcolormesh(e.t, e.m, z, shading="nearest", vmin=lo, vmax=hi)
        ax.set_title(f"{title}, mean of {K}", fontsize=9)
        time_axis(ax)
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
    for k, (sig, lab) in enumerate(((e.sigma_modes, "modes"), (e.sigma_ib, "IB (A.12)"))):
        mu, sd = sig.mean(axis=0), sig.std(axis=0, ddof=1)
        ax.fill_between(e.t, mu - sd, mu + sd, color=f"C{k}", alpha=0.25, lw=0)
        ax.plot(e.t, mu, "-" if k == 0 else "--", color=f"C{k}", label=f"{lab} mean $\\pm$ std")
    ax.axvspan(e.t[0], e.startup_time(), color="0.85", zorder=0, label="IB start-up transient")
    time_axis(ax)
    ax.set_ylabel(r"$\hat\sigma$")
    ax.legend(fontsize=7, **outside)
    figs["compare_tension.png"] = fig
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    z = e.z_score()
    for k, m in enumerate(show):
        ax.plot(e.t, z[:, m - 2], color=f"C{k}", label=f"m={m}")
    for y in (-2.0, 2.0):
        ax.axhline(y, color="0.5", lw=0.8, ls=":")
    ax.set_yscale("symlog", linthresh=2.0)  # linear inside +-2 (chance), logarithmic beyond
    time_axis(ax)
    ax.set_ylabel(r"$(\langle|p^{IB}_m|\rangle - \langle|p^{modes}_m|\rangle)\ /\ \mathrm{SE}$")
    ax.set_title(f"difference of the ensemble means in standard errors (K = {K})", fontsize=9)
    ax.legend(fontsize=7, **outside)
    figs["compare_zscore.png"] = fig
    return figs


def write_figures(c: Comparison | EnsembleComparison, out: str | Path,
                  modes_to_show: tuple[int, ...] = (2, 3, 4)) -> list[Path]:  # fmt: skip
    """compare_modes.png, compare_spectra.png, compare_shapes.png, compare_tension.png,
    compare_reldiff.png (an ensemble: compare_zscore.png) (`make_figures`); summary.csv,
    modes.csv, info.json (with the warnings of `Comparison.warnings`) and summary.json (what
    was compared, the grid choice and the statistics: info["summary"] and info["grid"]); an
    ensemble also ensemble.npz (t, m, seeds, |p_m| and sigma of every realization)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [_save(fig, out / name, tight=name != "compare_spectra.png")
             for name, fig in make_figures(c, modes_to_show).items()]  # fmt: skip
    c.summary().to_csv(out / "summary.csv", index=False)
    c.to_frame().to_csv(out / "modes.csv", index=False)
    summ = c.info.get("summary")
    if summ is None:
        summ = c.summary_dict() if isinstance(c, EnsembleComparison) else _deterministic_summary(c)
    summ = dict(summ, grid=c.info.get("grid"), warnings=c.warnings())
    info = {k: v for k, v in c.info.items() if k != "summary"}
    info["warnings"] = summ["warnings"]
    (out / "info.json").write_text(json.dumps(info, indent=2, default=str))
    (out / "summary.json").write_text(json.dumps(_jsonable(summ), indent=2))
    if isinstance(c, EnsembleComparison):  # the realizations themselves, for re-analysis
        np.savez_compressed(out / "ensemble.npz", t=c.t, m=c.m, seeds=np.array(c.seeds),
                            abs_modes=c.abs_modes, abs_ib=c.abs_ib, sigma_modes=c.sigma_modes,
                            sigma_ib=c.sigma_ib)  # fmt: skip
    return paths


def _jsonable(x: Any) -> Any:
    """JSON with NaN/inf as null (strict JSON has no NaN)."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, int | float | str | bool) or x is None:
        return x
    return str(x)


def _save(fig, path: Path, tight: bool = True) -> Path:  # noqa: ANN001
    import matplotlib.pyplot as plt

    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
