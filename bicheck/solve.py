"""`bicheck.simulate`: the boundary-integral run of a `modes.scene.Scene` (docs/bicheck.md).

Units (docs/model.md 1): kappa = 1, eta_out = 1, R0 = 1 (the initial shape scaled to area pi
about its area centroid at the origin, where the applied flow u = gdot(t) (x, -y) is centred),
time in tau = eta_out R0^3 / kappa, tension in kappa / R0^2. Free space: no box, no images.

The step is bicheck.system.StepSystem (the layer potentials of bicheck.stokes, the membrane
force and local inextensibility, docs/bicheck.md 2-3) advanced by a scheme of
bicheck.schemes (docs/bicheck.md 4); the flow protocol is bicheck.flow.FlowState
(docs/bicheck.md 5). This module owns the run: checks, initial nodes, the step loop with its
step control, saves, checkpoints, the status.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, replace
from typing import Any

import numpy as np

from bicheck._blas import blas_threads
from bicheck.flow import FlowState
from bicheck.geometry import Curve, curve_area, equal_arclength_nodes, self_intersects
from bicheck.krylov import KrylovSolver
from bicheck.result import ARRAYS, BIResult
from bicheck.schemes import SCHEMES, coefficient_sizes, coefficients, local_error_vector, mode_ratio
from bicheck.settings import LEGACY, BISettings, default_N, min_N
from bicheck.system import StepSystem, helfrich_tension
from modes import geometry as mgeo
from modes.flows import Custom
from modes.scene import Scene
from modes.status import Status

__all__ = ["check", "dt_bound", "initial_nodes", "rate_bound", "resume", "simulate"]


# ---------------------------------------------------------------------------------------------
# Checks and set-up
# ---------------------------------------------------------------------------------------------
def check(scene: Scene, s: BISettings) -> tuple[int, int]:
    """(N, M) of a run, or a one-line ValueError naming the argument the solver refuses
    (docs/bicheck.md 6)."""
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a modes.scene.Scene, got {type(scene).__name__}")
    lam = scene.params.lam
    if not (math.isfinite(lam) and lam > 0.0):
        raise ValueError(f"params.lam (viscosity ratio) must be finite and > 0 for bicheck, got "
                         f"{lam!r}")  # fmt: skip
    if scene.noise:
        raise ValueError("no thermal noise in bicheck; set noise = false")
    if scene.params.psi > 0.0 or scene.osmosis is not None:
        raise ValueError("bicheck has no permeation; set params.psi = 0 and no [osmosis]")
    if scene.params.tension is not None:
        raise ValueError("params.tension must be unset: bicheck's tension is the multiplier of "
                         "local inextensibility")  # fmt: skip
    M = s.M if s.M is not None else scene.M
    N = s.N if s.N is not None else default_N(M)
    if N < min_N(M):
        raise ValueError(
            f"N = {N} is too small for M = {M} recorded modes: bicheck needs N >= 2 (M + 2) = "
            f"{min_N(M)} (modes_from_curve measures p_m for m <= N/2 - 2); raise N or set M"
        )
    if s.save_dt is not None and s.t_end is None and s.save_dt > scene.t_end:
        raise ValueError(f"save_dt = {s.save_dt} exceeds t_end = {scene.t_end}")
    return N, M


def initial_nodes(scene: Scene, N: int) -> tuple[np.ndarray, np.ndarray]:
    """N nodes equally spaced in arclength on the scene's initial shape, area pi, centroid at
    the origin (bicheck.geometry.equal_arclength_nodes); ValueError naming the shape if it
    does not give a simple closed curve."""
    p = scene.initial_modes()
    try:
        x, y = equal_arclength_nodes(p, N)
    except ValueError as e:
        raise ValueError(f"shape: {e}".replace("shape: initial shape: ", "shape: ")) from None
    if self_intersects(x, y):
        raise ValueError("shape: the initial curve intersects itself; reduce the mode amplitudes")
    return x, y


def rate_bound(scene: Scene, M: int) -> float:
    """The fastest linear rate a run must resolve (docs/bicheck.md 4.4; docs/model.md 3-4),
    per tau: the strain rate |gdot|; the fastest growth rate m (3/2 - sigma - m^2) / (2 (1 +
    lam)) at sigma = -ts (a reversed flow) and the relaxation rates m (m^2 - 3/2 + ts) / (2 (1
    + lam)) of the modes the initial shape has (|p_m| >= 1e-3 max |p|) at sigma = +ts, with ts
    = (1 + lam) |chi| / max(|p_2|, 0.05) + 5/2 the aligned steady tension (docs/model.md 4)."""
    lam = scene.params.lam
    chi = abs(float(scene.flow.chi))
    if isinstance(scene.flow, Custom):  # its scale: |chi(t)| sampled over the run
        ts = np.linspace(0.0, scene.t_end, 65)
        chi = max(chi, max(abs(float(scene.flow.chi_at(float(t)))) for t in ts))
    p = scene.initial_modes()
    ts = (1.0 + lam) * chi / max(abs(p[0]), 0.05) + 2.5
    m = np.arange(2, M + 1, dtype=float)
    grow = np.max(m * (1.5 + ts - m * m)) / (2.0 * (1.0 + lam))
    present = np.abs(p[: M - 1]) >= 1e-3 * np.max(np.abs(p))
    mp = m[: present.size][present]
    relax = np.max(mp * (mp * mp - 1.5 + ts)) / (2.0 * (1.0 + lam)) if mp.size else 0.0
    gdot = (1.0 + lam) * chi / math.sqrt(2.0 * math.pi)
    return float(max(grow, relax, gdot, 1.0))


def dt_bound(scene: Scene, s: BISettings, M: int) -> float:
    """The accuracy bound of the step, bound_factor / rate_bound (docs/bicheck.md 4.4)."""
    return s.bound_factor / rate_bound(scene, M)


def restore_area(X: np.ndarray, A0: float, curve: Curve | None = None) -> tuple[np.ndarray, float]:
    """The curve X offset along its normal by the delta that restores the area A0 (docs/bicheck.md
    4.5): Steiner's formula A(delta) = A + L delta + pi delta^2 for a closed curve, solved for
    delta and refined by one secant step on the spectral area. Returns (X', A0 - A). curve:
    X's Curve if the caller has it (the same numbers, not computed twice)."""
    N = X.size // 2
    c = Curve(X[:N], X[N:]) if curve is None else curve
    dA = A0 - c.area
    if dA == 0.0:
        return X, 0.0
    L = c.length
    d = 2.0 * dA / (L + math.sqrt(L * L + 4.0 * math.pi * dA))
    n = np.concatenate([c.nx, c.ny])
    A1 = curve_area(X[:N] + d * c.nx, X[N:] + d * c.ny)
    if A1 != c.area:
        d = d * dA / (A1 - c.area)
    return X + d * n, dA


# ---------------------------------------------------------------------------------------------
# Record
# ---------------------------------------------------------------------------------------------
class _Record:
    def __init__(self, M: int, store_sigma: bool) -> None:
        self.M = M
        self.store_sigma = store_sigma
        self.cols: dict[str, list] = {k: [] for k in ARRAYS if k != "reversal_times"}
        self.sf: list[np.ndarray] = []

    def add(self, t: float, X: np.ndarray, sigma_h: np.ndarray, chi: float,
            curve: Curve | None = None) -> None:  # fmt: skip
        """One save; ValueError (from modes_from_curve) if the shape is not star-shaped. curve:
        X's Curve if the caller has it."""
        N = X.size // 2
        x, y = X[:N], X[N:]
        c = Curve(x, y) if curve is None else curve
        p, R, (cx, cy) = mgeo.modes_from_curve(x, y, self.M)
        col = self.cols
        col["t"].append(t)
        col["p"].append(p)
        col["sigma"].append(c.mean(sigma_h))
        col["area"].append(c.area)
        col["length"].append(c.length)
        col["R"].append(R)
        col["cx"].append(cx)
        col["cy"].append(cy)
        col["angle"].append(mgeo.inclination_angle(x, y))
        col["chi"].append(chi)
        col["X"].append(x.copy())
        col["Y"].append(y.copy())
        col["spacing"].append(c.spacing_error())
        if self.store_sigma:
            self.sf.append(np.array(sigma_h, dtype=float))

    def arrays(self, N: int) -> dict[str, np.ndarray]:
        c = self.cols
        out = {k: np.asarray(v, dtype=float) for k, v in c.items() if k not in ("X", "Y", "p")}
        out["X"] = np.asarray(c["X"], dtype=float).reshape(-1, N)
        out["Y"] = np.asarray(c["Y"], dtype=float).reshape(-1, N)
        out["p"] = np.asarray(c["p"], dtype=np.complex128).reshape(-1, self.M - 1)
        return out

    def sigma_field(self, N: int) -> np.ndarray | None:
        return np.asarray(self.sf, dtype=float).reshape(-1, N) if self.store_sigma else None

    def load(self, a: dict[str, np.ndarray], sf: np.ndarray | None) -> None:
        for k in self.cols:
            self.cols[k] = list(a[k])
        if self.store_sigma and sf is not None:
            self.sf = list(sf)


# ---------------------------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------------------------
class _Run:
    """The state of a run: everything a checkpoint stores (docs/bicheck.md 6)."""

    def __init__(self, scene: Scene, s: BISettings, N: int, M: int) -> None:
        self.scene, self.s, self.N, self.M = scene, s, N, M
        self.info_scheme = SCHEMES[s.scheme]
        x, y = initial_nodes(scene, N)
        self.X = np.concatenate([x, y])
        c0 = Curve(x, y)
        self.L0, self.A0 = c0.length, c0.area
        self.sys = StepSystem(N, scene.params.lam, c0.sa)
        self.krylov = (KrylovSolver() if s.linear_solver == "gmres" and s.constraint == "metric"
                       else None)  # fmt: skip
        self.delta0 = float(mgeo.excess_length(scene.initial_modes()))
        self.flow = FlowState(scene, self.delta0)
        self.t_end = s.t_end if s.t_end is not None else scene.t_end
        self.breaks = self.flow.breaks(self.t_end)
        self.t = 0.0
        self.hist: list[tuple[float, np.ndarray]] = []
        # the Curve of self.X, and |z_k| of self.X and of the hist states (mode_ratio's sizes),
        # each computed once per accepted state (None: not yet)
        self.curve: Curve | None = c0
        self.zk: np.ndarray | None = None
        self.hist_zk: list[np.ndarray | None] = []
        self.restart_left = self.info_scheme.restart_steps
        self.bound = dt_bound(scene, s, M)
        self.dt_target = s.dt if s.dt is not None else 0.01 * self.bound
        self.n_steps = 0
        self.n_rejected = 0
        self.n_solves = 0
        self.emax, self.et, self.eq = -math.inf, math.nan, self.info_scheme.order
        self.area_corr_sum = self.area_corr_max = 0.0
        self.ratio, self.rmax, self.rt = 0.0, 0.0, math.nan
        # step control memory (docs/bicheck.md 4.3): (dt, ratio) of the last rejected attempt
        # at the current t
        self.ctl_rej: tuple[float, float] | None = None
        self.reversals: list[float] = []
        self.rec = _Record(M, s.store_sigma)
        self.sigma_h = self._instant_tension()
        self.p2 = self.flow.p2(x, y) if self.flow.active else None
        self.next_save = 0
        self.chi_last = self.flow.chi(0.0)
        try:
            self.rec.add(0.0, self.X, self.sigma_h, self.chi_last, self.curve)
        except ValueError:
            raise ValueError(
                "shape: the initial curve is not star-shaped about its area centroid, so the "
                "modes p_m (docs/model.md 2) cannot describe it; reduce the mode amplitudes"
            ) from None

    # ---- one step ---------------------------------------------------------------------------
    def _instant_tension(self) -> np.ndarray:
        v, sv = self.sys.instant(self.X, self.flow.gdot(self.flow.chi(0.0)))
        return helfrich_tension(sv, self.curve)

    def _solve(self, a: float, b: np.ndarray, Xs: np.ndarray, dt: float, chi: float):  # noqa: ANN202
        self.n_solves += 1
        if self.krylov is not None:
            ops = self.sys.operators_free(Xs, self.curve if Xs is self.X else None)
            return self.sys.solve(ops, a, b, dt, self.flow.gdot(chi), krylov=self.krylov)
        ops = self.sys.operators(Xs)
        if self.s.constraint == "velocity":  # Div v = 0: the metric of b's own curve as target
            return self._solve_velocity(ops, a, b, dt, chi)
        return self.sys.solve(ops, a, b, dt, self.flow.gdot(chi))

    def _solve_velocity(self, ops: dict, a: float, b: np.ndarray, dt: float, chi: float):  # noqa: ANN202
        import scipy.linalg as sla

        A, rhs = self.sys.assemble(ops, a, b, dt, self.flow.gdot(chi))
        rhs[2 * self.N :] = 0.0
        sol = sla.solve(A, rhs, check_finite=False)
        return (b + dt * sol[: 2 * self.N]) / a, sol[2 * self.N :]

    def _euler(self, X: np.ndarray, dt: float, chi: float):  # noqa: ANN202
        return self._solve(1.0, X, X, dt, chi)

    def step(self, dt: float, chi: float) -> tuple[np.ndarray, np.ndarray, float, int]:
        """(xi, sigma_V, error estimate, estimate order) of a step of size dt from the current
        state (not applied)."""
        t, X = self.t, self.X
        if self.restart_left > 0:
            full, _ = self._euler(X, dt, chi)
            half, _ = self._euler(X, 0.5 * dt, chi)
            half2, sv = self._euler(half, 0.5 * dt, chi)
            xi = 2.0 * half2 - full
            e: np.ndarray | None = half2 - full
            q = 1
        else:
            a, b, Xs = coefficients(self.s.scheme, X, self.hist, t, dt)
            xi, sv = self._solve(a, b, Xs, dt, chi)
            e = local_error_vector(self.s.scheme, t + dt, xi, t, X, self.hist)
            q = self.info_scheme.order
        if e is None:
            return xi, sv, math.nan, q
        N = self.N
        est = float(np.max(np.hypot(e[:N], e[N:])))
        self.ratio = est / self.s.time_tol
        if self.s.mode_rtol is not None:
            # the sizes over the states the estimate is made of: X and the history
            mr = mode_ratio(e, xi, self.s.mode_rtol, self.s.mode_atol, sizes=self._sizes())
            self.ratio = max(self.ratio, mr)
        return xi, sv, est, q

    def _sizes(self) -> tuple[np.ndarray, ...]:
        """|z_k| of X and of the history states (bicheck.schemes.coefficient_sizes), cached."""
        if self.zk is None:
            self.zk = coefficient_sizes(self.X)
        for k, (_, Xh) in enumerate(self.hist):
            if self.hist_zk[k] is None:
                self.hist_zk[k] = coefficient_sizes(Xh)
        return (self.zk, *self.hist_zk)

    def accept(self, t_new: float, xi: np.ndarray, sv: np.ndarray, chi: float,
               curve: Curve | None = None) -> None:  # fmt: skip
        """Take the step to (t_new, xi); curve: xi's Curve if the caller has it."""
        self.chi_last = chi
        N = self.N
        c = curve
        if self.s.area_correction:
            xi_c, dA = restore_area(xi, self.A0, c)
            self.area_corr_sum += abs(dA) / self.A0
            self.area_corr_max = max(self.area_corr_max, abs(dA) / self.A0)
            if xi_c is not xi:
                xi, c = xi_c, None
        self.hist = [(self.t, self.X)] + self.hist[:1]
        self.hist_zk = [self.zk, *self.hist_zk[:1]]
        self.t, self.X = t_new, xi
        self.curve = Curve(xi[:N], xi[N:]) if c is None else c
        self.zk = None
        self.sigma_h = helfrich_tension(sv, self.curve)
        self.n_steps += 1
        if self.restart_left > 0:
            self.restart_left -= 1

    def restart(self) -> None:
        self.hist = []
        self.hist_zk = []
        self.restart_left = self.info_scheme.restart_steps

    # ---- checkpoints ------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        return {
            "t": self.t, "restart_left": self.restart_left, "dt_target": self.dt_target,
            "n_steps": self.n_steps, "n_rejected": self.n_rejected, "n_solves": self.n_solves,
            "emax": self.emax if math.isfinite(self.emax) else None, "et": self.et,
            "eq": self.eq, "rmax": self.rmax, "rt": self.rt,
            "reversals": self.reversals, "flow": self.flow.get_state(),
            "area_corr": [self.area_corr_sum, self.area_corr_max], "chi_last": self.chi_last,
            "hist_t": [h[0] for h in self.hist], "next_save": self.next_save,
            "p2": None if self.p2 is None else [self.p2.real, self.p2.imag],
            "krylov": None if self.krylov is None else self.krylov.get_state(),
            "ctl_rej": None if self.ctl_rej is None else list(self.ctl_rej),
        }  # fmt: skip

    def set_state(
        self, st: dict[str, Any], X: np.ndarray, hist: np.ndarray, sig: np.ndarray
    ) -> None:
        self.t = float(st["t"])
        self.restart_left = int(st["restart_left"])
        self.dt_target = float(st["dt_target"])
        self.n_steps, self.n_rejected = int(st["n_steps"]), int(st["n_rejected"])
        self.n_solves = int(st["n_solves"])
        self.emax = -math.inf if st["emax"] is None else float(st["emax"])
        self.et = float(st["et"]) if st["et"] is not None else math.nan
        self.eq = int(st["eq"])
        self.rmax = float(st["rmax"])
        self.rt = float(st["rt"]) if st["rt"] is not None else math.nan
        self.reversals = [float(v) for v in st["reversals"]]
        self.area_corr_sum, self.area_corr_max = (float(v) for v in st["area_corr"])
        self.chi_last = float(st["chi_last"])
        self.flow.set_state(st["flow"])
        self.X = X
        self.hist = [(float(tt), hist[k].copy()) for k, tt in enumerate(st["hist_t"])]
        self.curve = Curve(X[: self.N], X[self.N :])
        self.zk, self.hist_zk = None, [None] * len(self.hist)
        self.sigma_h = sig
        self.next_save = int(st["next_save"])
        self.p2 = None if st["p2"] is None else complex(st["p2"][0], st["p2"][1])
        if self.krylov is not None:
            self.krylov.set_state(self.sys, st.get("krylov"))
        rej = st.get("ctl_rej")
        self.ctl_rej = None if rej is None else (float(rej[0]), float(rej[1]))


