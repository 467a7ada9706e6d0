"""Every check of a run's arguments and sizes, done once before any work (issue 17): the types
and ranges of `simulate`'s arguments (`check_args`, the one place `dt` is checked), the scene
the model can run (`check_scene`: star-shaped, an excess length to conserve, noise and scheme
agreeing), the quasi-circular range (`outside_model`, docs/model.md 2) and the sizes
(`preflight` from M, t_end and dt alone; `estimate_resources` / `check_resources` for the saved
arrays and files)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from modes.defaults import default_fixman, suggest_dt
from modes.geometry import QUASI_CIRCULAR_TOL, excess_length, quasi_circular_error
from modes.integrators import Scheme, get_scheme
from modes.scene import Scene

#: default bound on the memory a run may allocate for its saved arrays (bytes)
MAX_MEMORY = 4 * 2**30


#: a run whose flow reverses more often than this is refused (the list of reversal times)
MAX_REVERSALS = 10**6


#: an initial Delta below this is a circle up to round-off (no excess length to conserve)
MIN_DELTA = 1e-12


#: floors of a run's cost, for `preflight` (docs/performance.md, results/bench_stochastic.json
#: at M = 512: em's kernel alone 7.1 ns per mode and step, the normal draws 22 ns per mode and
#: step): its time estimate is a lower bound of what the kernels take
NS_PER_MODE_STEP = 5.0


NS_PER_MODE_DRAW = 20.0


#: runs estimated longer than this are refused unless max_hours is raised
MAX_HOURS = 48.0


def check_dt(dt: Any, name: str = "dt") -> None:
    """dt None (the default step) or a finite number > 0; TypeError / ValueError naming `name`
    (the command line passes "--dt")."""
    if dt is None:
        return
    if isinstance(dt, bool) or not isinstance(dt, int | float | np.floating | np.integer):
        raise TypeError(f"{name} must be a number, got {dt!r}")
    if not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {dt!r}")


def check_args(
    scene: Scene,
    method: Any,
    dt: Any,
    save_every: Any,
    drift_tol: Any = None,
    max_memory: Any = MAX_MEMORY,
    checkpoint_every: Any = 0,
    max_hours: Any = MAX_HOURS,
    fixman: Any = None,
) -> Scheme:
    """Type and range checks of simulate's arguments (before any work). Returns the scheme."""
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a modes.Scene, got {type(scene).__name__}")
    if not isinstance(method, str):
        raise TypeError(f"method must be a string (one of the schemes), got {method!r}")
    scheme = get_scheme(method)
    check_dt(dt)
    for name, v in (("drift_tol", drift_tol), ("max_memory", max_memory)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float | np.floating
                                                                   | np.integer)):  # fmt: skip
            raise TypeError(f"{name} must be a number, got {v!r}")
    if isinstance(save_every, bool) or int(save_every) != save_every or save_every < 1:
        raise ValueError(f"save_every must be an integer >= 1, got {save_every!r}")
    if drift_tol is not None and not drift_tol > 0:
        raise ValueError(f"drift_tol must be > 0 (or inf to accept any drift), got {drift_tol!r}")
    if not max_memory > 0:
        raise ValueError(f"max_memory must be > 0 bytes, got {max_memory!r}")
    if int(checkpoint_every) != checkpoint_every or checkpoint_every < 0:
        raise ValueError(f"checkpoint_every must be an integer >= 0, got {checkpoint_every!r}")
    if isinstance(max_hours, bool) or not isinstance(max_hours, int | float) or not max_hours > 0:
        raise ValueError(f"max_hours must be a number > 0, got {max_hours!r}")
    if fixman is not None and not isinstance(fixman, bool | np.bool_):
        raise TypeError(f"fixman must be True, False or None (on where it applies), got "
                        f"{fixman!r}")  # fmt: skip
    return scheme


def check_scene(scene: Scene, scheme: Scheme) -> np.ndarray:
    """What the model needs of the scene for this scheme: noise only with a stochastic scheme,
    an initial shape that is star-shaped (its modes describe a curve) and, under the length
    constraint, an excess length to conserve (docs/model.md 2 and 4). Returns the initial
    modes p0."""
    if scene.noise and scheme.kind != "stochastic":
        raise ValueError(
            f"method {scheme.name!r} is deterministic but the scene has noise on; "
            "use one of em, heun, expou, sdeint_ito, sdeint_strat"
        )
    p0 = scene.initial_modes()
    d0 = float(excess_length(p0))
    r_min = quasi_circular_error(p0)[0]
    if not r_min > 0:
        raise ValueError(
            f"the initial shape is not star-shaped: r/R = 1 + p(phi) reaches {r_min:.3g} <= 0, "
            "so its modes p_m describe no curve; lower the initial amplitudes"
        )
    if scene.params.tension is None and not d0 > MIN_DELTA:
        raise ValueError(
            f"Delta (excess length) of the initial shape must be > {MIN_DELTA:g}, got {d0:.3g}: "
            "a circle (axis_ratio = 1) has no excess length, and the length constraint sets "
            "the tension only for a non-circular vesicle"
        )
    return p0


