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
from ibcheck.brownian import VirtualBrownianTree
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
from ibcheck.stepcontrol import ControllerState, PIController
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
#: floor of Delta_0 in the excess-length drift measure |Delta - Delta_0| / max(Delta_0, floor)
#: (docs/ibcheck.md 3, "Status"): a near-circle (Delta_0 ~ 0) is judged against 1e-3
DELTA_FLOOR = 1e-3
# the default time_tol of a deterministic adaptive run (docs/ibcheck.md 3d): at 1e-4 R0 per step
# the steps grow to the accuracy bound between reversals and the threshold reversal interval of
# the elongated scene came out 2.3 % short; at 1e-6 its reversal times are within 1.3e-4 t' of
# the converged run (benchmarks/results/ib_adaptive_work_precision.json, _convergence_tp3.json)
DEFAULT_ADAPTIVE_TIME_TOL = 1e-6
ROS2_RATE_DT = 0.15


# ---------------------------------------------------------------------------------------------
# Flow protocol state (threshold reversals evaluated on the measured shape)
# ---------------------------------------------------------------------------------------------
class _Trial:
    """The rule's decision on a candidate step (not yet applied): reverse, the new rule state,
    the measured p_2 and, when the rule's amplitude crosses the threshold upward inside the
    step, theta: the crossing's fraction of the step by linear interpolation (as modes does,
    modes/_kernels.py; None otherwise)."""

    def __init__(self, reverse: bool, state: Any, p2: complex | None, theta: float | None):
        self.reverse, self.state, self.p2, self.theta = reverse, state, p2, theta


