"""`simulate(scene, method, dt, ...)`: run a scene through the mode model.

The Python layer validates input, draws the random numbers with numpy.random.Generator (one
SeedSequence stream per realization) and hands chunks of steps to the numba kernel in
modes/_kernels.py. The scipy (BDF/Radau) and sdeint peers run the same equations in Python.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import threading
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from modes import _kernels as K
from modes import permeable
from modes.flows import Custom, ThresholdReversal
from modes.geometry import QUASI_CIRCULAR_TOL, excess_length, quasi_circular_error
from modes.integrators import Scheme, get_scheme
from modes.model import Coefficients, rates, steady_tension
from modes.result import Ensemble, Result
from modes.resume_check import checkpoint_differences
from modes.scene import Scene
from modes.status import Status

_SCIPY = {"bdf": "BDF", "radau": "Radau"}
_CHUNK_VALUES = 1 << 21  # complex values per chunk of noise (32 MiB of normals)

#: Result.status codes (modes.result.Result)
# modes' names for the shared statuses (modes.status.Status)
STATUS_OK, STATUS_BLOWUP, STATUS_SOLVER, STATUS_DRIFT, STATUS_INTERRUPTED = (
    Status.OK,
    Status.UNSTABLE,
    Status.FAILED,
    Status.INACCURATE,
    Status.INTERRUPTED,
)
#: default tolerance on the relative drift of the conserved length (Result.delta_drift)
DRIFT_TOL = 0.01
# scipy.integrate.solve_ivp's status codes (not ours): 0 reached the end, 1 a terminal event
_IVP_SUCCESS, _IVP_EVENT = 0, 1
#: default bound on the memory a run may allocate for its saved arrays (bytes)
MAX_MEMORY = 4 * 2**30
#: a run whose flow reverses more often than this is refused (the list of reversal times)
MAX_REVERSALS = 10**6
#: an initial Delta below this is a circle up to round-off (no excess length to conserve)
MIN_DELTA = 1e-12
_CHECKPOINT_FORMAT = "vesicle-modes checkpoint v1"


# --------------------------------------------------------------------------------------------
# step-size helpers
# --------------------------------------------------------------------------------------------
def max_rate(scene: Scene, sigma: float) -> float:
    """Largest linear rate A_m sigma + Gamma_m over m = 2..M (docs/model.md 7)."""
    return float(np.max(rates(scene.M, scene.params.lam, sigma)))


def stable_dt(scene: Scene, method: str, sigma: float) -> float:
    """Predicted stability limit of an explicit scheme on the linear part at tension sigma:
    dt < stability / max rate (docs/model.md 7). inf for schemes without a limit."""
    s = get_scheme(method)
    if s.stability is None:
        return math.inf
    return s.stability / max(max_rate(scene, sigma), 1e-300)


def suggest_dt(scene: Scene, method: str) -> float:
    """A default step: half the predicted explicit limit at the largest tension the scene is
    expected to reach (the initial one, or the steady tension |chi| sets on the initial |p_2|).

    Exponential schemes (etd2, expou) are stable for any step but accurate only while the step
    resolves the fastest rate that the tension feeds back on: they integrate the linear part
    exactly with the tension frozen over the step, and the error of that freezing in mode m
    grows with (A_m sigma + Gamma_m) dt. Their default is the accuracy criterion
    dt * max_m |A_m sigma_hi + Gamma_m| = 1 (docs/numerics.md), the same rate bound as the
    explicit schemes' stability. Measured on ExcessInP2(0.0587, seed_amplitude=0.06), steady
    chi = 5, M = 32, t_end = 2: etd2 drifts by 43 % at the former default dt = 1e-3, by 0.11 %
    at this one (3.7e-5; tests/test_drift.py::test_default_etd2_meets_drift_tolerance).
    At most t_end / 10 in every case (at least ten steps)."""
    s = get_scheme(method)
    p0 = scene.initial_modes()
    chi0 = abs(scene.flow.chi)
    sig0 = _initial_tension(scene, p0)
    sig_hi = max(sig0, steady_tension(chi0, max(abs(p0[0]), 1e-12), scene.params.lam))
    if s.stability is not None:
        dt = 0.5 * stable_dt(scene, method, sig_hi)
    else:
        dt = 1.0 / max(max_rate(scene, sig_hi), 1e-300)
    return min(dt, scene.t_end / 10)


def default_project(scene: Scene, method: str) -> bool:
    """Whether `simulate` projects onto the length constraint when project=None: yes for the
    stochastic kernel schemes em and heun on an impermeable scene with the length constraint
    (their noise drifts Delta off at O(dt) per unit time: without it heun at dt = 2e-4, M = 24,
    Theta = 1e-3 triples Delta by t = 20); expou always projects; deterministic schemes keep
    Delta to their order of accuracy and are not projected."""
    s = get_scheme(method)
    return bool(
        scene.noise and s.kind == "stochastic" and s.code is not None
        and scene.params.tension is None and not scene.permeable
    )  # fmt: skip


def default_fixman(scene: Scene, method: str, perm: bool = False) -> bool:
    """Whether the metric (Fixman) drift applies, and so whether `simulate` adds it when
    fixman=None (docs/stochastic.md 1): the Stratonovich schemes heun and sdeint_strat on an
    impermeable scene with noise and the length constraint (perm: the permeation terms on, as
    in `simulate_permeable`). Elsewhere there is no metric weight to cancel (no noise, fixed
    tension) or the correction is not derived (em is Ito; expou samples the plain law without
    it; permeable scenes)."""
    return bool(
        method in ("heun", "sdeint_strat") and scene.noise and not perm
        and not scene.permeable and scene.params.tension is None
    )  # fmt: skip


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


#: floors of a run's cost, for `preflight` (docs/performance.md, results/bench_stochastic.json
#: at M = 512: em's kernel alone 7.1 ns per mode and step, the normal draws 22 ns per mode and
#: step): its time estimate is a lower bound of what the kernels take
NS_PER_MODE_STEP = 5.0
NS_PER_MODE_DRAW = 20.0
#: runs estimated longer than this are refused unless max_hours is raised
MAX_HOURS = 48.0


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


def _initial_tension(scene: Scene, p0: np.ndarray) -> float:
    if scene.params.tension is not None:
        return float(scene.params.tension)
    c = Coefficients.build(scene.M, scene.params.lam)
    return float(K._tension_state(p0, scene.flow.chi_at(0.0), c.A, c.Gamma, c.w, False, 0.0))


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------
def _validate(scene: Scene, scheme: Scheme, dt: float | None, save_every: int) -> np.ndarray:
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a modes.Scene, got {type(scene).__name__}")
    if dt is not None and (not math.isfinite(dt) or dt <= 0):
        raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
    if int(save_every) != save_every or save_every < 1:
        raise ValueError(f"save_every must be an integer >= 1, got {save_every!r}")
    if scene.noise and scheme.kind != "stochastic":
        raise ValueError(
            f"method {scheme.name!r} is deterministic but the scene has noise on; "
            "use one of em, heun, expou, sdeint_ito, sdeint_strat"
        )
    p0 = scene.initial_modes()
    d0 = float(excess_length(p0))
    r_min, d_quad, d_curve = quasi_circular_error(p0)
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


def _check_args(
    scene: Scene,
    method: Any,
    dt: Any,
    save_every: Any,
    drift_tol: Any,
    max_memory: Any,
    checkpoint_every: Any,
) -> Scheme:
    """Type and range checks of simulate's arguments (before any work)."""
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a modes.Scene, got {type(scene).__name__}")
    if not isinstance(method, str):
        raise TypeError(f"method must be a string (one of the schemes), got {method!r}")
    scheme = get_scheme(method)
    for name, v in (("dt", dt), ("drift_tol", drift_tol), ("max_memory", max_memory)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float | np.floating
                                                                   | np.integer)):  # fmt: skip
            raise TypeError(f"{name} must be a number, got {v!r}")
    if dt is not None and (not math.isfinite(dt) or dt <= 0):
        raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
    if isinstance(save_every, bool) or int(save_every) != save_every or save_every < 1:
        raise ValueError(f"save_every must be an integer >= 1, got {save_every!r}")
    if drift_tol is not None and not drift_tol > 0:
        raise ValueError(f"drift_tol must be > 0 (or inf to accept any drift), got {drift_tol!r}")
    if not max_memory > 0:
        raise ValueError(f"max_memory must be > 0 bytes, got {max_memory!r}")
    if int(checkpoint_every) != checkpoint_every or checkpoint_every < 0:
        raise ValueError(f"checkpoint_every must be an integer >= 0, got {checkpoint_every!r}")
    return scheme


