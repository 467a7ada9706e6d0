"""The thesis's chapter-5 scenes on the permeable mode model (docs/permeable.md section 6).

    python benchmarks/permeable_scenes.py --scene a    # Fig. 5.1: quiescent osmotic shrinkage
    python benchmarks/permeable_scenes.py --scene b    # Fig. 5.2: one reversal, imp. vs perm.
    python benchmarks/permeable_scenes.py --scene c    # Figs. 5.3-5.4: m* vs psi and vs Pi0
    python benchmarks/permeable_scenes.py --scene all [--quick]

Each writes benchmarks/results/permeable_<scene>.png, .csv (the curves / the sweep table) and
.json (the scalar numbers docs/permeable.md quotes). SI input as printed in the thesis
(kappa = 1e-19 J, eta = 1e-3 Pa s, A = 1.0053e-9 m^2, T = 293 K, L_d = 4e-4 m), converted by
modes.SIParameters and modes.osmosis.PermeableSI. The thesis does not give its osmotic
pressure in a usable unit (F_p = 2 in eq. 5.15 is kappa / R^3, i.e. 3.5e-5 Pa) nor its decay
constant k0; the values used here are stated in each scene and in docs/permeable.md, and were
chosen before looking at the outcome (the drive psi_hat Pi_hat is what matters).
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

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import modes  # noqa: E402
from modes import diagnostics as D  # noqa: E402
from modes.geometry import shape_from_modes  # noqa: E402
from modes.osmosis import ExponentialDecay, PermeableSI, VantHoff  # noqa: E402
from modes.permeable import length_ratio  # noqa: E402
from modes.status import Status  # noqa: E402

RES = ROOT / "benchmarks" / "results"
SI = modes.SIParameters()  # the thesis's quasi-circular scene (docs/model.md 1)
THETA = SI.theta  # 1.81e-3
M_WRINKLE = 6  # modes m >= 6 count as wrinkles in W(t)


def psi_hat(psi_si: float) -> float:
    """eta_out psi / R0 for psi in m^3/(N s) (docs/model.md 1)."""
    return PermeableSI(psi=psi_si).psi_hat


def wrinkle_fraction(r: modes.Result, mmin: int = M_WRINKLE) -> np.ndarray:
    """W(t) = sum_{m >= mmin} (m^2 - 1)|p_m|^2 / Delta(t): the share of the excess length
    held by wrinkles."""
    m = r.m
    a = (m * m - 1.0) * np.abs(r.p) ** 2
    return a[:, m >= mmin].sum(axis=1) / a.sum(axis=1)


def smoothing_time(r: modes.Result, w: np.ndarray, t_from: float = 0.0) -> float:
    """First time after the peak of W (at t >= t_from) at which W < W_peak / 10 (NaN if never)."""
    idx = np.nonzero(r.t >= t_from)[0]
    ip = idx[np.argmax(w[idx])]
    after = np.nonzero((np.arange(w.size) > ip) & (w < 0.1 * w[ip]))[0]
    return float(r.t[after[0]]) if after.size else math.nan


def _summary(r: modes.Result, t_rev: float | None) -> dict[str, Any]:
    w = wrinkle_fraction(r)
    out: dict[str, Any] = {"status": r.status, "message": r.message}
    out["sigma_min"] = float(r.sigma.min())
    out["band_edge_at_sigma_min"] = math.sqrt(max(1.5 - float(r.sigma.min()), 0.0))
    ip = int(np.argmax(w))
    out["W_peak"], out["t_W_peak"] = float(w[ip]), float(r.t[ip])
    out["m_star_at_W_peak"] = float(D.dominant_mode(r.p[ip]))
    out["t_smooth"] = smoothing_time(r, w, t_rev or 0.0)
    out["W_end"] = float(w[-1])
    if t_rev is not None:
        ts, i = D.t_star(r.t, r.p, t_rev)
        out["t_star"], out["m_star"] = ts, float(D.dominant_mode(r.p[i]))
    if r.R is not None:
        out["R_end"] = float(r.R[-1])
        out["area_ratio_end"] = float(r.area[-1] / r.area[0])
        out["length_drift"] = float(np.max(np.abs(length_ratio(r) - 1.0)))
    return out


def _heat(ax, r: modes.Result, title: str, vmin: float = -7.0) -> None:  # noqa: ANN001
    z = np.log10(np.abs(r.p).T + 1e-16)
    im = ax.pcolormesh(r.t, r.m, z, shading="nearest", vmin=vmin, vmax=0.0, cmap="viridis")
    for tr in r.reversal_times:
        ax.axvline(tr, color="w", lw=0.6, ls=":")
    ax.set_title(title, fontsize=8)
    ax.set_xlabel(r"$t/\tau_0$")
    ax.set_ylabel("m")
    plt.colorbar(im, ax=ax, label=r"$\log_{10}|p_m|$")


def _shape(ax, r: modes.Result, i: int, **kw: Any) -> None:  # noqa: ANN001
    R = 1.0 if r.R is None else float(r.R[i])
    x, y = shape_from_modes(r.p[i], 512, R=R)
    ax.plot(np.r_[x, x[0]], np.r_[y, y[0]], **kw)


# --------------------------------------------------------------------------------------------
# (a) quiescent fluid, osmotic shrinkage (thesis section 5.2, Fig. 5.1)
# --------------------------------------------------------------------------------------------
def scene_a(quick: bool) -> dict[str, Any]:
    """psi = 5e-6 m^3/(N s) (psi_hat0 = 2.80e-4), ellipse 0.8 (Delta = 0.060 quadratic;
    the thesis's 0.058), Pi_hat0 = 1e5 (1.75 Pa), k tau0 = 1000 (k = 17.5 1/s): shrinkage
    psi Pi0 / k = 2.8 % of R. Van 't Hoff with the same initial Pi and the same final area:
    c_in0 / c_out = 0.945, c_out - c_in0 = 1e5. Deterministic (rk2, seed amplitude 1e-4 in
    every mode, like the thermal amplitude of m ~ 20) and stochastic (heun, Theta = 1.81e-3)."""
    M = 64 if quick else 96
    psi = psi_hat(5e-6)
    Pi0, k, t_end, dt = 1e5, 1000.0, 0.01, 2e-6
    ratio = 0.945
    c_out = Pi0 / (1.0 - ratio)
    laws = {"exp": ExponentialDecay(Pi0=Pi0, k=k), "vanthoff": VantHoff(c_out, ratio * c_out)}
    runs = {}
    for law_name, law in laws.items():
        for noise in (False, True):
            sc = modes.Scene(
                params=modes.ModelParams(psi=psi, theta=THETA),
                shape=modes.Ellipse(axis_ratio=0.8, seed_amplitude=0.0 if noise else 1e-4),
                M=M, t_end=t_end, noise=noise, osmosis=law, name=f"a {law_name}",
            )  # fmt: skip
            runs[(law_name, noise)] = modes.simulate(sc, "heun" if noise else "rk2", dt,
                                                     seed=11, save_every=25,
                                                     fixman=False)  # fmt: skip
    rd, rs = runs[("exp", False)], runs[("exp", True)]
    fig, ax = plt.subplots(2, 3, figsize=(15, 8.5))
    _heat(ax[0, 0], rd, "[a] deterministic (rk2, seeded 1e-4), exponential Pi")
    _heat(ax[0, 1], rs, "[b] stochastic (heun, Theta = 1.81e-3), exponential Pi")
    for (ln, noise), r in runs.items():
        ls = "-" if not noise else "--"
        lab = f"{ln}, {'stoch' if noise else 'det'}"
        ax[0, 2].plot(r.t, r.Pi, ls, label=lab)
        ax[1, 0].plot(r.t, r.area / r.area[0], ls, label=lab)
        ax[1, 1].plot(r.t, wrinkle_fraction(r), ls, label=lab)
    ax[0, 2].set_title("[c] osmotic pressure (kappa/R0^3)", fontsize=8)
    ax[1, 0].axhline(ratio, color="k", lw=0.6, ls=":", label="c_in0/c_out")
    ax[1, 0].set_title("[d] area A(t)/A0", fontsize=8)
    ax[1, 1].set_yscale("log")
    ax[1, 1].set_title(f"[e] W(t): share of Delta in modes m >= {M_WRINKLE}", fontsize=8)
    for a in (ax[0, 2], ax[1, 0], ax[1, 1]):
        a.set_xlabel(r"$t/\tau_0$")
        a.legend(fontsize=7)
    ws = wrinkle_fraction(rs)
    ip = int(np.argmax(ws))
    for i, c, lab in ((0, "k", "t = 0"), (ip, "r", f"W peak t = {rs.t[ip]:.4f}"),
                      (-1, "b", f"end t = {rs.t[-1]:.3f}")):  # fmt: skip
        _shape(ax[1, 2], rs, i, color=c, lw=0.8, label=lab)
    ax[1, 2].set_aspect("equal")
    ax[1, 2].legend(fontsize=7, loc="center")  # inside the shapes, where no curve runs
    ax[1, 2].set_title("[f] stochastic shapes (R in R0)", fontsize=8)
    ax[1, 2].set_xlabel(r"$x/R_0$")
    ax[1, 2].set_ylabel(r"$y/R_0$")
    ax[0, 2].set_ylabel(r"$\hat\Pi = \Pi R_0^3/\kappa$")
    ax[1, 0].set_ylabel(r"$A/A_0$")
    ax[1, 1].set_ylabel("W")
    fig.suptitle(f"Scene a: quiescent osmotic shrinkage, psi_hat0 = {psi:.3g}, M = {M}")
    fig.tight_layout()
    fig.savefig(RES / "permeable_a.png", dpi=110)
    plt.close(fig)
    rows = []
    for (ln, noise), r in runs.items():
        w = wrinkle_fraction(r)
        ms = D.dominant_mode(r.p)
        for j in range(r.t.size):
            rows.append(dict(law=ln, noise=noise, t=r.t[j], R=r.R[j], area=r.area[j],
                             Pi=r.Pi[j], sigma=r.sigma[j], delta=r.delta[j], W=w[j],
                             m_star=ms[j]))  # fmt: skip
    pd.DataFrame(rows).to_csv(RES / "permeable_a.csv", index=False)
    out = {f"{ln}_{'stoch' if n else 'det'}": _summary(r, None) for (ln, n), r in runs.items()}
    out["params"] = dict(psi_hat0=psi, Pi0_hat=Pi0, k_tau0=k, c_ratio=ratio, c_out=c_out, M=M,
                         dt=dt, t_end=t_end, Pi0_Pa=Pi0 * PermeableSI().pressure_unit,
                         k_per_s=k / SI.tau)  # fmt: skip
    out["vanthoff_target_area_ratio"] = ratio
    return out


# --------------------------------------------------------------------------------------------
# (b) one reversal, impermeable vs permeable (thesis section 5.3.1, Fig. 5.2)
# --------------------------------------------------------------------------------------------
def scene_b(quick: bool) -> dict[str, Any]:
    """The thesis scene (S = 4 1/s, reversal at t' = 1, ellipse 0.8) with psi = 1e-6
    m^3/(N s) (psi_hat0 = 5.59e-5; the thesis prints 'm^3/(pN s)'): impermeable; F_p = 2
    (Pi_hat0 = 2, eq. 5.15 read literally); Pi_hat0 = 1e5 with k tau0 = 250 (the pressure
    decays over the post-reversal window)."""
    M = 64 if quick else 96
    base = modes.thesis_scene(noise=False, M=M)
    t0 = base.flow.t0
    t_end = t0 + (0.006 if quick else 0.008)
    psi = psi_hat(1e-6)
    cases = [("impermeable", 0.0, None),
             ("psi=1e-6, F_p=2", psi, ExponentialDecay(Pi0=2.0, k=0.0)),
             ("psi=1e-6, Pi0=1e5", psi, ExponentialDecay(Pi0=1e5, k=250.0))]  # fmt: skip
    runs = {}
    for name, ps, law in cases:
        for noise in (False, True):
            sc = base.replace(
                params=modes.ModelParams(lam=1.0, theta=THETA, psi=ps),
                shape=modes.Ellipse(axis_ratio=0.8, seed_amplitude=0.0 if noise else 1e-4),
                t_end=t_end, noise=noise, osmosis=law, name=f"b {name}",
            )  # fmt: skip
            # fixman=False: one scheme for psi = 0 and psi > 0 (the Fixman drift, the default
            # since issue 10 on impermeable noisy runs, is not derived for permeable ones)
            runs[(name, noise)] = modes.simulate(sc, "heun" if noise else "rk2", 2e-6, seed=5,
                                                 save_every=10, fixman=False)  # fmt: skip
    t138 = 1.38 / (SI.strain_rate * SI.tau)  # the thesis's t' = 1.38
    fig, ax = plt.subplots(3, 3, figsize=(15, 12))
    for j, (name, _, _) in enumerate(cases):
        _heat(ax[0, j], runs[(name, False)], f"deterministic (seeded 1e-4): {name}")
        _heat(ax[1, j], runs[(name, True)], f"stochastic: {name}")
    for (name, noise), r in runs.items():
        ls = "--" if noise else "-"
        lab = f"{name}, {'stoch' if noise else 'det'}"
        ax[2, 0].semilogy(r.t, wrinkle_fraction(r) + 1e-16, ls, label=lab)
        if r.R is not None:
            ax[2, 1].plot(r.t, r.area / r.area[0], ls, label=lab)
    for a in (ax[2, 0], ax[2, 1]):
        a.axvline(t0, color="k", lw=0.6, ls=":")
        a.axvline(t138, color="r", lw=0.6, ls=":")
        a.set_xlabel(r"$t/\tau_0$")
        a.legend(fontsize=7)
    ax[2, 0].set_ylim(1e-6, 1.5)
    ax[2, 0].set_title(f"W(t), share of Delta in m >= {M_WRINKLE} (red: t' = 1.38)", fontsize=8)
    ax[2, 1].set_title("area A(t)/A0", fontsize=8)
    i138 = {k: int(np.argmin(np.abs(r.t - t138))) for k, r in runs.items()}
    colors = ["k", "tab:blue", "tab:red"]
    for j, (name, _, _) in enumerate(cases):
        r = runs[(name, True)]
        _shape(ax[2, 2], r, i138[(name, True)], color=colors[j], lw=0.8, label=name)
    ax[2, 2].set_aspect("equal")
    ax[2, 2].legend(fontsize=7)
    ax[2, 2].set_title("stochastic shapes at t' = 1.38", fontsize=8)
    fig.suptitle(f"Scene b: one reversal (S = 4 1/s, t0 = {t0:.4g} tau0), M = {M}")
    fig.tight_layout()
    fig.savefig(RES / "permeable_b.png", dpi=100)
    plt.close(fig)
    rows = []
    for (name, noise), r in runs.items():
        w = wrinkle_fraction(r)
        for j in range(0, r.t.size, 5):
            rows.append(dict(case=name, noise=noise, t=r.t[j], W=w[j], sigma=r.sigma[j],
                             delta=r.delta[j], p2=abs(r.p[j, 0]),
                             R=1.0 if r.R is None else r.R[j]))  # fmt: skip
    pd.DataFrame(rows).to_csv(RES / "permeable_b.csv", index=False)
    out: dict[str, Any] = {}
    for (name, noise), r in runs.items():
        s = _summary(r, t0)
        s["W_at_t138"] = float(wrinkle_fraction(r)[i138[(name, noise)]])
        out[f"{name}, {'stoch' if noise else 'det'}"] = s
    out["params"] = dict(psi_hat0=psi, M=M, t0=t0, t_end=t_end, t138=t138, dt=2e-6)
    return out


# --------------------------------------------------------------------------------------------
# (c) m* against psi and against Pi0 for several flow strengths (Figs. 5.3-5.4)
# --------------------------------------------------------------------------------------------
def _reversal_scene(S: float, M: int, psi: float, Pi0: float, k0: float, noise: bool):
    si = modes.SIParameters(strain_rate=S)
    t0 = float(si.nondim_time(1.0 / S))
    law = ExponentialDecay.thesis(Pi0=Pi0, k0=k0, psi=psi) if psi > 0 else None
    return modes.Scene(
        params=modes.ModelParams(lam=1.0, theta=THETA, psi=psi),
        shape=modes.Ellipse(axis_ratio=0.8, seed_amplitude=0.0 if noise else 1e-4),
        flow=modes.Reversal(chi=si.chi, t0=t0), M=M, t_end=t0 + 0.003, noise=noise,
        osmosis=law, name=f"c S={S}",
    )  # fmt: skip


def scene_c(quick: bool) -> dict[str, Any]:
    """m* at t* (thesis eq. 3.2, t* = smallest |p_2| after the reversal) against psi at
    Pi_hat0 = 1e4 and against Pi_hat0 at psi = 5e-6 m^3/(N s), for S = 4, 8, 16, 32 1/s;
    the thesis's law k = k0 psi with k0 fixed so that k tau0 = 250 at psi = 5e-6 (then the
    total shrinkage Pi0 / k0 does not depend on psi). Deterministic (rk2, seeded 1e-4) and
    stochastic (heun, n_real realizations, mean and standard deviation)."""
    M = 96 if quick else 128
    n_real = 2 if quick else 3
    S_list = (4.0, 8.0, 16.0, 32.0)
    psi_si = (1e-8, 1e-6, 5e-6) if quick else (1e-8, 1e-7, 1e-6, 5e-6)
    Pi_list = (0.0, 1e4, 1e5) if quick else (0.0, 1e3, 1e4, 3e4, 1e5)
    k0 = 250.0 / psi_hat(5e-6)
    rows = []
    t_wall = time.perf_counter()
    grid = [("psi", psi_hat(p), 1e4, p) for p in psi_si]
    grid += [("Pi0", psi_hat(5e-6), P, 5e-6) for P in Pi_list]
    for S in S_list:
        imp = _reversal_scene(S, M, 0.0, 0.0, k0, True)
        dt = 0.5 * modes.suggest_dt(imp, "heun")
        for sweep, psi, Pi0, p_si in grid:
            for real in range(n_real + 1):
                noise = real > 0
                sc = _reversal_scene(S, M, psi, Pi0, k0, noise)
                r = modes.simulate(sc, "heun" if noise else "rk2", dt, seed=100 + real,
                                   save_every=5, fixman=False)  # fmt: skip
                row = dict(sweep=sweep, S=S, psi_si=p_si, psi_hat=psi, Pi0_hat=Pi0,
                           noise=noise, realization=real, status=r.status, dt=dt)  # fmt: skip
                if r.status is Status.OK:
                    ts, i = D.t_star(r.t, r.p, sc.flow.t0)
                    row.update(t_star=ts, m_star=float(D.dominant_mode(r.p[i])),
                               sigma_min=float(r.sigma.min()), R_end=float(r.R[-1]),
                               delta_end=float(r.delta[-1]))  # fmt: skip
                rows.append(row)
    df = pd.DataFrame(rows)
    df.to_csv(RES / "permeable_c.csv", index=False)
    fig, ax = plt.subplots(1, 2, figsize=(13, 5))
    axes = (
        ("psi", "psi_si", r"$\psi$ [m$^3$/(N s)]"),
        ("Pi0", "Pi0_hat", r"$\hat\Pi_0$ ($\kappa/R_0^3$)"),
    )
    for j, (sweep, xcol, xlab) in enumerate(axes):
        d = df[df.sweep == sweep]
        for c, S in zip(["k", "tab:blue", "tab:green", "tab:red"], S_list, strict=True):
            dd = d[(d.S == S) & ~d.noise].sort_values(xcol)
            x = dd[xcol].to_numpy(float)
            xp = np.where(x > 0, x, (x[x > 0].min() / 10) if (x > 0).any() else 1.0)
            ax[j].plot(xp, dd.m_star, "o-", color=c, label=f"S = {S:g} det")
            st = d[(d.S == S) & d.noise].groupby(xcol).m_star.agg(["mean", "std"])
            xs = st.index.to_numpy(float)
            xs = np.where(xs > 0, xs, xp.min())
            ax[j].errorbar(xs * 1.08, st["mean"], st["std"], fmt="s--", color=c, ms=4,
                           label=f"S = {S:g} stoch (n = {n_real})")  # fmt: skip
        ax[j].axhline(4.0, color="gray", lw=0.6, ls=":")
        ax[j].set_xscale("log")
        ax[j].set_xlabel(xlab + (" (0 plotted at the left)" if sweep == "Pi0" else ""))
        ax[j].set_ylabel("m* at t*")
        ax[j].legend(fontsize=6, ncol=2)
    ax[0].set_title(r"m* vs $\psi$ at $\hat\Pi_0 = 10^4$ (thesis Fig. 5.3a)", fontsize=9)
    ax[1].set_title(r"m* vs $\hat\Pi_0$ at $\psi = 5\times10^{-6}$ (thesis Fig. 5.4a)",
                    fontsize=9)  # fmt: skip
    fig.suptitle(f"Scene c: M = {M}, k = k0 psi with k tau0 = 250 at psi = 5e-6")
    fig.tight_layout()
    fig.savefig(RES / "permeable_c.png", dpi=110)
    plt.close(fig)
    agg = (df[df.status == Status.OK].groupby(["sweep", "S", "psi_si", "Pi0_hat", "noise"]).m_star
           .agg(["mean", "std", "count"]).reset_index())  # fmt: skip
    wall = time.perf_counter() - t_wall
    return {
        "table": agg.to_dict(orient="records"),
        "n_failed": int((df.status != Status.OK).sum()),
        "params": dict(M=M, n_real=n_real, k0_hat=k0, wall_s=wall),
    }


def _clean(x: Any) -> Any:
    """NaN -> None so that the .json is strict JSON."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, float | np.floating) and not math.isfinite(float(x)):
        return None
    if isinstance(x, np.generic):
        return x.item()
    return x


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scene", choices=["a", "b", "c", "all"], default="all")
    ap.add_argument("--quick", action="store_true", help="fewer modes / points")
    args = ap.parse_args(argv)
    RES.mkdir(parents=True, exist_ok=True)
    for s in ("a", "b", "c") if args.scene == "all" else (args.scene,):
        t = time.perf_counter()
        out = {"a": scene_a, "b": scene_b, "c": scene_c}[s](args.quick)
        out["wall_time_s"] = time.perf_counter() - t
        out["command"] = f"python benchmarks/permeable_scenes.py --scene {s}" + (
            " --quick" if args.quick else "")  # fmt: skip
        (RES / f"permeable_{s}.json").write_text(json.dumps(_clean(out), indent=1, default=float))
        print(f"scene {s}: {out['wall_time_s']:.1f} s -> {RES}/permeable_{s}.png/.csv/.json")


if __name__ == "__main__":
    main()
