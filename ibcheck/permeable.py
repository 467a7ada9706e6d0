"""Permeable membrane in the immersed-boundary solver (issue 4; docs/ibcheck_permeable.md).

Node velocity (docs/ibcheck_permeable.md 1; docs/permeable.md 8; docs/model.md 6):

    dX_i/dt = J(X) G S(X) F + u_inf(X_i, t) + V_perm,i
    V_perm,i = psi [ (F_i . n_i) / ds_i - Pi(t, A) ] n_i          ("normal", the default)
    V_perm,i = psi [  F_i / ds_i        - Pi(t, A)   n_i ]        ("full", thesis eq. 5.4)

F_i is the nodal membrane force (springs + bending, the force that is spread to the fluid),
so F_i / ds_i is the force density; Pi > 0 pushes inward and drives permeation only (it is
not spread to the fluid). n_i is the outward unit normal of the chord X_{i+1} - X_{i-1} and
ds_i = |X_{i+1} - X_{i-1}| / 2, so that n_i ds_i = grad_{X_i} A exactly (A the polygon area):
the osmotic nodal force -Pi n_i ds_i is -Pi grad A, and the permeation flux changes the
area by exactly sum_i n_i ds_i . V_perm,i. The tangential part of the "full" option then
contributes nothing to dA/dt (docs/ibcheck_permeable.md 2).

Thermal noise (docs/ibcheck_permeable.md 3): the permeation is an extra mobility
P_ii = (psi / ds_i) n_i n_i^T ("full": (psi / ds_i) I) acting on the nodal force, so
fluctuation-dissipation adds the independent per-node noise sqrt(2 kT psi / ds_i) dW_i n_i
(dW_i scalar; "full": a 2-vector). P_ii depends on X_{i-1}, X_{i+1} only, never on X_i, so
div_X P = 0 and Ito = Stratonovich: no drift correction. In the midpoint rule of
ibcheck/solve.py the increments are used as the fluid's: B1 over dt/2 in the half step, B1 + B2
in the whole step.

Units (docs/permeable.md 1, 8): kappa = eta = R0 = 1, so psi = psi_hat0 = eta_out psi / R0
(scene.params.psi) and Pi = Pi_hat0 = Pi R0^3 / kappa (scene.osmosis). The initial polygon
has area pi (ibcheck.solve.initial_nodes), so rho = R / R0 = sqrt(A / pi) for the van 't
Hoff law Pi = c_out - c_in0 / rho^2 (modes/osmosis.py).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from numba import njit

from ibcheck import extract
from ibcheck.membrane import edge_lengths
from ibcheck.result import IBResult
from ibcheck.solve import (
    KAPPA,
    SQRT2PI,
    IBSettings,
    _Flow,
    _Record,
    _Stepper,
    checked_initial_nodes,
    run_loop,
    spring_constant,
    validate,
)
from modes import geometry
from modes.osmosis import OsmoticLaw
from modes.scene import Scene

PERMEATION = ("normal", "full")


@njit(cache=True)
def chord_frame(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(nx, ny, ds): outward unit normal of the chord X_{i+1} - X_{i-1} (counter-clockwise
    nodes) and ds_i = |X_{i+1} - X_{i-1}| / 2, so that (nx, ny) ds = grad_{X_i} A of the
    polygon area (shoelace formula)."""
    N = X.shape[0]
    nx = np.empty(N)
    ny = np.empty(N)
    ds = np.empty(N)
    for i in range(N):
        a = (i - 1) % N
        b = (i + 1) % N
        tx = X[b] - X[a]
        ty = Y[b] - Y[a]
        le = math.sqrt(tx * tx + ty * ty)
        nx[i] = ty / le
        ny[i] = -tx / le
        ds[i] = 0.5 * le
    return nx, ny, ds


