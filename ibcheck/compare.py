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
from modes.diagnostics import dominant_mode, t_star, tension_peak_periods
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
        """t*, m* at t*, min sigma, reversal times and tension-peak periods from both."""
        rows = []
        rev = self.modes_result.reversal_times
        for name, p, sig in (("modes", self.p_modes, self.sigma_modes),
                             ("ibcheck", self.p_ib, self.sigma_ib)):  # fmt: skip
            row: dict[str, Any] = {"solver": name}
            if len(rev) and self.t[-1] >= rev[0]:
                ts, i = t_star(self.t, p, float(rev[0]))
                row.update(t_star=ts, m_star=float(dominant_mode(p[i])))
            else:
                row.update(t_star=np.nan, m_star=np.nan)
            row["min_sigma"] = float(np.min(sig))
            per = tension_peak_periods(self.t, sig)
            row["mean_tension_period"] = float(np.mean(per)) if per.size else np.nan
            rows.append(row)
        rows[0]["reversal_times"] = list(np.round(rev, 10))
        chi = np.asarray(self.ib_result.chi)
        flips = self.t[1:][np.sign(chi[1:]) != np.sign(chi[:-1])]
        rows[1]["reversal_times"] = list(np.round(flips, 10))
        return pd.DataFrame(rows)

    def to_frame(self) -> pd.DataFrame:
        nt, nm = self.p_modes.shape
        rd = self.relative_difference()
        return pd.DataFrame({
            "t": np.repeat(self.t, nm), "m": np.tile(self.m, nt),
            "abs_modes": np.abs(self.p_modes).ravel(), "abs_ib": np.abs(self.p_ib).ravel(),
            "rel_diff": rd.ravel(),
        })  # fmt: skip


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


def write_figures(c: Comparison, out: str | Path, modes_to_show: tuple[int, ...] = (2, 3, 4)
                  ) -> list[Path]:  # fmt: skip
    """compare_modes.png (|p_m|(t) overlaid), compare_spectra.png (heat maps side by side),
    compare_shapes.png, compare_tension.png, compare_reldiff.png; summary.csv, modes.csv."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from modes.geometry import shape_from_modes

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    # |p_m|(t)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    i_dom = int(np.argmax(np.max(np.abs(c.p_modes[:, 2:]), axis=0))) + 4
    show = list(dict.fromkeys([m for m in (*modes_to_show, i_dom) if m <= c.m[-1]]))
    for k, m in enumerate(show):
        ax.semilogy(c.t, np.abs(c.p_modes[:, m - 2]) + 1e-300, color=f"C{k}", label=f"m={m} modes")
        ax.semilogy(c.t, np.abs(c.p_ib[:, m - 2]) + 1e-300, "--", color=f"C{k}", label=f"m={m} IB")
    ax.set_xlabel(r"$t/\tau$")
    ax.set_ylabel(r"$|p_m|$")
    ax.set_ylim(1e-7, 1.0)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("linear (solid) vs immersed boundary (dashed)", fontsize=9)
    paths.append(_save(fig, out / "compare_modes.png"))
    # spectra
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    zs = [np.log10(np.abs(p).T + 1e-12) for p in (c.p_modes, c.p_ib)]
    lo, hi = max(min(z.min() for z in zs), -8), max(z.max() for z in zs)
    for ax, z, title in zip(axes, zs, ("modes (linear)", "ibcheck (nonlinear)"), strict=True):
        im = ax.pcolormesh(c.t, c.m, z, shading="nearest", vmin=lo, vmax=hi)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(r"$t/\tau$")
    axes[0].set_ylabel("m")
    fig.colorbar(im, ax=axes, label=r"$\log_{10}|p_m|$")
    paths.append(_save(fig, out / "compare_spectra.png", tight=False))
    # shapes at labelled times
    fig, ax = plt.subplots(figsize=(8, 2.8))
    idx = np.linspace(0, len(c.t) - 1, 5).astype(int)
    ib = c.ib_result
    for k, j in enumerate(idx):
        x, y = shape_from_modes(c.p_modes[j], 512)
        ax.plot(x + 2.6 * k, y, "C0", lw=1, label="modes" if k == 0 else None)
        R = float(ib.R[j])
        ax.plot((ib.X[j] - ib.cx[j]) / R + 2.6 * k, (ib.Y[j] - ib.cy[j]) / R, "C3--", lw=1,
                label="IB" if k == 0 else None)  # fmt: skip
        ax.text(2.6 * k, -1.5, f"t={c.t[j]:.3g}", ha="center", fontsize=7)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.legend(fontsize=7, loc="upper right")
    paths.append(_save(fig, out / "compare_shapes.png"))
    # tension
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.plot(c.t, c.sigma_modes, label="modes")
    ax.plot(c.t, c.sigma_ib, "--", label="IB (mean spring tension, A.12)")
    ax.set_xlabel(r"$t/\tau$")
    ax.set_ylabel(r"$\hat\sigma$")
    ax.legend(fontsize=8)
    paths.append(_save(fig, out / "compare_tension.png"))
    # relative difference per mode
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    rd = c.relative_difference()
    for k, m in enumerate(show):
        ax.semilogy(c.t, rd[:, m - 2] + 1e-16, color=f"C{k}", label=f"m={m}")
    ax.set_xlabel(r"$t/\tau$")
    ax.set_ylabel(r"$|p^{IB}_m - p^{modes}_m| / \max_t |p^{modes}_m|$")
    ax.legend(fontsize=8)
    paths.append(_save(fig, out / "compare_reldiff.png"))
    c.summary().to_csv(out / "summary.csv", index=False)
    c.to_frame().to_csv(out / "modes.csv", index=False)
    (out / "info.json").write_text(json.dumps(c.info, indent=2, default=str))
    return paths


def _save(fig, path: Path, tight: bool = True) -> Path:  # noqa: ANN001
    import matplotlib.pyplot as plt

    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