class _Flow:
    """The flow protocol of a run: chi(t) with the sign flips of a ThresholdReversal, decided
    on the measured shape by the flow's own reference rule (modes.flows.ThresholdRule: "rearm",
    "rising" or "re", with its dwell; docs/studies.md 5), the same rule the mode model's kernel
    applies. `reversals` lists the threshold flips (time of the step end where each
    happened); `known` the reversals fixed in time (Reversal t0, Periodic square switches,
    ThresholdReversal t_first) before t_end."""

    def __init__(self, scene: Scene, delta0: float, t_end: float | None = None) -> None:
        self.flow = scene.flow
        thr = isinstance(self.flow, ThresholdReversal)
        self.rule = self.flow.reference_rule(delta0) if thr else None
        self.threshold = self.rule.threshold if thr else None
        self.flip = 1.0
        self.state = self.rule.start(self.flow.t_first) if thr else None
        self.p2_prev: complex | None = None
        self.reversals: list[float] = []
        t_end = scene.t_end if t_end is None else t_end
        known = list(self.flow.known_reversals(t_end))
        if thr and self.flow.t_first < t_end:
            known.append(float(self.flow.t_first))
        self.known = sorted(float(x) for x in known)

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
            self.reversals.append(float(t))

    def trial(self, t: float, X: np.ndarray, Y: np.ndarray) -> _Trial:
        """`update`'s decision for a candidate step ending at t with nodes X, Y, without
        applying it (the adaptive loop may shorten the step first, docs/ibcheck.md 3d)."""
        if self.rule is None or t < self.flow.t_first:
            return _Trial(False, self.state, None, None)
        p2 = complex(geometry.modes_from_curve(X, Y, 3)[0][0])
        prev = p2 if self.p2_prev is None else self.p2_prev
        reverse, state = self.rule.update(self.state, t, p2, prev)
        theta = None
        if reverse and self.p2_prev is not None:
            C = self.rule.threshold
            a, b = self.rule.amplitude(prev), self.rule.amplitude(p2)
            if a < C <= b:
                theta = (C - a) / (b - a)
        return _Trial(reverse, state, p2, theta)

    def commit(self, tr: _Trial, t: float) -> None:
        """Apply the decision `tr` of the accepted step ending at t."""
        if tr.p2 is None:
            return
        self.state = tr.state
        self.p2_prev = tr.p2
        if tr.reverse:
            self.flip = -self.flip
            self.reversals.append(float(t))

    def reversal_times(self, t_now: float) -> np.ndarray:
        """The known reversals up to t_now and the threshold flips, sorted."""
        known = [x for x in self.known if x <= t_now]
        return np.array(sorted(known + self.reversals), dtype=float)

    def get_state(self) -> dict[str, Any]:
        st = self.state
        p = self.p2_prev
        return {
            "flip": self.flip,
            "armed": bool(st.armed) if st is not None else False,
            "t_last": float(st.t_last) if st is not None else None,
            "p2_prev": None if p is None else [p.real, p.imag],
            "reversals": list(self.reversals),
        }

    def set_state(self, d: dict[str, Any]) -> None:
        self.flip = d["flip"]
        self.reversals = [float(x) for x in d.get("reversals", [])]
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
    uninterrupted run (noise included). The semi-implicit schemes with dt=None control their
    step (settings.adaptive, docs/ibcheck.md 3d: accept/reject on the error estimate, known
    reversals hit, threshold reversals located inside the step, noisy runs on a virtual
    Brownian tree); otherwise the step is fixed. Returns an IBResult whose status
    (modes.status.Status) is OK; UNSTABLE (stopped, message naming the estimated stable dt;
    never NaN arrays); INTERRUPTED (checkpoint written); SHAPE_LOST; INACCURATE (a
    deterministic fixed-step run whose local time-step error estimate exceeded time_tol, or an
    adaptive run held at dt_min above it; the message names a dt that would meet it), and
    its reversal_times.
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
    flow = _Flow(scene, delta0, t_end)
    rng = np.random.default_rng(s.seed)
    permeable = dyn.psi > 0.0 or scene.osmosis is not None
    Pi: list[float] = []
    # the scheme's set-up (ros2: the mobility symbol) always from the initial nodes, so a
    # resumed run is the uninterrupted one
    scheme = make_scheme(s.scheme, dyn, X, Y, **(s.scheme_options or {}))
    if use_adaptive(s, scheme.info):
        return _simulate_adaptive(
            scene, s, dyn, X, Y, (k_s, tol, tscale), delta0, t_end, M, flow, scheme,
            resume_from, progress, permeation, fluid,
        )  # fmt: skip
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
    status, message = _excess_check(s, info, rec, status, message, dyn.kT > 0.0 or permeable)
    return IBResult(
        **rec.arrays(s.N), status=status, message=message, scene=scene, settings=s, info=info,
        reversal_times=flow.reversal_times(step * dt),
    )  # fmt: skip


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


def excess_drift(length: np.ndarray, R: np.ndarray) -> dict[str, float]:
    """The excess-length drift of a run's saved frames (docs/ibcheck.md 3, "Status"; the
    springs' compliance, docs/ibcheck.md 2 caveat (a), docs/bicheck.md 10): Delta = L / R -
    2 pi of the polygon at each frame, Delta_0 its first value; `delta_drift` = max |Delta -
    Delta_0|, at `delta_drift_t`'s frame index, relative to max(Delta_0, DELTA_FLOOR)."""
    d = np.asarray(length, dtype=float) / np.asarray(R, dtype=float) - 2.0 * math.pi
    if d.size == 0 or not np.all(np.isfinite(d)):
        return {"delta_poly0": math.nan, "delta_drift": math.nan, "delta_drift_rel": math.nan}
    dev = np.abs(d - d[0])
    k = int(np.argmax(dev))
    return {
        "delta_poly0": float(d[0]),
        "delta_drift": float(dev[k]),
        "delta_drift_rel": float(dev[k] / max(float(d[0]), DELTA_FLOOR)),
        "delta_drift_frame": k,
    }


