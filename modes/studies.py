"""Small reproducible studies that print tables quoted in docs/ (each also a CLI command)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from modes.scene import SIParameters, thesis_scene
from modes.solve import simulate
from modes.status import Status

THESIS_H_SECONDS = 1e-5  # the thesis's Table 3.1 step h


#: an Err within this factor of its round-off floor gives no order (see `table31`)
ROUNDOFF_MARGIN = 10.0


def table31(
    M: int = 32,
    methods: tuple[str, ...] = ("euler", "rk2"),
    h: float | None = None,
    levels: int = 4,
    seed_amplitude: float = 1e-6,
) -> pd.DataFrame:
    """The thesis's Table 3.1 on its quasi-circular scene (modes.thesis_scene, deterministic):
    Err = (max Delta - min Delta) / max Delta over the run, for dt = h, h/2, h/4, h/8 with
    h = 1e-5 s (= 1.747e-7 tau), and the observed order r_C = log2(Err(dt) / Err(dt/2))
    (thesis eq. 3.33). Every mode gets a 1e-6 seed (modes.scene.InitialShape).

    Column `floor`: the round-off floor of Err, n_steps x eps (rounding accumulated over the
    run's steps, each of relative size eps = 2.2e-16, in the worst case additively). An order
    from an Err within ROUNDOFF_MARGIN x of its floor measures rounding, not the scheme:
    r_C is NaN there and `at_floor` True (issue 21: at the thesis's h, rk2's Err is 1.5e-12
    against a floor of 1.1e-11, and its "orders" came out 2.42, -1.00, -1)."""
    sc = thesis_scene(noise=False, M=M)
    sc = sc.replace(shape=sc.shape.__class__(axis_ratio=0.8, seed_amplitude=seed_amplitude))
    if h is None:
        h = float(SIParameters().nondim_time(THESIS_H_SECONDS))
    rows = []
    for meth in methods:
        prev, prev_floor = None, False
        for k in range(levels):
            dt = h / 2**k
            # fixman=False: Table 3.1 is the plain schemes (on this deterministic scene the
            # metric drift does not apply anyway; pinned so that a noisy method stays plain)
            r = simulate(sc, meth, dt, save_every=8, progress=False, fixman=False)
            if r.status is not Status.OK:
                raise RuntimeError(r.message)
            err = r.delta_drift
            floor = r.info["n_steps"] * np.finfo(float).eps
            at_floor = bool(err <= ROUNDOFF_MARGIN * floor)
            ok = prev is not None and not at_floor and not prev_floor
            rate = math.log2(prev / err) if ok else np.nan
            rows.append({"method": meth, "dt/h": f"1/{2**k}", "dt_tau": dt, "Err": err,
                         "r_C": rate, "floor": floor, "at_floor": at_floor})  # fmt: skip
            prev, prev_floor = err, at_floor
    return pd.DataFrame(rows)


def fitted_order(dts: np.ndarray, errs: np.ndarray) -> float:
    """Least-squares slope of log(err) against log(dt)."""
    return float(np.polyfit(np.log(dts), np.log(errs), 1)[0])