# --------------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------------
def simulate(
    scene: Scene,
    method: str = "rk2",
    dt: float | None = None,
    *,
    save_every: int = 1,
    seed: int | np.random.SeedSequence | None = None,
    project: bool | None = None,
    xi: np.ndarray | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-12,
    progress: bool | None = None,
    blowup: float = 4.0,
    drift_tol: float | None = DRIFT_TOL,
    max_memory: float = MAX_MEMORY,
    checkpoint: str | Path | None = None,
    checkpoint_every: int = 0,
    resume_from: str | Path | None = None,
    fixman: bool | None = None,
    max_hours: float = MAX_HOURS,
) -> Result:
    """Integrate `scene` with `method` (see modes.integrators.SCHEMES).

    dt: step (tau); None picks `suggest_dt`. The number of steps is round(t_end / dt) and the
    step actually used, t_end / n_steps, is stored in the result (a reversal time t0 on the
    grid is then exact). save_every: keep every k-th step (and the last). seed: int or
    SeedSequence for the noise. project: restore the length constraint after each step by a
    tension impulse (docs/model.md 7; expou always does); None (default): `default_project`,
    on for em/heun with noise, off otherwise (project=False keeps the unprojected scheme).
    xi: optional standard normals of shape (n_steps, M - 1, 2) to use instead of drawing (the
    same Brownian path across schemes or step sizes). rtol/atol: for the scipy methods.
    blowup: a constrained run whose Delta exceeds blowup * Delta0 is stopped as numerically
    unstable.

    drift_tol: tolerance on the relative drift of the conserved length, Result.delta_drift
    (default 1 %; None or inf: not checked). A run that exceeds it has status 3 and a message
    naming the drift and a step predicted to meet it. Runs at fixed tension conserve no length
    and are not checked. max_memory: bytes the saved arrays may take; a larger run is refused
    before it starts (`check_resources`).
    checkpoint / checkpoint_every: write the state to the .npz file `checkpoint` every
    checkpoint_every steps (rounded up to the kernel's chunks) and on Ctrl-C; resume_from: a
    checkpoint of the same scene and settings, continued bit-identically (kernel schemes only).
    Ctrl-C stops the run at the end of the current chunk with status 4 ("interrupted") and the
    states saved so far (a second Ctrl-C aborts at once). max_hours: a run whose estimated
    time (`preflight`, a lower bound) exceeds it is refused before any set-up, as is one
    above max_memory. fixman: add the metric (Fixman)
    drift -(Theta/2) A_m^2 p_m / sum w A |p|^2 so that the constrained noisy dynamics of heun
    and sdeint_strat sample the plain constrained Boltzmann law instead of the
    sqrt(sum w A |p|^2)-weighted one (docs/stochastic.md 1). None (default): on wherever it
    applies (`default_fixman`: heun or sdeint_strat on an impermeable scene with noise and
    the length constraint), off elsewhere; True where it does not apply is a ValueError;
    False: the uncorrected scheme (the weighted law; the behaviour before the default
    changed). Result.info["fixman"] says which ran. expou needs none: with its exact
    projection it samples the plain law already (measured, docs/stochastic.md 1).

    A permeable scene (psi > 0; docs/permeable.md) runs on the same kernel and peers with the
    permeation terms switched on: every method works, t is in tau0, and the Result carries
    R, area and Pi (modes/permeable.py).
    """
    scheme = _check_args(scene, method, dt, save_every, drift_tol, max_memory, checkpoint_every)
    if isinstance(max_hours, bool) or not isinstance(max_hours, int | float) or not max_hours > 0:
        raise ValueError(f"max_hours must be a number > 0, got {max_hours!r}")
    preflight(scene, method, dt, save_every, max_memory, max_hours)  # before any set-up
    if fixman is not None and not isinstance(fixman, bool | np.bool_):
        raise TypeError(f"fixman must be True, False or None (on where it applies), got "
                        f"{fixman!r}")  # fmt: skip
    if project is None:
        project = default_project(scene, method)
    if (checkpoint is not None or resume_from is not None) and scheme.code is None:
        raise ValueError(f"checkpoint/resume_from: method {method!r} runs in Python (no "
                         "checkpoints); use a kernel scheme")  # fmt: skip
    if scene.permeable:  # psi > 0: shrinking R(t) (modes/permeable.py, docs/permeable.md)
        if checkpoint is not None or resume_from is not None:
            raise ValueError("checkpoint/resume_from: not supported for permeable scenes")
    else:
        _validate(scene, scheme, dt, save_every)
    check_resources(scene, method, dt, save_every, max_memory)
    res = _simulate(scene, method, dt, scene.permeable, save_every=save_every, seed=seed,
                    project=project, xi=xi, rtol=rtol, atol=atol, progress=progress,
                    blowup=blowup, fixman=fixman, checkpoint=checkpoint,
                    checkpoint_every=checkpoint_every, resume_from=resume_from)  # fmt: skip
    res = _judge(res, scheme, drift_tol, rtol)
    why = outside_model(scene)
    if why is not None:  # run, but never silently (issue 21)
        warnings.warn(why, stacklevel=2)
        res.info["outside_model"] = why
        res = dataclasses.replace(res, message=f"{res.message}; warning: {why}")
    return res


