"""Set-up of an immersed-boundary run: numerical settings, input checks, initial nodes, spring
constant and the run's `Dynamics` (docs/ibcheck.md 2-3; docs/ibcheck_permeable.md).

Units (docs/model.md "Units and groups"): kappa = 1, eta = 1, R0 = 1 (the initial shape is
scaled to area pi), time in tau = eta R0^3 / kappa, kT_2D = scene.params.theta.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ibcheck import extract
from ibcheck.dynamics import Dynamics
from ibcheck.images import IMAGE_MODES
from ibcheck.membrane import edge_lengths
from ibcheck.permeation import check_permeation, osmotic_tension_scale
from ibcheck.schemes import SCHEMES
from ibcheck.stepcontrol import CONTROLLER_OPTIONS, PIController
from modes import geometry
from modes.scene import Scene

NOISE_DRAWS = ("fourier", "grid")
AREA_CORRECTIONS = ("area", "flux", "none")
# the values that reproduce runs made before a field existed (a stored settings dict without it)
LEGACY = {"noise_draw": "grid", "area_correction": "none"}


def settings_from_dict(d: dict[str, Any]) -> IBSettings:
    """IBSettings of a stored settings dict (result file, checkpoint): unknown keys dropped,
    fields it lacks that changed a run's numbers when they were added take their LEGACY
    values, the others their defaults."""
    from dataclasses import fields

    names = {f.name for f in fields(IBSettings)}
    kw = {k: v for k, v in d.items() if k in names}
    for k, v in LEGACY.items():
        kw.setdefault(k, v)
    return IBSettings(**kw)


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
    stretch_guard: a step whose max local stretch exceeds stretch_guard * stretch_tol (and 0.5
    in any case) is called unstable; fft_workers: threads for scipy.fft;
    scheme: time stepper, a name of ibcheck.schemes.SCHEMES ("midpoint", the explicit default;
    "ros2", semi-implicit for deterministic runs; "trap", semi-implicit for thermal runs);
    scheme_options: keyword options of that scheme;
    time_tol: bound on the local time-step error estimate per step (R0) of a deterministic
    run (None: 1e-4 R0; docs/ibcheck.md 3b); a run that exceeds it ends INACCURATE; an
    adaptive run's tolerance (None: 1e-6 R0 deterministic, 1e-4 R0 noisy; 3d);
    interrupt_path: where Ctrl-C writes its checkpoint when checkpoint_path is None;
    images: "periodic" (the FFT solver's periodic array of vesicles), "corrected" (the image
    field removed by ibcheck.images.correction, docs/ibcheck.md 10) or "free" (the Hockney
    free-space solve of ibcheck.images.FreeSpaceStokes, ~4-14x the FFT cost, a reference);
    deterministic runs only;
    noise_draw: how the explicit midpoint rule draws its two thermal increments
    (docs/ibcheck.md 4): "fourier" (default: Fourier coefficients drawn directly,
    PeriodicStokes.increments_hat) or "grid" (white noise on the grid and two forward FFTs, the
    draw of every result made before issue 20; same distribution, other numbers);
    area_correction: "area" (default: a noisy run's polygon is dilated about its centroid after
    each step back to its initial area, the impermeable membrane's constraint, removing the
    stochastic schemes' time-step drift of the area and the thermal random walk of the IB's
    leakage, docs/ibcheck.md 4b), "flux" (dilated so that its area changes by the step's
    quadrature of the continuous IB's area rate: the time-step drift only) or "none" (before
    issue 20); no effect on deterministic, permeable or fluid-free runs.
    Results and checkpoints written before these fields existed load with their LEGACY values.
    max_memory_gib / max_hours: a run whose estimated memory or time (`check_size`) exceeds
    them is refused before any set-up (not compared on resume).

    Step-size control (docs/ibcheck.md 3d; ibcheck/stepcontrol.py): adaptive: None (default)
    = on for the semi-implicit schemes (ros2, trap) when dt is None, off otherwise; True: on
    (dt, if given, is the first step; midpoint: deterministic runs only, dt capped by
    dt_safety x the explicit stable step); False: the fixed step. With it each step is accepted
    when its local error estimate is <= time_tol (R0) and the PI controller sets the next;
    dt_min / dt_max bound the controller's step (None: 1e-3 x the first step; the accuracy
    bound of the semi-implicit schemes, accuracy_bound / the fastest linear rate of the
    recorded modes, also capped by thermal_dt_limit x the explicit step for a thermal run;
    midpoint: dt_safety x the explicit stable step); a step that needs less than dt_min is
    taken at dt_min and the run ends with status INACCURATE; reversal_tol: a threshold reversal
    happens at most this long (tau) after the crossing located inside the step (None: 1e-3 x
    the first step); controller_options: safety, pcoeff, icoeff, factor_min, factor_max of the
    PI controller. Noisy adaptive runs draw their noise from a virtual Brownian tree of the
    seed (ibcheck/brownian.py), so rejected and shortened steps stay on one Brownian path.
    save_dt: an adaptive run saves at the multiples of save_dt (its steps end on them exactly,
    as on known reversals) instead of every save_every accepted steps, so that runs with other
    step sequences (realizations of an ensemble, the other solver of a comparison) share their
    saved times (None: every save_every accepted steps; fixed-step runs ignore it).
    delta_tol: bound on the drift of the excess length of a deterministic impermeable run,
    max over saved frames of |Delta(t) - Delta_0| / max(Delta_0, DELTA_FLOOR) with Delta = L / R
    - 2 pi of the polygon (the springs keep L only to g (sigma - sigma_0), g = (L / R)
    stretch_tol / tension_scale, docs/ibcheck.md 2 caveat (a)); a run above it ends
    INACCURATE naming the stretch_tol that would meet it (docs/ibcheck.md 3, "Status");
    None or inf: not checked (the drift is still recorded in info).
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
    stretch_guard: float = 20.0
    fft_workers: int = 1
    scheme: str = "midpoint"
    scheme_options: dict[str, Any] | None = None
    time_tol: float | None = None
    interrupt_path: str | None = None
    images: str = "periodic"
    max_memory_gib: float = 16.0
    max_hours: float = 48.0
    noise_draw: str = "fourier"
    area_correction: str = "area"
    adaptive: bool | None = None
    dt_min: float | None = None
    dt_max: float | None = None
    reversal_tol: float | None = None
    controller_options: dict[str, float] | None = None
    save_dt: float | None = None
    delta_tol: float | None = 0.1

    def __post_init__(self) -> None:
        for name in ("box", "dt_safety", "pretension", "max_step_move", "stretch_guard",
                     "max_memory_gib", "max_hours"):  # fmt: skip
            _finite(name, getattr(self, name))
        for name in ("dt", "t_end", "k_spring", "stretch_tol", "tension_scale", "time_tol",
                     "dt_min", "dt_max", "reversal_tol", "save_dt"):  # fmt: skip
            v = getattr(self, name)
            if v is not None and _finite(name, v) <= 0:
                raise ValueError(f"{name} must be > 0, got {v!r}")
        dtol = self.delta_tol
        if dtol is not None and not (
            isinstance(dtol, (int, float)) and not isinstance(dtol, bool) and dtol > 0
        ):
            raise ValueError(f"delta_tol must be > 0 (inf or None: not checked), got {dtol!r}")
        for name in ("n", "N", "save_every", "noise_substeps", "fft_workers"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if self.N < 16:
            raise ValueError(f"N (number of membrane nodes) must be >= 16, got {self.N}")
        if self.n < 8:
            raise ValueError(f"n (grid points per side) must be >= 8, got {self.n}")
        if not (self.max_memory_gib > 0 and self.max_hours > 0):
            raise ValueError(f"max_memory_gib and max_hours must be > 0, got "
                             f"{self.max_memory_gib!r}, {self.max_hours!r}")  # fmt: skip
        if self.box <= 0:
            raise ValueError(f"box (L_C / R) must be > 0, got {self.box}")
        if not 0 < self.dt_safety <= 1:
            raise ValueError(f"dt_safety must be in (0, 1], got {self.dt_safety}")
        if self.M is not None and (int(self.M) != self.M or self.M < 2):
            raise ValueError(f"M must be an integer >= 2, got {self.M!r}")
        if self.checkpoint_every < 0:
            raise ValueError(f"checkpoint_every must be >= 0, got {self.checkpoint_every}")
        if self.stretch_guard <= 1:
            raise ValueError(f"stretch_guard must be > 1 (x stretch_tol), got {self.stretch_guard}")
        if self.images not in IMAGE_MODES:
            raise ValueError(f"images must be one of {IMAGE_MODES}, got {self.images!r}")
        if self.noise_draw not in NOISE_DRAWS:
            raise ValueError(f"noise_draw must be one of {NOISE_DRAWS}, got {self.noise_draw!r}")
        if self.area_correction not in AREA_CORRECTIONS:
            raise ValueError(
                f"area_correction must be one of {AREA_CORRECTIONS}, got {self.area_correction!r}"
            )
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {sorted(SCHEMES)}, got {self.scheme!r}")
        if self.scheme_options is not None and not isinstance(self.scheme_options, dict):
            raise ValueError(f"scheme_options must be a dict, got {self.scheme_options!r}")
        if self.adaptive is not None and not isinstance(self.adaptive, bool):
            raise ValueError(f"adaptive must be None, True or False, got {self.adaptive!r}")
        if self.dt_min is not None and self.dt_max is not None and self.dt_min > self.dt_max:
            raise ValueError(f"dt_min = {self.dt_min} must be <= dt_max = {self.dt_max}")
        co = self.controller_options
        if co is not None:
            if not isinstance(co, dict):
                raise ValueError(f"controller_options must be a dict, got {co!r}")
            bad = sorted(set(co) - set(CONTROLLER_OPTIONS))
            if bad:
                known = list(CONTROLLER_OPTIONS)
                raise ValueError(f"controller_options: unknown {bad}; known {known}")
            PIController(**co)  # checks the values (ValueError naming the option)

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
    if settings.images == "free" and scene.noise:
        raise ValueError(
            "images = 'free' is deterministic only (the free-space reference has no thermal "
            "solve); use images='corrected' (FDT-consistent with noise, docs/ibcheck.md 10.8) "
            "or 'periodic'"
        )
    h = settings.h
    if h > 0.25:
        raise ValueError(
            f"n = {settings.n} is too coarse for box = {settings.box}: h = {h:.3g} R but the "
            "4-point kernel (support 4h) needs h <= R/4"
        )


#: peak memory of a run per grid point n^2 (numpy's allocations, set-up and steps), bytes:
#: measured up to 71 deterministic and 171 thermal (midpoint; ros2/trap 84) over the three
#: schemes at n = 128..512 (benchmarks/ib_size_costs.py, results/ib_size_costs.json)
BYTES_PER_POINT = {False: 75.0, True: 175.0}
#: the free-space solve (images="free") works on the doubled grid
FREE_GRID_FACTOR = 4.0
#: bytes per membrane node (the arclength resampling of `initial_nodes`: 32 N samples)
BYTES_PER_NODE = 3000.0
#: floor of one step's time per n^2 log2(n^2): 5.0e-8 s is the smallest measured
#: (results/ib_size_costs.json); the estimate is a lower bound
S_PER_STEP_POINT_LOG = 5.0e-8


def check_size(scene: Scene, s: IBSettings) -> dict[str, float]:
    """Refuse, before any set-up or allocation, a run whose memory (BYTES_PER_POINT n^2 +
    BYTES_PER_NODE N) exceeds s.max_memory_gib, or whose time (at least S_PER_STEP_POINT_LOG
    n^2 log2(n^2) per step, times t_end / dt when dt is given) exceeds s.max_hours: ValueError,
    one line with both estimates (issue 21: n = 100000 died with a MemoryError traceback)."""
    pts = float(s.n) ** 2 * (FREE_GRID_FACTOR if s.images == "free" else 1.0)
    mem = BYTES_PER_POINT[bool(scene.noise)] * pts + BYTES_PER_NODE * s.N
    per_step = S_PER_STEP_POINT_LOG * pts * math.log2(pts)
    t_end = s.t_end if s.t_end is not None else scene.t_end
    steps = math.ceil(t_end / s.dt) if s.dt is not None else None
    total = per_step * steps if steps is not None else per_step
    gib = mem / 2.0**30
    if gib > s.max_memory_gib or total / 3600.0 > s.max_hours:
        when = f", {steps:.3g} steps: at least {total / 3600:.3g} h" if steps else ""
        raise ValueError(
            f"n = {s.n}, N = {s.N}: the run would need about {gib:.3g} GiB and at least "
            f"{per_step:.3g} s per step{when} (limits: max_memory_gib = {s.max_memory_gib:g}, "
            f"max_hours = {s.max_hours:g}); lower n or N, or raise the limits"
        )
    return {"memory_bytes": mem, "seconds_per_step": per_step}


def make_dynamics(
    scene: Scene, s: IBSettings, permeation: str = "normal", fluid: bool = True
) -> tuple[Dynamics, np.ndarray, np.ndarray, tuple[float, float, float], float]:
    """(dynamics, X, Y, (k_spring, stretch_tol, tension_scale), Delta0) of a run's initial
    state, with the input checks (ValueError naming the argument). With permeation and an
    osmotic law, and tension_scale None, the springs are sized for the default tension plus
    the osmotic one (`ibcheck.permeation.osmotic_tension_scale`)."""
    check_size(scene, s)  # before anything is allocated
    check_permeation(scene, permeation)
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
    dyn = Dynamics(
        scene,
        s.n,
        s.box,
        dL,
        k_s,
        s.noise_substeps,
        s.fft_workers,
        permeation,
        fluid,
        s.images,
        noise_draw=s.noise_draw,
        area_correction=s.area_correction,
    )
    dyn.area_ref = float(geometry.polygon_area_centroid(X, Y)[0])
    dyn.setup_noisy_images(X, Y)
    return dyn, X, Y, (k_s, tol, tscale), delta0