def _write_checkpoint(path: str, run: _Run, status_msg: str) -> None:
    res = _result(run, Status.INTERRUPTED, status_msg, {})
    hist = np.array([h[1] for h in run.hist]).reshape(len(run.hist), 2 * run.N)
    extra = {"X_now": run.X, "hist_X": hist, "sigma_now": run.sigma_h,
             "state_json": np.array(json.dumps(run.state()))}  # fmt: skip
    tmp = path + ".tmp"
    res.save(tmp, extra=extra)
    os.replace(tmp, path)


def _result(run: _Run, status: Status, message: str, info: dict[str, Any]) -> BIResult:
    a = run.rec.arrays(run.N)
    return BIResult(**a, reversal_times=np.array(sorted(run.reversals), dtype=float),
                    status=status, message=message, scene=run.scene, settings=run.s,
                    info=info, sigma_field=run.rec.sigma_field(run.N))  # fmt: skip


def simulate(
    scene: Scene,
    settings: BISettings | None = None,
    *,
    resume_from: str | None = None,
    progress: bool = False,
    **overrides: Any,
) -> BIResult:
    """Run `scene` with the boundary-integral method (docs/bicheck.md).

    settings: a BISettings; keyword overrides (N=, scheme=, dt=, t_end=, time_tol=, ...)
    replace its fields. Refusals (a scene or setting bicheck cannot run honestly) are one-line
    ValueErrors naming the argument, raised before any step. resume_from: a checkpoint of the
    same scene and settings; the run continues bit-identically. Returns a BIResult whose
    status is a modes.status.Status: OK (finished; every accepted step's error estimate within
    time_tol and area and length within conservation_tol), INACCURATE (finished but not
    within them: the message says by how much and names a dt or time_tol that would meet it),
    UNSTABLE (a step gave non-finite positions or lost the equal spacing), SHAPE_LOST (not
    star-shaped about the centroid: the p_m no longer describe it), INTERRUPTED (Ctrl-C;
    checkpoint written), FAILED (the step control could not meet time_tol, or max_steps).
    """
    s = replace(settings or BISettings(), **overrides)
    N, M = check(scene, s)
    with blas_threads(s.blas_threads):
        return _simulate(scene, s, N, M, resume_from, progress)