def _delta_verdict(s: IBSettings, info: dict[str, Any], t: np.ndarray) -> tuple[int, str]:
    """INACCURATE when a deterministic impermeable run's excess length drifted by more than
    delta_tol (relative, `excess_drift`). The drift is g (sigma - sigma_0) with g = (L / R)
    stretch_tol / tension_scale (docs/ibcheck.md 2 caveat (a)): linear in stretch_tol (or
    1 / k_spring), so the message names 0.5 x the stretch_tol (k_spring 2 x) that scales it to
    delta_tol (the factor 0.5 a margin for the changed tension history)."""
    tol = s.delta_tol
    info["delta_tol"] = tol
    rel = info.get("delta_drift_rel", math.nan)
    if tol is None or not math.isfinite(tol) or not math.isfinite(rel) or rel <= tol:
        return STATUS_OK, "ok"
    k = info["delta_drift_frame"]
    fix = 0.5 * tol / rel
    if s.k_spring is not None:
        ks = info["k_spring"]
        cure = f"use k_spring >= {ks / fix:.4g} (k_spring = {ks:.4g})"
    else:
        st = info["stretch_tol"]
        cure = f"use stretch_tol <= {st * fix:.3g} (stretch_tol = {st:.3g})"
    return STATUS_INACCURATE, (
        f"excess length drifted off its constraint: max |Delta - Delta0| = "
        f"{info['delta_drift']:.3g} = {rel:.3g} x max(Delta0, {DELTA_FLOOR:g}) (Delta0 = "
        f"{info['delta_poly0']:.4g}) at t = {float(t[k]):.6g} exceeds delta_tol = {tol:.3g} "
        f"(membrane springs too soft); {cure}"
    )


def _excess_check(
    s: IBSettings, info: dict[str, Any], rec: _Record, status: int, message: str, exempt: bool
) -> tuple[int, str]:
    """Record the excess-length drift in info (every run) and, for an OK deterministic
    impermeable run (`exempt` False: thermal runs' Delta fluctuates by physics, a permeable
    one's changes with its area), apply `_delta_verdict`."""
    info.update(excess_drift(np.asarray(rec.cols["length"]), np.asarray(rec.cols["R"])))
    if status != STATUS_OK or exempt:
        return status, message
    return _delta_verdict(s, info, np.asarray(rec.cols["t"]))


def _guard_check(
    X: np.ndarray,
    Y: np.ndarray,
    Xn: np.ndarray,
    Yn: np.ndarray,
    dL: float,
    limit: float,
    guard: float,
) -> tuple[bool, float, float, np.ndarray]:
    """The stability guard of a step X -> Xn (docs/ibcheck.md 3): (passed, largest node move,
    largest local stretch |l / dL - 1|, the new edge lengths); it fails on a non-finite move,
    a move above `limit` or a stretch at or above `guard`."""
    move = max(np.max(np.abs(Xn - X)), np.max(np.abs(Yn - Y))) if Xn.size else 0.0
    el = edge_lengths(Xn, Yn)
    strain = np.max(np.abs(el / dL - 1.0))
    return bool(np.isfinite(move) and move <= limit and strain < guard), move, strain, el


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
            ok, move, strain, el = _guard_check(X, Y, Xn, Yn, dL, limit, guard)
            if not ok:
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


# ---------------------------------------------------------------------------------------------
# Adaptive runs: step-size control, reversals inside the step (docs/ibcheck.md 3d)
# ---------------------------------------------------------------------------------------------
LOCATE_MAX = 40  # shortened retries per located threshold crossing
GUARD_FACTOR = 0.25  # step factor after a step that tripped the stability guard
# a noisy step's end is put on the Brownian tree's dyadic grid of spacing <= SNAP x the step
# (the step moves by <= SNAP / 2 = 6 %, within the controller's safety factor): each step then
# bisects ~log2(1 / SNAP) + 1 new tree nodes per noise stream (ibcheck/brownian.py)
SNAP = 1.0 / 8.0


def use_adaptive(s: IBSettings, info: Any) -> bool:
    """Whether a run with settings s and scheme info (SchemeInfo) controls its step: s.adaptive
    if set, else on for the semi-implicit schemes when dt is None (IBSettings)."""
    if s.adaptive is not None:
        return bool(s.adaptive)
    return bool(info.implicit) and s.dt is None


