"""Linear vs nonlinear, side by side: one scene through `modes` and through `ibcheck`.

This module depends on both solvers, so it lives in the layer above both: `ibcheck` (which
exists to check `modes`) imports `modes`, never the reverse. The `modes compare` command
reaches it by importing `ibcheck.compare` inside its command function (modes/cli.py
`_compare`), so no module of `modes` imports `ibcheck` (tests/test_compare.py checks that).
Both solvers use the same scene, units (R0, tau) and p_m normalization (modes.geometry), so
their modes are compared directly, at the IB's saved times.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ibcheck.solve import simulate as ib_simulate
from modes.diagnostics import dominant_mode, t_star, t_star_warning, tension_peak_periods
from modes.result import Result
from modes.scene import Scene
from modes.solve import simulate, suggest_dt


@dataclass(frozen=True, eq=False)
class Comparison:
    """Both results, aligned: `t` = the IB's saved times, `p_modes` and `p_ib` of shape
    (len(t), M - 1) for the shared modes m = 2..M, `sigma_modes` and `sigma_ib`."""

    scene: Scene
    modes_result: Result
    ib_result: Any
    t: np.ndarray
    m: np.ndarray
    p_modes: np.ndarray
    p_ib: np.ndarray
    sigma_modes: np.ndarray
    sigma_ib: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    def relative_difference(self) -> np.ndarray:
        """|p_ib - p_modes| / max_t |p_modes| per mode and time, shape (len(t), M - 1)."""
        scale = np.max(np.abs(self.p_modes), axis=0)
        return np.abs(self.p_ib - self.p_modes) / np.where(scale > 0, scale, 1.0)

    def summary(self) -> pd.DataFrame:
        """t*, m* at t*, min sigma (over the run and after the IB's start-up transient,
        `startup_time`), reversal times and tension-peak periods from both; see `warnings()`
        for the numbers that mean nothing."""
        rows = []
        rev = self.modes_result.reversal_times
        t_su = self.startup_time()
        for name, p, sig in (("modes", self.p_modes, self.sigma_modes),
                             ("ibcheck", self.p_ib, self.sigma_ib)):  # fmt: skip
            row: dict[str, Any] = {"solver": name}
            if len(rev) and self.t[-1] >= rev[0]:
                ts, i = t_star(self.t, p, float(rev[0]))
                row.update(t_star=ts, m_star=float(dominant_mode(p[i])))
            else:
                row.update(t_star=np.nan, m_star=np.nan)
            row["min_sigma"] = float(np.min(sig))
            after = sig[self.t >= t_su]
            row["min_sigma_after_startup"] = float(np.min(after)) if after.size else np.nan
            per = tension_peak_periods(self.t, sig)
            row["mean_tension_period"] = float(np.mean(per)) if per.size else np.nan
            rows.append(row)
        rows[0]["reversal_times"] = list(np.round(rev, 10))
        chi = np.asarray(self.ib_result.chi)
        flips = self.t[1:][np.sign(chi[1:]) != np.sign(chi[:-1])]
        rows[1]["reversal_times"] = list(np.round(flips, 10))
        return pd.DataFrame(rows)

    def startup_time(self, tol: float = 0.1) -> float:
        """End of the IB's start-up transient: the first saved time at which the IB tension is
        within tol * max_t |sigma_modes| of the model's. The IB springs start unstretched and
        the fluid at rest, so its tension takes a while to build up, while the mode model's
        tension is set at every instant by the length constraint (docs/model.md 4). t[-1]
        when it never catches up (then every IB tension of the run is transient)."""
        return startup_time(self.t, self.sigma_ib, self.sigma_modes, tol)

    def warnings(self, tol: float = 0.1) -> list[str]:
        """Numbers of `summary()` that mean nothing: the IB's min sigma taken inside its
        start-up transient; t* where |p_2| never dipped (modes.diagnostics.t_star_warning)."""
        out = []
        t_su = self.startup_time(tol)
        j = int(np.argmin(self.sigma_ib))
        if self.t[j] < t_su or t_su >= self.t[-1]:
            after = self.sigma_ib[self.t >= t_su]
            rest = (f"the smallest after it is {float(np.min(after)):.4g}" if after.size > 1
                    else "no IB tension after it")  # fmt: skip
            out.append(f"ibcheck min_sigma = {self.sigma_ib[j]:.4g} at t = {self.t[j]:.4g} is "
                       f"from the start-up transient (the IB tension comes within {tol:.0%} of "
                       f"the model's only at t = {t_su:.4g}); {rest}")  # fmt: skip
        rev = self.modes_result.reversal_times
        if len(rev) and self.t[-1] >= rev[0]:
            for name, p in (("modes", self.p_modes), ("ibcheck", self.p_ib)):
                w = t_star_warning(self.t, p, float(rev[0]))
                if w:
                    out.append(f"{name}: {w}")
        return out

    def to_frame(self) -> pd.DataFrame:
        nt, nm = self.p_modes.shape
        rd = self.relative_difference()
        return pd.DataFrame({
            "t": np.repeat(self.t, nm), "m": np.tile(self.m, nt),
            "abs_modes": np.abs(self.p_modes).ravel(), "abs_ib": np.abs(self.p_ib).ravel(),
            "rel_diff": rd.ravel(),
        })  # fmt: skip


def startup_time(t: np.ndarray, sigma_ib: np.ndarray, sigma_ref: np.ndarray,
                 tol: float = 0.1) -> float:  # fmt: skip
    """First t at which |sigma_ib - sigma_ref| <= tol * max|sigma_ref| (t[-1] if never):
    the end of the IB's start-up transient (see Comparison.startup_time)."""
    if not 0 < tol < 1:
        raise ValueError(f"tol must be in (0, 1), got {tol}")
    t, a, b = np.asarray(t), np.asarray(sigma_ib), np.asarray(sigma_ref)
    scale = float(np.max(np.abs(b))) or 1.0
    ok = np.nonzero(np.abs(a - b) <= tol * scale)[0]
    return float(t[ok[0]]) if ok.size else float(t[-1])


