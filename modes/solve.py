"""`simulate(scene, method, dt, ...)`: run a scene through the mode model.

The public face of the linear model's run; the work is done by one module per concept
(issue 17):

- modes/checks.py: every argument and size check, once, before any work (`check_args`,
  `check_scene`, `preflight`, `check_resources`);
- modes/defaults.py: the step and options a run takes when not given (`suggest_dt`,
  `stable_dt`, `default_project`, `default_fixman`);
- modes/equation.py: the p_m equations, written once (docs/model.md 3-6);
- modes/driver.py: the numba kernel's run, chunk by chunk (`run_kernel`, `run_chunks`);
- modes/peers.py: the scipy (BDF/Radau) and sdeint peers on the same equations;
- modes/checkpoint.py: checkpoints, resume and Ctrl-C (`Interrupt`);
- modes/judge.py: the status from the stated tolerances (`judge`).

The Python layer validates input and draws the random numbers with numpy.random.Generator
(one SeedSequence stream per realization); the kernel (modes/_kernels.py) takes arrays.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from modes import permeable
from modes.checkpoint import Interrupt, read_checkpoint_meta
from modes.checks import (
    MAX_HOURS,
    MAX_MEMORY,
    NS_PER_MODE_DRAW,
    NS_PER_MODE_STEP,
    check_args,
    check_fixman,
    check_resources,
    check_scene,
    estimate_resources,
    outside_model,
    preflight,
)
from modes.defaults import default_fixman, default_project, max_rate, stable_dt, suggest_dt
from modes.driver import progress_bar, run_kernel
from modes.integrators import Scheme
from modes.judge import DRIFT_TOL, judge
from modes.peers import sdeint_functions, simulate_scipy, simulate_sdeint
from modes.result import Ensemble, Result
from modes.scene import Scene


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
    (default 1 %; None or inf: not checked). A run that exceeds it is INACCURATE, its message
    naming the drift and a step predicted to meet it. Runs at fixed tension conserve no length
    and are not checked. max_memory: bytes the saved arrays may take; a larger run is refused
    before it starts (`check_resources`).
    checkpoint / checkpoint_every: write the state to the .npz file `checkpoint` every
    checkpoint_every steps (rounded up to the kernel's chunks) and on Ctrl-C; resume_from: a
    checkpoint of the same scene and settings, continued bit-identically (kernel schemes only).
    Ctrl-C stops the run at the end of the current chunk, INTERRUPTED, with the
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
    scheme = check_args(scene, method, dt, save_every, drift_tol, max_memory, checkpoint_every,
                        max_hours, fixman)  # fmt: skip
    preflight(scene, method, dt, save_every, max_memory, max_hours)  # before any set-up
    if project is None:
        project = default_project(scene, method)
    if (checkpoint is not None or resume_from is not None) and scheme.code is None:
        raise ValueError(f"checkpoint/resume_from: method {method!r} runs in Python (no "
                         "checkpoints); use a kernel scheme")  # fmt: skip
    if scene.permeable and (checkpoint is not None or resume_from is not None):
        raise ValueError("checkpoint/resume_from: not supported for permeable scenes")
    p0 = check_scene(scene, scheme)
    check_resources(scene, method, dt, save_every, max_memory)
    res = _simulate(scene, scheme, p0, dt, scene.permeable, save_every=save_every, seed=seed,
                    project=project, xi=xi, rtol=rtol, atol=atol, progress=progress,
                    blowup=blowup, fixman=fixman, checkpoint=checkpoint,
                    checkpoint_every=checkpoint_every, resume_from=resume_from)  # fmt: skip
    res = judge(res, scheme, drift_tol, rtol)
    why = outside_model(scene)
    if why is not None:  # run, but never silently (issue 21)
        warnings.warn(why, stacklevel=2)
        res.info["outside_model"] = why
        res = dataclasses.replace(res, message=f"{res.message}; warning: {why}")
    return res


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
    scheme = check_args(scene, method, dt, kw.get("save_every", 1),
                        fixman=kw.get("fixman"))  # fmt: skip
    p0 = check_scene(scene, scheme)
    return _simulate(scene, scheme, p0, dt, True, max_slope=max_slope, **kw)


def _simulate(
    scene: Scene,
    scheme: Scheme,
    p0: np.ndarray,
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
    """The run behind `simulate` and `simulate_permeable` (arguments checked there, p0 the
    checked initial modes): the scipy peers, the sdeint peers or the kernel; perm: the
    permeation terms on (docs/permeable.md)."""
    fixman = check_fixman(scene, scheme.name, fixman, perm)
    need = permeable.validate(scene, max_slope) if perm else 0.0
    if scheme.code is None and scheme.kind == "deterministic":
        return simulate_scipy(scene, scheme, p0, dt, save_every, rtol, atol, perm)
    if dt is None:
        dt = suggest_dt(scene, scheme.name)
    n_steps = max(1, int(round(scene.t_end / dt)))
    dt_used = scene.t_end / n_steps
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    seed_int = seed if isinstance(seed, int) else None
    if scheme.code is None:
        return simulate_sdeint(scene, scheme, p0, dt_used, n_steps, save_every, ss, xi,
                               seed_int, perm, fixman)  # fmt: skip
    return run_kernel(scene, scheme, p0, dt, dt_used, n_steps, perm, need,
                      save_every=save_every, ss=ss, seed=seed, seed_int=seed_int,
                      project=project, xi=xi, progress=progress, blowup=blowup, fixman=fixman,
                      checkpoint=checkpoint, checkpoint_every=checkpoint_every,
                      resume_from=resume_from)  # fmt: skip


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
    (INTERRUPTED) and returns the realizations run so far."""
    if int(n_realizations) != n_realizations or n_realizations < 1:
        raise ValueError(f"n_realizations must be an integer >= 1, got {n_realizations!r}")
    children = np.random.SeedSequence(seed).spawn(int(n_realizations))
    bar = progress_bar(len(children), progress if progress is not None else len(children) > 20,
                       "realizations")  # fmt: skip
    out = []
    with Interrupt() as intr:  # Ctrl-C ends the realization in progress and the ensemble
        for c in children:
            out.append(simulate(scene, method, dt, seed=c, progress=False, **kw))
            if bar is not None:
                bar.update(1)
            if intr.requested:
                break
    if bar is not None:
        bar.close()
    return Ensemble(tuple(out))


__all__ = [
    "DRIFT_TOL",
    "MAX_HOURS",
    "MAX_MEMORY",
    "NS_PER_MODE_DRAW",
    "NS_PER_MODE_STEP",
    "check_resources",
    "default_fixman",
    "default_project",
    "estimate_resources",
    "max_rate",
    "outside_model",
    "preflight",
    "read_checkpoint_meta",
    "sdeint_functions",
    "simulate",
    "simulate_ensemble",
    "simulate_permeable",
    "stable_dt",
    "suggest_dt",
]