def _simulate(scene: Scene, s: BISettings, N: int, M: int, resume_from: str | None,
              progress: bool) -> BIResult:  # fmt: skip
    run = _Run(scene, s, N, M)
    adaptive = s.is_adaptive
    if s.dt is not None and s.dt > run.bound:
        raise ValueError(
            f"dt = {s.dt:.4g} is above the {s.scheme} scheme's accuracy bound dt <= "
            f"{run.bound:.4g} (= {s.bound_factor:g} / the fastest linear rate "
            f"{rate_bound(scene, M):.4g} per tau, docs/bicheck.md 4.4); use a smaller dt, dt=None "
            "(adaptive), or bound_factor=inf to run beyond it"
        )
    if resume_from is not None:
        _resume_into(run, resume_from)
    return _loop(run, adaptive, progress)


def _loop(run: _Run, adaptive: bool, progress: bool) -> BIResult:
    s = run.s
    tol = s.time_tol
    eps_t = 1e-12 * run.t_end
    status, message = Status.OK, "ok"
    wall0 = time.perf_counter()
    save_times = (
        [k * s.save_dt for k in range(1, int(math.floor(run.t_end / s.save_dt + 1e-9)) + 1)]
        if s.save_dt is not None else []
    )  # fmt: skip
    stops = sorted(set(run.breaks) | {run.t_end})
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=run.t_end, initial=run.t, unit="tau", desc=f"bicheck {s.scheme}",
                   bar_format="{l_bar}{bar}| {n:.4g}/{total:.4g} [{elapsed}]")  # fmt: skip
    try:
        while run.t < run.t_end - eps_t:
            if run.n_steps >= s.max_steps:
                status = Status.FAILED
                message = f"max_steps = {s.max_steps} reached at t = {run.t:.6g}"
                break
            stop = next(x for x in stops if x > run.t + eps_t)
            rem = stop - run.t
            dt = run.dt_target
            if run.hist and run.restart_left == 0:
                dt = min(dt, 2.0 * (run.t - run.hist[0][0]))  # BDF2 zero-stability: w <= 2
            shortened = True
            if rem <= dt * (1.0 + 1e-9):
                dt = rem
            elif rem < 2.0 * dt:
                dt = 0.5 * rem
            else:
                shortened = dt < run.dt_target
            t_new = stop if dt == rem else run.t + dt
            dt = t_new - run.t
            chi = run.flow.chi_step(run.t, t_new)
            xi, sv, est, q = run.step(dt, chi)
            N = run.N
            good = bool(np.all(np.isfinite(xi)))
            cxi = None
            if good:
                cxi = Curve(xi[:N], xi[N:])
                sp = cxi.spacing_error()
                good = sp < 0.05
            fac = _step_factor(run, xi, dt, est, q) if good else 0.25
            if adaptive and fac < 1.0:
                run.n_rejected += 1
                run.dt_target = dt * (_rejected_factor(run, dt, q) if good else fac)
                if run.dt_target < 1e-12 * run.t_end:
                    status = Status.FAILED
                    message = (f"step control failed at t = {run.t:.6g}: dt fell to "
                               f"{run.dt_target:.3g} (time_tol = {tol:.3g})")  # fmt: skip
                    break
                continue
            if not good:
                status = Status.UNSTABLE
                message = (
                    f"unstable at step {run.n_steps + 1} (t = {t_new:.6g}): "
                    + ("non-finite positions" if not np.all(np.isfinite(xi)) else
                       f"node spacing off equal arclength by {sp:.3g} (guard 0.05)")
                    + f"; scheme {s.scheme}, dt = {dt:.4g}: use dt <= {0.25 * dt:.4g} or the "
                    "adaptive default dt=None"
                )  # fmt: skip
                break
            # ---- threshold reversals: located inside the step, the step redone in two parts
            p2_new = run.flow.p2(xi[:N], xi[N:]) if run.flow.active else None
            if p2_new is not None and run.t >= run.flow.flow.t_first - eps_t:
                p2_old = run.p2 if run.p2 is not None else p2_new
                th = run.flow.crossing(run.t, t_new, p2_old, p2_new)
                t_c = run.t + th * dt if th is not None else t_new
                if run.flow.decide(t_c, p2_new, p2_old):
                    if th is not None:
                        dt = t_c - run.t
                        xi, sv, est, q = run.step(dt, chi)
                        cxi = None
                        t_new, shortened = t_c, True
                        p2_new = run.flow.p2(xi[:N], xi[N:])
                        fac = _step_factor(run, xi, dt, est, q)
                    run.reversals.append(t_new)
                    run.accept(t_new, xi, sv, chi, cxi)
                    run.restart()
                    run.p2 = p2_new
                    _track(run, est, t_new, q)
                    _after_step(run, save_times, eps_t, shortened, dt, fac, adaptive, est, q)
                    if bar is not None:
                        bar.update(run.t - bar.n)
                    continue
            run.p2 = p2_new
            run.accept(t_new, xi, sv, chi, cxi)
            _track(run, est, t_new, q)
            if any(abs(t_new - b) <= eps_t for b in run.breaks):
                run.reversals.append(t_new)
                run.restart()
            _after_step(run, save_times, eps_t, shortened, dt, fac, adaptive, est, q)
            if bar is not None:
                bar.update(run.t - bar.n)
    except KeyboardInterrupt:
        path = s.checkpoint_path or s.interrupt_path or "bicheck_interrupted.npz"
        _write_checkpoint(path, run, f"interrupted at t = {run.t:.6g}")
        status, message = Status.INTERRUPTED, f"interrupted at t = {run.t:.6g}; checkpoint {path}"
    except ValueError as exc:  # modes_from_curve: not star-shaped about the centroid
        status = Status.SHAPE_LOST
        message = f"shape lost at t = {run.t:.6g}: {exc}"
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - wall0
    if status is Status.OK and run.rec.cols["t"][-1] < run.t - eps_t:
        run.rec.add(run.t, run.X, run.sigma_h, run.chi_last, run.curve)
    info = _info(run, adaptive, wall)
    if status is Status.OK:
        status, message = _verdict(run, info, adaptive)
    return _result(run, status, message, info)