def _judge(res: Result, scheme: Scheme, drift_tol: float | None, rtol: float) -> Result:
    """Status from the stated tolerance: a finished run whose conserved length drifted by more
    than drift_tol gets status 3 and a message naming the drift and a step predicted to meet
    the tolerance, from drift ~ dt (first order: conservative for higher-order schemes, and
    what etd2 shows before its asymptotic range: 0.43 -> 0.0206 -> 0.0093 at dt = 1e-3, 3e-4,
    1e-4 on the scene of `suggest_dt`);
    an interrupted run gets its message. The drift and the tolerance go into the result."""
    import dataclasses

    info = dict(res.info)
    tol = None if drift_tol is None or not math.isfinite(drift_tol) else float(drift_tol)
    checked = res.scene.params.tension is None and res.t.size > 1
    drift = res.delta_drift if checked else None
    info.update(drift_tol=tol, drift_checked=bool(checked and tol is not None))
    status, message = res.status, res.message
    sig_seen = info.get("sigma_max_seen")
    if status == STATUS_INTERRUPTED:
        message = (f"interrupted (Ctrl-C) at t = {float(res.t[-1]):.6g} of "
                   f"{res.scene.t_end:.6g}; the states saved up to then are kept")  # fmt: skip
    elif (status == STATUS_OK and scheme.explicit and info.get("project") and sig_seen is not None
          and res.dt > stable_dt(res.scene, scheme.name, sig_seen)):  # fmt: skip
        # the projection holds Delta, so an unstable explicit step does not blow up: it is
        # detected from the step and the largest tension of the run (docs/model.md 7)
        pred = stable_dt(res.scene, scheme.name, sig_seen)
        info.update(sigma_max=sig_seen, predicted_stable_dt=pred)
        status = STATUS_BLOWUP
        message = (
            f"numerical instability: explicit {scheme.name} with projection ran at dt = "
            f"{res.dt:.4g} above its stable step; at the largest tension of the run (sigma = "
            f"{sig_seen:.4g}) the largest linear rate is {max_rate(res.scene, sig_seen):.4g}, "
            f"so the predicted stable step is dt < {scheme.stability:.4g}/rate = {pred:.4g} "
            "(the projection held Delta, the modes are not resolved)"
        )
    elif status == STATUS_OK and checked and tol is not None and not drift <= tol:
        if scheme.code is None and scheme.kind == "deterministic":
            fix = f"a tighter rtol (<= {rtol * tol / max(drift, 1e-300) / 2:.3g})"
        else:
            dt_ok = float(res.dt) * 0.8 * tol / drift
            info["dt_to_meet_drift_tol"] = dt_ok
            fix = f"dt <= {dt_ok:.3g} (predicted from drift ~ dt)"
            if res.scene.noise and scheme.name in ("em", "heun") and not info.get("project"):
                fix += ", or project=True"
        status = STATUS_DRIFT
        message = (
            f"constraint drift: Delta drifted by {100 * drift:.3g} % over the run "
            f"(tolerance {100 * tol:.3g} %, dt = {res.dt:.4g}); use {fix}"
        )
    return dataclasses.replace(res, status=int(status), message=message, info=info,
                               drift_tol=tol)  # fmt: skip


class _Interrupt:
    """Ctrl-C (SIGINT) as a request: the handler only sets `requested`, and the chunk loop
    (`run_chunks`) stops at the end of the current chunk, so the state and the saved arrays are
    consistent. A second Ctrl-C raises KeyboardInterrupt at once. Only in the main thread
    (signals cannot be handled elsewhere); nested uses share the outermost handler."""

    active: _Interrupt | None = None

    def __init__(self) -> None:
        self.requested = False
        self._old: Any = None
        self._installed = False

    def __enter__(self) -> _Interrupt:
        if _Interrupt.active is not None:
            return _Interrupt.active
        if threading.current_thread() is threading.main_thread():
            self._old = signal.getsignal(signal.SIGINT)
            signal.signal(signal.SIGINT, self._handler)
            self._installed = True
            _Interrupt.active = self
        return self

    def _handler(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc: Any) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._old)
            _Interrupt.active = None
            self._installed = False


def simulate_permeable(
    scene: Scene,
    method: str = "rk2",
    dt: float | None = None,
    *,
    max_slope: float = permeable.MAX_SLOPE,
    **kw: Any,
) -> Result:
    """`simulate` with the permeation terms on even at psi = 0 (then it is the impermeable
    model on the permeable branch of the kernel, equal to `simulate` to round-off;
    docs/permeable.md 7). max_slope: the quasi-circular bound of
    `modes.permeable.check_resolvable`. A run whose Delta exceeds blowup * max(Delta0,
    predicted Delta needed) is stopped with status 1."""
    return _simulate(scene, method, dt, True, max_slope=max_slope, **kw)