def outside_model(scene: Scene) -> str | None:
    """Why the initial shape is outside the quasi-circular model, or None: its quadratic excess
    length (what the model conserves) differs from the curve's own by more than
    QUASI_CIRCULAR_TOL (docs/model.md 2). `modes run` refuses such a shape unless
    --allow-outside-model; `simulate` runs it (the thesis's elongated b/a = 0.4 study is one,
    docs/studies.md) and records this in Result.info["outside_model"], the message and a
    warning."""
    _, d_quad, d_curve = quasi_circular_error(scene.initial_modes())
    if abs(d_quad - d_curve) <= QUASI_CIRCULAR_TOL * abs(d_curve):
        return None
    return (
        f"the initial shape is outside the quasi-circular model: its quadratic excess length "
        f"Delta = {d_quad:.3g} differs from the curve's {d_curve:.3g} by "
        f"{abs(d_quad - d_curve) / abs(d_curve):.0%} (> {QUASI_CIRCULAR_TOL:.0%}, docs/model.md "
        "2); lower the initial amplitudes, or use ibcheck, which is nonlinear"
    )


def estimate_resources(
    scene: Scene, method: str, dt: float | None = None, save_every: int = 1
) -> dict[str, Any]:
    """What a run will allocate and write, before it runs: the number of steps and of saved
    states, the bytes of the saved arrays (complex p plus five real series per save), the size
    of the CSV files `modes run` writes (about 60 bytes per (t, m) row) and the number of
    flow reversals the protocol lists. dt None: `suggest_dt`."""
    s = get_scheme(method)
    if dt is None:
        dt = scene.t_end / 1000 if s.code is None and s.kind == "deterministic" else (
            suggest_dt(scene, method))  # fmt: skip
    n_steps = max(1, int(round(scene.t_end / dt)))
    n_save = n_steps // save_every + 2
    nm = scene.M - 1
    per_save = nm * 16 + 6 * 8
    n_rev = 0
    period = getattr(scene.flow, "period", None)
    if period is not None and getattr(scene.flow, "waveform", "") == "square":
        n_rev = int(min(2 * scene.t_end / period, 1e18))
    return {
        "dt": float(dt),
        "n_steps": n_steps,
        "n_save": n_save,
        "array_bytes": float(n_save) * per_save + 2.0 * nm * 8 * 6,
        "csv_bytes": float(n_save) * nm * 60 + float(n_save) * 80,
        "n_reversals": n_rev,
    }


def check_resources(
    scene: Scene,
    method: str,
    dt: float | None,
    save_every: int,
    max_memory: float = MAX_MEMORY,
    max_output: float | None = None,
) -> dict[str, Any]:
    """Refuse, before anything is allocated, a run whose saved arrays would exceed max_memory
    bytes (or whose CSV output would exceed max_output bytes, when given), or whose flow lists
    more than MAX_REVERSALS reversal times. ValueError with the numbers and what to change."""
    est = estimate_resources(scene, method, dt, save_every)
    gib = 2.0**30
    if est["array_bytes"] > max_memory:
        raise ValueError(
            f"the run would store {est['n_save']:.3g} states of M - 1 = {scene.M - 1} modes "
            f"({est['n_steps']:.3g} steps of dt = {est['dt']:.3g}, save_every = {save_every}): "
            f"{est['array_bytes'] / gib:.3g} GiB > the limit max_memory = "
            f"{max_memory / gib:.3g} GiB; raise save_every or dt, lower M, or raise max_memory"
        )
    if max_output is not None and est["csv_bytes"] > max_output:
        raise ValueError(
            f"the run would write about {est['csv_bytes'] / gib:.3g} GiB of CSV "
            f"({est['n_save']:.3g} saves x {scene.M - 1} modes) > the limit max_output = "
            f"{max_output / gib:.3g} GiB; raise save_every or dt, or raise the limit"
        )
    if est["n_reversals"] > MAX_REVERSALS:
        raise ValueError(
            f"the flow would reverse {est['n_reversals']:.3g} times in t_end = {scene.t_end:.4g} "
            f"(period {scene.flow.period:.3g}; at most {MAX_REVERSALS:.0e}): the period is "
            "far below any resolvable time; raise period or shorten t_end"
        )
    return est


