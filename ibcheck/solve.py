"""`ibcheck.simulate`: the immersed-boundary run of a `modes.scene.Scene` (docs/ibcheck.md 3).

Units (docs/model.md "Units and groups"): kappa = 1, eta = 1, R0 = 1 (the initial shape is
scaled to area pi), time in tau = eta R0^3 / kappa, kT_2D = scene.params.theta.

Time stepping is the explicit midpoint rule (RK2), in the overdamped stochastic form of
Delong et al. 2014 (docs/ibcheck.md 3-4):
  X_mid = X + (dt/2) [J(X) G (S(X) F(X) + w1) + u_inf(X, t)],
  X_new = X + dt [J(X_mid) G (S(X_mid) F(X_mid) + w2) + u_inf(X_mid, t + dt/2)],
where the thermal grid velocities are G^{1/2}-filtered white noise with Brownian increments
B1 (first half step) and B1 + B2 (whole step): w1 ~ sqrt(2 kT) B1 / (h dt/2),
w2 ~ sqrt(2 kT) (B1 + B2) / (h dt) (see ibcheck/fluid.py for the covariance).
Membrane velocity = interpolated fluid velocity + applied flow (thesis eq. 2.18), with
u_inf = gamma_dot (x - x_c, -(y - y_c)) about the box centre and
gamma_dot = chi (1 + lambda) / sqrt(2 pi) (docs/model.md "Applied flow").
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from ibcheck import extract
from ibcheck.fluid import PeriodicStokes
from ibcheck.kernel import interpolate, spread
from ibcheck.membrane import edge_lengths, membrane_forces
from ibcheck.result import (
    STATUS_GEOMETRY,
    STATUS_INTERRUPTED,
    STATUS_OK,
    STATUS_UNSTABLE,
    IBResult,
)
from modes import geometry
from modes.scene import Scene, ThresholdReversal

SQRT2PI = math.sqrt(2.0 * math.pi)
KAPPA = 1.0
ETA = 1.0


@dataclass(frozen=True)
class IBSettings:
    """Numerical settings of an immersed-boundary run (docs/ibcheck.md 3).

    n: grid points per side; N: membrane nodes; box: L_C / R0; dt: time step (None: dt_safety
    times the estimated stable step); t_end: None = scene.t_end; save_every: steps between
    snapshots; seed: noise seed; M: highest mode extracted (None: min(scene.M, N // 4));
    k_spring: spring constant lambda_L of eq. (A.7) (None: from stretch_tol, see
    `spring_constant`); stretch_tol: bound on the local length error (None: 1e-3 without
    noise, 3e-3 with noise, as in thesis A.2.2); tension_scale: |sigma_hat| the springs must carry
    at that error (None: estimated from the scene); pretension: sigma_hat of the initial
    shape (rest length dL = ds0 - pretension / k_spring); noise_substeps: each half-step
    Brownian increment is the sum of this many finer ones (same-noise refinement studies);
    checkpoint_every / checkpoint_path: periodic checkpoints (Ctrl-C also writes one);
    max_step_move: a step moving a node by more than this many h is called unstable;
    fft_workers: threads for scipy.fft.
    """

    n: int = 64
    N: int = 128
    box: float = 8.0
    dt: float | None = None
    dt_safety: float = 0.5
    t_end: float | None = None
    save_every: int = 10
    seed: int = 0
    M: int | None = None
    k_spring: float | None = None
    stretch_tol: float | None = None
    tension_scale: float | None = None
    pretension: float = 0.0
    noise_substeps: int = 1
    checkpoint_every: int = 0
    checkpoint_path: str | None = None
    max_step_move: float = 0.5
    fft_workers: int = 1

    def __post_init__(self) -> None:
        for name in ("box", "dt_safety", "pretension", "max_step_move"):
            _finite(name, getattr(self, name))
        for name in ("dt", "t_end", "k_spring", "stretch_tol", "tension_scale"):
            v = getattr(self, name)
            if v is not None and _finite(name, v) <= 0:
                raise ValueError(f"{name} must be > 0, got {v!r}")
        for name in ("n", "N", "save_every", "noise_substeps", "fft_workers"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if self.N < 16:
            raise ValueError(f"N (number of membrane nodes) must be >= 16, got {self.N}")
        if self.n < 8:
            raise ValueError(f"n (grid points per side) must be >= 8, got {self.n}")
        if self.box <= 0:
            raise ValueError(f"box (L_C / R) must be > 0, got {self.box}")
        if not 0 < self.dt_safety <= 1:
            raise ValueError(f"dt_safety must be in (0, 1], got {self.dt_safety}")
        if self.M is not None and (int(self.M) != self.M or self.M < 2):
            raise ValueError(f"M must be an integer >= 2, got {self.M!r}")
        if self.checkpoint_every < 0:
            raise ValueError(f"checkpoint_every must be >= 0, got {self.checkpoint_every}")

    @property
    def h(self) -> float:
        return self.box / self.n


def _finite(name: str, v: float) -> float:
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v!r}")
    return v


# ---------------------------------------------------------------------------------------------
# Set-up
# ---------------------------------------------------------------------------------------------
def initial_nodes(scene: Scene, N: int, box: float) -> tuple[np.ndarray, np.ndarray]:
    """N nodes on the scene's initial shape, equally spaced in arclength (thesis A.2.1), on the
    exact curve r(phi) of the modes, scaled to area pi (R0 = 1) and centred in the box."""
    p = scene.initial_modes()
    nf = max(32 * N, 4096)
    phi = np.linspace(0.0, 2.0 * np.pi, nf + 1)
    r = geometry.radius_function(p, phi)
    x, y = r * np.cos(phi), r * np.sin(phi)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    phik = np.interp(np.linspace(0.0, s[-1], N, endpoint=False), s, phi)
    rk = geometry.radius_function(p, phik)
    X, Y = rk * np.cos(phik), rk * np.sin(phik)
    area, cx, cy = geometry.polygon_area_centroid(X, Y)
    scale = 1.0 / math.sqrt(abs(area) / math.pi)
    return (X - cx) * scale + 0.5 * box, (Y - cy) * scale + 0.5 * box


def checked_initial_nodes(scene: Scene, s: IBSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Initial nodes and their edge lengths, with the checks that need them (ValueError naming
    the argument): the box must hold the vesicle plus the kernel support of both images, and
    the node spacing must not exceed h (docs/ibcheck.md 2)."""
    X, Y = initial_nodes(scene, s.N, s.box)
    extent = max(np.ptp(X), np.ptp(Y))
    if extent + 8 * s.h >= s.box:
        raise ValueError(
            f"box = {s.box} must exceed the vesicle extent {extent:.3g} plus the kernel support "
            f"of both images (8 h = {8 * s.h:.3g})"
        )
    ds = edge_lengths(X, Y)
    if ds.max() > s.h:
        raise ValueError(
            f"N = {s.N} nodes are spaced up to {ds.max():.3g} > h = {s.h:.3g}: fluid would leak "
            f"between nodes; use N >= {int(np.ceil(s.N * ds.max() / s.h))}"
        )
    return X, Y, ds


def spring_constant(
    scene: Scene, settings: IBSettings, ds0: float, p2: float
) -> tuple[float, float, float]:
    """(k_spring, stretch_tol, tension_scale): lambda_L so that the local length error
    eps = |T| / (k_s dL) stays below stretch_tol for tensions up to tension_scale
    (deterministic bound), and, with noise, the thermal rms stretch sqrt(kT / k_s) / dL is below
    it as well (equipartition of one spring, eq. A.7). tension_scale defaults to
    10 + |pretension| + (1 + lambda) |chi| / max(|p_2|, 0.05) + 5/2 (the aligned steady tension,
    docs/model.md "Tension")."""
    tol = settings.stretch_tol or (3e-3 if scene.noise else 1e-3)
    lam = scene.params.lam
    ts = settings.tension_scale
    if ts is None:
        ts = 10.0 + abs(settings.pretension) + (1 + lam) * abs(scene.flow.chi) / max(p2, 0.05)
        ts += 2.5
    if settings.k_spring is not None:
        return float(settings.k_spring), tol, ts
    k = ts / (tol * ds0)
    if scene.noise:
        k = max(k, scene.params.theta / (tol * ds0) ** 2)
    return float(k), tol, ts


def validate(scene: Scene, settings: IBSettings) -> None:
    """Raise ValueError naming the argument for inputs the solver cannot run honestly."""
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a modes.scene.Scene, got {type(scene).__name__}")
    if abs(scene.params.lam - 1.0) > 1e-12:
        raise ValueError(
            f"scene.params.lam = {scene.params.lam}: the single-viscosity FFT Stokes solver "
            "needs viscosity ratio lambda = 1"
        )
    h = settings.h
    if h > 0.25:
        raise ValueError(
            f"n = {settings.n} is too coarse for box = {settings.box}: h = {h:.3g} R but the "
            "4-point kernel (support 4h) needs h <= R/4"
        )


class _Stepper:
    """Forces, Stokes solve and midpoint step for one run."""

    def __init__(self, scene: Scene, s: IBSettings, dL: float, k_s: float) -> None:
        self.n, self.h, self.L = s.n, s.h, s.box
        self.fluid = PeriodicStokes(s.n, s.box, ETA, workers=s.fft_workers)
        self.dL, self.k_s = dL, k_s
        self.lam = scene.params.lam
        self.kT = scene.params.theta if scene.noise else 0.0
        self.centre = 0.5 * s.box
        self.K = s.noise_substeps

    def forces(self, X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return membrane_forces(X, Y, self.dL, self.k_s, KAPPA, True)

    def mobility(self, X, Y, FX, FY):  # noqa: ANN001, ANN201
        u = self.fluid.solve(spread(X, Y, FX, FY, self.n, self.h))
        return interpolate(u, X, Y, self.h)

    def velocity(self, X, Y, chi, wh):  # noqa: ANN001, ANN201
        FX, FY = self.forces(X, Y)
        uh = self.fluid.apply_G(self.fluid.fft(spread(X, Y, FX, FY, self.n, self.h)))
        if wh is not None:
            uh += wh
        UX, UY = interpolate(self.fluid.ifft(uh), X, Y, self.h)
        if chi != 0.0:
            # applied flow, docs/model.md "Applied flow": gamma_dot = chi (1 + lam) / sqrt(2 pi)
            g = chi * (1.0 + self.lam) / SQRT2PI
            UX = UX + g * (X - self.centre)
            UY = UY - g * (Y - self.centre)
        return UX, UY

    def noise(self, rng: np.random.Generator, dt: float):  # noqa: ANN201
        """Transformed thermal grid velocities (w1, w2) of one step (see module docstring)."""
        if self.kT <= 0.0:
            return None, None
        K, n = self.K, self.n
        xi = rng.standard_normal((2 * K, 2, n, n))
        sc = math.sqrt(0.5 * dt / K)
        b1 = self.fluid.fft(xi[:K].sum(axis=0) * sc)
        b2 = self.fluid.fft(xi[K:].sum(axis=0) * sc)
        amp = math.sqrt(2.0 * self.kT) / self.h
        w1 = self.fluid.apply_sqrtG(b1) * (amp / (0.5 * dt))
        w2 = self.fluid.apply_sqrtG(b1 + b2) * (amp / dt)
        return w1, w2

    def step(self, X, Y, t, dt, chi_fn, rng):  # noqa: ANN001, ANN201
        w1, w2 = self.noise(rng, dt)
        U1x, U1y = self.velocity(X, Y, chi_fn(t), w1)
        Xm, Ym = X + 0.5 * dt * U1x, Y + 0.5 * dt * U1y
        U2x, U2y = self.velocity(Xm, Ym, chi_fn(t + 0.5 * dt), w2)
        return X + dt * U2x, Y + dt * U2y

    def stable_dt(self, X: np.ndarray, Y: np.ndarray, iters: int = 60) -> tuple[float, float]:
        """Estimated stable step of the explicit midpoint rule (docs/ibcheck.md 3).

        Power iteration for the largest eigenvalue lam_max of the linearized deterministic
        operator M H (M = J G S the IB mobility at X, H the Hessian of the spring + bending
        energy by a finite difference of the forces); the RK2 stability interval on the negative
        real axis is dt lam_max <= 2, so dt_stable = 2 / lam_max. Also returns the cruder
        formula 2 / (mu0 (4 k_s + 16 kappa / ds^3)) with mu0 the self-mobility of one node
        (the largest spring and bending Hessian eigenvalues of a zigzag, docs/ibcheck.md 3)."""
        rng = np.random.default_rng(12345)
        F0x, F0y = self.forces(X, Y)
        vx, vy = rng.standard_normal(X.size), rng.standard_normal(X.size)
        lam = 0.0
        eps = 1e-6 * self.dL
        for _ in range(iters):
            nv = math.sqrt(np.sum(vx**2 + vy**2) / X.size)
            vx, vy = vx / nv, vy / nv
            Fx, Fy = self.forces(X + eps * vx, Y + eps * vy)
            hx, hy = -(Fx - F0x) / eps, -(Fy - F0y) / eps
            ax, ay = self.mobility(X, Y, hx, hy)
            lam = math.sqrt(np.sum(ax**2 + ay**2) / X.size)
            vx, vy = ax, ay
        ex = np.zeros(X.size)
        ex[0] = 1.0
        mu0 = float(self.mobility(X, Y, ex, np.zeros(X.size))[0][0])
        ds = float(np.mean(edge_lengths(X, Y)))
        formula = 2.0 / (mu0 * (4.0 * self.k_s + 16.0 * KAPPA / ds**3))
        return 2.0 / lam, formula


# ---------------------------------------------------------------------------------------------
# Flow protocol state (threshold reversals evaluated on the measured shape)
# ---------------------------------------------------------------------------------------------
class _Flow:
    def __init__(self, scene: Scene, delta0: float) -> None:
        self.flow = scene.flow
        self.threshold = (
            self.flow.absolute_threshold(delta0)
            if isinstance(self.flow, ThresholdReversal)
            else None
        )
        self.flip = 1.0
        self.armed = False

    def chi(self, t: float) -> float:
        return self.flip * self.flow.chi_at(t)

    def update(self, t: float, X: np.ndarray, Y: np.ndarray) -> None:
        """ThresholdReversal (docs/model.md "Flow protocols"): after t_first, arm once |p_2|
        falls below C_h, and reverse the flow when an armed |p_2| rises through C_h."""
        if self.threshold is None or t < self.flow.t_first:
            return
        a = extract.p2_modulus(X, Y)
        if not self.armed and a < self.threshold:
            self.armed = True
        elif self.armed and a >= self.threshold:
            self.flip = -self.flip
            self.armed = False


# ---------------------------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------------------------
class _Record:
    def __init__(self, M: int) -> None:
        self.M = M
        self.cols: dict[str, list] = {k: [] for k in _COLS}

    def add(self, t, X, Y, chi, dL, k_s) -> None:  # noqa: ANN001
        info = extract.measure(X, Y, self.M, dL, k_s)
        c = self.cols
        c["t"].append(t)
        c["X"].append(X.copy())
        c["Y"].append(Y.copy())
        c["modes"].append(info.modes)
        c["area"].append(info.area)
        c["length"].append(info.length)
        c["R"].append(info.R)
        c["cx"].append(info.centroid[0])
        c["cy"].append(info.centroid[1])
        c["tension"].append(info.tension)
        c["stretch"].append(info.stretch)
        c["angle"].append(info.angle)
        c["chi"].append(chi)

    def arrays(self, N: int) -> dict[str, np.ndarray]:
        c = self.cols
        out = {k: np.asarray(v, dtype=float) for k, v in c.items() if k not in ("X", "Y", "modes")}
        out["X"] = np.asarray(c["X"], dtype=float).reshape(-1, N)
        out["Y"] = np.asarray(c["Y"], dtype=float).reshape(-1, N)
        out["modes"] = np.asarray(c["modes"], dtype=np.complex128).reshape(-1, self.M - 1)
        return out

    @classmethod
    def from_arrays(cls, M: int, a: dict[str, np.ndarray]) -> _Record:
        r = cls(M)
        for k in _COLS:
            r.cols[k] = list(a[k])
        return r


_COLS = (
    "t",
    "X",
    "Y",
    "modes",
    "area",
    "length",
    "R",
    "cx",
    "cy",
    "tension",
    "stretch",
    "angle",
    "chi",
)


def simulate(
    scene: Scene,
    settings: IBSettings | None = None,
    *,
    resume_from: str | None = None,
    progress: bool = False,
    **overrides: Any,
) -> IBResult:
    """Run `scene` with the immersed-boundary method (docs/ibcheck.md).

    settings: an IBSettings; keyword overrides (n=, N=, box=, dt=, save_every=, seed=, ...)
    replace its fields. resume_from: a checkpoint written by an earlier run of the same scene and
    settings; the run continues from it and gives the same numbers as an uninterrupted run.
    Returns an IBResult; an unstable step stops the run with status 1 and a message naming the
    estimated stable dt (never NaN arrays).
    """
    if scene.params.psi > 0 or scene.osmosis is not None:
        # a permeable scene (docs/ibcheck_permeable.md): never run it as impermeable
        if resume_from is not None:
            raise ValueError("resume_from: checkpoints are not supported for permeable scenes")
        from ibcheck.permeable import simulate_permeable

        return simulate_permeable(scene, settings, progress=progress, **overrides)
    settings = replace(settings or IBSettings(), **overrides)
    validate(scene, settings)
    s = settings
    t_end = s.t_end if s.t_end is not None else scene.t_end
    M = s.M if s.M is not None else min(scene.M, s.N // 4)
    if M > s.N // 2 - 2:
        raise ValueError(f"M = {M} needs N >= {2 * M + 4} nodes, got N = {s.N}")

    X, Y, ds = checked_initial_nodes(scene, s)
    p2_0 = extract.p2_modulus(X, Y)
    k_s, tol, tscale = spring_constant(scene, s, float(ds.mean()), p2_0)
    dL = float(ds.mean()) - s.pretension / k_s
    st = _Stepper(scene, s, dL, k_s)
    flow = _Flow(scene, extract.excess_length(geometry.polygon_length(X, Y), 1.0))
    rng = np.random.default_rng(s.seed)

    if resume_from is not None:
        ck = _load_checkpoint(resume_from, scene, s)
        X, Y = ck["X_now"], ck["Y_now"]
        step0, dt, dt_stable, dt_formula = ck["step"], ck["dt"], ck["dt_stable"], ck["dt_formula"]
        rng.bit_generator.state = ck["rng_state"]
        flow.flip, flow.armed = ck["flip"], ck["armed"]
        rec = _Record.from_arrays(M, ck["arrays"])
        nsteps = ck["nsteps"]
    else:
        dt_stable, dt_formula = st.stable_dt(X, Y)
        dt = s.dt if s.dt is not None else s.dt_safety * dt_stable
        nsteps = max(1, int(math.ceil(t_end / dt - 1e-9)))
        dt = t_end / nsteps
        step0 = 0
        rec = _Record(M)
        rec.add(0.0, X, Y, flow.chi(0.0), dL, k_s)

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
    }
    t0 = time.perf_counter()

    def ckpt(path: str, X: np.ndarray, Y: np.ndarray, step: int) -> None:
        _write_checkpoint(
            path, scene, s, rec, X, Y, step, nsteps, dt, dt_stable, dt_formula, rng, flow, info
        )

    X, Y, step, status, message = run_loop(
        st, X, Y, step0, nsteps, dt, dt_stable, flow, rng, rec, s, dL, k_s, progress,
        checkpoint=ckpt,
    )  # fmt: skip
    info["steps_done"] = step
    info["wall_time"] = time.perf_counter() - t0
    return IBResult(
        **rec.arrays(s.N), status=status, message=message, scene=scene, settings=s, info=info
    )


def run_loop(
    st: Any,
    X: np.ndarray,
    Y: np.ndarray,
    step0: int,
    nsteps: int,
    dt: float,
    dt_stable: float,
    flow: _Flow,
    rng: np.random.Generator,
    rec: _Record,
    s: IBSettings,
    dL: float,
    k_s: float,
    progress: bool,
    on_save: Any = None,
    checkpoint: Any = None,
) -> tuple[np.ndarray, np.ndarray, int, int, str]:
    """The stepping loop shared by `simulate` and `ibcheck.permeable.simulate_permeable`:
    step, stop an unstable step with a message naming the estimated stable dt (never NaN),
    update the flow protocol, record every save_every steps (and call on_save(t, X, Y)),
    checkpoint every checkpoint_every steps and on Ctrl-C (checkpoint(path, X, Y, step); without
    a checkpoint callable Ctrl-C propagates). Returns (X, Y, step, status, message)."""
    status, message = STATUS_OK, "ok"
    step = step0
    limit = s.max_step_move * s.h
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=nsteps, initial=step0, unit="step", desc="ibcheck IB steps")
    try:
        while step < nsteps:
            t = step * dt
            Xn, Yn = st.step(X, Y, t, dt, flow.chi, rng)
            move = max(np.max(np.abs(Xn - X)), np.max(np.abs(Yn - Y))) if Xn.size else 0.0
            strain = np.max(np.abs(edge_lengths(Xn, Yn) / dL - 1.0))
            if not (np.isfinite(move) and move <= limit and strain < 0.5):
                status = STATUS_UNSTABLE
                message = (
                    f"unstable at step {step + 1} (t = {t + dt:.6g}): a node moved "
                    f"{move:.3g} (limit {limit:.3g} = {s.max_step_move} h), max stretch "
                    f"{strain:.3g}; dt = {dt:.4g} vs estimated stable dt = {dt_stable:.4g} "
                    f"(use dt <= {s.dt_safety * dt_stable:.4g})"
                )
                break
            X, Y = Xn, Yn
            step += 1
            flow.update(step * dt, X, Y)
            if step % s.save_every == 0 or step == nsteps:
                rec.add(step * dt, X, Y, flow.chi(step * dt), dL, k_s)
                if on_save is not None:
                    on_save(step * dt, X, Y)
            if (checkpoint is not None and s.checkpoint_every and s.checkpoint_path
                    and step % s.checkpoint_every == 0):  # fmt: skip
                checkpoint(s.checkpoint_path, X, Y, step)
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:
        if checkpoint is None:
            raise
        path = s.checkpoint_path or "ibcheck_interrupted.npz"
        checkpoint(path, X, Y, step)
        status, message = STATUS_INTERRUPTED, f"interrupted at step {step}; checkpoint {path}"
    except ValueError as err:  # shape no longer star-shaped about its centroid
        status, message = STATUS_GEOMETRY, f"shape measurement failed at step {step}: {err}"
    finally:
        if bar is not None:
            bar.close()
    if status == STATUS_UNSTABLE and rec.cols["t"][-1] != step * dt:
        try:
            rec.add(step * dt, X, Y, flow.chi(step * dt), dL, k_s)
            if on_save is not None:
                on_save(step * dt, X, Y)
        except ValueError:
            pass
    return X, Y, step, status, message


def _write_checkpoint(
    path, scene, s, rec, X, Y, step, nsteps, dt, dt_stable, dt_formula, rng, flow, info
) -> None:  # noqa: ANN001
    state = {
        "step": step,
        "nsteps": nsteps,
        "dt": dt,
        "dt_stable": dt_stable,
        "dt_formula": dt_formula,
        "rng_state": rng.bit_generator.state,
        "flip": flow.flip,
        "armed": flow.armed,
    }
    res = IBResult(
        **rec.arrays(s.N),
        status=STATUS_INTERRUPTED,
        message=f"checkpoint at step {step}",
        scene=scene,
        settings=s,
        info=info,
    )
    tmp = path + ".tmp"
    res.save(tmp, extra={"X_now": X, "Y_now": Y, "state_json": np.array(json.dumps(state))})
    os.replace(tmp, path)


def _load_checkpoint(path: str, scene: Scene, s: IBSettings) -> dict[str, Any]:
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta_json"]))
        state = json.loads(str(z["state_json"]))
        arrays = {k: z[k] for k in _COLS}
        X, Y = z["X_now"].copy(), z["Y_now"].copy()
    mine = {k: v for k, v in asdict(s).items() if k not in ("checkpoint_path", "checkpoint_every")}
    theirs = {k: v for k, v in meta["settings"].items() if k in mine}
    if mine != theirs:
        diff = sorted(k for k in mine if mine[k] != theirs.get(k))
        raise ValueError(f"resume_from: checkpoint settings differ in {diff}")
    if meta["scene"] is not None and meta["scene"] != json.loads(json.dumps(scene.to_dict())):
        raise ValueError("resume_from: checkpoint was written for a different scene")
    state.update(X_now=X, Y_now=Y, arrays=arrays)
    return state


def resume(path: str, progress: bool = False, **overrides: Any) -> IBResult:
    """Continue the run stored in checkpoint `path` (scene and settings read from it)."""
    res = IBResult.load(path)
    if res.scene is None:
        raise ValueError(f"checkpoint {path} holds no serializable scene; call simulate(...)")
    return simulate(res.scene, res.settings, resume_from=path, progress=progress, **overrides)