def _track(run: _Run, est: float, t: float, q: int) -> None:
    if math.isfinite(est) and est > run.emax:
        run.emax, run.et, run.eq = est, t, q
    if math.isfinite(est) and run.ratio > run.rmax:
        run.rmax, run.rt = run.ratio, t


def _step_factor(run: _Run, xi: np.ndarray, dt: float, est: float, q: int) -> float:
    """The factor by which dt could change for the step to meet its tolerances (> 1:
    accepted): est / time_tol and, with mode_rtol, the modes' relative errors (run.ratio, the
    larger of the two), of order q + 1 in dt (docs/bicheck.md 4.3)."""
    if not math.isfinite(est):
        return 2.0
    return (1.0 / max(run.ratio, 1e-300)) ** (1.0 / (q + 1))


def _rejected_factor(run: _Run, dt: float, q: int) -> float:
    """The factor of a rejected step's retry (docs/bicheck.md 4.3): 0.9 ratio^(-1/p), p = q + 1
    the estimate's order in dt, or -- when this t already had a rejected attempt at a larger
    dt -- the exponent the two attempts show (in [0.5, q + 1]): an estimate that falls more
    slowly than dt^(q+1) (outside its asymptotic range) is not retried with a step that its
    nominal order over-predicts; in [0.2, 0.9]."""
    r = max(run.ratio, 1e-300)
    p = q + 1.0
    if run.ctl_rej is not None:
        dt0, r0 = run.ctl_rej
        if dt < dt0 * (1.0 - 1e-9):
            p = math.log(r0 / r) / math.log(dt0 / dt) if r < r0 else 0.5
            p = min(q + 1.0, max(0.5, p))
    run.ctl_rej = (dt, r)
    return min(0.9, max(0.2, 0.9 * r ** (-1.0 / p)))