def _simulate(
    scene: Scene,
    method: str,
    dt: float | None,
    perm: bool,
    *,
    save_every: int = 1,
    seed: int | np.random.SeedSequence | None = None,
    project: bool = False,
    xi: np.ndarray | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-12,
    progress: bool | None = None,
    blowup: float = 4.0,
    max_slope: float = permeable.MAX_SLOPE,
    fixman: bool | None = None,
    checkpoint: str | Path | None = None,
    checkpoint_every: int = 0,
    resume_from: str | Path | None = None,
) -> Result:
    """The run behind `simulate` and `simulate_permeable` (arguments checked there); perm:
    the permeation terms of the kernel on (docs/permeable.md)."""
    scheme = get_scheme(method)
    p0 = _validate(scene, scheme, dt, save_every)
    applies = default_fixman(scene, method, perm)
    if fixman is None:  # the default: on wherever it applies (docs/stochastic.md 1)
        fixman = applies
    elif fixman and not applies:
        raise ValueError(
            "fixman=True needs method heun or sdeint_strat on an impermeable scene "
            f"with noise and the length constraint (got method {method!r}); use "
            "fixman=None (on where it applies) or False"
        )
    fixman = bool(fixman)
    need = permeable.validate(scene, max_slope) if perm else 0.0
    if scheme.code is None and scheme.kind == "deterministic":
        return _simulate_scipy(scene, scheme, p0, dt, save_every, rtol, atol, perm)
    if dt is None:
        dt = suggest_dt(scene, method)
    n_steps = max(1, int(round(scene.t_end / dt)))
    dt_used = scene.t_end / n_steps
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    seed_int = seed if isinstance(seed, int) else None
    if scheme.code is None:
        return _simulate_sdeint(scene, scheme, p0, dt_used, n_steps, save_every, ss, xi,
                                seed_int, perm, fixman)  # fmt: skip

    coef = Coefficients.build(scene.M, scene.params.lam, scene.params.theta if scene.noise else 0)
    nm = scene.M - 1
    has_noise = bool(scene.noise)
    fixed = scene.params.tension is not None
    sigma_fixed = float(scene.params.tension) if fixed else 0.0
    delta0 = float(excess_length(p0))
    flow = scene.flow
    fp = flow.kernel_params(delta0)
    code = flow.code
    if xi is not None:
        xi = np.ascontiguousarray(xi, dtype=np.float64)
        if xi.shape != (n_steps, nm, 2):
            raise ValueError(f"xi must have shape {(n_steps, nm, 2)}, got {xi.shape}")
    rng = np.random.Generator(np.random.PCG64(ss)) if has_noise and xi is None else None

    n_save = n_steps // save_every + (0 if n_steps % save_every == 0 else 1) + 1
    save_p = np.empty((n_save, nm), np.complex128)
    save_t = np.empty(n_save)
    save_sigma = np.empty(n_save)
    save_savg = np.empty(n_save)
    save_chi = np.empty(n_save)
    save_delta = np.empty(n_save)
    chi0 = flow.chi_at(0.0)
    dmax = blowup * max(delta0, need)
    # the permeation term of the kernel: None (impermeable, compiled out) or its data
    pm = permeable.kernel_data(scene, coef, delta0, dmax, n_save) if perm else None
    fx = np.array([0.5 * float(scene.params.theta)]) if fixman else None  # Fixman drift
    save_p[0] = p0
    save_t[0] = 0.0
    save_chi[0] = chi0
    if pm is None:
        save_sigma[0] = K._tension_state(p0, chi0, coef.A, coef.Gamma, coef.w, fixed,
                                         sigma_fixed)  # fmt: skip
    else:
        save_sigma[0] = permeable.initial_tension(p0, chi0, coef, pm)
    save_savg[0] = save_sigma[0]
    save_delta[0] = delta0
    rev = np.zeros(10_000)
    # sign, armed, first_done, sigma*dt since save, t_fail, step of last save, max sigma
    st = np.array([1.0, 0.0, 0.0, 0.0, -1.0, 0.0, save_sigma[0]])

    def chunk_fn(n0: int, ns: int, x: np.ndarray, tab: np.ndarray, isave: int, nrev: int):
        return K.integrate_chunk(
            scheme.code, p, n0, ns, dt_used, coef.A, coef.Gamma, coef.w, coef.b, x,
            has_noise, fixed, sigma_fixed, project, delta0, code, fp, tab, st,
            int(save_every), n_steps, save_p, save_t, save_sigma, save_savg, save_chi,
            save_delta, isave, rev, nrev, blowup, pm, fx,
        )  # fmt: skip

    p = p0.copy()
    start = (0, 1, 0)
    settings = {"method": method, "dt": dt_used, "n_steps": n_steps, "save_every": int(save_every),
                "project": bool(project), "blowup": float(blowup), "noise": has_noise,
                "xi_given": xi is not None, "fixman": fixman,
                "seed": _seed_record(ss) if rng is not None else None,
                "scene": scene.to_dict()}  # fmt: skip
    saves = {"p": save_p, "t": save_t, "sigma": save_sigma, "sigma_avg": save_savg,
             "chi": save_chi, "delta": save_delta}  # fmt: skip
    if resume_from is not None:
        if seed is None and rng is not None:  # no seed given: continue the checkpoint's
            theirs = read_checkpoint_meta(resume_from)["settings"].get("seed")
            if isinstance(theirs, dict):
                settings["seed"] = theirs
                seed_int = theirs["entropy"] if not theirs.get("spawn_key") else None
        start = _read_checkpoint(resume_from, settings, p, st, rev, saves, rng)
    on_chunk = None
    if checkpoint is not None:
        last = [start[0]]

        def on_chunk(n_done: int, isave_: int, nrev_: int, final: bool = False) -> None:
            if final or (checkpoint_every and n_done - last[0] >= checkpoint_every):
                _write_checkpoint(checkpoint, settings, n_done, isave_, nrev_, p, st, rev,
                                  saves, rng)  # fmt: skip
                last[0] = n_done

    done: dict[str, int] = {}
    with _Interrupt():
        status, isave, nrev, wall = run_chunks(
            chunk_fn, n_steps, nm, has_noise, xi, rng, flow, scheme, dt_used, progress,
            f"{scene.name} [{method}{', permeable' if perm else ''}]", start=start,
            on_chunk=on_chunk, done=done,
        )  # fmt: skip

    info: dict[str, Any] = {
        "n_steps": n_steps,
        "dt_requested": dt,
        "wall_time_s": wall,
        "project": bool(project),
        "delta0": delta0,
        "steps_done": done.get("n_done", n_steps),
        "sigma_max_seen": float(st[6]),
        "fixman": bool(fixman),
    }
    if perm:
        info.update(permeable.INFO, delta_needed=need, mobility=scene.params.mobility)
    if resume_from is not None:
        info["resumed_from"] = str(resume_from)
    if checkpoint is not None:
        info["checkpoint"] = str(checkpoint)
    if status == STATUS_OK:
        message = "success"
    elif status == STATUS_INTERRUPTED:
        message = "interrupted"
    elif pm is not None:
        message, more = permeable.failure_message(scene, scheme, st, float(pm[3][0]), dt_used,
                                                  dmax)  # fmt: skip
        info.update(more)
    else:
        t_fail = float(st[4])
        sig = float(K._tension_state(p, flow.chi_at(t_fail), coef.A, coef.Gamma, coef.w,
                                     fixed, sigma_fixed))  # fmt: skip
        sig_max = max(float(st[6]), sig)
        pred = stable_dt(scene, method, sig_max)
        info.update(t_fail=t_fail, sigma_max=sig_max, predicted_stable_dt=pred)
        if scheme.explicit:
            message = (
                f"numerical instability: explicit {method} blew up at t = {t_fail:.6g} with "
                f"dt = {dt_used:.4g}; at the largest tension of the run (sigma = "
                f"{sig_max:.4g}) the largest linear rate is {max_rate(scene, sig_max):.4g}, "
                f"so the predicted stable step is dt < {scheme.stability:.4g}/rate = {pred:.4g}"
            )
        else:
            message = (
                f"amplitudes left the model's range at t = {t_fail:.6g} (Delta > {blowup} "
                f"Delta0 or |p| too large); sigma = {sig:.4g}"
            )
    reversal = list(rev[: min(nrev, rev.shape[0])]) + flow.known_reversals(scene.t_end)
    chi_saved = save_chi[:isave]
    if isinstance(flow, Custom):
        tt = np.maximum(save_t[:isave] - K._NUDGE * dt_used, 0.0)  # left limits, as the kernel
        chi_saved = np.array([flow.chi_at(t) for t in tt])
    extra: dict[str, Any] = {}
    if pm is not None:
        R = pm[4][:isave].copy()
        extra = {"R": R, "area": math.pi * R * R, "Pi": pm[5][:isave].copy()}
    return Result(
        t=save_t[:isave].copy(),
        m=scene.m,
        p=save_p[:isave].copy(),
        sigma=save_sigma[:isave].copy(),
        sigma_avg=save_savg[:isave].copy(),
        chi=chi_saved.copy(),
        delta=save_delta[:isave].copy(),
        reversal_times=np.array(sorted(reversal)),
        status=int(status),
        message=message,
        scene=scene,
        method=method,
        dt=dt_used,
        save_every=int(save_every),
        seed=seed_int,
        info=info,
        **extra,
    )


