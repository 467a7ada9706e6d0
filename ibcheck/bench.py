"""Speed against accuracy for ibcheck: work-precision data and stability maps
(docs/speed_accuracy.md section 5; the solver is docs/ibcheck.md).

Each function returns plain data (JSON-ready dicts of lists) and has a plotting companion, as
in `modes.bench`. Costs are the CPU time of this process (`time.process_time`; the FFTs run on
one thread, `fft_workers = 1`) and the wall time, of the whole `ibcheck.simulate` call
(set-up and the stable-step estimate included); the machine is recorded.
"""

from __future__ import annotations

import math
import os
import re
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ibcheck.result import STATUS_INACCURATE, STATUS_OK, STATUS_UNSTABLE, IBResult
from ibcheck.solve import IBSettings, simulate
from modes.bench import _stamp, machine_info
from modes.scene import Ellipse, FromArray, Reversal, Scene, thesis_scene

PRETENSION = 2.0  # sigma_hat of the pre-tensioned circle (docs/ibcheck.md 6, "Relaxation rates")


# --------------------------------------------------------------------------------------------
# scenes
# --------------------------------------------------------------------------------------------
def ellipse_scene(axis_ratio: float = 0.9, t_end: float = 0.05) -> Scene:
    """A relaxing ellipse, no flow, sigma from the springs (docs/ibcheck.md 6, "Shapes")."""
    return Scene(shape=Ellipse(axis_ratio=axis_ratio), M=16, t_end=t_end,
                 name=f"ellipse {axis_ratio:g} relaxation")  # fmt: skip


def pretensioned_scene(amp: float = 1e-3, t_end: float = 0.1) -> Scene:
    """The pre-tensioned circle (sigma_hat = 2 from the spring rest length, docs/ibcheck.md 6)
    with p_2 = p_3 = p_4 = amp: each relaxes at |m|(m^2 - 3/2 + 2)/4 (docs/model.md 3)."""
    v = np.zeros(5, complex)
    v[:3] = amp
    return Scene(shape=FromArray(values=tuple(v)), M=6, t_end=t_end,
                 name="pre-tensioned circle p2=p3=p4=1e-3")  # fmt: skip


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _timed(fn: Callable[[], IBResult]) -> tuple[IBResult, float, float]:
    c0, w0 = time.process_time(), time.perf_counter()
    r = fn()
    return r, time.process_time() - c0, time.perf_counter() - w0


def estimated_dt(scene: Scene, settings: IBSettings) -> dict[str, float]:
    """The solver's own stable-step estimate at the initial state (docs/ibcheck.md 3): a one-step
    run's info["dt_stable"] (2 / lam_max of M H by power iteration) and info["dt_formula"]."""
    r = simulate(scene, settings, t_end=1e-12, save_every=1)
    return {k: float(r.info[k]) for k in ("dt_stable", "dt_formula", "k_spring", "h")}


