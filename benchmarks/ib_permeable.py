"""Permeable scenes on the immersed-boundary solver vs the mode model (docs/ibcheck_permeable.md 6).

    python benchmarks/ib_permeable.py --scene a    # quiescent osmotic shrinkage (Fig. 5.1)
    python benchmarks/ib_permeable.py --scene b    # one reversal, impermeable vs permeable (5.2)
    python benchmarks/ib_permeable.py --scene d    # |p_2| and m*, linear vs IB (Fig. 5.5)
    python benchmarks/ib_permeable.py --scene fdt  # equipartition of a permeable vesicle (slow)
    python benchmarks/ib_permeable.py --scene d --n 128 --N 256 --seeds 1   # finer IB grid

Each writes benchmarks/results/ib_permeable_<scene>.png, .csv and .json (with a grid other
than the default: ib_permeable_<scene>_n<n>.*). IB grid n = 64, N = 128, box 8 (h = R/8) unless
stated; modes with M = 32 (the IB's measured modes, N / 4).
IB units are kappa = eta = R0 = 1, so psi = psi_hat0 and Pi = Pi_hat0 (docs/permeable.md 1, 8).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import matplotlib

from ibcheck.setup import LEGACY  # the settings of its committed results

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import modes  # noqa: E402
from ibcheck.result import IBResult  # noqa: E402
from ibcheck.solve import simulate_permeable  # noqa: E402
from modes import diagnostics as D  # noqa: E402
from modes.geometry import shape_from_modes  # noqa: E402
from modes.osmosis import ExponentialDecay, VantHoff  # noqa: E402

RES = ROOT / "benchmarks" / "results"
GRID = dict(n=64, N=128, box=8.0, **LEGACY)
M_WRINKLE = 6  # modes m >= 6 count as wrinkles in W(t) (as benchmarks/permeable_scenes.py)


def wrinkle_share(p: np.ndarray) -> np.ndarray:
    """W = sum_{m >= 6} (m^2 - 1)|p_m|^2 / sum_m (m^2 - 1)|p_m|^2 (p: (nt, M - 1), m from 2)."""
    m = np.arange(2, p.shape[1] + 2)
    a = (m * m - 1.0) * np.abs(p) ** 2
    return a[:, m >= M_WRINKLE].sum(axis=1) / a.sum(axis=1)


def _heat(ax, t: np.ndarray, p: np.ndarray, title: str) -> None:  # noqa: ANN001
    m = np.arange(2, p.shape[1] + 2)
    z = np.log10(np.abs(p).T + 1e-12)
    im = ax.imshow(z, aspect="auto", origin="lower", extent=(t[0], t[-1], m[0] - 0.5, m[-1] + 0.5),
                   vmin=-6, vmax=0, cmap="viridis")  # fmt: skip
    ax.set(xlabel=r"$t/\tau_0$", ylabel="m", title=title)
    ax.title.set_fontsize(8)
    plt.colorbar(im, ax=ax, label=r"log$_{10}|p_m|$")


def _ib_shape(ax, r: IBResult, i: int, **kw: Any) -> None:  # noqa: ANN001
    x = np.append(r.X[i], r.X[i, 0]) - r.cx[i]
    y = np.append(r.Y[i], r.Y[i, 0]) - r.cy[i]
    ax.plot(x, y, **kw)


def _modes_shape(ax, r: modes.Result, i: int, **kw: Any) -> None:  # noqa: ANN001
    x, y = shape_from_modes(r.p[i], 512)
    rho = 1.0 if r.R is None else r.R[i]
    ax.plot(rho * np.append(x, x[0]), rho * np.append(y, y[0]), **kw)


def _clean(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, float | np.floating) and not math.isfinite(float(x)):
        return None
    if isinstance(x, np.generic):
        return x.item()
    return x


# --------------------------------------------------------------------------------------------
# (a) quiescent osmotic shrinkage
# --------------------------------------------------------------------------------------------
def scene_a(tag: str = "a") -> dict[str, Any]:
    """Ellipse 0.8 (Delta = 0.060; the thesis's 0.058), quiescent. Exponential law psi = 0.002,
    Pi = 100 exp(-10 t) (predicted shrinkage psi Pi0 / k = 2 % of R without the tension),
    t_end = 0.5, IB with normal and with full-vector permeation; van 't Hoff psi = 0.01,
    c_out = 1000, c_in0 = 970 (target A/A0 = 0.97), t_end = 0.5. Each against modes.simulate
    (rk2, dt = 1e-4, M = 32, exact mobility) of the same Scene."""
    shape = modes.Ellipse(axis_ratio=0.8)
    cases = {
        "exp": modes.Scene(params=modes.ModelParams(psi=0.002), shape=shape, M=32, t_end=0.5,
                           osmosis=ExponentialDecay(Pi0=100.0, k=10.0), name="ib a exp"),
        "vanthoff": modes.Scene(params=modes.ModelParams(psi=0.01), shape=shape, M=32, t_end=0.5,
                                osmosis=VantHoff(c_out=1000.0, c_in0=970.0), name="ib a vh"),
    }  # fmt: skip
    ib: dict[str, IBResult] = {}
    md: dict[str, modes.Result] = {}
    for name, sc in cases.items():
        md[name] = modes.simulate(sc, "rk2", 1e-4, save_every=10)
        ib[name] = simulate_permeable(sc, save_every=50, **GRID)
    ib["exp_full"] = simulate_permeable(cases["exp"], permeation="full", save_every=400, **GRID)

    fig, ax = plt.subplots(2, 3, figsize=(15, 8.5))
    out: dict[str, Any] = {}
    rows = []
    for name, sty in (("exp", "-"), ("vanthoff", "--")):
        r, m = ib[name], md[name]
        Rm = np.interp(r.t, m.t, m.R)
        ax[0, 0].plot(m.t, m.R, "k" + sty, lw=1, label=f"modes, {name}")
        ax[0, 0].plot(r.t, r.R, "r" + sty, lw=1, label=f"IB normal, {name}")
        rel = (1.0 - r.R[1:]) / (1.0 - Rm[1:]) - 1.0
        ax[0, 1].plot(r.t[1:], rel, sty, label=name)
        ax[0, 2].plot(m.t, m.sigma, "k" + sty, lw=1, label=f"modes, {name}")
        ax[0, 2].plot(r.t, r.tension, "r" + sty, lw=1, label=f"IB spring tension, {name}")
        ax[1, 1].plot(m.t, np.abs(m.p[:, 0]), "k" + sty, lw=1, label=f"modes, {name}")
        ax[1, 1].plot(r.t, np.abs(r.modes[:, 0]), "r" + sty, lw=1, label=f"IB, {name}")
        sel = r.t >= 0.05
        out[name] = dict(
            R_end_ib=r.R[-1], R_end_modes=m.R[-1], area_end_ib=r.area[-1] / np.pi,
            area_end_modes=m.area[-1] / m.area[0],
            max_rel_shrinkage_diff_t_ge_0p05=float(np.max(np.abs(rel[sel[1:]]))),
            max_rel_shrinkage_diff_all=float(np.max(np.abs(rel))),
            sigma_ib_end=r.tension[-1], sigma_modes_end=m.sigma[-1],
            p2_end_ib=abs(r.modes[-1, 0]), p2_end_modes=abs(m.p[-1, 0]),
            length_change_ib=r.length[-1] / r.length[0] - 1.0,
            ib_dt=r.info["dt"], ib_steps=r.info["nsteps"], ib_wall_s=r.info["wall_time"],
        )  # fmt: skip
        for j in range(r.t.size):
            rows.append(dict(case=name, permeation="normal", t=r.t[j], R_ib=r.R[j], R_modes=Rm[j],
                             area_ib=r.area[j] / np.pi, Pi_ib=r.info["Pi"][j],
                             sigma_ib=r.tension[j], sigma_modes=np.interp(r.t[j], m.t, m.sigma),
                             p2_ib=abs(r.modes[j, 0]),
                             p2_modes=np.interp(r.t[j], m.t, np.abs(m.p[:, 0]))))  # fmt: skip
    out["vanthoff"]["target_area"] = 0.97
    out["vanthoff"]["area_rel_to_target"] = ib["vanthoff"].area[-1] / np.pi / 0.97 - 1.0
    rf, rn = ib["exp_full"], ib["exp"]
    ax[0, 0].plot(rf.t, rf.R, "b:", lw=1.5, label="IB full vector (5.4), exp")
    ax[1, 0].axhline(0.97, color="k", lw=0.6, ls=":", label="c_in0/c_out = 0.97")
    ax[1, 0].plot(md["vanthoff"].t, md["vanthoff"].area / np.pi, "k--", lw=1, label="modes")
    ax[1, 0].plot(ib["vanthoff"].t, ib["vanthoff"].area / np.pi, "r--", lw=1, label="IB")
    for i, c in ((0, "k"), (-1, "r")):
        _ib_shape(ax[1, 2], rn, i, color=c, lw=0.8, label=f"IB exp t = {rn.t[i]:.2f}")
    _modes_shape(ax[1, 2], md["exp"], -1, color="b", lw=0.8, ls="--", label="modes exp, end")
    ax[1, 2].set_aspect("equal")
    titles = [["R/R0", "(1-R_IB)/(1-R_modes) - 1", "tension sigma_hat"],
              ["A/A0 (van 't Hoff)", "|p_2|", "shapes (about the centroid)"]]  # fmt: skip
    for i in range(2):
        for j in range(3):
            ax[i, j].set_title(titles[i][j], fontsize=9)
            ax[i, j].legend(fontsize=7)
            if (i, j) != (1, 2):
                ax[i, j].set_xlabel(r"$t/\tau_0$")
    ax[0, 1].set_ylim(-0.1, 0.1)
    fig.suptitle("IB scene a: quiescent osmotic shrinkage, n = 64, N = 128, box 8 vs modes M = 32")
    fig.tight_layout()
    fig.savefig(RES / f"ib_permeable_{tag}.png", dpi=100)
    plt.close(fig)
    for j in range(rf.t.size):
        rows.append(dict(case="exp", permeation="full", t=rf.t[j], R_ib=rf.R[j],
                         area_ib=rf.area[j] / np.pi, sigma_ib=rf.tension[j],
                         p2_ib=abs(rf.modes[j, 0])))  # fmt: skip
    pd.DataFrame(rows).to_csv(RES / f"ib_permeable_{tag}.csv", index=False)

    def edge_tension_sd(r: IBResult) -> float:
        e = np.hypot(np.roll(r.X[-1], -1) - r.X[-1], np.roll(r.Y[-1], -1) - r.Y[-1])
        return float(np.std(r.info["k_spring"] * (e - r.info["dL"])))

    common = np.intersect1d(np.round(rn.t, 12), np.round(rf.t, 12))
    ia = np.searchsorted(np.round(rn.t, 12), common)
    ib_ = np.searchsorted(np.round(rf.t, 12), common)
    out["normal_vs_full"] = dict(
        max_area_diff_over_shrinkage=float(np.max(np.abs(rn.area[ia] - rf.area[ib_]))
                                           / (np.pi - rn.area[-1])),
        max_node_diff=float(np.max(np.hypot(rn.X[ia] - rf.X[ib_], rn.Y[ia] - rf.Y[ib_]))),
        max_p2_diff=float(np.max(np.abs(rn.modes[ia, 0] - rf.modes[ib_, 0]))),
        edge_tension_sd_end=dict(normal=edge_tension_sd(rn), full=edge_tension_sd(rf)),
        dt_stable=dict(normal=rn.info["dt_stable"], full=rf.info["dt_stable"]),
        dt_formula_full=rf.info["dt_formula"], steps=dict(normal=rn.info["nsteps"],
                                                           full=rf.info["nsteps"]),
        wall_s=dict(normal=rn.info["wall_time"], full=rf.info["wall_time"]),
    )  # fmt: skip
    out["params"] = dict(grid=GRID, modes_M=32, modes_dt=1e-4)
    return out


# --------------------------------------------------------------------------------------------
# (b) one reversal, impermeable vs permeable; (d) |p_2| and m*, linear vs IB
# --------------------------------------------------------------------------------------------
PSI_B = 5.59e-5  # psi = 1e-6 m^3/(N s), the thesis's scene b (docs/permeable.md 6 b)


def _reversal_scenes(noise: bool = True) -> dict[str, modes.Scene]:
    """The thesis scene (chi = 287, reversal at t0 = 4.37e-3 tau0, ellipse 0.8, Theta = 1.81e-3,
    t_end = t0 + 0.004) at M = 32: impermeable, and psi_hat0 = 5.59e-5 with Pi_hat0 = 1e5,
    k tau0 = 250 (docs/permeable.md 6 b)."""
    base = modes.thesis_scene(noise=noise, M=32)
    th = base.params.theta
    return {
        "impermeable": base.replace(name="ib b impermeable"),
        "permeable": base.replace(params=modes.ModelParams(lam=1.0, theta=th, psi=PSI_B),
                                  osmosis=ExponentialDecay(Pi0=1e5, k=250.0),
                                  name="ib b permeable"),
    }  # fmt: skip


def _rev_summary(t: np.ndarray, p: np.ndarray, sigma: np.ndarray, area: np.ndarray,
                 t0: float) -> dict[str, Any]:  # fmt: skip
    ts, i = D.t_star(t, p, t0)
    w = wrinkle_share(p)
    t138 = 1.38 * t0
    j = int(np.argmin(np.abs(t - t138)))
    after = t >= t0
    return dict(
        t_star=ts,
        m_star_at_t_star=float(D.dominant_mode(p[i])),
        p2_at_t_star=float(abs(p[i, 0])),
        sigma_min=float(np.min(sigma[after])),
        area_end=float(area[-1]),
        W_at_t138=float(w[j]),
        W_peak=float(np.max(w[after])),
    )


def scene_b(tag: str = "b") -> dict[str, Any]:
    scenes = _reversal_scenes()
    t0 = scenes["impermeable"].flow.t0
    ib = {k: simulate_permeable(sc, save_every=20, seed=5, **GRID) for k, sc in scenes.items()}
    # fixman=False: the same (uncorrected) heun on the impermeable scene as on the permeable
    # ones, which the Fixman drift does not cover (docs/stochastic.md 1), and as the committed
    # results were run with
    md = {k: modes.simulate(sc, "heun", 2e-6, seed=5, save_every=10, fixman=False)
          for k, sc in scenes.items()}  # fmt: skip
    fig, ax = plt.subplots(3, 3, figsize=(15, 12))
    for j, k in enumerate(scenes):
        _heat(ax[0, j], ib[k].t, ib[k].modes, f"IB (n = {GRID['n']}, N = {GRID['N']}), {k}")
        _heat(ax[1, j], md[k].t, md[k].p, f"modes (M = 32, heun), {k}")
    out: dict[str, Any] = {}
    rows = []
    for k in scenes:
        r, m = ib[k], md[k]
        sty = "-" if k == "impermeable" else "--"
        ax[0, 2].plot(r.t, r.tension, "r" + sty, lw=1, label=f"IB, {k}")
        ax[0, 2].plot(m.t, m.sigma, "k" + sty, lw=1, label=f"modes, {k}")
        am = np.ones_like(m.t) if m.R is None else m.area / m.area[0]
        ax[1, 2].plot(r.t, r.area / np.pi, "r" + sty, lw=1, label=f"IB, {k}")
        ax[1, 2].plot(m.t, am, "k" + sty, lw=1, label=f"modes, {k}")
        ax[2, 0].plot(r.t, np.abs(r.modes[:, 0]), "r" + sty, lw=1, label=f"IB, {k}")
        ax[2, 0].plot(m.t, np.abs(m.p[:, 0]), "k" + sty, lw=1, label=f"modes, {k}")
        ax[2, 1].semilogy(r.t, wrinkle_share(r.modes), "r" + sty, lw=1, label=f"IB, {k}")
        ax[2, 1].semilogy(m.t, wrinkle_share(m.p), "k" + sty, lw=1, label=f"modes, {k}")
        i = int(np.argmin(np.abs(r.t - 1.38 * t0)))
        _ib_shape(ax[2, 2], r, i, color="r", ls=sty, lw=0.8, label=f"IB {k}")
        out[f"ib_{k}"] = _rev_summary(r.t, r.modes, r.tension, r.area / np.pi, t0)
        out[f"ib_{k}"].update(wall_s=r.info["wall_time"], steps=r.info["nsteps"], dt=r.info["dt"],
                              status=r.status)  # fmt: skip
        out[f"modes_{k}"] = _rev_summary(m.t, m.p, m.sigma, am, t0)
        for j in range(r.t.size):
            rows.append(dict(solver="ibcheck", case=k, t=r.t[j], sigma=r.tension[j],
                             area=r.area[j] / np.pi, p2=abs(r.modes[j, 0]),
                             W=wrinkle_share(r.modes[j : j + 1])[0],
                             m_star=D.dominant_mode(r.modes[j])))  # fmt: skip
        for j in range(0, m.t.size, 2):
            rows.append(dict(solver="modes", case=k, t=m.t[j], sigma=m.sigma[j], area=am[j],
                             p2=abs(m.p[j, 0]), W=wrinkle_share(m.p[j : j + 1])[0],
                             m_star=D.dominant_mode(m.p[j])))  # fmt: skip
    for a, title in ((ax[0, 2], "tension"), (ax[1, 2], "A/A0"), (ax[2, 0], "|p_2|"),
                     (ax[2, 1], f"W: share of Delta in m >= {M_WRINKLE}")):  # fmt: skip
        a.axvline(t0, color="k", lw=0.5, ls=":")
        a.axvline(1.38 * t0, color="r", lw=0.5, ls=":")
        a.set_title(title, fontsize=9)
        a.set_xlabel(r"$t/\tau_0$")
        a.legend(fontsize=7)
    ax[2, 2].set_aspect("equal")
    ax[2, 2].legend(fontsize=7)
    ax[2, 2].set_title("IB shapes at t' = 1.38", fontsize=9)
    fig.suptitle("IB scene b: one reversal (chi = 287), impermeable vs psi = 5.59e-5, "
                 "Pi = 1e5 exp(-250 t); stochastic, seed 5")  # fmt: skip
    fig.tight_layout()
    fig.savefig(RES / f"ib_permeable_{tag}.png", dpi=100)
    plt.close(fig)
    pd.DataFrame(rows).to_csv(RES / f"ib_permeable_{tag}.csv", index=False)
    out["params"] = dict(grid=GRID, t0=t0, psi=PSI_B, Pi0=1e5, k=250.0, seed=5, modes_dt=2e-6)
    return out


def scene_d(seeds: tuple[int, ...] = (1, 2, 3), tag: str = "d") -> dict[str, Any]:
    """|p_2|(t) and m*(t) (eq. 3.2, floor 1e-5) of the permeable and impermeable reversal of
    scene b: modes (linear, M = 32 and M = 96) vs IB (N = 128), 3 stochastic seeds each."""
    scenes = _reversal_scenes()
    t0 = scenes["impermeable"].flow.t0
    IBLAB = f"IB N={GRID['N']}"
    M_ib = GRID["N"] // 4
    fig, ax = plt.subplots(2, 2, figsize=(13, 9))
    out: dict[str, Any] = {}
    rows = []
    for col, (k, sc) in enumerate(scenes.items()):
        series: dict[str, list] = {IBLAB: [], "modes M=32": [], "modes M=96": []}
        for s in seeds:
            r = simulate_permeable(sc.replace(M=max(M_ib, 32)), save_every=20, seed=s, **GRID)
            series[IBLAB].append((r.t, r.modes))
            # fixman=False: one scheme for permeable and impermeable (see scene_b)
            m = modes.simulate(sc, "heun", 2e-6, seed=s, save_every=10, fixman=False)
            series["modes M=32"].append((m.t, m.p))
            m96 = modes.simulate(sc.replace(M=96), "heun", 2e-6, seed=s, save_every=10,
                                 fixman=False)  # fmt: skip
            series["modes M=96"].append((m96.t, m96.p))
        for lab, c in ((IBLAB, "r"), ("modes M=32", "k"), ("modes M=96", "b")):
            tt = series[lab][0][0]
            p2 = np.array([np.interp(tt, t, np.abs(p[:, 0])) for t, p in series[lab]])
            ms = np.array([np.interp(tt, t, D.dominant_mode(p)) for t, p in series[lab]])
            ax[0, col].plot(tt, p2.mean(0), c, lw=1, label=lab)
            ax[0, col].fill_between(tt, p2.mean(0) - p2.std(0), p2.mean(0) + p2.std(0),
                                    color=c, alpha=0.2)  # fmt: skip
            ax[1, col].plot(tt, ms.mean(0), c, lw=1, label=lab)
            ax[1, col].fill_between(tt, ms.mean(0) - ms.std(0), ms.mean(0) + ms.std(0),
                                    color=c, alpha=0.2)  # fmt: skip
            stars = [_rev_summary(t, p, np.zeros(t.size), np.ones(t.size), t0)
                     for t, p in series[lab]]  # fmt: skip
            mst = np.array([x["m_star_at_t_star"] for x in stars])
            tst = np.array([x["t_star"] for x in stars])
            out[f"{k} {lab}"] = dict(m_star_at_t_star=mst.tolist(), mean=float(mst.mean()),
                                     sd=float(mst.std(ddof=1)), t_star=tst.tolist(),
                                     p2_at_t_star=[x["p2_at_t_star"] for x in stars])  # fmt: skip
            for j in range(0, tt.size, 2):
                rows.append(dict(case=k, solver=lab, t=tt[j], p2_mean=p2[:, j].mean(),
                                 p2_sd=p2[:, j].std(), m_star_mean=ms[:, j].mean(),
                                 m_star_sd=ms[:, j].std()))  # fmt: skip
        for a in ax[:, col]:
            a.axvline(t0, color="k", lw=0.5, ls=":")
            a.set_xlabel(r"$t/\tau_0$")
            a.legend(fontsize=7)
        ax[0, col].set_title(f"|p_2|, {k} (mean +- sd, {len(seeds)} seeds)", fontsize=9)
        ax[1, col].set_title(f"m* (eq. 3.2), {k}", fontsize=9)
    fig.suptitle("IB scene d (Fig. 5.5): linear modes vs IB, one reversal, chi = 287")
    fig.tight_layout()
    fig.savefig(RES / f"ib_permeable_{tag}.png", dpi=100)
    plt.close(fig)
    pd.DataFrame(rows).to_csv(RES / f"ib_permeable_{tag}.csv", index=False)
    out["params"] = dict(grid=GRID, seeds=list(seeds), t0=t0, psi=PSI_B, Pi0=1e5, k=250.0)
    return out


# --------------------------------------------------------------------------------------------
# (fdt) equipartition of a fluctuating permeable vesicle, fluid + permeation
# --------------------------------------------------------------------------------------------
def scene_fdt(t_end: float = 6.0, psi: float = 0.1) -> dict[str, Any]:
    """Theta = 0.01, ExcessInP2(Delta = 0.006), n = 32, N = 64, box 4 (as ibcheck's own
    equipartition test), psi = 0.1 with van 't Hoff c_out = c_in0 = 1000 (the area pinned near
    A0 by the osmotic stiffness), fluid + normal permeation + both noises. Expected
    <|p_m|^2> = Theta / E_m(sigma), E_m = (m^2 - 1)(m^2 - 3/2 + sigma) (docs/model.md), with
    sigma the mean spring tension and, as a second estimate, the band mean field sigma_bar
    (m = 2..12) of tests/test_ib_thermal.py."""
    from scipy.optimize import brentq

    th, M = 0.01, 12
    sc = modes.Scene(params=modes.ModelParams(theta=th, psi=psi),
                     shape=modes.ExcessInP2(delta=0.006), noise=True, t_end=t_end, M=M,
                     osmosis=VantHoff(c_out=1000.0, c_in0=1000.0))  # fmt: skip
    r = simulate_permeable(sc, n=32, N=64, box=4.0, save_every=20, seed=1, M=M)
    sel = r.t >= 0.5
    P = np.mean(np.abs(r.modes[sel]) ** 2, axis=0)
    s = float(np.mean(r.tension[sel]))
    m = np.arange(2, M + 1)
    ratio_s = P / (th / ((m * m - 1) * (m * m - 1.5 + s)))
    dband = float(np.sum((m * m - 1) * P))
    sbar = brentq(lambda x: float(np.sum(th / (m * m - 1.5 + x)) - dband), -2.49, 1e4)
    ratio_b = P / (th / ((m * m - 1) * (m * m - 1.5 + sbar)))
    # block standard error (10 blocks)
    blocks = np.array_split(np.abs(r.modes[sel]) ** 2, 10)
    se = np.std([b.mean(0) for b in blocks], axis=0, ddof=1) / np.sqrt(10) / P
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.errorbar(m, ratio_s, yerr=se * ratio_s, fmt="o", label=f"sigma = spring tension {s:.2f}")
    ax.errorbar(m + 0.1, ratio_b, yerr=se * ratio_b, fmt="s", label=f"band mean field {sbar:.2f}")
    ax.axhline(1.0, color="k", lw=0.6)
    ax.set(xlabel="m", ylabel=r"$\langle|p_m|^2\rangle E_m/\Theta$",
           title=f"permeable IB equipartition, psi = {psi}, Theta = {th}, t = {t_end}")  # fmt: skip
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(RES / "ib_permeable_fdt.png", dpi=100)
    plt.close(fig)
    pd.DataFrame(dict(m=m, mean_abs2=P, ratio_spring=ratio_s, ratio_band=ratio_b,
                      rel_stderr=se)).to_csv(RES / "ib_permeable_fdt.csv", index=False)  # fmt: skip
    return dict(psi=psi, theta=th, t_end=t_end, sigma_spring=s, sigma_band=sbar,
                ratio_spring=ratio_s.tolist(), ratio_band=ratio_b.tolist(),
                rel_stderr=se.tolist(), area_mean=float(np.mean(r.area[sel]) / np.pi),
                area_sd=float(np.std(r.area[sel]) / np.pi), steps=r.info["nsteps"],
                dt=r.info["dt"], status=r.status, wall_s=r.info["wall_time"])  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scene", choices=["a", "b", "d", "fdt"], required=True)
    ap.add_argument("--t-end", type=float, default=6.0, help="fdt only: run length (tau)")
    ap.add_argument("--n", type=int, default=64, help="a, b, d: IB grid points per side")
    ap.add_argument("--N", type=int, default=128, help="a, b, d: IB membrane nodes")
    ap.add_argument("--seeds", type=int, default=3, help="d only: stochastic seeds 1..seeds")
    args = ap.parse_args(argv)
    RES.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    s = args.scene
    GRID.update(n=args.n, N=args.N)
    tag = s if (args.n, args.N) == (64, 128) or s == "fdt" else f"{s}_n{args.n}"
    if s == "fdt":
        out = scene_fdt(args.t_end)
    elif s == "d":
        out = scene_d(tuple(range(1, args.seeds + 1)), tag)
    else:
        out = {"a": scene_a, "b": scene_b}[s](tag)
    out["wall_time_s"] = time.perf_counter() - t
    out["command"] = "python benchmarks/ib_permeable.py " + " ".join(argv or sys.argv[1:])
    (RES / f"ib_permeable_{tag}.json").write_text(json.dumps(_clean(out), indent=1, default=float))
    print(f"scene {s}: {out['wall_time_s']:.1f} s -> {RES}/ib_permeable_{tag}.png/.csv/.json")


if __name__ == "__main__":
    main()