def simulate_ensemble(
    scene: Scene,
    n_realizations: int,
    method: str = "heun",
    dt: float | None = None,
    *,
    seed: int | None = None,
    progress: bool | None = None,
    **kw: Any,
) -> Ensemble:
    """`n_realizations` runs of `scene`, realization i on stream SeedSequence(seed).spawn(n)[i]
    (so realization i is the same whatever n is). Ctrl-C stops the realization in progress
    (status 4) and returns the realizations run so far."""
    if int(n_realizations) != n_realizations or n_realizations < 1:
        raise ValueError(f"n_realizations must be an integer >= 1, got {n_realizations!r}")
    children = np.random.SeedSequence(seed).spawn(int(n_realizations))
    bar = _progress(len(children), progress if progress is not None else len(children) > 20,
                    "realizations")  # fmt: skip
    out = []
    with _Interrupt() as intr:  # Ctrl-C ends the realization in progress and the ensemble
        for c in children:
            out.append(simulate(scene, method, dt, seed=c, progress=False, **kw))
            if bar is not None:
                bar.update(1)
            if intr.requested:
                break
    if bar is not None:
        bar.close()
    return Ensemble(tuple(out))


# --------------------------------------------------------------------------------------------
# internals
# --------------------------------------------------------------------------------------------
def run_chunks(
    chunk_fn: Any,
    n_steps: int,
    nm: int,
    has_noise: bool,
    xi: np.ndarray | None,
    rng: np.random.Generator | None,
    flow: Any,
    scheme: Scheme,
    dt: float,
    progress: bool | None,
    desc: str,
    start: tuple[int, int, int] = (0, 1, 0),
    on_chunk: Any = None,
    done: dict[str, int] | None = None,
) -> tuple[int, int, int, float]:
    """Drive a numba kernel chunk by chunk (shared by the impermeable and permeable solvers):
    draw each chunk's normals in step order (so the stream does not depend on the chunk size),
    tabulate a custom flow, advance the progress bar, stop at the first failure.
    chunk_fn(n0, ns, xi_chunk, table, isave, nrev) -> (status, isave, nrev).
    start: (first step, isave, nrev) of a resumed run. on_chunk(n_done, isave, nrev[, final])
    after each good chunk (checkpoints; final=True on an interrupt). A Ctrl-C requested through
    `_Interrupt` stops after the current chunk with status STATUS_INTERRUPTED. done, if given,
    receives n_done, the steps completed.
    Returns (status, isave, nrev, wall time of the kernels)."""
    chunk = max(1, min(n_steps, _CHUNK_VALUES // nm))
    empty_xi = np.zeros((0, nm, 2))
    show = progress if progress is not None else n_steps * nm > 3e7
    bar = _progress(n_steps, show, desc)
    n0, isave, nrev = start
    status = STATUS_OK
    stop = _Interrupt.active
    if bar is not None and n0:
        bar.update(n0)
    t_wall = time.perf_counter()
    while n0 < n_steps:
        ns = min(chunk, n_steps - n0)
        if has_noise:
            x = xi[n0 : n0 + ns] if xi is not None else rng.standard_normal((ns, nm, 2))
        else:
            x = empty_xi
        status, isave, nrev = chunk_fn(n0, ns, x, _table(flow, scheme, n0, ns, dt), isave, nrev)
        n0 += ns
        if bar is not None:
            bar.update(ns)
        if status != STATUS_OK:  # the kernel's code: 0 ok, 1 blow-up (modes/_kernels.py)
            break
        if stop is not None and stop.requested and n0 < n_steps:
            status = STATUS_INTERRUPTED
            if on_chunk is not None:
                on_chunk(n0, isave, nrev, True)
            break
        if on_chunk is not None:
            on_chunk(n0, isave, nrev)
    if bar is not None:
        bar.close()
    if done is not None:
        done["n_done"] = n0
    return status, isave, nrev, time.perf_counter() - t_wall


def _write_checkpoint(
    path: str | Path,
    settings: dict[str, Any],
    n_done: int,
    isave: int,
    nrev: int,
    p: np.ndarray,
    st: np.ndarray,
    rev: np.ndarray,
    saves: dict[str, np.ndarray],
    rng: np.random.Generator | None,
) -> None:
    """The whole state of a kernel run after n_done steps, as one .npz without pickles,
    written to a temporary file and renamed (a kill never leaves a half-written checkpoint)."""
    meta = {"format": _CHECKPOINT_FORMAT, "settings": settings, "n_done": n_done,
            "isave": isave, "nrev": nrev,
            "rng_state": rng.bit_generator.state if rng is not None else None}  # fmt: skip
    arrays = {f"save_{k}": v[:isave] for k, v in saves.items()}
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, p=p, st=st, rev=rev[: min(nrev, rev.shape[0])],
                 meta_json=np.array(json.dumps(meta, default=_json_num)), **arrays)  # fmt: skip
    os.replace(tmp, path)


def _json_num(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"cannot store {type(x).__name__} in a checkpoint")


def read_checkpoint_meta(path: str | Path) -> dict[str, Any]:
    """The metadata of a modes checkpoint; ValueError (one line) if `path` is not one."""
    import zipfile

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"resume_from: {str(path)!r} does not exist or is not a file")
    if not zipfile.is_zipfile(p):
        raise ValueError(f"resume_from: {str(path)!r} is not a modes checkpoint (.npz)")
    try:
        with np.load(p, allow_pickle=False) as z:
            meta = json.loads(str(z["meta_json"]))
    except (KeyError, ValueError, OSError) as e:
        raise ValueError(f"resume_from: {str(path)!r} is not a modes checkpoint ({e})") from None
    if not isinstance(meta, dict) or meta.get("format") != _CHECKPOINT_FORMAT:
        raise ValueError(f"resume_from: {str(path)!r} is not a modes checkpoint")
    return meta


