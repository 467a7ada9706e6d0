"""Time-stepping schemes of ibcheck, in a registry (docs/ibcheck.md 3, 3b).

Each scheme advances the node positions of an `ibcheck.dynamics.Dynamics` by one step and
returns a local error estimate (the difference to its embedded first-order solution, in R0):

- "midpoint": the explicit midpoint rule (RK2) in the overdamped stochastic form of Delong et
  al. 2014 (docs/ibcheck.md 3-4); order 2 deterministic; its step is limited by the membrane
  stiffness (dt <= 2 / lam_max of M H, `Dynamics.stable_dt`).
- "ros2": the two-stage Rosenbrock-W method ROS2 of Verwer et al. (1999), linearly implicit in
  the approximate stiffness A = C H_+ of ibcheck/implicit.py (docs/ibcheck.md 3b):
      W = I + gamma dt A,  W k1 = f(X, t),  W k2 = f(X + dt k1, t + dt) - 2 k1,
      X_new = X + dt (3/2 k1 + 1/2 k2),
  second order for any A, and with gamma = 1 + 1/sqrt(2) stable far beyond the explicit limit
  when A captures the stiff part within a factor 4 gamma. Stochastic form: the thermal
  velocity of the whole step's Brownian increment (and the permeation noise of that increment)
  enters both stages; with W = I this is the stochastic Heun (Stratonovich) scheme, and
  Ito = Stratonovich = kinetic here since div_X M ~ 0 (docs/ibcheck.md 4, 3b).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ibcheck.area import area_rate, polygon_area, project_area
from ibcheck.dynamics import KAPPA, Dynamics
from ibcheck.implicit import (
    StageSolver,
    _inv2,
    curvature_change,
    measure_mobility_symbol,
    node_curvature,
)


@dataclass(frozen=True)
class SchemeInfo:
    """name; order (deterministic, measured in tests/test_ib_schemes.py); implicit: whether the
    step is free of the membrane-stiffness limit; stochastic: how the noise enters;
    thermal_dt_limit: the largest dt / (explicit stable step) at which its stochastic form keeps
    equipartition (a thermal run beyond it ends INACCURATE, ibcheck/solve.py);
    error_order: the power of dt the local error estimate `last_error` scales with (the
    embedded solution's order + 1), the exponent of the adaptive step control
    (ibcheck/stepcontrol.py)."""

    name: str
    order: int
    implicit: bool
    stochastic: str
    description: str
    thermal_dt_limit: float = math.inf
    error_order: int = 2


def midpoint_step(
    dyn: Dynamics,
    X: np.ndarray,
    Y: np.ndarray,
    t: float,
    dt: float,
    chi_fn: Callable[[float], float],
    rng: np.random.Generator,
    err: list[float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Explicit midpoint step (module docstring; docs/ibcheck.md 3):
    X_mid = X + (dt/2) U(X, t; w1) [+ permeation noise of B1],
    X_new = X + dt U(X_mid, t + dt/2; w2) [+ permeation noise of B1 + B2 at X_mid].
    err: a list to which the local error estimate is appended, max over the nodes of
    dt |U2 - U1|, the difference to the embedded Euler solution X + dt U1 (deterministic
    adaptive runs, docs/ibcheck.md 3d)."""
    return _midpoint(dyn, X, Y, t, dt, chi_fn, rng, err)[:2]


def _midpoint(dyn, X, Y, t, dt, chi_fn, rng, err=None):  # noqa: ANN001, ANN202
    """`midpoint_step` and the step's quadrature of the area rate, dt Phi(X_mid; U2)
    (ibcheck/area.py; nan without noise)."""
    dyn.begin_step(X, Y)
    w1, w2 = dyn.grid_noise(rng, dt)
    z1, z2 = dyn.perm_increments(rng, dt, X.size)
    U1x, U1y = dyn.drift(X, Y, t, chi_fn(t), w1)
    Xm, Ym = X + 0.5 * dt * U1x, Y + 0.5 * dt * U1y
    if z1 is not None:
        DX, DY = dyn.perm_displacement(X, Y, z1)
        Xm, Ym = Xm + DX, Ym + DY
    U2x, U2y = dyn.drift(Xm, Ym, t + 0.5 * dt, chi_fn(t + 0.5 * dt), w2)
    Xn, Yn = X + dt * U2x, Y + dt * U2y
    if err is not None:
        err.append(dt * float(np.max(np.hypot(U2x - U1x, U2y - U1y))))
    if z1 is not None:
        DX, DY = dyn.perm_displacement(Xm, Ym, z1 + z2)
        Xn, Yn = Xn + DX, Yn + DY
    flux = dt * area_rate(Xm, Ym, U2x, U2y) if dyn.kT > 0.0 else math.nan
    return Xn, Yn, flux


def _area_step(scheme, dyn, X, Y, Xn, Yn, flux):  # noqa: ANN001, ANN202
    """Record the step's area change and its quadrature `flux` of the area rate on the scheme
    (last_area_change, last_area_flux) and, when the run projects (Dynamics.area_fix), dilate
    the new polygon so that its area change is `flux` (docs/ibcheck.md 4b)."""
    if not math.isfinite(flux):
        scheme.last_area_change = scheme.last_area_flux = math.nan
        return Xn, Yn
    a0 = polygon_area(X, Y)
    scheme.last_area_flux = flux
    scheme.last_area_change = polygon_area(Xn, Yn) - a0
    if dyn.area_fix == "flux":
        Xn, Yn = project_area(Xn, Yn, a0 + flux)
    elif dyn.area_fix == "area":
        Xn, Yn = project_area(Xn, Yn, dyn.area_ref)
    return Xn, Yn


class Midpoint:
    """The explicit midpoint rule (module docstring)."""

    info = SchemeInfo(
        name="midpoint",
        order=2,
        implicit=False,
        stochastic="Delong et al. 2014 midpoint (increments B1, B1 + B2)",
        description="explicit midpoint (RK2); dt limited by the membrane stiffness",
    )

    def __init__(self, dyn: Dynamics, X: np.ndarray, Y: np.ndarray, **options: Any) -> None:
        if options:
            raise ValueError(f"scheme_options: midpoint takes none, got {sorted(options)}")
        self.dyn = dyn
        self.last_error = math.nan
        # the embedded estimate is computed only when the step control asks for it
        # (ibcheck/solve.py run_adaptive); fixed-step runs report none, as before
        self.estimate_error = False

    def setup_info(self) -> dict[str, Any]:
        return {}

    def step(self, X, Y, t, dt, chi_fn, rng):  # noqa: ANN001, ANN201
        err: list[float] | None = [] if self.estimate_error else None
        Xn, Yn, flux = _midpoint(self.dyn, X, Y, t, dt, chi_fn, rng, err)
        self.last_error = err[0] if err else math.nan
        return _area_step(self, self.dyn, X, Y, Xn, Yn, flux)


class ROS2:
    """The Rosenbrock-W method ROS2 with the implicit stiffness of ibcheck/implicit.py
    (module docstring). Options: gamma (1 + 1/sqrt(2), the L-stable choice), rtol and max_iter
    of the stage solves, n_probe (wavenumbers at which the mobility symbol is measured),
    solve ("pcg" or "diag": the Fourier-diagonal approximation alone, for comparison),
    accuracy_bound (a deterministic run's dt must be <= accuracy_bound / the fastest linear
    rate of its recorded modes, ibcheck.solve.check_semi_implicit_dt; inf: no bound),
    refresh_tol (the mobility symbol is measured anew at the start of a step when
    h max_i |kappa_i - kappa_ref,i| exceeds it, kappa the nodes' curvature and kappa_ref that
    of the shape the symbol was measured on; "auto": REFRESH_TOL for deterministic runs, off
    with noise; None, the default: measured once, as before issue 20)."""

    SETTLE = 3
    # h max |kappa - kappa_ref| that triggers a new mobility symbol (docs/ibcheck.md 3b)
    REFRESH_TOL = 0.02

    info = SchemeInfo(
        name="ros2",
        order=2,
        implicit=True,
        stochastic="whole-step increment in both stages (stochastic Heun when W = I)",
        description="Rosenbrock-W ROS2, linearly implicit in the spring + bending stiffness",
        # the scalar model of this stochastic form (rate lam, both stages fed the step's
        # increment) samples the stationary variance x 0.964 at lam dt = 0.2, 0.871 at 0.5,
        # 0.540 at 2, 0.092 at 20 (benchmarks/scalar_stationary_variance.py); the stiffest
        # mode has lam dt = 2 dt / dt_stable, so 0.1 keeps it within 5 % (docs/ibcheck.md 3b)
        thermal_dt_limit=0.1,
    )

    def __init__(
        self,
        dyn: Dynamics,
        X: np.ndarray,
        Y: np.ndarray,
        gamma: float = 1.0 + 1.0 / math.sqrt(2.0),
        rtol: float = 1e-7,
        max_iter: int = 300,
        n_probe: int = 48,
        solve: str = "pcg",
        accuracy_bound: float = 1.0,
        refresh_tol: float | str | None = None,
    ) -> None:
        if not (math.isfinite(gamma) and gamma > 0.25):
            raise ValueError(f"scheme_options gamma must be > 1/4 (ROS2 stability), got {gamma}")
        if not (isinstance(accuracy_bound, int | float) and accuracy_bound > 0):
            raise ValueError(f"scheme_options accuracy_bound must be > 0, got {accuracy_bound!r}")
        self.accuracy_bound = float(accuracy_bound)
        self.dyn = dyn
        self.gamma = float(gamma)
        if dyn.with_fluid:
            mob = measure_mobility_symbol(X, Y, dyn.mobility, n_probe=n_probe)
        else:
            raise ValueError("scheme='ros2' needs the fluid (fluid=True)")
        # refresh of the mobility symbol when the shape has moved away from the one it was
        # measured on (docs/ibcheck.md 3b): h max |kappa - kappa_ref| > refresh_tol; "auto":
        # REFRESH_TOL for deterministic runs, off with noise (thermal node-scale roughness is
        # stationary and would trigger it every step); None (default, as before issue 20, so
        # committed results stay reproducible): never
        if refresh_tol == "auto":
            refresh_tol = self.REFRESH_TOL if dyn.kT == 0.0 else None
        if refresh_tol is not None and not (
            isinstance(refresh_tol, int | float) and refresh_tol > 0
        ):
            raise ValueError(f"scheme_options refresh_tol must be > 0 or None, got {refresh_tol!r}")
        self.refresh_tol = refresh_tol
        self.n_probe = n_probe
        self.kappa_ref = node_curvature(X, Y)
        self.refresh_ref = (np.array(X, dtype=float), np.array(Y, dtype=float))
        self.refreshes = 0
        self.solver = StageSolver(mob, dyn.dL, dyn.k_s, KAPPA, rtol=rtol, max_iter=max_iter,
                                  mode=solve)  # fmt: skip
        self.last_error = math.nan
        self.settle = self.SETTLE

    def setup_info(self) -> dict[str, Any]:
        return {"gamma": self.gamma, "stage_rtol": self.solver.rtol,
                "refresh_tol": self.refresh_tol}  # fmt: skip

    def stats(self) -> dict[str, Any]:
        s = self.solver
        return {
            "stage_solves": s.n_solves,
            "mean_stage_iterations": s.total_iters / max(s.n_solves, 1),
            "stage_solve_failures": s.failures,
            "symbol_refreshes": self.refreshes,
        }

    def maybe_refresh(self, X: np.ndarray, Y: np.ndarray) -> bool:
        """Measure the mobility symbol anew on (X, Y) when the refresh criterion holds
        (`ibcheck.implicit.curvature_change` > refresh_tol). True if it did."""
        if self.refresh_tol is None:
            return False
        if curvature_change(X, Y, self.kappa_ref, self.dyn.h) <= self.refresh_tol:
            return False
        self._measure(X, Y)
        self.refreshes += 1
        return True

    def _measure(self, X: np.ndarray, Y: np.ndarray) -> None:
        mob = measure_mobility_symbol(X, Y, self.dyn.mobility, n_probe=self.n_probe)
        self.solver.mob = mob
        self.solver.inv_c = _inv2(mob.c)
        self.kappa_ref = node_curvature(X, Y)
        self.refresh_ref = (np.array(X, dtype=float), np.array(Y, dtype=float))

    def get_state(self) -> dict[str, Any]:
        """What a checkpoint keeps: the nodes the current symbol was measured on."""
        X, Y = self.refresh_ref
        return {"refreshes": self.refreshes, "ref_X": X.tolist(), "ref_Y": Y.tolist()}

    def set_state(self, d: dict[str, Any]) -> None:
        if d.get("refreshes", 0) > 0:
            self._measure(np.array(d["ref_X"]), np.array(d["ref_Y"]))
        self.refreshes = int(d.get("refreshes", 0))

    def set_breaks(self, times: list[float]) -> None:
        """Times where the applied flow jumps (Reversal t0, square-wave switches): a step that
        straddles one is taken as two sub-steps meeting there, so the jump costs no order."""
        self.breaks = np.asarray(sorted(times), dtype=float)

    def step(self, X, Y, t, dt, chi_fn, rng):  # noqa: ANN001, ANN201
        dyn = self.dyn
        dyn.begin_step(X, Y)
        self.maybe_refresh(X, Y)
        w = dyn.whole_step_noise(rng, dt)
        z1, z2 = dyn.perm_increments(rng, dt, X.size)
        z = None if z1 is None else z1 + z2
        cuts = [t]
        b = getattr(self, "breaks", None)
        if b is not None and b.size:
            eps = 1e-9 * dt
            cuts += [float(x) for x in b[(b > t + eps) & (b < t + dt - eps)]]
        cuts.append(t + dt)
        err = 0.0
        X0, Y0 = X, Y
        self._flux = 0.0 if dyn.kT > 0.0 else math.nan
        for ta, tb in zip(cuts[:-1], cuts[1:], strict=True):
            # noise: the whole step's increments as constant velocities w, z / dt over
            # each sub-step (their sum is the step's increment)
            X, Y, e = self._substep(X, Y, ta, tb - ta, chi_fn, w, z, dt)
            err = max(err, e)
        X, Y = _area_step(self, dyn, X0, Y0, X, Y, self._flux)
        if len(cuts) > 2:
            self.settle = self.SETTLE
        # the first steps of a run and after a flow jump carry the springs' stiff start-up
        # transient (their stretch jumping to the new tension), which the L-stable step damps
        # within a few steps: not counted in the accuracy estimate (docs/ibcheck.md 3b)
        if self.settle > 0:
            self.settle -= 1
            err = math.nan
        self.last_error = err
        return X, Y

    def _force(self, X, Y, t, chi_fn, w, z, dt):  # noqa: ANN001, ANN202
        """The stage velocity: drift with the step's thermal velocity w, plus the permeation
        displacement z of the whole step spread over it (dt)."""
        dyn = self.dyn
        fx, fy = dyn.drift(X, Y, t, chi_fn(t), w)
        if z is not None:
            DX, DY = dyn.perm_displacement(X, Y, z)
            fx, fy = fx + DX / dt, fy + DY / dt
        return fx, fy

    def _add_flux(self, X, Y, f1x, f1y, X2, Y2, f2x, f2y, h):  # noqa: ANN001, ANN202
        """Accumulate the sub-step's trapezoidal quadrature of the area rate over its two stage
        points (ibcheck/area.py; only with noise)."""
        if math.isfinite(self._flux):
            self._flux += 0.5 * h * (area_rate(X, Y, f1x, f1y) + area_rate(X2, Y2, f2x, f2y))

    def _substep(self, X, Y, t, h, chi_fn, w, z, dt):  # noqa: ANN001, ANN202
        self.solver.prepare(X, Y, self.gamma * h)
        f1x, f1y = self._force(X, Y, t, chi_fn, w, z, dt)
        k1x, k1y = self.solver.solve(f1x, f1y)
        X2, Y2 = X + h * k1x, Y + h * k1y
        # stage 2 at the end of the (sub-)step; just before a break: its left limit
        t2 = t + h * (1.0 - 1e-12)
        f2x, f2y = self._force(X2, Y2, t2, chi_fn, w, z, dt)
        k2x, k2y = self.solver.solve(f2x - 2.0 * k1x, f2y - 2.0 * k1y)
        self._add_flux(X, Y, f1x, f1y, X2, Y2, f2x, f2y, h)
        # embedded first-order solution X + h k1: raw local error estimate h/2 (k1 + k2),
        # filtered by W^{-1} (Hairer & Wanner IV.8, Shampine): the stiff components of the raw
        # difference are the decaying spring transients the L-stable step damps, not error
        ex, ey = self.solver.solve(0.5 * h * (k1x + k2x), 0.5 * h * (k1y + k2y), rtol=1e-3)
        e = float(np.max(np.hypot(ex, ey)))
        return X + h * (1.5 * k1x + 0.5 * k2x), Y + h * (1.5 * k1y + 0.5 * k2y), e


class Trapezoid(ROS2):
    """The linearly implicit trapezoidal rule (docs/ibcheck.md 3c): one simplified-Newton
    iteration of the implicit trapezoidal rule with the approximate stiffness A = C H_+ of
    ibcheck/implicit.py, started from a linearly implicit Euler predictor, W = I + (h/2) A:
        W D = h F(X),                      (predictor, D = X* - X)
        W K = h/2 (F(X) + F(X + D)) - D,   (correction; (h/2) A D = h F(X) - D by the predictor)
        X_new = X + D + K,
    F the drift plus the whole step's thermal velocity (both stages, as in ROS2). Second order
    for any A (the correction removes the O(h^2) predictor error up to (J + A) O(h^3)); for a
    linear system with A = -J exact it is the Crank-Nicolson step, whose stationary covariance
    solves the continuous Lyapunov equation exactly for every h: equipartition of the stiff
    (node-scale) spring modes is kept at any step (ROS2's L-stable damping suppresses their
    variance ~ 1/(lam dt) and leaves the membrane slack). Its price: stiff modes are not damped
    (amplification -> -1 + O(A - J) as lam dt -> inf), so deterministic runs keep ros2.
    K = X_new - X* is the local error estimate (zero on a linear stiff mode with A exact)."""

    info = SchemeInfo(
        name="trap",
        order=2,
        implicit=True,
        stochastic="whole-step increment in both stages; Crank-Nicolson stationary covariance "
        "(equipartition of stiff modes at any dt)",
        description="linearly implicit trapezoidal rule in the spring + bending stiffness",
    )

    def __init__(
        self,
        dyn: Dynamics,
        X: np.ndarray,
        Y: np.ndarray,
        rtol: float = 1e-7,
        max_iter: int = 300,
        n_probe: int = 48,
        solve: str = "pcg",
        accuracy_bound: float = 1.0,
        refresh_tol: float | str | None = None,
    ) -> None:
        super().__init__(dyn, X, Y, gamma=0.5, rtol=rtol, max_iter=max_iter, n_probe=n_probe,
                         solve=solve, accuracy_bound=accuracy_bound,
                         refresh_tol=refresh_tol)  # fmt: skip

    def setup_info(self) -> dict[str, Any]:
        return {"stage_rtol": self.solver.rtol, "refresh_tol": self.refresh_tol}

    def _substep(self, X, Y, t, h, chi_fn, w, z, dt):  # noqa: ANN001, ANN202
        self.solver.prepare(X, Y, 0.5 * h)
        f1x, f1y = self._force(X, Y, t, chi_fn, w, z, dt)
        dx, dy = self.solver.solve(h * f1x, h * f1y)
        # end of the (sub-)step; just before a break: its left limit
        t2 = t + h * (1.0 - 1e-12)
        f2x, f2y = self._force(X + dx, Y + dy, t2, chi_fn, w, z, dt)
        kx, ky = self.solver.solve(0.5 * h * (f1x + f2x) - dx, 0.5 * h * (f1y + f2y) - dy)
        self._add_flux(X, Y, f1x, f1y, X + dx, Y + dy, f2x, f2y, h)
        e = float(np.max(np.hypot(kx, ky)))
        return X + dx + kx, Y + dy + ky, e


SCHEMES: dict[str, type] = {"midpoint": Midpoint, "ros2": ROS2, "trap": Trapezoid}


def make_scheme(name: str, dyn: Dynamics, X: np.ndarray, Y: np.ndarray, **options: Any):  # noqa: ANN201
    """The scheme `name` of SCHEMES for this run (ValueError naming the admissible names)."""
    if name not in SCHEMES:
        raise ValueError(f"scheme must be one of {sorted(SCHEMES)}, got {name!r}")
    import inspect

    params = inspect.signature(SCHEMES[name].__init__).parameters
    bad = sorted(set(options) - {k for k in params if k not in ("self", "dyn", "X", "Y")})
    if bad and not any(p.kind is p.VAR_KEYWORD for p in params.values()):
        ok = sorted(k for k in params if k not in ("self", "dyn", "X", "Y"))
        raise ValueError(f"scheme_options: {name} takes {ok}, got unknown {bad}")
    return SCHEMES[name](dyn, X, Y, **options)