def adaptive_bounds(
    scene: Scene, s: IBSettings, scheme: Any, dt_stable: float, tension_scale: float, kT: float
) -> dict[str, float]:
    """The first step dt0, the controller's bounds dt_min, dt_max, the located-reversal
    tolerance and time_tol of an adaptive run (IBSettings; docs/ibcheck.md 3d). dt0: s.dt, or
    `default_dt`. dt_max: s.dt_max, else for the semi-implicit schemes the accuracy bound
    accuracy_bound / rate_max (`check_semi_implicit_dt`; 1000 x the explicit step if the
    bound is lifted), for a thermal run also thermal_dt_limit x the explicit step; the
    midpoint rule: dt_safety x the explicit stable step (re-estimated during the run, as the
    fixed-step loop does). dt_min: s.dt_min, else 1e-3 dt0. time_tol: s.time_tol, else
    DEFAULT_ADAPTIVE_TIME_TOL (1e-6 R0) deterministic, DEFAULT_TIME_TOL (1e-4 R0) noisy."""
    info = scheme.info
    dt0 = s.dt if s.dt is not None else default_dt(scene, s, dt_stable, tension_scale)
    if s.dt_max is not None:
        dt_max = s.dt_max
    elif info.implicit:
        bound = getattr(scheme, "accuracy_bound", 1.0)
        rate = physical_rate_max(scene, s, tension_scale)
        dt_max = bound / rate if math.isfinite(bound) else 1000.0 * dt_stable
        if kT > 0.0:
            dt_max = min(dt_max, info.thermal_dt_limit * dt_stable)
    else:
        dt_max = s.dt_safety * dt_stable
    if not info.implicit:
        dt_max = min(dt_max, s.dt_safety * dt_stable)
    dt0 = min(dt0, dt_max)
    dt_min = s.dt_min if s.dt_min is not None else 1e-3 * dt0
    if dt_min > dt_max:
        raise ValueError(
            f"dt_min = {dt_min:.4g} is above the adaptive run's largest step dt_max = "
            f"{dt_max:.4g} (scheme {s.scheme}); admissible 0 < dt_min <= {dt_max:.4g}"
        )
    dt0 = max(dt0, dt_min)
    if s.time_tol is not None:
        tol = s.time_tol
    else:  # noisy runs: the pathwise estimate, not their accuracy (3d)
        tol = DEFAULT_TIME_TOL if kT > 0.0 else DEFAULT_ADAPTIVE_TIME_TOL
    rtol = s.reversal_tol if s.reversal_tol is not None else 1e-3 * dt0
    return {"dt0": dt0, "dt_min": dt_min, "dt_max": dt_max, "reversal_tol": rtol, "time_tol": tol}


class _AdaptState:
    """The state of the adaptive loop after its last accepted step (checkpointed as JSON)."""

    FIELDS = (
        "t", "step", "h", "forced", "loc_iter", "rejected_error", "rejected_guard",
        "rejected_location", "dt_history", "t_history", "emax", "et", "esum", "n_at_min",
        "needed", "at_min_err", "at_min_t", "pending_save", "dt_stable_min", "t_ref",
    )  # fmt: skip

    def __init__(self, h: float, dt_stable: float, t_ref: float) -> None:
        self.t = 0.0
        self.step = 0
        self.h = h  # the controller's proposal for the next step
        self.forced: float | None = None  # a shortened retry (located threshold crossing)
        self.loc_iter = 0
        self.rejected_error = self.rejected_guard = self.rejected_location = 0
        self.dt_history: list[float] = []
        self.t_history: list[float] = []
        self.emax, self.et, self.esum = -math.inf, math.nan, 0.0
        self.n_at_min = 0  # steps taken at dt_min above time_tol
        self.needed = math.inf  # the smallest step those would have needed
        self.at_min_err, self.at_min_t = -math.inf, math.nan
        self.pending_save = False
        self.dt_stable_min = dt_stable
        self.t_ref = t_ref
        self.ctrl = ControllerState()

    def to_dict(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in self.FIELDS}
        d["ctrl"] = self.ctrl.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> _AdaptState:
        st = cls(d["h"], d["dt_stable_min"], d["t_ref"])
        for k in cls.FIELDS:
            setattr(st, k, d[k])
        st.ctrl = ControllerState.from_dict(d["ctrl"])
        return st