def _read_checkpoint(
    path: str | Path,
    settings: dict[str, Any],
    p: np.ndarray,
    st: np.ndarray,
    rev: np.ndarray,
    saves: dict[str, np.ndarray],
    rng: np.random.Generator | None,
) -> tuple[int, int, int]:
    """Fill the run's state from checkpoint `path` (refused unless it was written by a run of
    the same scene and settings). Returns (first step, isave, nrev)."""
    meta = read_checkpoint_meta(path)
    mine = json.loads(json.dumps(settings, default=_json_num))
    theirs = meta["settings"]
    diff = checkpoint_differences(theirs, mine)  # modes/resume_check.py
    if diff:
        raise ValueError(
            "resume_from: the checkpoint was written with other settings: "
            + "; ".join(diff)
            + " (resume with the checkpoint's values)"
        )
    with np.load(path, allow_pickle=False) as z:
        p[:] = z["p"]
        st[:] = z["st"]
        r = z["rev"]
        rev[: r.shape[0]] = r
        for k, v in saves.items():
            a = z[f"save_{k}"]
            v[: a.shape[0]] = a
    if rng is not None:
        rng.bit_generator.state = meta["rng_state"]
    return int(meta["n_done"]), int(meta["isave"]), int(meta["nrev"])


def _seed_record(ss: np.random.SeedSequence) -> dict[str, Any]:
    """What a checkpoint stores of the noise seed (an int seed is its entropy)."""
    return {"entropy": ss.entropy, "spawn_key": [int(k) for k in ss.spawn_key]}


def _progress(total: int, show: bool, desc: str) -> Any:
    if not show:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="step" if "real" not in desc else "run")


def _table(flow: Any, scheme: Scheme, n0: int, ns: int, dt: float) -> np.ndarray:
    if not isinstance(flow, Custom):
        return np.zeros((0, 0))
    stages = np.clip(np.array(scheme.stages), K._NUDGE, 1 - K._NUDGE)
    tt = (np.arange(n0, n0 + ns)[:, None] + stages[None, :]) * dt
    return np.vectorize(flow.chi_at, otypes=[float])(tt)


def _drift_real(scene: Scene, coef: Coefficients, fixed: bool, sigma_fixed: float):
    """f(y, t) of the real form y = (Re p, Im p) and the tension (docs/model.md 4)."""
    nm = scene.M - 1
    A, G, w = coef.A, coef.Gamma, coef.w

    def f(y: np.ndarray, chi: float, t: float = 0.0) -> tuple[np.ndarray, float]:
        p = y[:nm] + 1j * y[nm:]
        if fixed:
            sig = sigma_fixed
        else:
            a2 = np.abs(p) ** 2
            sig = (3 * chi * p[0].real - np.sum(w * G * a2)) / np.sum(w * A * a2)
        d = -(A * sig + G) * p
        d[0] += chi
        return np.concatenate([d.real, d.imag]), sig

    return f


def _breaks(scene: Scene) -> list[float]:
    return [t for t in scene.flow.known_reversals(scene.t_end) if 0 < t < scene.t_end]