@njit(cache=True)
def permeation_velocity(
    X: np.ndarray,
    Y: np.ndarray,
    FX: np.ndarray,
    FY: np.ndarray,
    psi: float,
    Pi: float,
    full: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """V_perm of the module docstring: psi [(F.n)/ds - Pi] n (full=False) or
    psi [F/ds - Pi n] (full=True, thesis eq. 5.4 with the whole force vector)."""
    nx, ny, ds = chord_frame(X, Y)
    N = X.shape[0]
    VX = np.empty(N)
    VY = np.empty(N)
    for i in range(N):
        if full:
            VX[i] = psi * (FX[i] / ds[i] - Pi * nx[i])
            VY[i] = psi * (FY[i] / ds[i] - Pi * ny[i])
        else:
            fn = (FX[i] * nx[i] + FY[i] * ny[i]) / ds[i] - Pi
            VX[i] = psi * fn * nx[i]
            VY[i] = psi * fn * ny[i]
    return VX, VY


@njit(cache=True)
def permeation_noise(
    X: np.ndarray, Y: np.ndarray, z: np.ndarray, amp: float, full: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Displacement sqrt(2 kT psi / ds_i) z_i n_i (full: sqrt(2 kT psi / ds_i) (z_x, z_y)) for
    Brownian increments z (shape (1, N) or (2, N)); amp = sqrt(2 kT psi)."""
    nx, ny, ds = chord_frame(X, Y)
    N = X.shape[0]
    DX = np.empty(N)
    DY = np.empty(N)
    for i in range(N):
        b = amp / math.sqrt(ds[i])
        if full:
            DX[i] = b * z[0, i]
            DY[i] = b * z[1, i]
        else:
            DX[i] = b * z[0, i] * nx[i]
            DY[i] = b * z[0, i] * ny[i]
    return DX, DY


def polygon_area(X: np.ndarray, Y: np.ndarray) -> float:
    """|A| of the node polygon (shoelace)."""
    return abs(0.5 * float(np.sum(X * np.roll(Y, -1) - np.roll(X, -1) * Y)))


def osmotic_pressure(law: OsmoticLaw | None, t: float, area: float) -> float:
    """Pi_hat0 (kappa / R0^3) at time t and polygon area A, rho = sqrt(A / pi) (A0 = pi)."""
    if law is None:
        return 0.0
    return float(law.pi_at(t, math.sqrt(area / math.pi)))


def osmotic_tension_scale(scene: Scene, p2: float, delta0: float) -> float:
    """|sigma_hat| the springs must carry at the start of an osmotic run: the length-constraint
    tension of docs/model.md 6, sigma_hat ~ -P Pi / (P + 2B), with P = psi (2 pi - Delta),
    B = (m^2 - 1)^2 (beta_2 + psi) |p_2|^2 of m = 2 only (lambda = 1, beta_2 = 1/6), Pi the
    initial pressure. Used only to choose the spring constant (ibcheck.solve.spring_constant)."""
    psi = scene.params.psi
    if psi <= 0.0 or scene.osmosis is None:
        return 0.0
    Pi = max(osmotic_pressure(scene.osmosis, 0.0, math.pi), 0.0)
    P = psi * (2.0 * math.pi - delta0)
    B = 9.0 * (1.0 / 6.0 + psi) * p2 * p2
    return Pi * P / (P + 2.0 * B)


class PermeableStepper(_Stepper):
    """ibcheck's midpoint stepper with permeation (module docstring) and, with fluid=False,
    without the fluid (permeation and applied flow only: the fluctuation-dissipation check of
    the permeation noise alone)."""

    def __init__(
        self,
        scene: Scene,
        s: IBSettings,
        dL: float,
        k_s: float,
        permeation: str = "normal",
        fluid: bool = True,
    ) -> None:
        super().__init__(scene, s, dL, k_s)
        self.psi = float(scene.params.psi)
        self.law = scene.osmosis
        self.full = permeation == "full"
        self.with_fluid = bool(fluid)

    def pressure(self, t: float, X: np.ndarray, Y: np.ndarray) -> float:
        return osmotic_pressure(self.law, t, polygon_area(X, Y))

    def perm(self, X: np.ndarray, Y: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        FX, FY = self.forces(X, Y)
        return permeation_velocity(X, Y, FX, FY, self.psi, self.pressure(t, X, Y), self.full)

    def drift(
        self, X: np.ndarray, Y: np.ndarray, t: float, chi: float, wh: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fluid (+ thermal grid velocity wh) + applied flow + permeation velocity."""
        if self.with_fluid:
            UX, UY = self.velocity(X, Y, chi, wh)
        else:
            g = chi * (1.0 + self.lam) / SQRT2PI
            UX, UY = g * (X - self.centre), -g * (Y - self.centre)
        if self.psi > 0.0:
            VX, VY = self.perm(X, Y, t)
            UX, UY = UX + VX, UY + VY
        return UX, UY

    def perm_increments(
        self, rng: np.random.Generator, dt: float, N: int
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Brownian increments (B1 over dt/2, B2 over the second half) of the permeation noise,
        each the sum of noise_substeps finer ones (as the fluid's, ibcheck/solve.py)."""
        if self.kT <= 0.0 or self.psi <= 0.0:
            return None, None
        K = self.K
        xi = rng.standard_normal((2 * K, 2 if self.full else 1, N))
        sc = math.sqrt(0.5 * dt / K)
        return xi[:K].sum(axis=0) * sc, xi[K:].sum(axis=0) * sc

    def step(
        self,
        X: np.ndarray,
        Y: np.ndarray,
        t: float,
        dt: float,
        chi_fn: Callable[[float], float],
        rng: np.random.Generator,
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.with_fluid:
            w1, w2 = self.noise(rng, dt)
        else:
            w1 = w2 = None
        z1, z2 = self.perm_increments(rng, dt, X.size)
        U1x, U1y = self.drift(X, Y, t, chi_fn(t), w1)
        Xm, Ym = X + 0.5 * dt * U1x, Y + 0.5 * dt * U1y
        if z1 is not None:
            amp = math.sqrt(2.0 * self.kT * self.psi)
            DX, DY = permeation_noise(X, Y, z1, amp, self.full)
            Xm, Ym = Xm + DX, Ym + DY
        U2x, U2y = self.drift(Xm, Ym, t + 0.5 * dt, chi_fn(t + 0.5 * dt), w2)
        Xn, Yn = X + dt * U2x, Y + dt * U2y
        if z1 is not None:
            DX, DY = permeation_noise(Xm, Ym, z1 + z2, amp, self.full)
            Xn, Yn = Xn + DX, Yn + DY
        return Xn, Yn

    def stable_dt(self, X: np.ndarray, Y: np.ndarray, iters: int = 60) -> tuple[float, float]:
        """As ibcheck's (docs/ibcheck.md 3) with the permeation in the linearized operator:
        power iteration for the largest |eigenvalue| of (M H - dV_perm/dX), V_perm including the
        osmotic pressure at t = 0; dt_stable = 2 / lam_max (RK2). At psi = 0 with the fluid it
        is ibcheck's own estimate (same numbers)."""
        if self.psi == 0.0 and self.with_fluid:
            return super().stable_dt(X, Y, iters)
        if self.psi == 0.0:  # neither fluid nor permeation: only the applied flow moves nodes
            return math.inf, math.inf
        rng = np.random.default_rng(12345)
        F0x, F0y = self.forces(X, Y)
        V0x, V0y = self.perm(X, Y, 0.0) if self.psi > 0 else (0.0 * X, 0.0 * Y)
        vx, vy = rng.standard_normal(X.size), rng.standard_normal(X.size)
        lam = 0.0
        eps = 1e-6 * self.dL
        for _ in range(iters):
            nv = math.sqrt(np.sum(vx**2 + vy**2) / X.size)
            vx, vy = vx / nv, vy / nv
            Xe, Ye = X + eps * vx, Y + eps * vy
            ax, ay = 0.0 * X, 0.0 * Y
            if self.with_fluid:
                Fx, Fy = self.forces(Xe, Ye)
                ax, ay = self.mobility(X, Y, -(Fx - F0x) / eps, -(Fy - F0y) / eps)
            if self.psi > 0.0:
                Vx, Vy = self.perm(Xe, Ye, 0.0)
                ax, ay = ax - (Vx - V0x) / eps, ay - (Vy - V0y) / eps
            lam = math.sqrt(np.sum(ax**2 + ay**2) / X.size)
            vx, vy = ax, ay
        ds = float(np.mean(edge_lengths(X, Y)))
        # crude zigzag bound, as ibcheck's formula, for the permeation part only:
        # bending 16 kappa / ds^3 (normal) and, for "full", springs 4 k_s (tangential), over ds
        stiff = 16.0 * KAPPA / ds**3 + (4.0 * self.k_s if self.full else 0.0)
        formula = 2.0 / (self.psi * stiff / ds) if self.psi > 0 else math.inf
        return 2.0 / lam, formula


def _check(scene: Scene, permeation: str) -> None:
    """ValueError naming the argument (docs/ibcheck_permeable.md 5)."""
    if permeation not in PERMEATION:
        raise ValueError(f"permeation must be one of {PERMEATION}, got {permeation!r}")
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a modes.scene.Scene, got {type(scene).__name__}")
    psi = float(scene.params.psi)
    if not math.isfinite(psi) or psi < 0.0:
        raise ValueError(f"scene.params.psi (permeability psi_hat0) must be >= 0, got {psi!r}")
    if scene.osmosis is not None and not isinstance(scene.osmosis, OsmoticLaw):
        raise ValueError(f"scene.osmosis must be a modes.osmosis law, got {scene.osmosis!r}")


def make_stepper(
    scene: Scene, s: IBSettings, permeation: str = "normal", fluid: bool = True
) -> tuple[PermeableStepper, np.ndarray, np.ndarray, tuple[float, float, float], float]:
    """(stepper, X, Y, (k_spring, stretch_tol, tension_scale), Delta0) of a run's initial state,
    with the input checks of ibcheck.simulate (ValueError naming the argument)."""
    _check(scene, permeation)
    validate(scene, s)
    X, Y, ds = checked_initial_nodes(scene, s)
    p2_0 = extract.p2_modulus(X, Y)
    delta0 = extract.excess_length(geometry.polygon_length(X, Y), 1.0)
    k_s, tol, tscale = spring_constant(scene, s, float(ds.mean()), p2_0)
    extra = osmotic_tension_scale(scene, p2_0, delta0)
    if s.tension_scale is None and extra > 0.0:
        k_s, tol, tscale = spring_constant(
            scene, replace(s, tension_scale=tscale + extra), float(ds.mean()), p2_0
        )
    dL = float(ds.mean()) - s.pretension / k_s
    st = PermeableStepper(scene, s, dL, k_s, permeation, fluid)
    return st, X, Y, (k_s, tol, tscale), delta0


def simulate_permeable(
    scene: Scene,
    settings: IBSettings | None = None,
    *,
    permeation: str = "normal",
    fluid: bool = True,
    progress: bool = False,
    **overrides: Any,
) -> IBResult:
    """Immersed-boundary run of a permeable scene (docs/ibcheck_permeable.md).

    scene.params.psi (psi_hat0) and scene.osmosis (modes.osmosis law or None) set the
    permeation; permeation: "normal" (default; docs/permeable.md 8) or "full" (the whole force
    vector, the source's eq. 5.4); fluid=False drops the fluid (permeation + applied flow only).
    settings / overrides as ibcheck.simulate (checkpoints are not supported here). If
    settings.tension_scale is None, the springs are sized for ibcheck's default tension plus
    `osmotic_tension_scale`. At psi = 0 (with the fluid) the run is ibcheck.simulate's, number
    for number. The result is an IBResult; info adds psi, permeation, fluid and Pi (the osmotic
    pressure at each saved time, kappa / R0^3).
    """
    _check(scene, permeation)
    psi = float(scene.params.psi)
    if "resume_from" in overrides:
        raise ValueError("resume_from: checkpoints are not supported by simulate_permeable")
    settings = replace(settings or IBSettings(), **overrides)
    if settings.checkpoint_every:
        raise ValueError("checkpoint_every: checkpoints are not supported by simulate_permeable")
    validate(scene, settings)
    s = settings
    t_end = s.t_end if s.t_end is not None else scene.t_end
    M = s.M if s.M is not None else min(scene.M, s.N // 4)
    if M > s.N // 2 - 2:
        raise ValueError(f"M = {M} needs N >= {2 * M + 4} nodes, got N = {s.N}")

    st, X, Y, (k_s, tol, tscale), delta0 = make_stepper(scene, s, permeation, fluid)
    dL = st.dL
    flow = _Flow(scene, delta0)
    rng = np.random.default_rng(s.seed)

    dt_stable, dt_formula = st.stable_dt(X, Y)
    dt = s.dt if s.dt is not None else s.dt_safety * dt_stable
    nsteps = max(1, int(math.ceil(t_end / dt - 1e-9)))
    dt = t_end / nsteps
    rec = _Record(M)
    rec.add(0.0, X, Y, flow.chi(0.0), dL, k_s)
    Pi = [st.pressure(0.0, X, Y)]

    info: dict[str, Any] = {
        "dt": dt,
        "dt_stable": dt_stable,
        "dt_formula": dt_formula,
        "k_spring": k_s,
        "stretch_tol": tol,
        "tension_scale": tscale,
        "dL": dL,
        "nsteps": nsteps,
        "h": s.h,
        "psi": psi,
        "permeation": permeation,
        "fluid": bool(fluid),
    }
    t0 = time.perf_counter()
    X, Y, step, status, message = run_loop(
        st, X, Y, 0, nsteps, dt, dt_stable, flow, rng, rec, s, dL, k_s, progress,
        on_save=lambda t, X, Y: Pi.append(st.pressure(t, X, Y)),
    )  # fmt: skip
    arrays = rec.arrays(s.N)
    info["Pi"] = [float(p) for p in Pi[: arrays["t"].size]]
    info["steps_done"] = step
    info["wall_time"] = time.perf_counter() - t0
    return IBResult(**arrays, status=status, message=message, scene=scene, settings=s, info=info)