def _simulate_adaptive(
    scene: Scene,
    s: IBSettings,
    dyn: Dynamics,
    X: np.ndarray,
    Y: np.ndarray,
    springs: tuple[float, float, float],
    delta0: float,
    t_end: float,
    M: int,
    flow: _Flow,
    scheme: Any,
    resume_from: str | None,
    progress: bool,
    permeation: str,
    fluid: bool,
) -> IBResult:
    """`simulate` with step-size control (docs/ibcheck.md 3d): set-up, the loop
    `run_adaptive`, the verdict."""
    k_s, tol, tscale = springs
    dL = dyn.dL
    noisy = dyn.kT > 0.0 and (dyn.with_fluid or dyn.psi > 0.0)
    if noisy and not scheme.info.implicit:
        raise ValueError(
            f"adaptive=True with noise needs a semi-implicit scheme (ros2 or trap), got scheme "
            f"{s.scheme!r}: its two half-step increments are not one Brownian path under a "
            "changing step; use adaptive=False or scheme='trap'"
        )
    if hasattr(scheme, "settle"):
        scheme.settle = 0  # every accepted step is judged (no start-up skip, docs 3d)
    if hasattr(scheme, "estimate_error"):
        scheme.estimate_error = True
    # noise: one Brownian path, however the steps are cut (ibcheck/brownian.py)
    noise: Any = VirtualBrownianTree(s.seed, t_end) if noisy else np.random.default_rng(s.seed)
    permeable = dyn.psi > 0.0 or scene.osmosis is not None
    Pi: list[float] = []
    if resume_from is not None:
        ck = _load_checkpoint(resume_from, scene, s, permeation, fluid)
        if "adaptive" not in ck:
            raise ValueError(f"resume_from: {resume_from} was written by a fixed-step run")
        X, Y = ck["X_now"], ck["Y_now"]
        dt_stable, dt_formula = ck["dt_stable"], ck["dt_formula"]
        bounds = ck["adaptive"]["bounds"]
        st = _AdaptState.from_dict(ck["adaptive"]["state"])
        flow.set_state(ck["flow"])
        rec = _Record.from_arrays(M, ck["arrays"])
        Pi = list(ck.get("Pi", []))
    else:
        dt_stable, dt_formula = dyn.stable_dt(X, Y)
        bounds = adaptive_bounds(scene, s, scheme, dt_stable, tscale, dyn.kT)
        t_ref = abs(k_s * (float(np.sum(edge_lengths(X, Y))) / X.size - dL))
        st = _AdaptState(bounds["dt0"], dt_stable, t_ref)
        rec = _Record(M)
        rec.add(0.0, X, Y, flow.chi(0.0), dL, k_s)
        if permeable:
            Pi.append(dyn.pressure(0.0, X, Y))
    info: dict[str, Any] = {
        "dt": bounds["dt0"],
        "dt_stable": dt_stable,
        "dt_formula": dt_formula,
        "k_spring": k_s,
        "stretch_tol": tol,
        "tension_scale": tscale,
        "dL": dL,
        "h": s.h,
        "scheme": s.scheme,
        "delta0": delta0,
        "adaptive": True,
        "noise_path": "virtual Brownian tree" if noisy else None,
        **{k: bounds[k] for k in ("dt_min", "dt_max", "reversal_tol", "time_tol")},
    }
    info.update(scheme.setup_info())
    if permeable:
        info.update(psi=dyn.psi, permeation=permeation, fluid=bool(fluid))
    t0 = time.perf_counter()
    on_save = (lambda t, X, Y: Pi.append(dyn.pressure(t, X, Y))) if permeable else None

    def ckpt(path: str, X: np.ndarray, Y: np.ndarray, state: _AdaptState) -> None:
        d = {
            "step": state.step,
            "nsteps": None,
            "dt": bounds["dt0"],
            "dt_stable": dt_stable,
            "dt_formula": dt_formula,
            "rng_state": None,
            "flip": flow.flip,
            "armed": flow.armed,
            "flow": flow.get_state(),
            "Pi": Pi[: len(rec.cols["t"])],
            "adaptive": {"bounds": bounds, "state": state.to_dict()},
            "permeation": permeation,
            "fluid": bool(fluid),
        }
        _write_checkpoint(path, scene, s, rec, X, Y, d, info)

    loop = run_adaptive(
        scheme, X, Y, st, t_end, bounds, flow, noise, rec, s, dL, k_s, tol, progress,
        on_save=on_save, checkpoint=ckpt, dyn=dyn,
    )  # fmt: skip
    status, message = loop.status, loop.message
    info.update(loop.info)
    if hasattr(scheme, "stats"):
        info.update(scheme.stats())
    if status == STATUS_OK:
        status, message = _adaptive_verdict(st, bounds)
    if permeable:
        info["Pi"] = [float(p) for p in Pi[: len(rec.cols["t"])]]
    info["nsteps"] = info["steps_done"] = st.step
    info["wall_time"] = time.perf_counter() - t0
    status, message = _excess_check(s, info, rec, status, message, dyn.kT > 0.0 or permeable)
    return IBResult(
        **rec.arrays(s.N), status=status, message=message, scene=scene, settings=s, info=info,
        reversal_times=flow.reversal_times(st.t),
    )  # fmt: skip