def compare(
    scene: Scene,
    ib_settings: Any = None,
    *,
    method: str | None = None,
    dt: float | None = None,
    seed: int = 0,
    progress: bool = False,
    **ib_overrides: Any,
) -> Comparison:
    """Run `scene` through both solvers and align them in time and mode.

    ib_settings / ib_overrides: ibcheck.IBSettings (n, N, box, dt, save_every, ...).
    method/dt: for `modes` (default rk4, or heun with noise, at the suggested step). The same
    integer seed is given to both (their noise streams are different objects: the mode model's
    are per mode, the IB's per grid cell, so realizations are not the same path)."""
    if scene.params.tension is not None and "pretension" not in ib_overrides:
        # a fixed-tension scene: the IB springs are pre-stretched to carry that tension
        ib_overrides["pretension"] = float(scene.params.tension)
    ib = ib_simulate(scene, ib_settings, seed=seed, progress=progress, **ib_overrides)
    M = ib.modes.shape[1] + 1
    sc = scene.replace(M=max(M, 3)) if scene.M != M else scene
    meth = method or ("heun" if sc.noise else "rk4")
    step = dt if dt is not None else suggest_dt(sc, meth)
    # the modes grid refines the IB's save interval, so every IB snapshot is a modes step
    t_ib = np.asarray(ib.t)
    ib_dt = float(ib.info["dt"])
    k = max(1, int(np.ceil(ib_dt / step - 1e-9)))
    res = simulate(sc.replace(t_end=float(t_ib[-1])), meth, ib_dt / k, seed=seed,
                   save_every=k)  # fmt: skip
    idx = np.clip(np.searchsorted(res.t, t_ib - 0.25 * res.dt), 0, len(res.t) - 1)
    return Comparison(
        scene=sc, modes_result=res, ib_result=ib, t=np.asarray(ib.t), m=np.arange(2, M + 1),
        p_modes=res.p[idx], p_ib=np.asarray(ib.modes), sigma_modes=res.sigma[idx],
        sigma_ib=np.asarray(ib.tension),
        info={"modes_method": meth, "modes_dt": res.dt, "ib_status": ib.status,
              "ib_message": ib.message, "modes_status": res.status,
              "max_time_offset": float(np.max(np.abs(res.t[idx] - ib.t)))},
    )  # fmt: skip


