"""The stochastic IB step in yardstick pairs (issue 20 item 3; docs/ibcheck.md 8b): one step of
each scheme, as the solver takes it (`scheme.step` of ibcheck.schemes on the run's Dynamics:
forces, noise draw, velocities, stage solves, area projection), against the yardstick of one
numpy.fft.fft2 + ifft2 pair of a complex n x n array, timed around each step in the same
process (`ibcheck.bench._paired_ratios`: per round yardstick, step, yardstick; median ratio over
rounds, on the wall clock and on this thread's CPU clock). Scene: the thesis ellipse (axis ratio
0.8) with thermal noise Theta = 0.01, box 6, N = 2n, no flow, scipy.fft with one worker.

Variants (same run, so their ratios are comparable): the explicit midpoint rule at 0.5 x its
stable step with the draw before issue 20 ("grid", area_correction "none"), with the new
Fourier draw alone ("fourier", "none") and as the default ("fourier", "area"); trap at 10 x
the explicit stable step before ("none") and now ("area"); and the default midpoint step with
its normals drawn by numpy's `standard_normal(shape)` into fresh arrays ("_numpy_normals", the
route before the numba fill of `ibcheck.fluid._fill_normals`; the same numbers).

Parts (the profile of the default steps, timed the same way in the same run, keys "part_*"):
the midpoint's noise draw (`Dynamics.grid_noise`, Fourier), of which its normals alone
(`ibcheck.fluid._fill_normals` of the same count; beside it numpy's `standard_normal(out=)`
of the same normals, the route before); one drift evaluation (forces + fused
velocity with the noise, `Dynamics.drift`; the step takes two), of which the velocity's own
transforms alone (rfft / fft / ifft / irfft of `PeriodicStokes.velocity`); the area step
(`schemes._area_step`: two shoelace areas and the projection) with the step's area-rate
quadrature; trap's draw (`Dynamics.whole_step_noise`). "parts_pairs" lists them with the
remainder of each step (midpoint: Python glue; trap: its two PCG stage solves and glue).
Usage:

    python benchmarks/ib_step_pairs.py [--n 256 512] [--rounds 7]

Writes benchmarks/results/ib_step_pairs.json (with the load average before and after).
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

import ibcheck
from ibcheck.area import area_rate
from ibcheck.bench import _paired_ratios
from ibcheck.fluid import _fill_normals
from ibcheck.kernel import _spread_rows, _touched_rows
from ibcheck.schemes import _area_step, make_scheme
from ibcheck.setup import make_dynamics
from modes.bench import machine_info
from modes.scene import Ellipse, ModelParams, Scene

RES = Path(__file__).parent / "results"
VARIANTS = (
    ("midpoint_grid_none", "midpoint", "grid", "none", 0.5),
    ("midpoint_fourier_none", "midpoint", "fourier", "none", 0.5),
    ("midpoint_fourier_area", "midpoint", "fourier", "area", 0.5),
    ("midpoint_fourier_area_numpy_normals", "midpoint", "fourier", "area", 0.5),
    ("trap_none", "trap", "fourier", "none", 10.0),
    ("trap_area", "trap", "fourier", "area", 10.0),
)


class NumpyNormals:
    """A Generator seen only through `standard_normal(shape)` (the route of a Brownian path,
    ibcheck/brownian.py): the solver then draws its normals with numpy's own call into fresh
    arrays, as every draw did before the numba fill (`ibcheck.fluid._fill_normals`)."""

    brownian_path = True

    def __init__(self, g: np.random.Generator) -> None:
        self.g = g

    def standard_normal(self, size: tuple[int, ...]) -> np.ndarray:
        return self.g.standard_normal(size)


def case(n: int, rounds: int) -> dict:
    sc = Scene(params=ModelParams(theta=0.01), shape=Ellipse(axis_ratio=0.8), noise=True,
               t_end=1.0, M=8)  # fmt: skip
    base = ibcheck.IBSettings(n=n, N=2 * n, box=6.0, seed=0)
    chi = lambda t: 0.0  # noqa: E731
    fns = {}
    info = {}
    objs = {}
    dts = None
    for key, scheme, draw, area, f in VARIANTS:
        s = replace(base, scheme=scheme, noise_draw=draw, area_correction=area)
        dyn, X, Y, _, _ = make_dynamics(sc, s)
        if dts is None:
            dts = dyn.stable_dt(X, Y)[0]
        sch = make_scheme(scheme, dyn, X, Y)
        rng = np.random.default_rng(1)
        if key.endswith("_numpy_normals"):
            rng = NumpyNormals(rng)
        dt = f * dts
        state = {"X": X, "Y": Y}

        def step(sch=sch, rng=rng, dt=dt, state=state, X0=X, Y0=Y) -> None:  # noqa: ANN001
            # restart from the initial nodes every 20 steps (the same state statistics for all)
            state["k"] = state.get("k", 0) + 1
            if state["k"] % 20 == 0:
                state["X"], state["Y"] = X0, Y0
            state["X"], state["Y"] = sch.step(state["X"], state["Y"], 0.0, dt, chi, rng)

        fns[key] = step
        info[key] = {"scheme": scheme, "noise_draw": draw, "area_correction": area,
                     "dt_over_explicit": f, "dt": dt}  # fmt: skip
        objs[key] = (dyn, sch, X, Y, dt)
    fns.update(parts(objs))
    c = np.random.default_rng(0).standard_normal((n, n)) * (1 + 0j)
    yard = lambda: np.fft.ifft2(np.fft.fft2(c))  # noqa: E731
    reps = max(2, int(4e5 / n**2))
    r = _paired_ratios(fns, yard, reps, rounds)
    w, cpu = r["wall"], r["cpu"]
    return {"n": n, "N": 2 * n, "box": 6.0, "dt_stable_explicit": dts, "variants": info,
            "pairs": w, "pairs_cpu": cpu, "best_s": r["best_s"],
            "parts_pairs": {"wall": parts_table(w), "cpu": parts_table(cpu)},
            "area_projection_cost_pairs": {
                "midpoint": w["midpoint_fourier_area"] - w["midpoint_fourier_none"],
                "trap": w["trap_area"] - w["trap_none"]},
            "fourier_draw_saving_pairs": w["midpoint_grid_none"] - w["midpoint_fourier_none"],
            "reps": reps, "rounds": rounds}  # fmt: skip


def parts(objs: dict) -> dict:
    """The parts of the default steps (module docstring) as timed callables."""
    from scipy import fft as sfft

    dyn, sch, X, Y, dt = objs["midpoint_fourier_area"]
    rng = np.random.default_rng(2)
    w1, _ = dyn.grid_noise(rng, dt)
    w1 = w1.copy()
    fl, n = dyn.fluid, dyn.n
    Xn, Yn = sch.step(X, Y, 0.0, dt, lambda t: 0.0, rng)
    U = dyn.drift(X, Y, 0.0, 0.0, w1)
    g, gb = np.empty(2 * n * fl.m * 2), np.empty(4 * n if n % 2 == 0 else 0)
    rows, rowmap = _touched_rows(X, n, fl.h)
    fc = _spread_rows(X, Y, *dyn.forces(X, Y), n, fl.h, rowmap, rows.size)

    def velocity_ffts() -> None:
        fh = np.zeros((2, n, fl.m), dtype=complex)
        fh[:, rows] = sfft.rfft(fc, axis=-1, workers=1)
        uh = sfft.fft(fh, axis=-2, workers=1, overwrite_x=True)
        uh = sfft.ifft(uh, axis=-2, workers=1, overwrite_x=True)
        sfft.irfft(uh[:, rows], n=n, axis=-1, workers=1)

    def area() -> None:
        _area_step(sch, dyn, X, Y, Xn, Yn, dt * area_rate(X, Y, *U))

    tdyn = objs["trap_area"][0]
    trng = np.random.default_rng(3)
    return {
        "part_midpoint_draw": lambda: dyn.grid_noise(rng, dt),
        "part_draw_normals": lambda: _fill_normals(rng, g, gb),
        "part_draw_normals_numpy": lambda: [rng.standard_normal(out=a) for a in (g, gb)],
        "part_drift": lambda: dyn.drift(X, Y, 0.0, 0.0, w1),
        "part_velocity_ffts": velocity_ffts,
        "part_area": area,
        "part_trap_draw": lambda: tdyn.whole_step_noise(trng, dt),
    }


def parts_table(p: dict) -> dict:
    """Each default step as its parts (yardstick pairs) and the remainder."""
    mid = {"draw": p["part_midpoint_draw"], "of_which_normals": p["part_draw_normals"],
           "two_drifts": 2 * p["part_drift"], "of_which_ffts": 2 * p["part_velocity_ffts"],
           "normals_numpy_route": p["part_draw_normals_numpy"], "area": p["part_area"]}  # fmt: skip
    mid["rest"] = p["midpoint_fourier_area"] - mid["draw"] - mid["two_drifts"] - mid["area"]
    trap = {"draw": p["part_trap_draw"], "two_drifts": 2 * p["part_drift"]}
    trap["stage_solves_and_rest"] = p["trap_area"] - trap["draw"] - trap["two_drifts"]
    return {"midpoint_fourier_area": mid, "trap_area": trap}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, nargs="+", default=[256, 512])
    ap.add_argument("--rounds", type=int, default=7)
    a = ap.parse_args(argv)
    load0 = os.getloadavg()
    rows = []
    for n in a.n:
        row = case(n, a.rounds)
        print(json.dumps({k: row[k] for k in ("n", "pairs", "pairs_cpu")}), flush=True)
        rows.append(row)
    out = {"rows": rows, "machine": machine_info(), "loadavg_before": load0,
           "loadavg_after": os.getloadavg(), "fft": "numpy fft2+ifft2 yardstick; scipy.fft "
           "1 worker in the solver"}  # fmt: skip
    RES.mkdir(exist_ok=True)
    (RES / "ib_step_pairs.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