def _accepted_factor(run: _Run, est: float, q: int) -> float:
    """The next step's factor after an accepted one (docs/bicheck.md 4.3): 0.9 r^(-1/(q+1)) in
    [0.2, 2] (r the step's error ratio), at most 1 right after a rejection (Hairer, Norsett &
    Wanner I, II.4: no growth in the step after a rejected one), 1.8 without an estimate."""
    rejected_before = run.ctl_rej is not None
    run.ctl_rej = None
    if not math.isfinite(est):
        return 1.8  # 0.9 x the largest growth
    fac = min(2.0, max(0.2, 0.9 * max(run.ratio, 1e-300) ** (-1.0 / (q + 1))))
    return min(fac, 1.0) if rejected_before else fac


def _after_step(run: _Run, save_times: list[float], eps_t: float, shortened: bool, dt: float,
                fac: float, adaptive: bool, est: float = math.nan, q: int = 2) -> None:  # fmt: skip
    s = run.s
    if adaptive:
        fac = _accepted_factor(run, est, q)
        run.dt_target = min(run.dt_target, dt * fac) if shortened else dt * fac
    due = False
    if save_times:  # the first step at or after each multiple of save_dt (saves set no steps)
        while run.next_save < len(save_times) and run.t >= save_times[run.next_save] - eps_t:
            run.next_save += 1
            due = True
    else:
        due = run.n_steps % s.save_every == 0
    if due or run.t >= run.t_end - eps_t:
        run.rec.add(run.t, run.X, run.sigma_h, run.chi_last, run.curve)
    if s.checkpoint_every and s.checkpoint_path and run.n_steps % s.checkpoint_every == 0:
        _write_checkpoint(s.checkpoint_path, run, f"checkpoint at t = {run.t:.6g}")