def preflight(
    scene: Scene,
    method: str,
    dt: float | None,
    save_every: int = 1,
    max_memory: float = MAX_MEMORY,
    max_hours: float = MAX_HOURS,
) -> dict[str, float]:
    """The size check of a run from M, t_end, dt and the method alone, before the initial
    shape, the coefficients or any array is made (issue 21: an M of 1e7 hung in the ellipse's
    set-up). dt None: the default step resolves the largest linear rate, at least
    Gamma_M / 2 = M (M^2 - 3/2) / (4 (1 + lambda)) for any tension above -(M^2 - 3/2) / 2
    (docs/model.md 3), so n_steps >= t_end Gamma_M / 2 / stability (explicit schemes: half the
    limit) or t_end Gamma_M / 2 (exponential ones). Memory: the saved arrays, the set-up's
    arrays (8 M angles, coefficients), the sdeint peers' whole path and G matrix, the scipy
    methods' dense Jacobian and its LU (3 (2(M - 1))^2 doubles). Time: NS_PER_MODE_STEP (+
    NS_PER_MODE_DRAW with noise) per mode and step; the peers' (2(M - 1))^2 G products; for
    bdf/radau one LU of the Jacobian, (2(M - 1))^3 / 3 flops at 10 GFLOP/s. ValueError, one
    line with both estimates and what to change, when either exceeds its limit."""
    s = get_scheme(method)
    M, nm = int(scene.M), int(scene.M) - 1
    gamma_half = M * (M * M - 1.5) / (4.0 * (1.0 + scene.params.lam))  # Gamma_M / 2 (model 3)
    scipy_ode = s.code is None and s.kind == "deterministic"
    if dt is not None:
        n_steps = max(1.0, scene.t_end / dt)
    elif scipy_ode:
        n_steps = 1.0  # adaptive steps: no count known in advance
    else:
        per = 2.0 / s.stability if s.stability is not None else 1.0
        n_steps = max(10.0, min(scene.t_end * gamma_half * per, 1e300))
    n_save = 1001.0 if scipy_ode and dt is None else n_steps / save_every + 2
    mem = n_save * (nm * 16.0 + 48.0) + 8.0 * max(4096, 8 * M) * 8.0 + 12.0 * M * 8.0
    ns = n_steps * nm * (NS_PER_MODE_STEP + (NS_PER_MODE_DRAW if scene.noise else 0.0))
    if s.code is None and not scipy_ode:  # sdeint: the path and dW kept, G (2nm x 2nm)
        mem += 2.0 * n_steps * 2 * nm * 8.0 + 3.0 * (2 * nm) ** 2 * 8.0
        ns = n_steps * (2.0 * nm) ** 2
    if scipy_ode:
        mem += 3.0 * (2 * nm) ** 2 * 8.0
        ns = (2.0 * nm) ** 3 / 3.0 / 10.0
    est = {"n_steps": float(n_steps), "memory_bytes": float(mem), "seconds": ns * 1e-9}
    if mem > max_memory or ns * 1e-9 / 3600.0 > max_hours:
        steps = (f"{n_steps:.3g} steps of dt = {scene.t_end / n_steps:.3g}" if not scipy_ode
                 else "adaptive steps")  # fmt: skip
        raise ValueError(
            f"M = {M}, t_end = {scene.t_end:.4g}, method {method}: {steps} would need about "
            f"{mem / 2.0**30:.3g} GiB and at least {_duration(ns * 1e-9)} (limits: max_memory = "
            f"{max_memory / 2.0**30:.3g} GiB, max_hours = {max_hours:g} h); lower M or t_end, "
            "raise dt or save_every, or raise the limits"
        )
    return est


def _duration(seconds: float) -> str:
    if seconds < 3600:
        return f"{seconds:.3g} s"
    if seconds < 86400 * 365:
        return f"{seconds / 3600:.3g} h"
    return f"{seconds / (86400 * 365.25):.3g} years"


def check_fixman(scene: Scene, method: str, fixman: bool | None, perm: bool) -> bool:
    """The Fixman drift a run adds: None -> `default_fixman` (on wherever it applies,
    docs/stochastic.md 1); True where it does not apply is a ValueError."""
    applies = default_fixman(scene, method, perm)
    if fixman is None:
        return applies
    if fixman and not applies:
        raise ValueError(
            "fixman=True needs method heun or sdeint_strat on an impermeable scene "
            f"with noise and the length constraint (got method {method!r}); use "
            "fixman=None (on where it applies) or False"
        )
    return bool(fixman)
