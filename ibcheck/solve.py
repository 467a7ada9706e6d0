"""`ibcheck.simulate`: the immersed-boundary run of a `modes.scene.Scene` (docs/ibcheck.md 3;
permeable scenes: docs/ibcheck_permeable.md).

Units (docs/model.md "Units and groups"): kappa = 1, eta = 1, R0 = 1 (the initial shape is
scaled to area pi), time in tau = eta R0^3 / kappa, kT_2D = scene.params.theta.

The equation (its terms: fluid, thermal noise, applied flow, permeation) is
`ibcheck.dynamics.Dynamics`; the time stepper a scheme of `ibcheck.schemes.SCHEMES`
(explicit "midpoint", the default, or semi-implicit "ros2" / "trap"); this module owns the
run: set-up (ibcheck/setup.py), the stepping loop with its guards, the flow protocol, the
saved record and checkpoints.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, replace
from typing import Any

import numpy as np

from ibcheck import extract
from ibcheck.dynamics import KAPPA, SQRT2PI, Dynamics
from ibcheck.membrane import edge_lengths
from ibcheck.result import (
    _ARRAYS,
    STATUS_GEOMETRY,
    STATUS_INACCURATE,
    STATUS_INTERRUPTED,
    STATUS_OK,
    STATUS_UNSTABLE,
    IBResult,
)
from ibcheck.schemes import make_scheme
from ibcheck.setup import (
    LEGACY,
    IBSettings,
    checked_initial_nodes,
    initial_nodes,
    make_dynamics,
    spring_constant,
    validate,
)
from modes import geometry
from modes.resume_check import checkpoint_differences
from modes.scene import Scene, ThresholdReversal

__all__ = [
    "KAPPA",
    "SQRT2PI",
    "Dynamics",
    "IBSettings",
    "checked_initial_nodes",
    "initial_nodes",
    "resume",
    "simulate",
    "simulate_permeable",
    "spring_constant",
    "validate",
]

DEFAULT_TIME_TOL = 1e-4
#: a deterministic semi-implicit run at the default dt whose local error estimate exceeds
#: time_tol is run again at the step the estimate names, at most this many times (issue 21)
MAX_DT_REFINEMENTS = 3
ROS2_RATE_DT = 0.15


# ---------------------------------------------------------------------------------------------
# Flow protocol state (threshold reversals evaluated on the measured shape)
# ---------------------------------------------------------------------------------------------
class _Flow:
    """The flow protocol of a run: chi(t) with the sign flips of a ThresholdReversal, decided
    on the measured shape by the flow's own reference rule (modes.flows.ThresholdRule: "rearm",
    "rising" or "re", with its dwell; docs/studies.md 5), the same rule the mode model's kernel
    applies."""

    def __init__(self, scene: Scene, delta0: float) -> None:
        self.flow = scene.flow
        thr = isinstance(self.flow, ThresholdReversal)
        self.rule = self.flow.reference_rule(delta0) if thr else None
        self.threshold = self.rule.threshold if thr else None
        self.flip = 1.0
        self.state = self.rule.start(self.flow.t_first) if thr else None
        self.p2_prev: complex | None = None

    @property
    def armed(self) -> bool:
        return bool(self.state.armed) if self.state is not None else False

    def chi(self, t: float) -> float:
        return self.flip * self.flow.chi_at(t)

    def update(self, t: float, X: np.ndarray, Y: np.ndarray) -> None:
        """After t_first, one decision of the rule per step on the complex p_2 at the end and
        the start of the step (docs/model.md "Flow protocols")."""
        if self.rule is None or t < self.flow.t_first:
            return
        p2 = complex(geometry.modes_from_curve(X, Y, 3)[0][0])
        prev = p2 if self.p2_prev is None else self.p2_prev
        reverse, self.state = self.rule.update(self.state, t, p2, prev)
        self.p2_prev = p2
        if reverse:
            self.flip = -self.flip

    def get_state(self) -> dict[str, Any]:
        st = self.state
        p = self.p2_prev
        return {
            "flip": self.flip,
            "armed": bool(st.armed) if st is not None else False,
            "t_last": float(st.t_last) if st is not None else None,
            "p2_prev": None if p is None else [p.real, p.imag],
        }

    def set_state(self, d: dict[str, Any]) -> None:
        self.flip = d["flip"]
        if self.state is not None:
            t_last = d.get("t_last")
            self.state = type(self.state)(
                armed=bool(d["armed"]),
                t_last=self.state.t_last if t_last is None else float(t_last),
            )
            p = d.get("p2_prev")
            self.p2_prev = None if p is None else complex(p[0], p[1])


# ---------------------------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------------------------
class _Record:
    def __init__(self, M: int) -> None:
        self.M = M
        self.cols: dict[str, list] = {k: [] for k in _ARRAYS}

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
        for k in _ARRAYS:
            r.cols[k] = list(a[k])
        return r


def simulate(
    scene: Scene,
    settings: IBSettings | None = None,
    *,
    resume_from: str | None = None,
    progress: bool = False,
    permeation: str = "normal",
    fluid: bool = True,
    **overrides: Any,
) -> IBResult:
    """Run `scene` with the immersed-boundary method (docs/ibcheck.md).

    settings: an IBSettings; keyword overrides (n=, N=, box=, dt=, scheme=, save_every=, seed=,
    ...) replace its fields. A permeable scene (scene.params.psi > 0 and/or scene.osmosis) adds
    the permeation velocity and noise (docs/ibcheck_permeable.md): permeation "normal"
    (default) or "full" (the whole force vector, thesis eq. 5.4); fluid=False drops the fluid
    (permeation + applied flow only). resume_from: a checkpoint written by an earlier run of
    the same scene and settings; the run continues from it and gives the same numbers as an
    uninterrupted run (noise included). Returns an IBResult whose status
    (modes.status.Status) is OK; UNSTABLE (stopped, message naming the estimated stable dt;
    never NaN arrays); INTERRUPTED (checkpoint written); SHAPE_LOST; INACCURATE (a
    deterministic run whose local time-step error estimate exceeded time_tol, message naming
    a dt that would meet it).
    """
    refined_from = list(overrides.pop("_dt_refined_from", []))
    settings = replace(settings or IBSettings(), **overrides)
    s = settings
    dyn, X, Y, (k_s, tol, tscale), delta0 = make_dynamics(scene, s, permeation, fluid)
    t_end = s.t_end if s.t_end is not None else scene.t_end
    M = s.M if s.M is not None else min(scene.M, s.N // 4)
    if M > s.N // 2 - 2:
        raise ValueError(f"M = {M} needs N >= {2 * M + 4} nodes, got N = {s.N}")
    dL = dyn.dL
    flow = _Flow(scene, delta0)
    rng = np.random.default_rng(s.seed)
    permeable = dyn.psi > 0.0 or scene.osmosis is not None
    Pi: list[float] = []
    # the scheme's set-up (ros2: the mobility symbol) always from the initial nodes, so a
    # resumed run is the uninterrupted one
    scheme = make_scheme(s.scheme, dyn, X, Y, **(s.scheme_options or {}))
    if hasattr(scheme, "set_breaks") and hasattr(scene.flow, "known_reversals"):
        scheme.set_breaks(scene.flow.known_reversals(t_end))

    if resume_from is not None:
        ck = _load_checkpoint(resume_from, scene, s, permeation, fluid)
        X, Y = ck["X_now"], ck["Y_now"]
        step0, dt, dt_stable, dt_formula = ck["step"], ck["dt"], ck["dt_stable"], ck["dt_formula"]
        rng.bit_generator.state = ck["rng_state"]
        flow.set_state(ck.get("flow", {"flip": ck["flip"], "armed": ck["armed"]}))
        rec = _Record.from_arrays(M, ck["arrays"])
        if "scheme_state" in ck and hasattr(scheme, "set_state"):
            scheme.set_state(ck["scheme_state"])
        nsteps = ck["nsteps"]
        Pi = list(ck.get("Pi", []))
        err = ck.get("err", {})
        if (step0 % s.save_every == 0 or step0 == nsteps) and rec.cols["t"][-1] != step0 * dt:
            # interrupted between a step and its save: make the save now
            rec.add(step0 * dt, X, Y, flow.chi(step0 * dt), dL, k_s)
            if permeable:
                Pi.append(dyn.pressure(step0 * dt, X, Y))
    else:
        dt_stable, dt_formula = dyn.stable_dt(X, Y)
        dt = s.dt if s.dt is not None else default_dt(scene, s, dt_stable, tscale)
        if s.dt is not None and scheme.info.implicit:
            check_semi_implicit_dt(scene, s, dt, tscale, scheme.accuracy_bound)
        nsteps = max(1, int(math.ceil(t_end / dt - 1e-9)))
        dt = t_end / nsteps
        step0 = 0
        rec = _Record(M)
        rec.add(0.0, X, Y, flow.chi(0.0), dL, k_s)
        if permeable:
            Pi.append(dyn.pressure(0.0, X, Y))
        err = {}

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
        "scheme": s.scheme,
        "delta0": delta0,
    }
    info.update(scheme.setup_info())
    if permeable:
        info.update(psi=dyn.psi, permeation=permeation, fluid=bool(fluid))
    t0 = time.perf_counter()
    on_save = (lambda t, X, Y: Pi.append(dyn.pressure(t, X, Y))) if permeable else None

    def ckpt(path: str, X: np.ndarray, Y: np.ndarray, step: int, rng_state: dict, errs: dict):  # noqa: ANN202
        state = {
            "step": step,
            "nsteps": nsteps,
            "dt": dt,
            "dt_stable": dt_stable,
            "dt_formula": dt_formula,
            "rng_state": rng_state,
            "flip": flow.flip,
            "armed": flow.armed,
            "flow": flow.get_state(),
            "Pi": Pi[: len(rec.cols["t"])],
            "err": errs,
            "permeation": permeation,
            "fluid": bool(fluid),
        }
        if hasattr(scheme, "get_state"):  # the shape its implicit operator was measured on
            state["scheme_state"] = scheme.get_state()
        _write_checkpoint(path, scene, s, rec, X, Y, state, info)

    loop = run_loop(
        scheme, X, Y, step0, nsteps, dt, dt_stable, flow, rng, rec, s, dL, k_s, tol, progress,
        on_save=on_save, checkpoint=ckpt, err=err, dyn=dyn,
    )  # fmt: skip
    X, Y, step, status, message = loop.X, loop.Y, loop.step, loop.status, loop.message
    info.update(loop.info)
    if hasattr(scheme, "stats"):
        info.update(scheme.stats())
    if status == STATUS_OK and not (dyn.kT > 0.0):
        status, message = _accuracy_verdict(s, info, dt)
    elif status == STATUS_OK and dt > scheme.info.thermal_dt_limit * dt_stable:
        # a scheme whose stochastic form under-samples the stiff (node-scale) thermal modes
        # beyond thermal_dt_limit x the explicit step (ROS2: at 10 x the rms spring stretch is
        # 25 % below equipartition, the membrane slack; docs/ibcheck.md 3c;
        # tests/test_ib_schemes.py::test_trap_keeps_the_stiff_modes_equipartition_at_10x)
        lim = scheme.info.thermal_dt_limit
        status = STATUS_INACCURATE
        message = (
            f"thermal run with scheme {s.scheme} at dt = {dt:.4g} = {dt / dt_stable:.3g} x the "
            f"explicit stable step: {s.scheme} damps the stiff thermal modes (equipartition not "
            f"kept beyond {lim:g} x); use scheme='trap' or dt <= {lim * dt_stable:.4g}"
        )
    if permeable:
        info["Pi"] = [float(p) for p in Pi[: len(rec.cols["t"])]]
    info["steps_done"] = step
    info["wall_time"] = time.perf_counter() - t0
    err_now = info.get("local_error_max", math.nan)
    if (status == STATUS_INACCURATE and (s.dt is None or refined_from) and resume_from is None
            and not (dyn.kT > 0.0) and len(refined_from) < MAX_DT_REFINEMENTS
            and (not refined_from or err_now < 0.5 * refined_from[-1][1])):  # fmt: skip
        # the default step must meet the scheme's own accuracy test (issue 21): run again at
        # the step _accuracy_verdict names (0.5 dt time_tol / err), while the estimate keeps
        # falling with dt; the steps tried are recorded in the result
        sug = 0.5 * dt * info["time_tol"] / err_now
        return simulate(scene, replace(s, dt=sug), progress=progress, permeation=permeation,
                        fluid=fluid, _dt_refined_from=[*refined_from, (dt, err_now)])  # fmt: skip
    if refined_from:
        info["dt_default_refined_from"] = [d for d, _ in refined_from]
        info["local_error_of_refined_from"] = [e for _, e in refined_from]
        message += (f" (the default dt {refined_from[0][0]:.4g} had a local error estimate "
                    f"{refined_from[0][1]:.3g} > time_tol; refined to dt = {dt:.4g})")  # fmt: skip
    return IBResult(
        **rec.arrays(s.N), status=status, message=message, scene=scene, settings=s, info=info
    )


def simulate_permeable(
    scene: Scene,
    settings: IBSettings | None = None,
    *,
    permeation: str = "normal",
    fluid: bool = True,
    progress: bool = False,
    **overrides: Any,
) -> IBResult:
    """`simulate` of a permeable scene (docs/ibcheck_permeable.md); kept for existing callers:
    the same run as ibcheck.simulate(scene, settings, permeation=..., fluid=...)."""
    return simulate(
        scene, settings, permeation=permeation, fluid=fluid, progress=progress, **overrides
    )


def default_dt(scene: Scene, s: IBSettings, dt_stable: float, tension_scale: float) -> float:
    """Default time step (docs/ibcheck.md 3b). midpoint: dt_safety x the estimated stable
    step. ros2: from an accuracy criterion, dt = ROS2_RATE_DT / rate_max with rate_max the
    fastest physical linear rate |beta_m E_m(sigma)| (docs/model.md 3) over the modes the run
    resolves and records (m <= min(scene.M, N/4)) at the tensions sigma = +-tension_scale the
    springs were sized for, capped at 1000 x the explicit stable step (trap: the same).
    ROS2_RATE_DT = 0.15 is calibrated on the thesis scene
    (benchmarks/results/ib_semi_implicit_order.json: at n = 64, M = 32 it gives dt = 3.8e-6,
    where |p_2|(t) is within 0.6 % of the converged run)."""
    if s.scheme == "midpoint":
        return s.dt_safety * dt_stable
    return min(ROS2_RATE_DT / physical_rate_max(scene, s, tension_scale), 1000.0 * dt_stable)


def physical_rate_max(scene: Scene, s: IBSettings, tension_scale: float) -> float:
    """The fastest linear rate |beta_m E_m(sigma)| (docs/model.md 3, thesis eq. 2.36) of the
    modes m <= min(scene.M, N/4) at sigma = +-tension_scale (docs/ibcheck.md 3b)."""
    from modes.model import rates

    M = max(2, min(scene.M, s.N // 4))
    lam = scene.params.lam
    return max(float(np.max(np.abs(rates(M, lam, sg)))) for sg in (tension_scale, -tension_scale))


def check_semi_implicit_dt(
    scene: Scene, s: IBSettings, dt: float, tension_scale: float, bound_factor: float
) -> None:
    """ValueError for the dt of a deterministic semi-implicit run above the scheme's accuracy
    bound dt <= bound_factor / rate_max (rate_max of `physical_rate_max`; the schemes' option
    accuracy_bound, default 1): beyond it the fastest mode the run records is not resolved at
    all (docs/ibcheck.md 3b). Thermal runs are not checked: trap samples the equilibrium of
    the linearized modes at any dt (docs/ibcheck.md 3c)."""
    if scene.noise or not math.isfinite(bound_factor):
        return
    bound = bound_factor / physical_rate_max(scene, s, tension_scale)
    if dt > bound:
        raise ValueError(
            f"dt = {dt:.4g} is above the {s.scheme} scheme's accuracy bound: it needs "
            f"0 < dt <= {bound:.4g} (= {bound_factor:g} / the fastest linear rate of the "
            f"recorded modes m <= {max(2, min(scene.M, s.N // 4))}); "
            "scheme_options={'accuracy_bound': inf} runs beyond it (stability studies)"
        )


def _accuracy_verdict(s: IBSettings, info: dict[str, Any], dt: float) -> tuple[int, str]:
    """Status 4 when a deterministic run's largest local error estimate exceeds time_tol
    (docs/ibcheck.md 3b); the suggested dt scales dt by 0.5 tol / err (the measured estimate
    grows like dt^1.3-1.6 over the factors used, so a linear scaling is on the safe side)."""
    tol = s.time_tol if s.time_tol is not None else DEFAULT_TIME_TOL
    info["time_tol"] = tol
    emax = info.get("local_error_max", math.nan)
    if math.isfinite(emax) and emax > tol:
        sug = 0.5 * dt * tol / emax
        return STATUS_INACCURATE, (
            f"time step too coarse for accuracy: local error estimate {emax:.3g} R0 at "
            f"t = {info.get('local_error_t', math.nan):.6g} exceeds time_tol = {tol:.3g}; "
            f"use dt <= {sug:.4g} (dt = {dt:.4g})"
        )
    return STATUS_OK, "ok"


class _Loop:
    """What run_loop returns: final state, steps done, status, message, info entries."""

    def __init__(self, X, Y, step, status, message, info) -> None:  # noqa: ANN001
        self.X, self.Y, self.step, self.status, self.message, self.info = (
            X, Y, step, status, message, info,
        )  # fmt: skip


def run_loop(
    scheme: Any,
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
    stretch_tol: float,
    progress: bool,
    on_save: Any = None,
    checkpoint: Any = None,
    err: dict[str, float] | None = None,
    dyn: Dynamics | None = None,
) -> _Loop:
    """The stepping loop (docs/ibcheck.md 3): step with `scheme`, stop an unstable step with a
    message naming the estimated stable dt (never NaN): non-finite positions, a node moving
    more than max_step_move h, or a local stretch above stretch_guard x stretch_tol (or 50 %);
    for the explicit scheme re-estimate the stable step when the mean spring tension has grown
    by 4x since the last estimate. Update the flow protocol, record every save_every steps
    (and call on_save(t, X, Y)), checkpoint every checkpoint_every steps and on Ctrl-C
    (checkpoint(path, X, Y, step, rng_state, err) with the random state *before* the step not
    yet taken, so a resume redraws exactly its noise); without a checkpoint callable Ctrl-C
    propagates. Tracks the scheme's local error estimate (max and time of the max)."""
    status, message = STATUS_OK, "ok"
    step = step0
    limit = s.max_step_move * s.h
    guard = min(0.5, s.stretch_guard * stretch_tol)
    err = dict(err or {})
    emax = float(err.get("max", -math.inf))
    et = float(err.get("t", math.nan))
    esum = float(err.get("sum", 0.0))
    explicit = not scheme.info.implicit
    t_ref = abs(k_s * (float(np.sum(edge_lengths(X, Y))) / X.size - dL))
    dt_stable_min = dt_stable
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=nsteps, initial=step0, unit="step", desc=f"ibcheck {s.scheme}")
    rng_state = rng.bit_generator.state  # the random state before the step not yet taken
    try:
        while step < nsteps:
            t = step * dt
            Xn, Yn = scheme.step(X, Y, t, dt, flow.chi, rng)
            move = max(np.max(np.abs(Xn - X)), np.max(np.abs(Yn - Y))) if Xn.size else 0.0
            el = edge_lengths(Xn, Yn)
            strain = np.max(np.abs(el / dL - 1.0))
            if not (np.isfinite(move) and move <= limit and strain < guard):
                status = STATUS_UNSTABLE
                hint = (
                    f"use dt <= {s.dt_safety * dt_stable_min:.4g}"
                    if explicit
                    else "the semi-implicit step is not stiffness-limited: reduce dt for the "
                    "physical rates"
                )
                message = (
                    f"unstable at step {step + 1} (t = {t + dt:.6g}): a node moved "
                    f"{move:.3g} (limit {limit:.3g} = {s.max_step_move} h), max stretch "
                    f"{strain:.3g} (guard {guard:.3g} = {s.stretch_guard} x stretch_tol); "
                    f"scheme {s.scheme}, dt = {dt:.4g} vs estimated explicit stable dt = "
                    f"{dt_stable_min:.4g} ({hint})"
                )
                rng.bit_generator.state = rng_state
                break
            X, Y = Xn, Yn
            step += 1
            rng_state = rng.bit_generator.state
            e = scheme.last_error
            if math.isfinite(e):
                esum += e
                if e > emax:
                    emax, et = e, step * dt
            if explicit and dyn is not None:
                t_now = abs(k_s * (float(np.sum(el)) / X.size - dL))
                if t_now > 4.0 * max(t_ref, 1.0):
                    t_ref = t_now
                    dt_stable_min = min(dt_stable_min, dyn.stable_dt(X, Y, iters=30)[0])
            flow.update(step * dt, X, Y)
            if step % s.save_every == 0 or step == nsteps:
                rec.add(step * dt, X, Y, flow.chi(step * dt), dL, k_s)
                if on_save is not None:
                    on_save(step * dt, X, Y)
            if (checkpoint is not None and s.checkpoint_every and s.checkpoint_path
                    and step % s.checkpoint_every == 0):  # fmt: skip
                checkpoint(s.checkpoint_path, X, Y, step, rng.bit_generator.state,
                           {"max": emax, "t": et, "sum": esum})  # fmt: skip
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:
        if checkpoint is None:
            raise
        path = s.checkpoint_path or s.interrupt_path or "ibcheck_interrupted.npz"
        # X, Y are the state after `step` steps; the random state is the one before the step
        # that was interrupted (the draws of an unfinished step are redrawn on resume)
        checkpoint(path, X, Y, step, rng_state, {"max": emax, "t": et, "sum": esum})
        status, message = STATUS_INTERRUPTED, f"interrupted at step {step}; checkpoint {path}"
    except ValueError as exc:  # shape no longer star-shaped about its centroid
        status, message = STATUS_GEOMETRY, f"shape measurement failed at step {step}: {exc}"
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
    info = {
        "local_error_max": emax if math.isfinite(emax) else math.nan,
        "local_error_t": et,
        "local_error_sum": esum,
        "dt_stable_min": dt_stable_min,
    }
    return _Loop(X, Y, step, status, message, info)