def _info(run: _Run, adaptive: bool, wall: float) -> dict[str, Any]:
    a = np.asarray(run.rec.cols["area"])
    L = np.asarray(run.rec.cols["length"])
    return {
        "solver": "bicheck", "scheme": run.s.scheme, "order": run.info_scheme.order,
        "N": run.N, "M": run.M, "adaptive": adaptive, "dt": run.s.dt,
        "dt_bound": run.bound, "dt_last": run.dt_target, "t_end": run.t_end, "t": run.t,
        "n_steps": run.n_steps, "n_rejected": run.n_rejected, "n_solves": run.n_solves,
        "local_error_max": run.emax if math.isfinite(run.emax) else None,
        "local_error_t": run.et, "time_tol": run.s.time_tol,
        "error_ratio_max": run.rmax, "error_ratio_t": run.rt,
        "area_drift": float(np.max(np.abs(a / a[0] - 1.0))),
        "length_drift": float(np.max(np.abs(L / L[0] - 1.0))),
        "spacing_max": float(np.max(run.rec.cols["spacing"])),
        "area_correction": run.s.area_correction,
        "area_corrected_total": run.area_corr_sum, "area_corrected_max": run.area_corr_max,
        "delta0_quadratic": run.delta0, "wall_time_s": wall,
        "threshold_p2": None if run.flow.rule is None else run.flow.rule.threshold,
        **(run.krylov.stats() if run.krylov is not None else {"linear_solver": "lu"}),
    }  # fmt: skip