def _run(scene: Scene, s: IBSettings, dt: float, nsteps: int, n_save: int) -> IBResult:
    return simulate(scene, s, dt=dt, t_end=nsteps * dt, save_every=max(1, nsteps // n_save))


# --------------------------------------------------------------------------------------------
# work-precision
# --------------------------------------------------------------------------------------------
def work_precision(
    scene: Scene,
    ns: tuple[int, ...] = (32, 64, 128),
    fractions: tuple[float, ...] = (0.9, 0.5, 0.25, 0.125),
    box: float = 4.0,
    nodes_per_n: int = 2,
    n_ref: int = 256,
    ref_fraction: float = 0.5,
    low_modes: tuple[int, ...] = (2, 3, 4),
    pretension: float = 0.0,
    n_save: int = 10,
) -> dict[str, Any]:
    """Error against cost for grids n (fixed box, N = nodes_per_n * n so the node spacing is
    2 pi / (nodes_per_n box) h = 0.79 h at box 4) and steps dt = f * dt_stable
    (docs/ibcheck.md 3), f in `fractions`, each run on a step grid of n_save saves.
    Errors: max over the n_save + 1 saved times of max over `low_modes` of |p_m - p_ref| (also
    divided by max |p_ref|), against the reference run n_ref (N = nodes_per_n n_ref) at
    ref_fraction * its dt_stable, same box, same saved times; and the run's own area drift
    max |A/A0 - 1|; and the time-stepping error alone, against the same grid at
    min(fractions) / 2 (p_err_time_rel; at order 2 that is 3/4 of the
    smallest step's own time error). reference_vs_half: the n_ref / 2 line's error (an upper
    bound of the reference's own error for a method of order >= 1 in h)."""
    T = scene.t_end
    cols = [m - 2 for m in low_modes]

    def setting(n: int) -> IBSettings:
        return IBSettings(n=n, N=nodes_per_n * n, box=box, pretension=pretension, M=max(low_modes))

    def steps_for(est: float, f: float) -> int:
        return n_save * max(1, math.ceil(T / (f * est * n_save)))

    def perr(r: IBResult, ref: IBResult) -> tuple[float, float]:
        a = np.max(np.abs(r.modes[:, cols] - ref.modes[:, cols]))
        return float(a), float(a / np.max(np.abs(ref.modes[:, cols])))

    s_ref = setting(n_ref)
    est_ref = estimated_dt(scene, s_ref)
    k_ref = steps_for(est_ref["dt_stable"], ref_fraction)
    ref, c_ref, w_ref = _timed(lambda: _run(scene, s_ref, T / k_ref, k_ref, n_save))
    if not ref.ok:
        raise RuntimeError(f"reference run failed: {ref.message}")
    out: dict[str, Any] = {
        "scene": scene.name,
        "t_end": T,
        "box": box,
        "low_modes": list(low_modes),
        "pretension": pretension,
        "reference": {
            "n": n_ref,
            "N": s_ref.N,
            "dt": T / k_ref,
            "cpu_s": c_ref,
            "wall_s": w_ref,
            "dt_stable": est_ref["dt_stable"],
        },  # fmt: skip
        "lines": {},
    }
    for n in ns:
        s = setting(n)
        est = estimated_dt(scene, s)
        # same-grid fine-step run: the time-stepping error alone
        k_fine = steps_for(est["dt_stable"], min(fractions) / 2)
        fine = _run(scene, s, T / k_fine, k_fine, n_save)
        rows = []
        for f in fractions:
            k = steps_for(est["dt_stable"], f)
            r, cpu, wall = _timed(lambda s=s, k=k: _run(scene, s, T / k, k, n_save))
            row: dict[str, Any] = {"n": n, "N": s.N, "h": box / n, "fraction": f, "dt": T / k,
                                   "steps": k, "cpu_s": cpu, "wall_s": wall,
                                   "status": r.status}  # fmt: skip
            if r.ok and r.t.size == ref.t.size:
                row["p_err_abs"], row["p_err_rel"] = perr(r, ref)
                row["area_drift"] = float(np.max(np.abs(r.area / r.area[0] - 1.0)))
                if fine.ok:
                    row["p_err_time_rel"] = perr(r, fine)[1]
            rows.append(row)
        out["lines"][str(n)] = {"dt_stable": est["dt_stable"], "dt_fine": T / k_fine,
                                "rows": rows}  # fmt: skip
    out["reference"]["area_drift"] = float(np.max(np.abs(ref.area / ref.area[0] - 1.0)))
    # the reference's own error is below its difference from the n_ref / 2 line (order >= 1)
    half = out["lines"].get(str(n_ref // 2))
    out["reference_vs_half"] = (
        min(r["p_err_rel"] for r in half["rows"] if "p_err_rel" in r) if half else None
    )
    out["machine"] = machine_info()
    return out


# --------------------------------------------------------------------------------------------
# stability maps
# --------------------------------------------------------------------------------------------
def largest_stable_dt(
    scene: Scene, settings: IBSettings, est: float, steps: int = 600, iters: int = 9
) -> dict[str, Any]:
    """Largest dt with status == 0 on runs of `steps` steps (status 1 = the solver's instability
    stop, docs/ibcheck.md 3), by geometric bisection from [0.45 est, 2.3 est] (widened until
    the ends are stable / unstable); resolution 5.1^(1 / 2^iters)."""
    runs = 0

    def stable(dt: float) -> bool:
        nonlocal runs
        runs += 1
        r = simulate(scene, settings, dt=dt, t_end=steps * dt, save_every=steps)
        return r.status == STATUS_OK

    lo, hi = 0.45 * est, 2.3 * est  # asymmetric: no midpoint lands on est itself
    while not stable(lo):
        lo, hi = 0.5 * lo, lo
    while stable(hi):
        lo, hi = hi, 2.0 * hi
    for _ in range(iters):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return {"dt_max": lo, "dt_unstable": hi, "runs": runs, "steps": steps}


def stability_map(
    scene: Scene | None = None,
    box: float = 8.0,
    ns: tuple[int, ...] = (32, 48, 64, 96, 128),
    N_h: int = 128,
    k_factors: tuple[float, ...] = (0.001, 0.01, 0.1, 1.0, 10.0),
    Ns: tuple[int, ...] = (64, 128, 256, 512, 1024),
    soft: float = 0.01,
    n_fixed: int = 64,
    steps: int = 600,
    iters: int = 9,
) -> dict[str, Any]:
    """Measured largest stable dt against (a) h = box / n at fixed N = N_h, (b) the spring
    constant k_spring = factor * k_default (the solver's default at N = 128,
    `ibcheck.solve.spring_constant`) at n_fixed, N = 128, (c) the node count N (bending
    stiffness ~ kappa / ds^3) at n_fixed with k_spring held at k_default ("vs_N") and at
    soft * k_default ("vs_N_soft", where bending matters more), over
    the solver's estimate info["dt_stable"] and the cruder info["dt_formula"] (docs/ibcheck.md
    3). The default step of `simulate` is dt_safety (0.5) * dt_stable."""
    sc = scene if scene is not None else ellipse_scene(0.9, t_end=1.0)
    out: dict[str, Any] = {"scene": sc.name, "box": box, "steps": steps, "iters": iters,
                           "vs_h": [], "vs_k": [], "vs_N": [], "vs_N_soft": []}  # fmt: skip
    k_default = estimated_dt(sc, IBSettings(n=n_fixed, N=128, box=box))["k_spring"]
    out["k_default"] = k_default
    plan = (
        [("vs_h", IBSettings(n=n, N=N_h, box=box), {"n": n}) for n in ns]
        + [("vs_k", IBSettings(n=n_fixed, N=128, box=box, k_spring=f * k_default),
            {"k_factor": f}) for f in k_factors]
        + [("vs_N", IBSettings(n=n_fixed, N=N, box=box, k_spring=k_default), {"N": N})
           for N in Ns]
        + [("vs_N_soft", IBSettings(n=n_fixed, N=N, box=box, k_spring=soft * k_default),
            {"N": N}) for N in Ns]
    )  # fmt: skip
    for key, s, tag in plan:
        est = estimated_dt(sc, s)
        c0 = time.process_time()
        meas = largest_stable_dt(sc, s, est["dt_stable"], steps, iters)
        row = {**tag, "n": s.n, "N": s.N, "h": s.h, "ds": 2 * math.pi / s.N, **est, **meas,
               "ratio": meas["dt_max"] / est["dt_stable"],
               "ratio_formula": meas["dt_max"] / est["dt_formula"],
               "cpu_s": time.process_time() - c0}  # fmt: skip
        out[key].append(row)
    out["machine"] = machine_info()
    return out


# semi-implicit panel: the thesis scene's tension must build up before the reversal, and the
# run must cover the negative-tension phase after it (measured with ros2 at n = 64, 128, box 6,
# factors 2, 10, 30: the mean spring tension reaches 90 % of its pre-reversal ~5300 at
# t = 0.7-1.0e-4 tau, 80-110 dt_stable at n = 64 and 150-170 at n = 128; after the reversal it
# is most negative, ~ -4300, about 2e-4 tau later and positive again ~7.5e-4 tau later;
# docs/ibcheck.md 3c, "Stability map of the semi-implicit schemes")
SI_T_BUILD = 1.5e-4
SI_T_PAST = 1.0e-3


def _si_short_scene(scene: Scene, dt: float, k: int) -> tuple[Scene, int, int]:
    """The scene with its Reversal moved to t0 = k_before dt and t_end = t0 + k_after dt,
    k_before = max(k, ceil(SI_T_BUILD / dt)) (the tension built up), k_after =
    max(k, ceil(SI_T_PAST / dt)) (through the negative-tension phase)."""
    kb = max(k, math.ceil(SI_T_BUILD / dt - 1e-9))
    ka = max(k, math.ceil(SI_T_PAST / dt - 1e-9))
    chi = scene.flow.chi
    return scene.replace(flow=Reversal(chi=chi, t0=kb * dt), t_end=(kb + ka) * dt), kb, ka


_GUARD_RE = re.compile(r"moved ([^ ]+) \(limit ([^ ]+) .*max stretch ([^ ]+) \(guard ([^ ]+) ")


def _which_guard(message: str) -> dict[str, Any]:
    """The stop of a status 1 run from the stepping loop's message (ibcheck.solve.run_loop):
    node move and stretch against their limits and which was exceeded ("move": a node moved
    more than max_step_move h; "stretch": the local stretch above the stretch guard, a
    blow-up; "nonfinite")."""
    m = _GUARD_RE.search(message)
    if m is None:
        return {"guard": "unknown"}
    move, lim, strain, guard = (float(x) for x in m.groups())
    if not (math.isfinite(move) and math.isfinite(strain)):
        kind = "nonfinite"
    else:
        kind = "stretch" if strain >= guard else "move"
    return {"guard": kind, "move": move, "move_limit": lim, "stretch": strain,
            "stretch_guard": guard}  # fmt: skip


def _si_run(sc0: Scene, s: IBSettings, f: float, dts: float, steps: int) -> dict[str, Any]:
    """One run of `semi_implicit_stability`: dt = f dts on `_si_short_scene`."""
    dt = f * dts
    sc, kb, ka = _si_short_scene(sc0, dt, steps)
    w0 = time.perf_counter()
    r = simulate(sc, s, dt=dt, save_every=1)
    wall = time.perf_counter() - w0
    i0 = int(np.searchsorted(r.t, sc.flow.t0 - 0.5 * dt))  # the save at t0
    pre = float(r.tension[min(i0, r.t.size - 1)])
    post = float(np.min(r.tension[i0:])) if r.t.size > i0 + 1 else math.nan
    row = {"n": s.n, "N": s.N, "scheme": s.scheme, "factor": f, "dt": r.info["dt"],
           "dt_stable_explicit": dts, "status": r.status,
           "stable": r.status in (STATUS_OK, STATUS_INACCURATE),
           "steps_before": kb, "steps_after": ka, "t0": sc.flow.t0,
           "steps_done": r.info["steps_done"], "nsteps": r.info["nsteps"],
           "tension_at_reversal": pre, "tension_min_after": post,
           "tension_end": float(r.tension[-1]),
           "local_error_max": r.info.get("local_error_max", math.nan),
           "stage_iterations": r.info.get("mean_stage_iterations", math.nan),
           "wall_s": wall, "message": r.message}  # fmt: skip
    if r.status == STATUS_UNSTABLE:
        row["stopped_after_reversal"] = r.info["steps_done"] >= kb
        row["stop_time_after_reversal"] = (r.info["steps_done"] + 1 - kb) * dt
        row.update(_which_guard(r.message))
    return row


def semi_implicit_stability(
    ns: tuple[int, ...] = (64, 128, 256, 512),
    schemes: tuple[str, ...] = ("ros2", "trap"),
    factors: tuple[float, ...] = (10.0, 30.0, 100.0, 300.0, 1000.0),
    box: float = 6.0,
    steps: int = 30,
    bisect: int = 2,
    scene: Scene | None = None,
    log: Callable[[dict[str, Any]], None] | None = None,
    max_step_move: float = 0.5,
    known_stable: float | None = None,
) -> dict[str, Any]:
    """Largest stable dt / info["dt_stable"] (the explicit estimate, docs/ibcheck.md 3) of
    the semi-implicit schemes (docs/ibcheck.md 3b, 3c) on the thesis quasi-circular scene
    (deterministic, M = 32, chi = 287 reversed), grids n (N = 2 n, `box`), on a short scene
    per dt (`_si_short_scene`: reversal after max(steps, SI_T_BUILD / dt) steps, then
    max(steps, SI_T_PAST / dt) steps). Each scheme climbs `factors` until the first status
    other than 0 / 4 (0 ok, 4 completed with the local error estimate above time_tol; 1 the
    stepping loop's guard), then bisects geometrically `bisect` times between the last stable
    and the first unstable factor (if a factor of the ladder was stable). A run is recorded
    with its status, steps, the mean spring tension at the reversal and its minimum after,
    the message (status 1: the node move and stretch against the guards, and whether the stop
    came after the reversal), the PCG iterations and the wall time. max_step_move: the
    node-move guard in h (IBSettings; 0.5 the default); known_stable: a factor known to be
    stable, the result if the ladder's first factor is unstable (with a relaxed guard: the
    default guard's result, since a run that trips no guard is the same run)."""
    sc0 = scene if scene is not None else thesis_scene(noise=False, M=32)
    load0 = os.getloadavg()
    out: dict[str, Any] = {"scene": sc0.name, "box": box, "steps": steps, "bisect": bisect,
                           "factors": list(factors), "t_build": SI_T_BUILD,
                           "t_past": SI_T_PAST, "max_step_move": max_step_move,
                           "lines": []}  # fmt: skip
    for n in ns:
        est = estimated_dt(sc0, IBSettings(n=n, N=2 * n, box=box))
        dts = est["dt_stable"]
        for scheme in schemes:
            s = IBSettings(n=n, N=2 * n, box=box, scheme=scheme, max_step_move=max_step_move,
                           scheme_options={"accuracy_bound": float("inf")})  # fmt: skip
            runs: list[dict[str, Any]] = []

            def run(f: float, s: IBSettings = s, runs: list = runs, dts: float = dts) -> bool:
                row = _si_run(sc0, s, f, dts, steps)
                runs.append(row)
                if log is not None:
                    log(row)
                return row["stable"]

            lo, hi, climbed = known_stable, None, False
            for f in factors:
                if run(f):
                    lo, climbed = f, True
                else:
                    hi = f
                    break
            if climbed and hi is not None:
                for _ in range(bisect):
                    mid = math.sqrt(lo * hi)
                    lo, hi = (mid, hi) if run(mid) else (lo, mid)
            out["lines"].append({"n": n, "N": 2 * n, "h": box / n, "scheme": scheme,
                                 "dt_stable_explicit": dts, "dt_formula": est["dt_formula"],
                                 "factor_max": lo, "factor_unstable": hi,
                                 "dt_max": None if lo is None else lo * dts,
                                 "runs": runs,
                                 "wall_s": sum(r["wall_s"] for r in runs)})  # fmt: skip
    out["load_avg_start"] = list(load0)
    out["load_avg_end"] = list(os.getloadavg())
    out["machine"] = machine_info()
    return out


# --------------------------------------------------------------------------------------------
# plots
# --------------------------------------------------------------------------------------------
def plot_work_precision(data: list[dict[str, Any]], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(data), 3, figsize=(15, 4.2 * len(data)), squeeze=False)
    titles = {"p_err_time_rel": "time-step error alone (same n, vs dt half the smallest)",
              "area_drift": "area drift of each run"}  # fmt: skip
    for row_axes, d in zip(axes, data, strict=True):
        for ax, key, lab in ((row_axes[0], "p_err_rel", "max |p_m - p_ref| / max |p_ref|"),
                             (row_axes[1], "p_err_time_rel", "max |p_m - p_fine| / max |p_fine|"),
                             (row_axes[2], "area_drift", "max |A/A0 - 1|")):  # fmt: skip
            for n, line in d["lines"].items():
                pts = [(r["cpu_s"], r[key], r["fraction"]) for r in line["rows"] if key in r]
                if not pts:
                    continue
                c, e, f = zip(*pts, strict=True)
                ax.loglog(c, e, "o-", ms=4, label=f"n = {n}, N = {line['rows'][0]['N']}")
                for ci, ei, fi in pts[:1] + pts[-1:]:
                    ax.annotate(f"{fi:g}", (ci, ei), fontsize=6, xytext=(3, 3),
                                textcoords="offset points")  # fmt: skip
            ax.set_xlabel("CPU time [s] (labels: dt / dt_stable)")
            ax.set_ylabel(lab)
            modes_ = ",".join(str(m) for m in d["low_modes"])
            ref = d["reference"]
            ax.set_title(f"{d['scene']}, box {d['box']:g}, t_end {d['t_end']:g}\n"
                         f"m = {modes_}; ref n = {ref['n']}, N = {ref['N']}, dt = {ref['dt']:.2g}"
                         if key == "p_err_rel" else f"{d['scene']}: {titles[key]}",
                         fontsize=8)  # fmt: skip
            ax.legend(fontsize=7)
    _stamp(fig, data[0])
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_stability_map(data: dict[str, Any], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    panels = (
        ("vs_h", "h", "grid spacing h / R (n at box {box:g}, N = {N})"),
        ("vs_k", "k_spring", "spring constant k_spring (n = {n}, N = {N})"),
        ("vs_N", "ds", "node spacing ds = 2 pi R / N (n = {n}, bending ~ 1/ds^3)"),
    )
    for ax, (key, xk, lab) in zip(axes, panels, strict=True):
        series = [(key, "")] + ([("vs_N_soft", " (soft springs)")] if key == "vs_N" else [])
        for j, (k2, suffix) in enumerate(series):
            rows = data.get(k2, [])
            if not rows:
                continue
            x = np.array([r[xk] for r in rows])
            mk = "o" if j == 0 else "s"
            ax.loglog(x, [r["dt_max"] for r in rows], mk, color="C0",
                      label="measured (bisection)" + suffix)  # fmt: skip
            ax.loglog(x, [r["dt_stable"] for r in rows], "-", color="C1",
                      label="estimate dt_stable = 2 / lam_max" if j == 0 else None)  # fmt: skip
            ax.loglog(x, [0.5 * r["dt_stable"] for r in rows], "--", color="C1", lw=0.8,
                      label="default dt = 0.5 dt_stable" if j == 0 else None)  # fmt: skip
            ax.loglog(
                x,
                [r["dt_formula"] for r in rows],
                ":",
                color="C2",
                label="crude formula 2 / (mu0 (4 k + 16 / ds^3))" if j == 0 else None,
            )
            for xi, r in zip(x, rows, strict=True):
                ax.annotate(f"{r['ratio']:.2f}", (xi, r["dt_max"]), fontsize=6, xytext=(3, 4),
                            textcoords="offset points")  # fmt: skip
        r0 = data[key][0]
        ax.set_xlabel(lab.format(box=data["box"], N=r0["N"], n=r0["n"]), fontsize=8)
        ax.set_ylabel("largest stable dt [tau]")
        ax.set_title(f"{data['scene']}: labels measured / estimated", fontsize=8)
        ax.legend(fontsize=6)
    _stamp(fig, data)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_semi_implicit_stability(data: dict[str, Any], path: str) -> None:
    """Largest stable dt / explicit estimate against n per scheme (left; open markers: the
    largest factor run was stable, a lower bound) and the explicit estimate and the largest
    stable dt against h (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    schemes = sorted({ln["scheme"] for ln in data["lines"]})
    for j, sch in enumerate(schemes):
        lines = [ln for ln in data["lines"] if ln["scheme"] == sch and ln["factor_max"]]
        if not lines:
            continue
        ns = np.array([ln["n"] for ln in lines], float)
        fm = np.array([ln["factor_max"] for ln in lines])
        bound = np.array([ln["factor_unstable"] is None for ln in lines])
        c = f"C{j}"
        a1.loglog(ns, fm, "-", color=c, label=f"{sch}: largest stable factor")
        a1.loglog(ns[~bound], fm[~bound], "o", color=c)
        a1.loglog(
            ns[bound],
            fm[bound],
            "o",
            mfc="none",
            color=c,
            label=f"{sch}: stable at the top of the ladder" if bound.any() else None,
        )
        fu = [(ln["n"], ln["factor_unstable"]) for ln in lines if ln["factor_unstable"]]
        if fu:
            a1.loglog(*zip(*fu, strict=True), "x", color=c, label=f"{sch}: first unstable")
        a2.loglog([ln["h"] for ln in lines], [ln["dt_max"] for ln in lines], "o-", color=c,
                  label=f"{sch}: largest stable dt")  # fmt: skip
        rel = [ln for ln in data.get("lines_relaxed_move", []) if ln["scheme"] == sch]
        if rel:
            mv = data.get("relaxed_max_step_move")
            a1.loglog([ln["n"] for ln in rel], [ln["factor_max"] for ln in rel], "s--",
                      color=c, mfc="none", label=f"{sch}: node-move guard {mv:g} h")  # fmt: skip
    first = [ln for ln in data["lines"] if ln["scheme"] == schemes[0]]
    a2.loglog([ln["h"] for ln in first], [ln["dt_stable_explicit"] for ln in first], "k--",
              label="explicit estimate dt_stable = 2 / lam_max")  # fmt: skip
    a1.set_xlabel("n (N = 2 n, box {:g})".format(data["box"]))
    a1.set_ylabel("largest stable dt / explicit dt_stable")
    a1.set_title(f"{data['scene']}\nshort scene: reversal after >= {data['steps']} steps, "
                 f"status 0/4 stable, 1 unstable", fontsize=8)  # fmt: skip
    a2.set_xlabel("h = box / n")
    a2.set_ylabel("dt [tau]")
    a2.set_title("largest stable dt and the explicit estimate", fontsize=8)
    for ax in (a1, a2):
        ax.legend(fontsize=7)
    _stamp(fig, data)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


# --------------------------------------------------------------------------------------------
# model no more than a scene needs: the grid of ibcheck.autogrid against one step coarser
# --------------------------------------------------------------------------------------------
def autogrid_check(cases: tuple[tuple[int, float], ...] = ((3, 0.02), (2, 0.05))) -> list[dict]:
    """For each (m, tol): the pre-tensioned circle with p_m = 1e-3 (docs/ibcheck.md 6), the grid
    of `ibcheck.autogrid.plan_grid(scene, tol)` and one step coarser (n / 2, same box and N):
    the measured relaxation rate (log|p_m| fitted on [0.1 T, T], T = 0.4 / rate) against the
    linear rate |m|(m^2 - 3/2 + 2)/4 (docs/model.md 3), and the CPU time of each run."""
    from ibcheck.autogrid import plan_grid, predicted_rate_error
    from modes.scene import ModelParams

    out = []
    for m, tol in cases:
        rate = m * (m * m - 1.5 + PRETENSION) / 4.0
        M = max(m + 2, 6)
        v = np.zeros(M - 1, complex)
        v[m - 2] = 1e-3
        sc = Scene(params=ModelParams(tension=PRETENSION), shape=FromArray(values=tuple(v)),
                   M=M, t_end=0.4 / rate, name=f"pre-tensioned circle p_{m} = 1e-3")  # fmt: skip
        c0 = time.process_time()
        g = plan_grid(sc, tol)
        row: dict[str, Any] = {"m": m, "tol": tol, "plan": g.to_dict(),
                               "plan_cpu_s": time.process_time() - c0}  # fmt: skip
        for key, n in (("chosen", g.n), ("coarser", g.n // 2)):
            s = IBSettings(n=n, N=g.N, box=g.box, pretension=PRETENSION, save_every=5)
            r, cpu, wall = _timed(lambda sc=sc, s=s: simulate(sc, s))
            sel = r.t >= 0.1 * sc.t_end
            k = -np.polyfit(r.t[sel], np.log(np.abs(r.modes[sel, m - 2])), 1)[0]
            row[key] = {"n": n, "N": g.N, "box": g.box, "h": g.box / n, "status": r.status,
                        "rate": float(k), "rel_err": float(k / rate - 1.0),
                        "predicted": -predicted_rate_error(m, g.box / n, g.box),
                        "cpu_s": cpu, "wall_s": wall, "steps": r.info["steps_done"]}  # fmt: skip
        out.append(row)
    return out


# --------------------------------------------------------------------------------------------
# per-primitive costs of a step against the FFT yardstick (docs/performance.md IB)
# --------------------------------------------------------------------------------------------
def _paired_ratios(
    fns: dict[str, Callable[[], Any]], yard: Callable[[], Any], reps: int, rounds: int
) -> dict[str, dict[str, float]]:
    """Each fn timed against the yardstick in the same moment: per round and fn, `reps` calls
    of the yardstick, of fn, and of the yardstick again; the ratio is fn's time over the mean
    of the two yardstick blocks, on the wall clock ("wall") and on this thread's CPU clock
    ("cpu", `time.thread_time`, which preemption by other jobs does not inflate; it misses the
    work of extra FFT worker threads, so it is meaningful for workers = 1 only). Returns the
    median ratios over rounds ("wall", "cpu") and the best wall seconds per call ("best_s",
    with the yardstick under key "yardstick")."""

    def block(fn: Callable[[], Any]) -> tuple[float, float]:
        t0, c0 = time.perf_counter(), time.thread_time()
        for _ in range(reps):
            fn()
        return (time.perf_counter() - t0) / reps, (time.thread_time() - c0) / reps

    yard()
    for fn in fns.values():  # warm-up (numba compilation, FFT plans)
        fn()
    wall: dict[str, list[float]] = {k: [] for k in fns}
    cpu: dict[str, list[float]] = {k: [] for k in fns}
    best = dict.fromkeys(["yardstick", *fns], math.inf)
    for _ in range(rounds):
        for key, fn in fns.items():
            y0 = block(yard)
            t = block(fn)
            y1 = block(yard)
            wall[key].append(t[0] / (0.5 * (y0[0] + y1[0])))
            cpu[key].append(t[1] / max(0.5 * (y0[1] + y1[1]), 1e-12))
            best[key] = min(best[key], t[0])
            best["yardstick"] = min(best["yardstick"], y0[0], y1[0])
    return {
        "wall": {k: float(np.median(v)) for k, v in wall.items()},
        "cpu": {k: float(np.median(v)) for k, v in cpu.items()},
        "best_s": best,
    }


def primitive_costs(
    n: int,
    N: int,
    workers: int = 1,
    box: float = 6.0,
    axis_ratio: float = 0.8,
    theta: float = 0.01,
    dt: float = 1e-6,
    rounds: int = 9,
    seed: int = 0,
) -> dict[str, Any]:
    """Seconds per call of the pieces of an IB midpoint step on the thesis ellipse (axis ratio
    0.8, box 6, k_spring 1e5), against the yardstick: one numpy.fft.fft2 + ifft2 pair of a
    complex n x n array, timed around each piece in the same process (`_paired_ratios`;
    "pairs" / "pairs_cpu" are median ratios over rounds on the wall / thread-CPU clock,
    "best_s" best wall seconds per call).

    Old pieces (today's _Stepper.velocity / noise): spread, rfft2 (2 components), apply_G,
    irfft2, interpolate, their composition `velocity_old`, and `noise_old` (4 n^2 normals, 2
    rfft2, 2 apply_sqrtG: _Stepper.noise with K = 1). New: `velocity_new` =
    PeriodicStokes.velocity (+ wh: `velocity_new_noise`), `noise_new` =
    PeriodicStokes.thermal_increments (`noise_new_out`: into kept buffers, out=). Step
    estimates in yardstick pairs: deterministic
    2 (forces + velocity), stochastic 2 (forces + velocity with noise) + increments (out=); and
    measured, `step_new_*`: the midpoint step of `_Stepper.step` (no flow) assembled from them,
    also over its own transforms (`velocity_new_ffts_only`, twice)."""
    from ibcheck.fluid import PeriodicStokes
    from ibcheck.kernel import interpolate, spread
    from ibcheck.membrane import membrane_forces
    from ibcheck.solve import initial_nodes

    sc = Scene(shape=Ellipse(axis_ratio=axis_ratio), M=8)
    X, Y = initial_nodes(sc, N, box)
    ds = float(np.mean(np.hypot(np.roll(X, -1) - X, np.roll(Y, -1) - Y)))
    k_s = 1e5
    fl = PeriodicStokes(n, box, 1.0, workers=workers)
    h = fl.h
    rng = np.random.default_rng(seed)
    FX, FY = membrane_forces(X, Y, ds, k_s, 1.0, True)
    c = rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))
    f = spread(X, Y, FX, FY, n, h)
    fh = fl.fft(f)
    u = fl.ifft(fl.apply_G(fh))
    amp = math.sqrt(2.0 * theta) / h
    w1, _ = fl.thermal_increments(rng, theta, dt)
    wbuf = (np.empty_like(w1), np.empty_like(w1))

    def velocity_old() -> Any:
        return interpolate(fl.ifft(fl.apply_G(fl.fft(spread(X, Y, FX, FY, n, h)))), X, Y, h)

    def noise_old() -> Any:
        xi = rng.standard_normal((2, 2, n, n))
        sc_ = math.sqrt(0.5 * dt)
        b1, b2 = fl.fft(xi[0] * sc_), fl.fft(xi[1] * sc_)
        return fl.apply_sqrtG(b1) * (amp / (0.5 * dt)), fl.apply_sqrtG(b1 + b2) * (amp / dt)

    def step_new(noise: bool) -> Any:
        # the midpoint step of _Stepper.step (no applied flow) on the new primitives
        w1, w2 = fl.thermal_increments(rng, theta, dt, out=wbuf) if noise else (None, None)
        U1 = fl.velocity(X, Y, *membrane_forces(X, Y, ds, k_s, 1.0, True), w1)
        Xm, Ym = X + 0.5 * dt * U1[0], Y + 0.5 * dt * U1[1]
        U2 = fl.velocity(Xm, Ym, *membrane_forces(Xm, Ym, ds, k_s, 1.0, True), w2)
        return X + dt * U2[0], Y + dt * U2[1]

    from scipy import fft as sfft

    from ibcheck.kernel import _spread_rows, _touched_rows

    rows, rowmap = _touched_rows(X, n, h)
    fc = _spread_rows(X, Y, FX, FY, n, h, rowmap, rows.size)

    def velocity_ffts() -> Any:
        # the transforms of one `PeriodicStokes.velocity` call alone (its own FFTs)
        fh_ = np.zeros((2, n, fl.m), dtype=complex)
        fh_[:, rows] = sfft.rfft(fc, axis=-1, workers=workers)
        uh = sfft.fft(fh_, axis=-2, workers=workers, overwrite_x=True)
        uh = sfft.ifft(uh, axis=-2, workers=workers, overwrite_x=True)
        return sfft.irfft(uh[:, rows], n=n, axis=-1, workers=workers)

    yard = lambda: np.fft.ifft2(np.fft.fft2(c))  # noqa: E731
    fns: dict[str, Callable[[], Any]] = {
        "forces": lambda: membrane_forces(X, Y, ds, k_s, 1.0, True),
        "spread": lambda: spread(X, Y, FX, FY, n, h),
        "rfft2_2c": lambda: fl.fft(f),
        "apply_G": lambda: fl.apply_G(fh),
        "irfft2_2c": lambda: fl.ifft(fh),
        "interpolate": lambda: interpolate(u, X, Y, h),
        "velocity_old": velocity_old,
        "velocity_new": lambda: fl.velocity(X, Y, FX, FY),
        "velocity_new_noise": lambda: fl.velocity(X, Y, FX, FY, w1),
        "velocity_new_ffts_only": velocity_ffts,
        "noise_old": noise_old,
        "noise_new": lambda: fl.thermal_increments(rng, theta, dt),
        "noise_new_out": lambda: fl.thermal_increments(rng, theta, dt, out=wbuf),
        "normals_n2": lambda: rng.standard_normal(n * n),
        "step_new_deterministic": lambda: step_new(False),
        "step_new_stochastic": lambda: step_new(True),
    }
    reps = max(2, int(2e5 / n**2))
    r = _paired_ratios(fns, yard, reps, rounds)

    def estimates(p: dict[str, float]) -> dict[str, float]:
        det_old = 2.0 * (p["forces"] + p["velocity_old"])
        return {
            "deterministic_new": 2.0 * (p["forces"] + p["velocity_new"]),
            "stochastic_new": 2.0 * (p["forces"] + p["velocity_new_noise"]) + p["noise_new_out"],
            "deterministic_old_pieces": det_old,
            "stochastic_old_pieces": det_old + p["noise_old"],  # (without the uh += wh adds)
        }

    rows_touched = np.unique((np.floor(X / h).astype(int)[:, None] - 1 + np.arange(4)) % n).size
    return {
        "n": n,
        "N": N,
        "box": box,
        "workers": workers,
        "rows_touched_fraction": int(rows_touched) / n,
        "yardstick_s": r["best_s"]["yardstick"],
        "best_s": r["best_s"],
        "pairs": r["wall"],
        "pairs_cpu": r["cpu"],
        "step_estimate_pairs": estimates(r["wall"]),
        "step_estimate_pairs_cpu": estimates(r["cpu"]),
        # the new step over its own transforms (2 velocity calls' FFTs), as today's "rows"
        "ratio_step_to_own_ffts": {
            clock: {
                kind: r[clock][f"step_new_{kind}"] / (2.0 * r[clock]["velocity_new_ffts_only"])
                for kind in ("deterministic", "stochastic")
            }
            for clock in ("wall", "cpu")
        },
        "reps": reps,
        "rounds": rounds,
    }