def make_figures(c: Comparison, modes_to_show: tuple[int, ...] = (2, 3, 4)) -> dict:
    """The comparison's figures, by file name (matplotlib Figures, not yet saved): |p_m|(t)
    overlaid, the two spectra side by side, shapes at five times, the tensions (with the IB's
    start-up transient shaded), the per-mode relative difference. Legends sit outside the
    data; time axes carry at most 6 ticks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from modes.geometry import shape_from_modes

    def time_axis(ax) -> None:  # noqa: ANN001
        ax.xaxis.set_major_locator(MaxNLocator(nbins=5, min_n_ticks=3))
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4), useMathText=True)
        ax.set_xlabel(r"$t/\tau$")

    figs = {}
    outside = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    # |p_m|(t)
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    i_dom = int(np.argmax(np.max(np.abs(c.p_modes[:, 2:]), axis=0))) + 4
    show = list(dict.fromkeys([m for m in (*modes_to_show, i_dom) if m <= c.m[-1]]))
    for k, m in enumerate(show):
        ax.semilogy(c.t, np.abs(c.p_modes[:, m - 2]) + 1e-300, color=f"C{k}", label=f"m={m} modes")
        ax.semilogy(c.t, np.abs(c.p_ib[:, m - 2]) + 1e-300, "--", color=f"C{k}", label=f"m={m} IB")
    time_axis(ax)
    ax.set_ylabel(r"$|p_m|$")
    ax.set_ylim(1e-7, 1.0)
    ax.legend(fontsize=7, **outside)
    ax.set_title("linear (solid) vs immersed boundary (dashed)", fontsize=9)
    figs["compare_modes.png"] = fig
    # spectra
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    zs = [np.log10(np.abs(p).T + 1e-12) for p in (c.p_modes, c.p_ib)]
    lo, hi = max(min(z.min() for z in zs), -8), max(z.max() for z in zs)
    for ax, z, title in zip(axes, zs, ("modes (linear)", "ibcheck (nonlinear)"), strict=True):
        im = ax.pcolormesh(c.t, c.m, z, shading="nearest", vmin=lo, vmax=hi)
        ax.set_title(title, fontsize=9)
        time_axis(ax)
    axes[0].set_ylabel("m")
    fig.colorbar(im, ax=axes, label=r"$\log_{10}|p_m|$")
    figs["compare_spectra.png"] = fig
    # shapes at labelled times; the legend to the right of the last shape
    fig, ax = plt.subplots(figsize=(9, 2.8))
    idx = np.linspace(0, len(c.t) - 1, 5).astype(int)
    ib = c.ib_result
    for k, j in enumerate(idx):
        x, y = shape_from_modes(c.p_modes[j], 512)
        ax.plot(x + 2.6 * k, y, "C0", lw=1, label="modes" if k == 0 else None)
        R = float(ib.R[j])
        ax.plot((ib.X[j] - ib.cx[j]) / R + 2.6 * k, (ib.Y[j] - ib.cy[j]) / R, "C3--", lw=1,
                label="IB" if k == 0 else None)  # fmt: skip
        ax.text(2.6 * k, -1.5, f"$t = {c.t[j]:.3g}\\,\\tau$", ha="center", va="top", fontsize=7)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    figs["compare_shapes.png"] = fig
    # tension, with the IB's start-up transient shaded
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    ax.plot(c.t, c.sigma_modes, label="modes")
    ax.plot(c.t, c.sigma_ib, "--", label="IB (mean spring tension, A.12)")
    t_su = c.startup_time()
    ax.axvspan(c.t[0], t_su, color="0.85", zorder=0, label="IB start-up transient")
    time_axis(ax)
    ax.set_ylabel(r"$\hat\sigma$")
    ax.legend(fontsize=7, **outside)
    figs["compare_tension.png"] = fig
    # relative difference per mode
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    rd = c.relative_difference()
    for k, m in enumerate(show):
        ax.semilogy(c.t, rd[:, m - 2] + 1e-16, color=f"C{k}", label=f"m={m}")
    top = float(np.max(rd[:, [m - 2 for m in show]]))
    if top > 0:
        ax.set_ylim(max(1e-16, 1e-5 * top), 2 * top)  # the t = 0 zeros would squash the rest
    time_axis(ax)
    ax.set_ylabel(r"$|p^{IB}_m - p^{modes}_m|\ /\ \max_t |p^{modes}_m|$")
    ax.legend(fontsize=7, **outside)
    figs["compare_reldiff.png"] = fig
    return figs


def write_figures(c: Comparison, out: str | Path, modes_to_show: tuple[int, ...] = (2, 3, 4)
                  ) -> list[Path]:  # fmt: skip
    """compare_modes.png, compare_spectra.png, compare_shapes.png, compare_tension.png,
    compare_reldiff.png (`make_figures`); summary.csv, modes.csv, info.json (with the
    warnings of `Comparison.warnings`)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [_save(fig, out / name, tight=name != "compare_spectra.png")
             for name, fig in make_figures(c, modes_to_show).items()]  # fmt: skip
    c.summary().to_csv(out / "summary.csv", index=False)
    c.to_frame().to_csv(out / "modes.csv", index=False)
    info = dict(c.info, warnings=c.warnings())
    (out / "info.json").write_text(json.dumps(info, indent=2, default=str))
    return paths


def _save(fig, path: Path, tight: bool = True) -> Path:  # noqa: ANN001
    import matplotlib.pyplot as plt

    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