def _verdict(run: _Run, info: dict[str, Any], adaptive: bool) -> tuple[Status, str]:
    s = run.s
    emax = info["local_error_max"]
    if not adaptive and s.mode_rtol is not None and info["error_ratio_max"] > 1.0:
        r = info["error_ratio_max"]
        return Status.INACCURATE, (
            f"time step too coarse for accuracy: a mode's local error is {r:.3g} x its "
            f"tolerance mode_atol + mode_rtol |z_k| at t = {info['error_ratio_t']:.6g}; use dt <= "
            f"{0.5 * s.dt / r:.4g} (dt = {s.dt:.4g}) or the adaptive default dt=None"
        )
    if not adaptive and emax is not None and emax > s.time_tol:
        # asymptotically the worst step's estimate scales as dt^(q+1) (q its order: the
        # scheme's, or 1 for a Richardson restart step), but a coarse step that spans a fast
        # transient under-estimates it; the linear scaling used here is on the safe side
        # (tests/test_bi_schemes.py reruns with it)
        sug = s.dt * 0.5 * s.time_tol / emax
        return Status.INACCURATE, (
            f"time step too coarse for accuracy: local error estimate {emax:.3g} R0 at t = "
            f"{info['local_error_t']:.6g} exceeds time_tol = {s.time_tol:.3g}; use dt <= "
            f"{sug:.4g} (dt = {s.dt:.4g}) or the adaptive default dt=None"
        )
    worst = max(info["area_drift"], info["length_drift"])
    if worst > s.conservation_tol:
        what = "area" if info["area_drift"] >= info["length_drift"] else "length"
        hint = (f"a smaller time_tol (now {s.time_tol:.3g})" if adaptive else
                f"a smaller dt (now {s.dt:.4g})")  # fmt: skip
        return Status.INACCURATE, (
            f"{what} drifted by {worst:.3g} (relative) > conservation_tol = "
            f"{s.conservation_tol:.3g}; use {hint} or a larger N (now {run.N})"
        )
    return Status.OK, "ok"


