"""Speed against accuracy: work-precision data, stability maps (docs/performance.md).

Each function returns plain data (dicts of lists, JSON-ready) and has a plotting companion.
Wall times are medians of `repeat` runs measured in this process; the machine is recorded.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import modes
from modes.integrators import SCHEMES
from modes.model import rates
from modes.noise import mean_field_tension  # noqa: F401  (documented companion)


def machine_info() -> dict[str, Any]:
    import numba
    import scipy

    return {
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
    }


def _timed(fn: Callable[[], Any], repeat: int = 3) -> tuple[Any, float]:
    out, ts = None, []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return out, float(np.median(ts))


# --------------------------------------------------------------------------------------------
# scenes of the charts
# --------------------------------------------------------------------------------------------
def reversal_scene(M: int = 48, chi: float = 100.0) -> modes.Scene:
    """Deterministic wrinkling: all excess (Delta = 0.06) in p_2 aligned with the old flow, a
    1e-6 seed in every mode, the flow reversed at t = 0; m* ~ 17 at t* for M = 64."""
    return modes.Scene(shape=modes.ExcessInP2(delta=0.06, seed_amplitude=1e-6),
                       flow=modes.Reversal(chi=chi, t0=0.0), M=M, t_end=0.006,
                       name=f"reversal chi={chi:g} M={M}")  # fmt: skip


def thermal_scene(M: int = 32, tension: float | None = None) -> modes.Scene:
    """Thermal fluctuations at rest (Theta = 1e-3, Delta = 0.06); with `tension` a fixed
    sigma (the exactly solvable OU problem, <|p_m|^2> = Theta / E_m(sigma))."""
    return modes.Scene(params=modes.ModelParams(theta=1e-3, tension=tension),
                       shape=modes.Equilibrium(delta=0.06, seed_rng=3), M=M, t_end=0.05,
                       noise=True, name=f"thermal M={M}")  # fmt: skip


# --------------------------------------------------------------------------------------------
# work-precision
# --------------------------------------------------------------------------------------------
def _err(p: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(p - ref)) / np.max(np.abs(ref)))


def work_precision_deterministic(M: int = 48, n_levels: int = 6, repeat: int = 3) -> dict[str, Any]:
    """Relative error max|p - p_ref| / max|p_ref| over the run (on a common grid of 60
    saves) against wall time, for every deterministic scheme on `reversal_scene(M)`.
    Reference: RK4 at 1/16 of the finest explicit step (checked against 1/32)."""
    sc = reversal_scene(M)
    lim = modes.stable_dt(sc, "euler", 2 * 100 / math.sqrt(0.02))
    n_save = 60
    n_ref = n_save * int(2 ** math.ceil(math.log2(16 * sc.t_end / (lim * n_save))))
    ref = modes.simulate(sc, "rk4", sc.t_end / n_ref, save_every=n_ref // n_save)
    ref2 = modes.simulate(sc, "rk4", sc.t_end / (2 * n_ref), save_every=2 * n_ref // n_save)
    out: dict[str, Any] = {"scene": sc.name, "M": M, "explicit_limit": lim,
                           "reference_self_error": _err(ref.p, ref2.p), "schemes": {}}  # fmt: skip
    for name in ("euler", "rk2", "rk4", "etd2"):
        rows = []
        base = n_save * max(1, int(round(sc.t_end / (lim * n_save))))
        if name == "etd2":
            base = n_save
        for k in range(n_levels):
            n = base * 2**k
            r, wall = _timed(
                lambda n=n, name=name: modes.simulate(sc, name, sc.t_end / n,
                                                      save_every=n // n_save), repeat)  # fmt: skip
            err = _err(r.p, ref.p) if r.success else None
            rows.append({"dt": sc.t_end / n, "wall_s": wall, "error": err, "status": r.status})
        out["schemes"][name] = rows
    for name in ("bdf", "radau"):
        rows = []
        for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)[:n_levels]:
            r, wall = _timed(
                lambda rtol=rtol, name=name: modes.simulate(
                    sc, name, sc.t_end / n_save, rtol=rtol, atol=rtol * 1e-4), 1)  # fmt: skip
            err = _err(r.p, ref.p) if r.success and r.p.shape == ref.p.shape else None
            rows.append({"rtol": rtol, "wall_s": wall, "error": err, "status": r.status,
                         "nfev": r.info.get("nfev")})  # fmt: skip
        out["schemes"][name] = rows
    out["machine"] = machine_info()
    return out


def work_precision_stochastic(
    M: int = 24, n_levels: int = 5, n_paths: int = 8, repeat: int = 3
) -> dict[str, Any]:
    """(a) Strong error on the same Brownian path: the constrained thermal scene, error
    mean over paths of max|p - p_ref| / max|p_ref| at the saves, reference = stochastic Heun
    at 1/32 of the finest step on the same path. (b) Weak error of the stationary variance
    on the fixed-tension OU scene (exact: Theta / E_m(sigma)): relative error of
    sum_m <|p_m|^2> over time (after 5 relaxation times) and 16 realizations."""
    sc = thermal_scene(M)
    sig0 = float(mean_field_tension(M, 0.06, 1e-3))
    lim = modes.stable_dt(sc, "euler", sig0 + 20)
    n_save = 20
    base = n_save * max(1, int(round(sc.t_end / (0.5 * lim * n_save))))
    nf = base * 2 ** (n_levels - 1) * 32
    rng = np.random.default_rng(11)
    out: dict[str, Any] = {"scene": sc.name, "M": M, "explicit_limit": lim, "strong": {},
                           "weak": {}}  # fmt: skip
    names = ["em", "heun", "expou", "sdeint_ito", "sdeint_strat"]
    acc: dict[str, list[list[float]]] = {n: [[] for _ in range(n_levels)] for n in names}
    walls: dict[str, list[float]] = {n: [0.0] * n_levels for n in names}
    stats: dict[str, list[list[int]]] = {n: [[] for _ in range(n_levels)] for n in names}
    for ip in range(n_paths):
        xi = rng.standard_normal((nf, M - 1, 2))
        # fixman=False in the strong-error runs: every scheme and the reference solve the same
        # SDE, the one without the metric drift (em and expou have none; heun and
        # sdeint_strat would add it by default since issue 10, docs/stochastic.md 1), as in
        # the committed benchmarks/results/work_precision.json
        ref = modes.simulate(sc, "heun", sc.t_end / nf, save_every=nf // n_save, xi=xi,
                             fixman=False)  # fmt: skip
        for name in names:
            for k in range(n_levels):
                if name.startswith("sdeint") and (k > 2 or ip > 1):
                    continue  # the Python peer is slow: three levels, two paths
                n = base * 2**k
                r_ = nf // n
                xc = xi.reshape(n, r_, M - 1, 2).sum(axis=1) / math.sqrt(r_)
                res, wall = _timed(lambda n=n, xc=xc, name=name: modes.simulate(
                    sc, name, sc.t_end / n, save_every=n // n_save, xi=xc, fixman=False),
                    1 if name.startswith("sdeint") else repeat)  # fmt: skip
                if res.success:
                    acc[name][k].append(_err(res.p, ref.p))
                stats[name][k].append(int(res.status))
                walls[name][k] = wall
    for name in names:
        out["strong"][name] = [
            {"dt": sc.t_end / (base * 2**k), "wall_s": walls[name][k],
             "error": float(np.mean(acc[name][k])) if acc[name][k] else None,
             "status": max(stats[name][k])}
            for k in range(n_levels) if walls[name][k] > 0
        ]  # fmt: skip
    # (b) weak error of the stationary variance, fixed tension: max over m >= M/2 of
    # |<|p_m|^2> / (Theta / E_m(s0)) - 1| (the stiff modes, where the schemes differ; their
    # short correlation times give many independent samples)
    s0 = 5.0
    ou = thermal_scene(M, tension=s0).replace(t_end=10.0)
    m = np.arange(2, M + 1)
    exact = 1e-3 / ((m * m - 1) * (m * m - 1.5 + s0))
    hi = m >= M // 2
    k_lo = (M // 2) * ((M // 2) ** 2 - 1.5 + s0) / 4  # slowest rate among those modes
    lim_ou = modes.stable_dt(ou, "euler", s0)
    n_real = 32
    for name in ("em", "heun", "expou"):
        rows = []
        fs = (0.9, 0.45, 0.2, 0.1, 0.05) if name != "expou" else (100, 30, 10, 3, 1)
        for f in fs[:n_levels]:
            dt = f * lim_ou
            every = max(1, int(0.5 / (k_lo * dt)))
            ens, wall = _timed(lambda dt=dt, name=name, every=every: modes.simulate_ensemble(
                ou, n_real, name, dt, seed=4, save_every=every, progress=False), 1)  # fmt: skip
            keep = ens.t > 10 / k_lo
            var = np.mean(np.abs(ens.p[:, keep]) ** 2, axis=(0, 1))
            n_samp = n_real * int(keep.sum())
            rows.append({"dt": dt, "wall_s": wall,
                         "error": float(np.max(np.abs(var[hi] / exact[hi] - 1))),
                         "samples_per_mode": n_samp})  # fmt: skip
        out["weak"][name] = rows
    out["weak_samples"] = "32 realizations x saves every 0.5/k_(M/2) after 10/k_(M/2)"
    out["machine"] = machine_info()
    return out


# --------------------------------------------------------------------------------------------
# stability maps
# --------------------------------------------------------------------------------------------
def _largest_stable_dt(sc: modes.Scene, method: str, pred: float, steps: int = 400) -> float:
    def stable(dt: float) -> bool:
        return modes.simulate(sc.replace(t_end=steps * dt), method, dt, save_every=steps).success

    lo, hi = 0.25 * pred, 4.0 * pred
    if not stable(lo):
        return float("nan")
    while stable(hi):
        lo, hi = hi, 2 * hi
    for _ in range(14):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def stability_map(
    Ms: tuple[int, ...] = (8, 16, 32, 64, 128, 256),
    sigmas: tuple[float, ...] = (0.0, 10.0, 100.0, 1000.0, 10000.0),
) -> dict[str, Any]:
    """Largest stable dt of each explicit scheme, by bisection on runs of the fixed-tension
    linear problem (M modes of amplitude 1e-3), against M (sigma = 0) and against sigma
    (M = 32); the predicted limit stability / max rate; and whether the exponential schemes
    run stably at 100x the Euler limit at every point."""
    out: dict[str, Any] = {"vs_M": [], "vs_sigma": []}

    def scene(M: int, s: float) -> modes.Scene:
        return modes.Scene(params=modes.ModelParams(tension=s),
                           shape=modes.FromArray(values=tuple(np.full(M - 1, 1e-3 + 0j))),
                           M=M, t_end=1.0)  # fmt: skip

    for key, pts in (("vs_M", [(M, 0.0) for M in Ms]), ("vs_sigma", [(32, s) for s in sigmas])):
        for M, s in pts:
            sc = scene(M, s)
            kmax = float(np.max(rates(M, 1.0, s)))
            row: dict[str, Any] = {"M": M, "sigma": s, "max_rate": kmax}
            for name in ("euler", "rk2", "rk4"):
                pred = SCHEMES[name].stability / kmax
                row[name] = _largest_stable_dt(sc, name, pred)
                row[name + "_pred"] = pred
            dt_big = 100 * 2.0 / kmax
            for name in ("etd2", "expou"):
                r = modes.simulate(sc.replace(t_end=400 * dt_big), name, dt_big, save_every=400)
                row[name + "_stable_at_100x"] = bool(r.success and np.all(np.isfinite(r.p)))
            out[key].append(row)
    out["machine"] = machine_info()
    return out


# --------------------------------------------------------------------------------------------
# plots
# --------------------------------------------------------------------------------------------
def _stamp(fig, data: dict[str, Any]) -> None:  # noqa: ANN001
    m = data.get("machine", {})
    stamp = f"{m.get('date', '')}  {m.get('machine', '')}  {m.get('cpu_count', '')} cores"
    fig.text(0.99, 0.01, f"{stamp}  numba {m.get('numba', '')}", ha="right", fontsize=6,
             color="0.4")  # fmt: skip


def not_shown(det: dict[str, Any], sto: dict[str, Any] | None = None) -> list[str]:
    """One line per scheme that has no point on a work-precision panel, saying why: the
    statuses its runs ended with (modes.status.Status; e.g. euler unstable at every step the
    chart tries, a peer drifting off the constraint), so that a chart never drops a scheme
    silently (issue 21)."""
    from modes.status import Status

    panels = [("deterministic", det["schemes"])]
    if sto is not None:
        panels += [("strong", sto["strong"]), ("weak", sto["weak"])]
    out = []
    for panel, schemes in panels:
        for name, rows in schemes.items():
            if any(r.get("error") is not None for r in rows):
                continue
            st = sorted({int(r["status"]) for r in rows if r.get("status") is not None})
            why = ", ".join(f"{Status(v).label} (status {v})" for v in st) or "no run"
            step = [r.get("dt") for r in rows if r.get("dt") is not None]
            at = f" at dt = {min(step):.3g}..{max(step):.3g}" if step else ""
            out.append(f"{panel}: {name} not shown: every run{at} ended {why}")
    return out


def plot_work_precision(det: dict[str, Any], sto: dict[str, Any] | None, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = 1 if sto is None else 3
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.2))
    axes = np.atleast_1d(axes)
    ax = axes[0]
    for name, rows in det["schemes"].items():
        pts = [(r["wall_s"], r["error"]) for r in rows if r["error"] is not None]
        if pts:
            w, e = zip(*pts, strict=True)
            ax.loglog(w, e, "o-", label=name, ms=4)
    ax.set_title(f"deterministic: {det['scene']}", fontsize=9)
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("max |p - p_ref| / max |p_ref|")
    ax.legend(fontsize=8)
    if sto is not None:
        panels = (
            (axes[1], "strong", "strong error, same path"),
            (axes[2], "weak", "weak error of <|p_m|^2>, m >= M/2 (exact OU)"),
        )
        for ax, key, title in panels:
            for name, rows in sto[key].items():
                pts = [(r["wall_s"], r["error"]) for r in rows if r["error"] is not None]
                if pts:
                    w, e = zip(*pts, strict=True)
                    ax.loglog(w, e, "o-", label=name, ms=4)
            ax.set_title(f"{title}: {sto['scene']}", fontsize=9)
            ax.set_xlabel("wall time [s]")
            ax.set_ylabel("relative error")
            ax.legend(fontsize=8)
    missing = not_shown(det, sto)
    if missing:  # on the chart too, not only in the terminal
        fig.text(0.01, 0.995, "; ".join(missing), fontsize=6, va="top", color="C3")
    _stamp(fig, det)
    fig.tight_layout(rect=(0, 0.03, 1, 0.97 if missing else 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_stability_map(data: dict[str, Any], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.6))
    for ax, key, xk in ((axes[0], "vs_M", "M"), (axes[1], "vs_sigma", "sigma")):
        rows = data[key]
        x = np.array([r[xk] for r in rows], float)
        xs = np.where(x == 0, 1.0, x) if xk == "sigma" else x
        # Euler and Heun's RK2 share the real-axis limit dt < 2 / max rate, so their points
        # coincide: Euler is drawn as larger open rings around RK2's dots, and the legend says so
        style = {"euler": dict(marker="o", ms=10, mfc="none", mew=1.3, ls="none"),
                 "rk2": dict(marker="o", ms=4.5, ls="none"),
                 "rk4": dict(marker="s", ms=5, ls="none")}  # fmt: skip
        labels = {"euler": "euler measured (open rings: same limit as rk2, 2 / max rate)",
                  "rk2": "rk2 measured", "rk4": "rk4 measured"}  # fmt: skip
        for name, c in (("euler", "C0"), ("rk2", "C1"), ("rk4", "C2")):
            ax.loglog(xs, [r[name] for r in rows], color=c, label=labels[name], **style[name])
            if name != "euler":  # euler's predicted line is rk2's
                extra = " (= euler's)" if name == "rk2" else ""
                ax.loglog(xs, [r[name + "_pred"] for r in rows], "-", color=c, lw=0.8,
                          label=f"{name} predicted{extra}")  # fmt: skip
        ok = [r["etd2_stable_at_100x"] and r["expou_stable_at_100x"] for r in rows]
        big = [100 * r["euler_pred"] for r in rows]
        ax.loglog(xs, big, "k^" , ms=6, label="etd2, expou stable at 100x the euler limit"
                  if all(ok) else "exponential (some unstable)")  # fmt: skip
        ax.set_xlabel("M" if xk == "M" else "sigma (0 plotted at 1)")
        ax.set_ylabel("largest stable dt [tau]")
        ax.set_title("fixed tension sigma = 0" if xk == "M" else "M = 32", fontsize=9)
    h, lab = axes[0].get_legend_handles_labels()
    fig.legend(
        h, lab, loc="lower center", bbox_to_anchor=(0.5, 0.035), ncol=3, fontsize=7, frameon=False
    )  # below the data, above the machine stamp
    _stamp(fig, data)
    fig.tight_layout(rect=(0, 0.15, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)