def _simulate_scipy(
    scene: Scene,
    scheme: Scheme,
    p0: np.ndarray,
    dt: float | None,
    save_every: int,
    rtol: float,
    atol: float,
    perm: bool = False,
) -> Result:
    """Reference solution by scipy.integrate.solve_ivp (BDF or Radau), split at the known
    reversal times; threshold reversals by terminal events located on the rule's amplitude
    (modes.flows.ThresholdRule, the same decisions as the kernel, in continuous time: "rising"
    is |p_2| >= C and d|p_2|/dt >= 0, armed where d|p_2|/dt turns negative). A rule that
    reverses more than 50 times within 1e-9 t_end (chattering: the flow reverses at every
    instant) stops with status 2. Saved on the grid k * save_every * dt (default t_end/1000).
    perm: the permeable model, state (Re p, Im p, rho) (modes.permeable.drift_real)."""
    from scipy.integrate import solve_ivp

    from modes.flows import RuleState

    nm = scene.M - 1
    fixed = scene.params.tension is not None
    sigma_fixed = float(scene.params.tension) if fixed else 0.0
    coef = Coefficients.build(scene.M, scene.params.lam)
    if perm:
        f = permeable.drift_real(scene, coef)
    else:
        f = _drift_real(scene, coef, fixed, sigma_fixed)
    flow = scene.flow
    thr = isinstance(flow, ThresholdReversal)
    delta0 = float(excess_length(p0))
    rule = flow.reference_rule(delta0) if thr else None
    step = (dt if dt is not None else scene.t_end / 1000) * save_every
    n_out = max(1, int(round(scene.t_end / step)))
    t_eval = np.linspace(0.0, scene.t_end, n_out + 1)
    sign = [1.0]

    def chi_of(t: float) -> float:
        if thr:
            return sign[0] * flow.chi
        return flow.chi_at(t)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        return f(y, chi_of(t), t)[0]

    def jac(t: float, y: np.ndarray) -> np.ndarray:  # numerical Jacobian is fine for M ~ 100
        eps = 1e-7 * max(1.0, float(np.max(np.abs(y))))
        f0 = rhs(t, y)
        J = np.empty((y.size, y.size))
        for i in range(y.size):
            yy = y.copy()
            yy[i] += eps
            J[:, i] = (rhs(t, yy) - f0) / eps
        return J

    def amp(yy: np.ndarray) -> float:  # the rule's amplitude (|p_2| or |Re p_2|)
        return rule.amplitude(complex(yy[0], yy[nm]))  # type: ignore[union-attr]

    def rate(t: float, yy: np.ndarray) -> float:  # d|p_2|^2/dt under the current flow
        d = rhs(t, yy)
        return 2.0 * (yy[0] * d[0] + yy[nm] * d[nm])

    def event(g: Any, direction: float, kind: str) -> Any:
        g.terminal = True
        g.direction = direction
        g.kind = kind
        return g

    def rule_events(state: RuleState, in_dwell: bool) -> list:
        C = rule.threshold  # type: ignore[union-attr]
        if not state.armed:
            if rule.rule == "rising":  # type: ignore[union-attr]
                return [event(lambda t, yy: rate(t, yy), -1.0, "arm")]
            return [event(lambda t, yy: amp(yy) - C, -1.0, "arm")]
        if in_dwell:
            return []
        if rule.rule == "rising":  # type: ignore[union-attr]
            return [event(lambda t, yy: min(amp(yy) - C, rate(t, yy)), 1.0, "rev")]
        return [event(lambda t, yy: amp(yy) - C, 1.0, "rev")]

    def reverse_now(state: RuleState, t: float, yy: np.ndarray) -> bool:
        if not state.armed or t < state.t_last + rule.dwell:  # type: ignore[union-attr]
            return False
        up = rule.rule != "rising" or rate(t, yy) > 0  # type: ignore[union-attr]
        return amp(yy) > rule.threshold * (1 + 1e-12) and up  # type: ignore[union-attr]

    def arm_now(t: float, yy: np.ndarray) -> bool:
        if rule.rule == "rising":  # type: ignore[union-attr]
            return rate(t, yy) < 0
        return amp(yy) < rule.threshold  # type: ignore[union-attr]

    breaks = [0.0] + _breaks(scene) + [scene.t_end]
    if thr:
        breaks = [0.0] + ([flow.t_first] if 0 < flow.t_first < scene.t_end else []) + [scene.t_end]
    y = np.concatenate([p0.real, p0.imag] + ([[1.0]] if perm else []))
    ts, ys, rev = [], [], []
    nfev = 0
    status, message = 0, "success"
    state = RuleState()
    t_wall = time.perf_counter()
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        if thr and a > 0 and a == flow.t_first:
            sign[0] = -sign[0]
            rev.append(a)
            state = rule.start(a)  # type: ignore[union-attr]
        t0 = a
        while t0 < b - 1e-14 * scene.t_end:
            events = None
            t_stop = b
            if thr and (t0 >= flow.t_first or flow.t_first <= 0):
                if flow.t_first <= 0 and not rev:
                    sign[0] = -1.0
                    rev.append(0.0)
                    state = rule.start(0.0)  # type: ignore[union-attr]
                if reverse_now(state, t0, y):
                    sign[0] = -sign[0]
                    rev.append(t0)
                    state = RuleState(False, t0)
                    if len(rev) > 50 and rev[-1] - rev[-51] < 1e-9 * scene.t_end:
                        status = STATUS_SOLVER
                        message = (
                            f"threshold rule {rule.rule!r} chatters at t = {t0:.6g} (50 "  # type: ignore[union-attr]
                            "reversals within 1e-9 t_end); use dwell > 0"
                        )
                        break
                if not state.armed and arm_now(t0, y):
                    state = RuleState(True, state.t_last)
                in_dwell = t0 < state.t_last + rule.dwell  # type: ignore[union-attr]
                if in_dwell and state.armed:
                    t_stop = min(b, state.t_last + rule.dwell)  # type: ignore[union-attr]
                events = rule_events(state, in_dwell)
            te = t_eval[(t_eval >= t0) & (t_eval <= t_stop)]
            sol = solve_ivp(rhs, (t0, t_stop), y, method=_SCIPY[scheme.name], t_eval=te,
                            rtol=rtol, atol=atol, jac=jac, events=events or None)  # fmt: skip
            nfev += sol.nfev
            if sol.status < _IVP_SUCCESS:  # scipy's solve_ivp codes: < 0 failed
                status, message = STATUS_SOLVER, f"scipy {scheme.name}: {sol.message}"
                break
            if len(sol.t):
                ts.append(sol.t)
                ys.append(np.asarray(sol.y).reshape(y.size, -1).T)
            if sol.status == _IVP_EVENT:
                k = next(i for i, te_ in enumerate(sol.t_events) if len(te_))
                te_ = float(sol.t_events[k][0])
                y = sol.y_events[k][0].copy()
                if events[k].kind == "rev":  # type: ignore[index]
                    sign[0] = -sign[0]
                    rev.append(te_)
                    state = RuleState(False, te_)
                else:
                    state = RuleState(True, state.t_last)
                t0 = te_
                continue
            y = sol.y[:, -1].copy()
            t0 = t_stop
        if status:
            break
    t = np.concatenate(ts)
    Y = np.concatenate(ys)
    keep = np.concatenate([[True], np.diff(t) > 1e-15]) if t.size else np.zeros(0, bool)
    t, Y = t[keep], Y[keep]
    p = Y[:, :nm] + 1j * Y[:, nm : 2 * nm]
    if thr:
        sgn = np.ones_like(t)
        for r in rev:
            sgn[t >= r] *= -1
        chi = sgn * flow.chi
    else:
        chi = np.array([flow.chi_at(tt - 1e-12) if tt > 0 else flow.chi_at(0.0) for tt in t])
    extra: dict[str, Any] = {}
    if perm:
        R = Y[:, 2 * nm].copy()
        sig = permeable.tension_series(scene, coef, t, p, R, chi)
        extra = {"R": R, "area": math.pi * R * R, "Pi": _pi_series(scene, t, R)}
    else:
        sig = np.array(
            [f(np.concatenate([pp.real, pp.imag]), c)[1] for pp, c in zip(p, chi, strict=True)]
        )
    return Result(
        t=t, m=scene.m, p=p, sigma=sig, sigma_avg=sig.copy(), chi=chi,
        delta=excess_length(p), reversal_times=np.array(sorted(set(rev))), status=status,
        message=message, scene=scene, method=scheme.name, dt=dt, save_every=save_every,
        seed=None, info={"nfev": nfev, "rtol": rtol, "atol": atol,
                         "wall_time_s": time.perf_counter() - t_wall, "fixman": False,
                         **(permeable.INFO if perm else {})}, **extra,
    )  # fmt: skip