# ---------------------------------------------------------------------------------------------
# Resume
# ---------------------------------------------------------------------------------------------
def _resume_into(run: _Run, path: str) -> None:
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise ValueError(f"resume_from: {path} is not a bicheck checkpoint (.npz): {exc}") from None
    with z:
        if "state_json" not in z.files or "meta_json" not in z.files:
            raise ValueError(f"resume_from: {path} is not a bicheck checkpoint (no saved state)")
        meta = json.loads(str(z["meta_json"]))
        st = json.loads(str(z["state_json"]))
        arrays = {k: z[k] for k in ARRAYS}
        sf = z["sigma_field"] if "sigma_field" in z.files else None
        X, hist, sig = z["X_now"].copy(), z["hist_X"].copy(), z["sigma_now"].copy()
    skip = ("checkpoint_path", "checkpoint_every", "interrupt_path", "max_steps", "blas_threads")
    mine = {k: v for k, v in asdict(run.s).items() if k not in skip}
    theirs = {k: v for k, v in meta["settings"].items() if k in mine}
    for k, v in LEGACY.items():  # checkpoints written before the field existed
        theirs.setdefault(k, v)
    if mine != theirs:
        diff = sorted(k for k in mine if mine[k] != theirs.get(k))
        raise ValueError(f"resume_from: checkpoint settings differ in {diff}")
    if meta["scene"] != json.loads(json.dumps(run.scene.to_dict())):
        raise ValueError("resume_from: checkpoint was written for a different scene")
    run.rec.load(arrays, sf)
    run.set_state(st, X, hist, sig)


def resume(path: str, progress: bool = False, **overrides: Any) -> BIResult:
    """Continue the run stored in checkpoint `path` (scene and settings read from it)."""
    res = BIResult.load(path)
    if res.scene is None:
        raise ValueError(f"checkpoint {path} holds no serializable scene; call simulate(...)")
    return simulate(res.scene, res.settings, resume_from=path, progress=progress, **overrides)