def _write_checkpoint(
    path: str,
    scene: Scene,
    s: IBSettings,
    rec: _Record,
    X: np.ndarray,
    Y: np.ndarray,
    state: dict[str, Any],
    info: dict[str, Any],
) -> None:
    res = IBResult(
        **rec.arrays(s.N),
        status=STATUS_INTERRUPTED,
        message=f"checkpoint at step {state['step']}",
        scene=scene,
        settings=s,
        info=info,
    )
    tmp = path + ".tmp"
    res.save(tmp, extra={"X_now": X, "Y_now": Y, "state_json": np.array(json.dumps(state))})
    os.replace(tmp, path)


def _load_checkpoint(
    path: str, scene: Scene, s: IBSettings, permeation: str, fluid: bool
) -> dict[str, Any]:
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        msg = f"resume_from: {path} is not an ibcheck checkpoint (.npz): {exc}"
        raise ValueError(msg) from None
    with z:
        if "state_json" not in z.files or "meta_json" not in z.files:
            raise ValueError(f"resume_from: {path} is not an ibcheck checkpoint (no saved state)")
        meta = json.loads(str(z["meta_json"]))
        state = json.loads(str(z["state_json"]))
        arrays = {k: z[k] for k in _ARRAYS}
        X, Y = z["X_now"].copy(), z["Y_now"].copy()
    skip = (
        "checkpoint_path",
        "checkpoint_every",
        "interrupt_path",
        "max_memory_gib",
        "max_hours",
    )  # where and when to checkpoint, size limits: not the run's physics
    mine = json.loads(json.dumps({k: v for k, v in asdict(s).items() if k not in skip}))
    theirs = {k: v for k, v in {**LEGACY, **meta["settings"]}.items() if k in mine}
    if meta["scene"] is not None:
        mine["scene"], theirs["scene"] = json.loads(json.dumps(scene.to_dict())), meta["scene"]
    diff = checkpoint_differences(theirs, mine)  # each field with both values, one line
    if diff:
        raise ValueError(
            "resume_from: the checkpoint was written with other settings: "
            + "; ".join(diff)
            + " (resume with the checkpoint's values)"
        )
    if state.get("permeation", "normal") != permeation or state.get("fluid", True) != fluid:
        raise ValueError("resume_from: checkpoint was written with other permeation/fluid")
    state.update(X_now=X, Y_now=Y, arrays=arrays)
    return state


def resume(path: str, progress: bool = False, **overrides: Any) -> IBResult:
    """Continue the run stored in checkpoint `path` (scene, settings, permeation read from it)."""
    res = IBResult.load(path)
    if res.scene is None:
        raise ValueError(f"checkpoint {path} holds no serializable scene; call simulate(...)")
    with np.load(path, allow_pickle=False) as z:
        state = json.loads(str(z["state_json"]))
    return simulate(
        res.scene, res.settings, resume_from=path, progress=progress,
        permeation=state.get("permeation", "normal"), fluid=state.get("fluid", True),
        **overrides,
    )  # fmt: skip