def sdeint_functions(scene: Scene, fixman: bool = False):
    """(f, G) of the scene's SDE in the real form y = (Re p, Im p) for sdeint:
    dy = f dt + G dB with 2(M-1) standard Brownian motions; the noise is projected by the
    tension (docs/model.md 5): G = (I - (A y)(w y)^T / sum w A y^2) diag(b / sqrt 2).
    fixman: f gains the metric drift -(Theta/2) A^2 y / sum w A y^2, projected as the kernel
    projects it (docs/stochastic.md 1)."""
    if isinstance(scene.flow, ThresholdReversal):
        raise ValueError("the sdeint peers do not support threshold reversals")
    nm = scene.M - 1
    fixed = scene.params.tension is not None
    sigma_fixed = float(scene.params.tension) if fixed else 0.0
    coef = Coefficients.build(scene.M, scene.params.lam, scene.params.theta)
    fr = _drift_real(scene, coef, fixed, sigma_fixed)
    a = np.concatenate([coef.A, coef.A])
    ww = np.concatenate([coef.w, coef.w])
    bb = np.concatenate([coef.b, coef.b]) / math.sqrt(2.0)
    flow = scene.flow

    def f(y: np.ndarray, t: float) -> np.ndarray:
        if not fixman:
            return fr(y, flow.chi_at(t))[0]
        ay = a * y
        wy = ww * y
        fxd = -0.5 * scene.params.theta * a * ay / np.dot(wy, ay)
        return fr(y, flow.chi_at(t))[0] + fxd - ay * (np.dot(wy, fxd) / np.dot(wy, ay))

    def G(y: np.ndarray, t: float) -> np.ndarray:
        if fixed:
            return np.diag(bb)
        ay = a * y
        wy = ww * y
        P = np.eye(2 * nm) - np.outer(ay, wy) / np.dot(wy, ay)
        return P * bb[None, :]

    return f, G


def _simulate_sdeint(
    scene: Scene,
    scheme: Scheme,
    p0: np.ndarray,
    dt: float,
    n_steps: int,
    save_every: int,
    ss: np.random.SeedSequence,
    xi: np.ndarray | None,
    seed_int: int | None,
    perm: bool = False,
    fixman: bool = False,
) -> Result:
    """The peer reference: sdeint.itoEuler / sdeint.stratHeun on the same increments
    (permeable: on y = (Re p, Im p, rho), modes.permeable.sdeint_functions)."""
    import sdeint

    nm = scene.M - 1
    if perm:
        if isinstance(scene.flow, ThresholdReversal):
            raise ValueError("the sdeint peers do not support threshold reversals")
        coef = Coefficients.build(scene.M, scene.params.lam,
                                  scene.params.theta if scene.noise else 0.0)  # fmt: skip
        f, G = permeable.sdeint_functions(scene, coef, scene.flow.chi_at)
    else:
        f, G = sdeint_functions(scene, fixman)
    if xi is None:
        xi = np.random.Generator(np.random.PCG64(ss)).standard_normal((n_steps, nm, 2))
    if not scene.noise:
        xi = np.zeros((n_steps, nm, 2))
    # our complex dW_k = sqrt(dt/2)(xi_k0 + i xi_k1); real B_j increments sqrt(dt) xi
    dW = np.concatenate([xi[:, :, 0], xi[:, :, 1]], axis=1) * math.sqrt(dt)
    tspan = np.linspace(0.0, n_steps * dt, n_steps + 1)
    y0 = np.concatenate([p0.real, p0.imag] + ([[1.0]] if perm else []))
    t_wall = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fn = sdeint.itoEuler if scheme.name == "sdeint_ito" else sdeint.stratHeun
        Y = fn(f, G, y0, tspan, dW=dW)
    wall = time.perf_counter() - t_wall
    idx = np.unique(np.r_[np.arange(0, n_steps + 1, save_every), n_steps])
    p = Y[idx, :nm] + 1j * Y[idx, nm : 2 * nm]
    t = tspan[idx]
    chi = np.array([scene.flow.chi_at(tt) for tt in t])
    from modes.model import tension

    extra: dict[str, Any] = {}
    if perm:
        R = Y[idx, 2 * nm].copy()
        sig = permeable.tension_series(scene, coef, t, p, R, chi)
        extra = {"R": R, "area": math.pi * R * R, "Pi": _pi_series(scene, t, R)}
    else:
        sig = np.asarray(tension(p, chi, scene.params.lam)) if scene.params.tension is None else (
            np.full(t.shape, float(scene.params.tension)))  # fmt: skip
    ok = bool(np.all(np.isfinite(p))) and bool(np.all(np.isfinite(Y[idx])))
    return Result(
        t=t, m=scene.m, p=p, sigma=sig, sigma_avg=sig.copy(), chi=chi, delta=excess_length(p),
        reversal_times=np.array(scene.flow.known_reversals(scene.t_end)),
        status=STATUS_OK if ok else STATUS_BLOWUP,
        message="success" if ok else "sdeint run produced non-finite values", scene=scene,
        method=scheme.name, dt=dt, save_every=save_every, seed=seed_int,
        info={"n_steps": n_steps, "wall_time_s": wall, "fixman": bool(fixman),
              **(permeable.INFO if perm else {})},
        **extra,
    )  # fmt: skip


def _pi_series(scene: Scene, t: np.ndarray, R: np.ndarray) -> np.ndarray:
    law = scene.osmosis
    if law is None:
        return np.zeros_like(t)
    return np.asarray(law.pi_at(t, R), dtype=float) * np.ones_like(t)