def _adaptive_verdict(st: _AdaptState, bounds: dict[str, float]) -> tuple[int, str]:
    """OK when every accepted step met time_tol; INACCURATE, naming the step it would have
    needed, when the controller was held at dt_min above it (docs/ibcheck.md 3d)."""
    if st.n_at_min == 0:
        return STATUS_OK, "ok"
    return STATUS_INACCURATE, (
        f"time step too coarse for accuracy: {st.n_at_min} step(s) at dt_min = "
        f"{bounds['dt_min']:.4g} had a local error estimate above time_tol = "
        f"{bounds['time_tol']:.3g} (largest {st.at_min_err:.3g} R0 at t = {st.at_min_t:.6g}); "
        f"they would need dt <= {st.needed:.4g}: lower dt_min"
    )


def save_times(s: IBSettings, t_end: float) -> list[float]:
    """The multiples k save_dt in (0, t_end) an adaptive run saves at (empty without save_dt);
    computed as k * save_dt, so the same floats in every run of the settings."""
    if s.save_dt is None:
        return []
    n = int(math.floor(t_end / s.save_dt * (1.0 + 1e-12)))
    return [k * s.save_dt for k in range(1, n + 1) if k * s.save_dt < t_end * (1.0 - 1e-12)]


def run_adaptive(
    scheme: Any,
    X: np.ndarray,
    Y: np.ndarray,
    st: _AdaptState,
    t_end: float,
    bounds: dict[str, float],
    flow: _Flow,
    noise: Any,
    rec: _Record,
    s: IBSettings,
    dL: float,
    k_s: float,
    stretch_tol: float,
    progress: bool,
    on_save: Any = None,
    checkpoint: Any = None,
    dyn: Dynamics | None = None,
) -> _Loop:
    """The adaptive stepping loop (docs/ibcheck.md 3d). Each attempt from st.t takes the
    controller's step, clipped to [dt_min, dt_max] and ended exactly on the next known time
    (a known flow reversal, t_end); a noisy run's step end is put on the Brownian tree's
    dyadic grid (resolution h / 8, SNAP) and the tree's interval set before the step. The attempt
    is rejected when it trips the stability guard of `run_loop` (retry at GUARD_FACTOR x the
    step; at dt_min: stop, status UNSTABLE), when its error estimate exceeds time_tol above
    dt_min (the PI controller's retry), or when the threshold rule would reverse the flow and
    the rule's amplitude crossed the threshold more than reversal_tol before the step's end
    (retry ending reversal_tol / 2 after the interpolated crossing, so the flip happens within
    reversal_tol of it). A step at dt_min above time_tol is accepted and counted (the verdict
    is INACCURATE). Saves at the multiples of s.save_dt (steps end on them exactly, like on the
    known times), or without save_dt every save_every accepted steps, and at t_end;
    checkpoints every checkpoint_every accepted steps and on Ctrl-C (state after the last
    accepted step)."""
    status, message = STATUS_OK, "ok"
    ctrl = PIController(error_order=scheme.info.error_order, **(s.controller_options or {}))
    limit = s.max_step_move * s.h
    guard = min(0.5, s.stretch_guard * stretch_tol)
    tol = bounds["time_tol"]
    dt_min, dt_max, rev_tol = bounds["dt_min"], bounds["dt_max"], bounds["reversal_tol"]
    explicit = not scheme.info.implicit
    tree = noise if isinstance(noise, VirtualBrownianTree) else None
    grid = save_times(s, t_end)
    targets = sorted({x for x in flow.known if 0.0 < x < t_end} | {t_end} | set(grid))
    on_grid = set(grid)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=t_end, initial=st.t, unit="tau", desc=f"ibcheck {s.scheme} adaptive")

    def save(t: float, X: np.ndarray, Y: np.ndarray) -> None:
        st.pending_save = True
        rec.add(t, X, Y, flow.chi(t), dL, k_s)
        if on_save is not None:
            on_save(t, X, Y)
        st.pending_save = False

    try:
        if st.pending_save:  # interrupted between a step and its save: make the save now
            save(st.t, X, Y)
        while st.t < t_end:
            t = st.t
            target = targets[int(np.searchsorted(targets, t, side="right"))]
            cap = min(dt_max, s.dt_safety * st.dt_stable_min) if explicit else dt_max
            located = st.forced is not None
            h = st.forced if located else min(max(st.h, dt_min), cap)
            h_ctrl = h
            # end on the target when it is at most 1 % beyond the step (for the explicit
            # scheme not beyond its stability cap)
            if t + h >= target - 1e-2 * h and (not explicit or target - t <= cap):
                t1 = target
            else:
                if t + 2.0 * h > target:  # no sliver before the target
                    h = 0.5 * (target - t)
                t1 = t + h
                if tree is not None:  # on the tree's dyadic grid (ibcheck/brownian.py)
                    res = SNAP * h if not located else min(SNAP * h, 0.25 * rev_tol)
                    t1 = tree.snap(t1, res)
                    if not t < t1 < target:
                        t1 = t + h
            h = t1 - t
            if tree is not None:
                tree.set_interval(t, t1)
            Xn, Yn = scheme.step(X, Y, t, h, flow.chi, noise)
            ok, move, strain, el = _guard_check(X, Y, Xn, Yn, dL, limit, guard)
            if not ok:
                if h > dt_min * (1.0 + 1e-9):
                    st.rejected_guard += 1
                    st.forced = None
                    st.h = max(GUARD_FACTOR * h, dt_min)
                    st.ctrl.rejected = True
                    continue
                status = STATUS_UNSTABLE
                s0 = float(np.max(np.abs(edge_lengths(X, Y) / dL - 1.0)))
                hint = (
                    f"the stretch is {s0:.3g} at the step's start already, so no step helps: "
                    "stiffer springs (stretch_tol) or a finer grid"
                    if s0 > 0.9 * guard and move <= limit
                    else "lower dt_min"
                )
                message = (
                    f"unstable at t = {t1:.6g} at dt_min = {dt_min:.4g}: a node moved {move:.3g} "
                    f"(limit {limit:.3g} = {s.max_step_move} h), max stretch {strain:.3g} "
                    f"(guard {guard:.3g} = {s.stretch_guard} x stretch_tol); scheme {s.scheme}, "
                    f"estimated explicit stable dt = {st.dt_stable_min:.4g}; {hint}"
                )
                break
            e = scheme.last_error
            r = e / tol if math.isfinite(e) else 0.0
            if r > 1.0 and h > dt_min * (1.0 + 1e-9):
                st.rejected_error += 1
                st.forced = None
                st.h = max(ctrl.on_reject(st.ctrl, h, r), dt_min)
                continue
            tr = flow.trial(t1, Xn, Yn)
            if (tr.reverse and tr.theta is not None and (1.0 - tr.theta) * h > rev_tol
                    and st.loc_iter < LOCATE_MAX):  # fmt: skip
                # the crossing lies inside the step: retry, ending just after it
                st.rejected_location += 1
                st.loc_iter += 1
                if not located:
                    st.h = h_ctrl  # the controller's step, kept for after the reversal
                st.forced = min(tr.theta * h + 0.5 * rev_tol, 0.999 * h)
                continue
            # ---- accept
            X, Y = Xn, Yn
            st.t = t1
            st.step += 1
            st.loc_iter = 0
            flow.commit(tr, t1)
            st.dt_history.append(h)
            st.t_history.append(t1)
            if math.isfinite(e):
                st.esum += e
                if e > st.emax:
                    st.emax, st.et = e, t1
            if r > 1.0:  # held at dt_min
                st.n_at_min += 1
                # the step to name: h scaled by 0.5 tol / err, linear in the estimate as in
                # `_accuracy_verdict` (after a flow jump the estimate falls more slowly than
                # the controller's h^2, so its own proposal would be optimistic)
                st.needed = min(st.needed, 0.5 * h / r)
                if e > st.at_min_err:
                    st.at_min_err, st.at_min_t = e, t1
            if located:
                st.forced = None  # the controller's proposal st.h is kept
            else:
                st.h = ctrl.on_accept(st.ctrl, max(h, h_ctrl) if t1 == target else h, r)
            if explicit and dyn is not None:
                t_now = abs(k_s * (float(np.sum(el)) / X.size - dL))
                if t_now > 4.0 * max(st.t_ref, 1.0):
                    st.t_ref = t_now
                    st.dt_stable_min = min(st.dt_stable_min, dyn.stable_dt(X, Y, iters=30)[0])
            if (st.t in on_grid if s.save_dt is not None else st.step % s.save_every == 0
                    ) or st.t >= t_end:  # fmt: skip
                save(st.t, X, Y)
            if (checkpoint is not None and s.checkpoint_every and s.checkpoint_path
                    and st.step % s.checkpoint_every == 0):  # fmt: skip
                checkpoint(s.checkpoint_path, X, Y, st)
            if bar is not None:
                bar.update(h)
    except KeyboardInterrupt:
        if checkpoint is None:
            raise
        path = s.checkpoint_path or s.interrupt_path or "ibcheck_interrupted.npz"
        # X, Y and st are the state after the last accepted step (an unfinished attempt is
        # retaken on resume: same step, same Brownian increments)
        checkpoint(path, X, Y, st)
        status = STATUS_INTERRUPTED
        message = f"interrupted at t = {st.t:.6g} (step {st.step}); checkpoint {path}"
    except ValueError as exc:  # shape no longer star-shaped about its centroid
        status = STATUS_GEOMETRY
        message = f"shape measurement failed at t = {st.t:.6g} (step {st.step}): {exc}"
    finally:
        if bar is not None:
            bar.close()
    if status == STATUS_UNSTABLE and rec.cols["t"][-1] != st.t:
        try:
            save(st.t, X, Y)
        except ValueError:
            pass
    dts = st.dt_history
    info = {
        "local_error_max": st.emax if math.isfinite(st.emax) else math.nan,
        "local_error_t": st.et,
        "local_error_sum": st.esum,
        "dt_stable_min": st.dt_stable_min,
        "steps_accepted": st.step,
        "steps_rejected": st.rejected_error + st.rejected_guard + st.rejected_location,
        "rejected_error": st.rejected_error,
        "rejected_guard": st.rejected_guard,
        "rejected_location": st.rejected_location,
        "steps_at_dt_min": st.n_at_min,
        "dt_used_min": min(dts) if dts else math.nan,
        "dt_used_max": max(dts) if dts else math.nan,
        "dt_history": list(dts),
        "t_history": list(st.t_history),
    }
    return _Loop(X, Y, st.step, status, message, info)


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
