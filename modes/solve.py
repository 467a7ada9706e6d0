"""`simulate(scene, method, dt, ...)`: run a scene through the mode model.

The Python layer validates input, draws the random numbers with numpy.random.Generator (one
SeedSequence stream per realization) and hands chunks of steps to the numba kernel in
modes/_kernels.py. The scipy (BDF/Radau) and sdeint peers run the same equations in Python.
"""

from __future__ import annotations

import math
import time
import warnings
from typing import Any

import numpy as np

from modes import _kernels as K
from modes import permeable
from modes.flows import Custom, ThresholdReversal
from modes.geometry import excess_length
from modes.integrators import Scheme, get_scheme
from modes.model import Coefficients, rates, steady_tension
from modes.result import Ensemble, Result
from modes.scene import Scene

_SCIPY = {"bdf": "BDF", "radau": "Radau"}
_CHUNK_VALUES = 1 << 21  # complex values per chunk of noise (32 MiB of normals)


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
    expected to reach (the initial one, or the steady tension |chi| sets on the initial |p_2|);
    for exponential schemes 1e-3 tau or 1/200 of the run, whichever is smaller."""
    s = get_scheme(method)
    p0 = scene.initial_modes()
    chi0 = abs(scene.flow.chi)
    sig0 = _initial_tension(scene, p0)
    sig_hi = max(sig0, steady_tension(chi0, max(abs(p0[0]), 1e-12), scene.params.lam))
    if s.stability is not None:
        dt = 0.5 * stable_dt(scene, method, sig_hi)
    else:
        dt = min(1e-3, scene.t_end / 200)
    return min(dt, scene.t_end / 10)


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
    if scene.params.tension is None and excess_length(p0) <= 0:
        raise ValueError(
            "Delta (excess length) of the initial shape must be > 0: the length constraint "
            "sets the tension only for a non-circular vesicle"
        )
    return p0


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
    project: bool = False,
    xi: np.ndarray | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-12,
    progress: bool | None = None,
    blowup: float = 4.0,
    fixman: bool = False,
) -> Result:
    """Integrate `scene` with `method` (see modes.integrators.SCHEMES).

    dt: step (tau); None picks `suggest_dt`. The number of steps is round(t_end / dt) and the
    step actually used, t_end / n_steps, is stored in the result (a reversal time t0 on the
    grid is then exact). save_every: keep every k-th step (and the last). seed: int or
    SeedSequence for the noise. project: restore the length constraint after each step by a
    tension impulse (docs/model.md 7; expou always does). xi: optional standard normals of shape
    (n_steps, M - 1, 2) to use instead of drawing (the same Brownian path across schemes or
    step sizes). rtol/atol: for the scipy methods. blowup: a constrained run whose Delta
    exceeds blowup * Delta0 is stopped as numerically unstable. fixman: add the metric
    (Fixman) drift -(Theta/2) A_m^2 p_m / sum w A |p|^2 so that the constrained noisy dynamics
    of heun and sdeint_strat sample the plain constrained Boltzmann law instead of the
    sqrt(sum w A |p|^2)-weighted one (docs/stochastic.md 1; impermeable scenes with noise
    and the length constraint). expou needs none: with its exact projection it samples the
    plain law already (measured, docs/stochastic.md 1).

    A permeable scene (psi > 0; docs/permeable.md) runs on the same kernel and peers with the
    permeation terms switched on: every method works, t is in tau0, and the Result carries
    R, area and Pi (modes/permeable.py).
    """
    return _simulate(scene, method, dt, scene.permeable, save_every=save_every, seed=seed,
                     project=project, xi=xi, rtol=rtol, atol=atol, progress=progress,
                     blowup=blowup, fixman=fixman)  # fmt: skip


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
    fixman: bool = False,
) -> Result:
    scheme = get_scheme(method)
    p0 = _validate(scene, scheme, dt, save_every)
    if fixman and (method not in ("heun", "sdeint_strat") or perm
                   or scene.params.tension is not None or not scene.noise):  # fmt: skip
        raise ValueError(
            "fixman=True needs method heun or sdeint_strat on an impermeable scene "
            f"with noise and the length constraint (got method {method!r})"
        )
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
    status, isave, nrev, wall = run_chunks(
        chunk_fn, n_steps, nm, has_noise, xi, rng, flow, scheme, dt_used, progress,
        f"{scene.name} [{method}{', permeable' if perm else ''}]",
    )  # fmt: skip

    info: dict[str, Any] = {
        "n_steps": n_steps,
        "dt_requested": dt,
        "wall_time_s": wall,
        "project": bool(project),
        "delta0": delta0,
        "fixman": bool(fixman),
    }
    if perm:
        info.update(permeable.INFO, delta_needed=need, mobility=scene.params.mobility)
    if status == 0:
        message = "success"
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
    (so realization i is the same whatever n is)."""
    if int(n_realizations) != n_realizations or n_realizations < 1:
        raise ValueError(f"n_realizations must be an integer >= 1, got {n_realizations!r}")
    children = np.random.SeedSequence(seed).spawn(int(n_realizations))
    bar = _progress(len(children), progress if progress is not None else len(children) > 20,
                    "realizations")  # fmt: skip
    out = []
    for c in children:
        out.append(simulate(scene, method, dt, seed=c, progress=False, **kw))
        if bar is not None:
            bar.update(1)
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
) -> tuple[int, int, int, float]:
    """Drive a numba kernel chunk by chunk (shared by the impermeable and permeable solvers):
    draw each chunk's normals in step order (so the stream does not depend on the chunk size),
    tabulate a custom flow, advance the progress bar, stop at the first failure.
    chunk_fn(n0, ns, xi_chunk, table, isave, nrev) -> (status, isave, nrev).
    Returns (status, isave, nrev, wall time of the kernels)."""
    chunk = max(1, min(n_steps, _CHUNK_VALUES // nm))
    empty_xi = np.zeros((0, nm, 2))
    show = progress if progress is not None else n_steps * nm > 3e7
    bar = _progress(n_steps, show, desc)
    isave, nrev, n0, status = 1, 0, 0, 0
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
        if status != 0:
            break
    if bar is not None:
        bar.close()
    return status, isave, nrev, time.perf_counter() - t_wall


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
    reversal times; threshold reversals by terminal events (rising |p_2| - C_h, armed after
    the falling crossing). Saved on the grid k * save_every * dt (dt default t_end / 1000).
    perm: the permeable model, state (Re p, Im p, rho) (modes.permeable.drift_real)."""
    from scipy.integrate import solve_ivp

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
    C = flow.absolute_threshold(delta0) if thr else 0.0
    step = (dt if dt is not None else scene.t_end / 1000) * save_every
    n_out = max(1, int(round(scene.t_end / step)))
    t_eval = np.linspace(0.0, scene.t_end, n_out + 1)
    sign = [1.0]
    armed = [False]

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

    breaks = [0.0] + _breaks(scene) + [scene.t_end]
    if thr:
        breaks = [0.0] + ([flow.t_first] if 0 < flow.t_first < scene.t_end else []) + [scene.t_end]
    y = np.concatenate([p0.real, p0.imag] + ([[1.0]] if perm else []))
    ts, ys, rev = [], [], []
    nfev = 0
    status, message = 0, "success"
    t_wall = time.perf_counter()
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        if thr and a > 0 and a == flow.t_first:
            sign[0] = -sign[0]
            rev.append(a)
        t0 = a
        while t0 < b - 1e-14 * scene.t_end:
            events = None
            if thr and (t0 >= flow.t_first or flow.t_first <= 0):
                if flow.t_first <= 0 and not rev:
                    sign[0] = -1.0
                    rev.append(0.0)

                def ev(t: float, yy: np.ndarray) -> float:
                    return math.hypot(yy[0], yy[nm]) - C

                ev.terminal = True  # type: ignore[attr-defined]
                ev.direction = 1.0 if armed[0] else -1.0  # type: ignore[attr-defined]
                events = [ev]
            te = t_eval[(t_eval >= t0) & (t_eval <= b)]
            sol = solve_ivp(rhs, (t0, b), y, method=_SCIPY[scheme.name], t_eval=te,
                            rtol=rtol, atol=atol, jac=jac, events=events)  # fmt: skip
            nfev += sol.nfev
            if sol.status < 0:
                status, message = 2, f"scipy {scheme.name}: {sol.message}"
                break
            if len(sol.t):
                ts.append(sol.t)
                ys.append(np.asarray(sol.y).reshape(y.size, -1).T)
            if sol.status == 1:  # event
                te_ = float(sol.t_events[0][0])
                y = sol.y_events[0][0].copy()
                if armed[0]:
                    sign[0] = -sign[0]
                    rev.append(te_)
                armed[0] = not armed[0]
                # step slightly past the event so it is not found again at once
                t0 = te_
                continue
            y = sol.y[:, -1].copy()
            t0 = b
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
                         "wall_time_s": time.perf_counter() - t_wall,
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
        reversal_times=np.array(scene.flow.known_reversals(scene.t_end)), status=0 if ok else 1,
        message="success" if ok else "sdeint run produced non-finite values", scene=scene,
        method=scheme.name, dt=dt, save_every=save_every, seed=seed_int,
        info={"n_steps": n_steps, "wall_time_s": wall, **(permeable.INFO if perm else {})},
        **extra,
    )  # fmt: skip


def _pi_series(scene: Scene, t: np.ndarray, R: np.ndarray) -> np.ndarray:
    law = scene.osmosis
    if law is None:
        return np.zeros_like(t)
    return np.asarray(law.pi_at(t, R), dtype=float) * np.ones_like(t)
