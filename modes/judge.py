"""The status of a finished run, from its stated tolerances (docs/numerics.md 5: status OK
means the answer meets them): a conserved length that drifted beyond drift_tol is INACCURATE,
a projected explicit run above its stable step is UNSTABLE (the projection hides the blow-up),
an interrupted run says where it stopped; and the message of a run the kernel stopped, with the
predicted stable step (docs/model.md 7)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from modes import _kernels as K
from modes.defaults import max_rate, stable_dt
from modes.integrators import Scheme
from modes.result import Result
from modes.scene import Scene
from modes.status import Status

#: default tolerance on the relative drift of the conserved length (Result.delta_drift)
DRIFT_TOL = 0.01


def judge(res: Result, scheme: Scheme, drift_tol: float | None, rtol: float) -> Result:
    """Status from the stated tolerance: a finished run whose conserved length drifted by more
    than drift_tol is INACCURATE, with a message naming the drift and a step predicted to
    meet the tolerance, from drift ~ dt (first order: conservative for higher-order schemes, and
    what etd2 shows before its asymptotic range: 0.43 -> 0.0206 -> 0.0093 at dt = 1e-3, 3e-4,
    1e-4 on the scene of `suggest_dt`);
    an interrupted run gets its message. The drift and the tolerance go into the result."""
    info = dict(res.info)
    tol = None if drift_tol is None or not math.isfinite(drift_tol) else float(drift_tol)
    checked = res.scene.params.tension is None and res.t.size > 1
    drift = res.delta_drift if checked else None
    info.update(drift_tol=tol, drift_checked=bool(checked and tol is not None))
    status, message = res.status, res.message
    sig_seen = info.get("sigma_max_seen")
    if status == Status.INTERRUPTED:
        message = (f"interrupted (Ctrl-C) at t = {float(res.t[-1]):.6g} of "
                   f"{res.scene.t_end:.6g}; the states saved up to then are kept")  # fmt: skip
    elif (status == Status.OK and scheme.explicit and info.get("project") and sig_seen is not None
          and res.dt > stable_dt(res.scene, scheme.name, sig_seen)):  # fmt: skip
        # the projection holds Delta, so an unstable explicit step does not blow up: it is
        # detected from the step and the largest tension of the run (docs/model.md 7)
        pred = stable_dt(res.scene, scheme.name, sig_seen)
        info.update(sigma_max=sig_seen, predicted_stable_dt=pred)
        status = Status.UNSTABLE
        message = (
            f"numerical instability: explicit {scheme.name} with projection ran at dt = "
            f"{res.dt:.4g} above its stable step; at the largest tension of the run (sigma = "
            f"{sig_seen:.4g}) the largest linear rate is {max_rate(res.scene, sig_seen):.4g}, "
            f"so the predicted stable step is dt < {scheme.stability:.4g}/rate = {pred:.4g} "
            "(the projection held Delta, the modes are not resolved)"
        )
    elif status == Status.OK and checked and tol is not None and not drift <= tol:
        if scheme.code is None and scheme.kind == "deterministic":
            fix = f"a tighter rtol (<= {rtol * tol / max(drift, 1e-300) / 2:.3g})"
        else:
            dt_ok = float(res.dt) * 0.8 * tol / drift  # drift ~ dt (docs/numerics.md 5)
            info["dt_to_meet_drift_tol"] = dt_ok
            fix = f"dt <= {dt_ok:.3g} (predicted from drift ~ dt)"
            if res.scene.noise and scheme.name in ("em", "heun") and not info.get("project"):
                fix += ", or project=True"
        status = Status.INACCURATE
        message = (
            f"constraint drift: Delta drifted by {100 * drift:.3g} % over the run "
            f"(tolerance {100 * tol:.3g} %, dt = {res.dt:.4g}); use {fix}"
        )
    return dataclasses.replace(res, status=int(status), message=message, info=info,
                               drift_tol=tol)  # fmt: skip


def kernel_failure(
    scene: Scene,
    scheme: Scheme,
    p: np.ndarray,
    st: np.ndarray,
    coef: Any,
    dt: float,
    blowup: float,
) -> tuple[str, dict[str, Any]]:
    """Message and info of an impermeable kernel run stopped at st[4] (docs/model.md 7): for
    an explicit scheme the predicted stable step at the largest tension of the run (the
    kernel's record st[6], or the tension of the last finite state p), else the amplitudes
    left the model's range. (Permeable runs: modes.permeable.failure_message.)"""
    fixed = scene.params.tension is not None
    sigma_fixed = float(scene.params.tension) if fixed else 0.0
    t_fail = float(st[4])
    sig = float(K._tension_state(p, scene.flow.chi_at(t_fail), coef.A, coef.Gamma, coef.w,
                                 fixed, sigma_fixed))  # fmt: skip
    sig_max = max(float(st[6]), sig)
    pred = stable_dt(scene, scheme.name, sig_max)
    info = {"t_fail": t_fail, "sigma_max": sig_max, "predicted_stable_dt": pred}
    if scheme.explicit:
        return (
            f"numerical instability: explicit {scheme.name} blew up at t = {t_fail:.6g} with "
            f"dt = {dt:.4g}; at the largest tension of the run (sigma = "
            f"{sig_max:.4g}) the largest linear rate is {max_rate(scene, sig_max):.4g}, "
            f"so the predicted stable step is dt < {scheme.stability:.4g}/rate = {pred:.4g}"
        ), info
    return (
        f"amplitudes left the model's range at t = {t_fail:.6g} (Delta > {blowup} "
        f"Delta0 or |p| too large); sigma = {sig:.4g}"
    ), info
