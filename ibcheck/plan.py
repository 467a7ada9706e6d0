"""The plan of an immersed-boundary run: which grid resolves a scene, which time stepper, and
what it will cost (docs/ibcheck.md 11; `ibcheck.solver.IBSolver.plan`).

`plan_comparison_grid` runs the linear model first: its m* at t* is the mode the IB grid must
resolve (`ibcheck.autogrid.grid_for_mode` for a rate tolerance); "auto" picks the semi-implicit
scheme when its default step pays for its cost per step. `predicted_step_seconds` is the cost
model of one step, from the committed timings named where it is defined.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from ibcheck.setup import IBSettings
from modes.diagnostics import dominant_mode, t_star, t_star_warning
from modes.scene import Scene
from modes.solve import simulate, suggest_dt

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
        for name, v in (("n", n), ("N", N), ("box", box)):  # 0 is a value, not "pick one"
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0 (leave it out to pick the grid), got {v!r}")
        d = IBSettings()
        n_ = int(n) if n is not None else d.n
        N_ = int(N) if N is not None else d.N
        box_ = float(box) if box is not None else d.box
        IBSettings(n=n_, N=N_, box=box_)  # ValueError naming n, N or box before any run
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


#: Wall seconds of one IB step, c0 + c1 n^2 log2(n), per (scheme, noise): the fits of
#: `python benchmarks/plan_costs.py` (benchmarks/results/plan_costs.json "fit": timed short
#: runs at n = 32..512 on this shared 2-core box at load average 2.4-4.2; misfit <= 38 %).
#: ros2 with noise is not a default (docs/choosing.md 3): its cost is taken as trap's.
STEP_COST: dict[tuple[str, bool], tuple[float, float]] = {
    ("midpoint", False): (1.09e-3, 1.25e-8),
    ("midpoint", True): (1.46e-3, 1.65e-8),
    ("ros2", False): (3.26e-3, 2.31e-8),
    ("trap", False): (2.13e-3, 2.56e-8),
    ("trap", True): (2.64e-3, 2.04e-8),
}


def predicted_step_seconds(n: int, scheme: str, noise: bool) -> float:
    """Predicted wall time of one IB step on a grid of n x n (`STEP_COST`)."""
    key = (scheme, bool(noise))
    if key not in STEP_COST:
        key = ("trap", True) if noise else ("ros2", False)
    c0, c1 = STEP_COST[key]
    return c0 + c1 * n * n * math.log2(max(n, 2))


def predicted_memory_bytes(n: int, N: int, n_save: int, M: int) -> float:
    """Peak memory of a run: ~40 real n x n work arrays (the Stokes solve, the noise draw, the
    semi-implicit schemes' symbols) and the saved snapshots (two node coordinates, the modes
    and eleven scalar series per save)."""
    return 40.0 * 8 * n * n + float(n_save) * (16.0 * N + 16.0 * (M - 1) + 88.0)
