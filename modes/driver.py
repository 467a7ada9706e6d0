"""The kernel driver of `modes.simulate`: the set-up of one run on the numba kernel
(modes/_kernels.py `integrate_chunk`; impermeable, or with the permeation terms of
modes/permeable.py), the chunk loop that draws the noise, tabulates a custom flow, shows
progress, writes checkpoints and honours Ctrl-C (`run_chunks`), and the Result it returns.
Arguments are checked before (modes/checks.py); the status is judged after (modes/judge.py)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from modes import _kernels as K
from modes import checkpoint as _ckpt
from modes import permeable
from modes.flows import Custom
from modes.geometry import excess_length
from modes.integrators import Scheme
from modes.judge import kernel_failure
from modes.model import Coefficients
from modes.result import Result
from modes.scene import Scene
from modes.status import Status

_CHUNK_VALUES = 1 << 21  # complex values per chunk of noise (32 MiB of normals)


def run_kernel(
    scene: Scene,
    scheme: Scheme,
    p0: np.ndarray,
    dt: float | None,
    dt_used: float,
    n_steps: int,
    perm: bool,
    need: float,
    *,
    save_every: int,
    ss: np.random.SeedSequence,
    seed: int | np.random.SeedSequence | None,
    seed_int: int | None,
    project: bool,
    xi: np.ndarray | None,
    progress: bool | None,
    blowup: float,
    fixman: bool,
    checkpoint: str | Path | None,
    checkpoint_every: int,
    resume_from: str | Path | None,
) -> Result:
    """One run of `scheme` on the kernel, n_steps steps of dt_used (dt: the step asked for,
    recorded), from p0; perm: the permeation terms on (need: the Delta the predicted
    shrinkage needs, modes.permeable.validate). Returns the Result with the kernel's status
    (OK, UNSTABLE or INTERRUPTED), not yet judged."""
    method = scheme.name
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
                "seed": _ckpt.seed_record(ss) if rng is not None else None,
                "scene": scene.to_dict()}  # fmt: skip
    saves = {"p": save_p, "t": save_t, "sigma": save_sigma, "sigma_avg": save_savg,
             "chi": save_chi, "delta": save_delta}  # fmt: skip
    if resume_from is not None:
        if seed is None and rng is not None:  # no seed given: continue the checkpoint's
            theirs = _ckpt.read_checkpoint_meta(resume_from)["settings"].get("seed")
            if isinstance(theirs, dict):
                settings["seed"] = theirs
                seed_int = theirs["entropy"] if not theirs.get("spawn_key") else None
        start = _ckpt.read_checkpoint(resume_from, settings, p, st, rev, saves, rng)
    on_chunk = None
    if checkpoint is not None:
        last = [start[0]]

        def on_chunk(n_done: int, isave_: int, nrev_: int, final: bool = False) -> None:
            if final or (checkpoint_every and n_done - last[0] >= checkpoint_every):
                _ckpt.write_checkpoint(checkpoint, settings, n_done, isave_, nrev_, p, st, rev,
                                  saves, rng)  # fmt: skip
                last[0] = n_done

    done: dict[str, int] = {}
    with _ckpt.Interrupt():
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
    if status == Status.OK:
        message = "success"
    elif status == Status.INTERRUPTED:
        message = "interrupted"
    elif pm is not None:
        message, more = permeable.failure_message(scene, scheme, st, float(pm[3][0]), dt_used,
                                                  dmax)  # fmt: skip
        info.update(more)
    else:
        message, more = kernel_failure(scene, scheme, p, st, coef, dt_used, blowup)
        info.update(more)
    reversal = list(rev[: min(nrev, rev.shape[0])]) + flow.known_reversals(scene.t_end)
    chi_saved = save_chi[:isave]
    if isinstance(flow, Custom):
        tt = np.maximum(save_t[:isave] - K._NUDGE * dt_used, 0.0)  # left limits, as the kernel
        chi_saved = np.array([flow.chi_at(t) for t in tt])
    extra: dict[str, Any] = {}
    if pm is not None:
        R = pm[4][:isave].copy()
        extra = permeable.result_arrays(R, pm[5][:isave].copy())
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
    after each good chunk (checkpoints; final=True on an interrupt). A Ctrl-C requested
    through `modes.checkpoint.Interrupt` stops after the current chunk with
    Status.INTERRUPTED. done, if given, receives n_done, the steps completed.
    Returns (status, isave, nrev, wall time of the kernels)."""
    chunk = max(1, min(n_steps, _CHUNK_VALUES // nm))
    empty_xi = np.zeros((0, nm, 2))
    show = progress if progress is not None else n_steps * nm > 3e7
    bar = progress_bar(n_steps, show, desc)
    n0, isave, nrev = start
    status = Status.OK
    stop = _ckpt.Interrupt.active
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
        if status != Status.OK:  # the kernel's code: 0 ok, 1 blow-up (modes/_kernels.py)
            break
        if stop is not None and stop.requested and n0 < n_steps:
            status = Status.INTERRUPTED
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


def progress_bar(total: int, show: bool, desc: str) -> Any:
    """A tqdm bar of `total` steps (realizations when desc names them), or None."""
    if not show:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="step" if "real" not in desc else "run")


def _table(flow: Any, scheme: Scheme, n0: int, ns: int, dt: float) -> np.ndarray:
    """chi of a custom flow at the stage times of steps n0..n0+ns-1 (inside the step by
    K._NUDGE, docs/model.md 8), for the kernel's TABLE flow; empty for the other flows."""
    if not isinstance(flow, Custom):
        return np.zeros((0, 0))
    stages = np.clip(np.array(scheme.stages), K._NUDGE, 1 - K._NUDGE)
    tt = (np.arange(n0, n0 + ns)[:, None] + stages[None, :]) * dt
    return np.vectorize(flow.chi_at, otypes=[float])(tt)
