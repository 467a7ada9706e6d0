"""The Python peers of the kernel, on the same equations (modes/equation.py): scipy's
solve_ivp BDF and Radau (the deterministic reference, with threshold reversals located by
events) and sdeint's itoEuler and stratHeun (the stochastic reference, on the same normal
numbers as the kernel). They run the drift and the noise of `Equation.of(scene)`, impermeable
or permeable (docs/model.md 3-6, docs/permeable.md 2)."""

from __future__ import annotations

import math
import time
import warnings
from typing import Any

import numpy as np

from modes import permeable
from modes.equation import Equation
from modes.flows import ThresholdReversal
from modes.geometry import excess_length
from modes.integrators import Scheme
from modes.result import Result
from modes.scene import Scene
from modes.status import Status

_SCIPY = {"bdf": "BDF", "radau": "Radau"}
# scipy.integrate.solve_ivp's status codes (not ours): 0 reached the end, 1 a terminal event
_IVP_SUCCESS, _IVP_EVENT = 0, 1


def _breaks(scene: Scene) -> list[float]:
    """The flow's known reversal times inside (0, t_end), where solve_ivp restarts."""
    return [t for t in scene.flow.known_reversals(scene.t_end) if 0 < t < scene.t_end]


def simulate_scipy(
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
    instant) stops with Status.FAILED. Saved on the grid k * save_every * dt (default
    t_end/1000). The right-hand side is `Equation.drift_real` (docs/model.md 4; perm: the
    permeable model, state (Re p, Im p, rho), docs/model.md 6)."""
    from scipy.integrate import solve_ivp

    from modes.flows import RuleState

    nm = scene.M - 1
    eq = Equation.of(scene, permeable=perm)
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
        return eq.drift_real(y, chi_of(t), t)[0]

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
                        status = Status.FAILED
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
                status, message = Status.FAILED, f"scipy {scheme.name}: {sol.message}"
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
        sig = _permeable_tension(eq, t, p, R, chi)
        extra = permeable.result_arrays(R, _pi_series(scene, t, R))
    else:
        sig = np.array([eq.tension(pp, c) for pp, c in zip(p, chi, strict=True)])
    return Result(
        t=t, m=scene.m, p=p, sigma=sig, sigma_avg=sig.copy(), chi=chi,
        delta=excess_length(p), reversal_times=np.array(sorted(set(rev))), status=status,
        message=message, scene=scene, method=scheme.name, dt=dt, save_every=save_every,
        seed=None, info={"nfev": nfev, "rtol": rtol, "atol": atol,
                         "wall_time_s": time.perf_counter() - t_wall, "fixman": False,
                         **(permeable.INFO if perm else {})}, **extra,
    )  # fmt: skip


def sdeint_functions(scene: Scene, fixman: bool = False) -> tuple[Any, Any]:
    """(f, G) of the scene's SDE in the real form y = (Re p, Im p) (permeable: and rho) for
    sdeint: dy = f dt + G dB with 2(M-1) standard Brownian motions, the drift and the noise
    matrix of `Equation.of(scene)` (docs/model.md 4-6; G: the noise projected by the tension,
    docs/model.md 5). fixman: f gains the metric drift -(Theta/2) A^2 y / sum w A y^2,
    projected as the kernel projects it (docs/stochastic.md 1)."""
    if isinstance(scene.flow, ThresholdReversal):
        raise ValueError("the sdeint peers do not support threshold reversals")
    return Equation.of(scene, fixman=fixman).sdeint_functions(scene.flow.chi_at)


def simulate_sdeint(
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
    """The peer reference: sdeint.itoEuler / sdeint.stratHeun on the same increments, on
    the SDE of `Equation.of(scene)` (`sdeint_functions`; permeable: on y = (Re p, Im p, rho)).
    """
    import sdeint

    if isinstance(scene.flow, ThresholdReversal):
        raise ValueError("the sdeint peers do not support threshold reversals")
    nm = scene.M - 1
    eq = Equation.of(scene, permeable=perm, fixman=fixman)
    f, G = eq.sdeint_functions(scene.flow.chi_at)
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
    extra: dict[str, Any] = {}
    if perm:
        R = Y[idx, 2 * nm].copy()
        sig = _permeable_tension(eq, t, p, R, chi)
        extra = permeable.result_arrays(R, _pi_series(scene, t, R))
    elif eq.sigma_fixed is None:
        sig = np.asarray(eq.tension(p, chi))  # over the saved states at once
    else:
        sig = np.full(t.shape, eq.sigma_fixed)
    ok = bool(np.all(np.isfinite(p))) and bool(np.all(np.isfinite(Y[idx])))
    return Result(
        t=t, m=scene.m, p=p, sigma=sig, sigma_avg=sig.copy(), chi=chi, delta=excess_length(p),
        reversal_times=np.array(scene.flow.known_reversals(scene.t_end)),
        status=Status.OK if ok else Status.UNSTABLE,
        message="success" if ok else "sdeint run produced non-finite values", scene=scene,
        method=scheme.name, dt=dt, save_every=save_every, seed=seed_int,
        info={"n_steps": n_steps, "wall_time_s": wall, "fixman": bool(fixman),
              **(permeable.INFO if perm else {})},
        **extra,
    )  # fmt: skip


def _permeable_tension(
    eq: Equation, t: np.ndarray, p: np.ndarray, R: np.ndarray, chi: np.ndarray
) -> np.ndarray:
    """The deterministic tension at the saved states of a permeable peer run (docs/model.md
    6, `Equation.tension`)."""
    return np.array([eq.tension(pp, c, float(r), tt)
                     for tt, pp, r, c in zip(t, p, R, chi, strict=True)])  # fmt: skip


def _pi_series(scene: Scene, t: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The osmotic pressure Pi(t, R) at the saved states (docs/permeable.md 3; 0 without a
    law)."""
    law = scene.osmosis
    if law is None:
        return np.zeros_like(t)
    return np.asarray(law.pi_at(t, R), dtype=float) * np.ones_like(t)
