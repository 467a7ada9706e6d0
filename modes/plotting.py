"""Figures of a mode-model run (matplotlib, Agg backend; written to files)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.transforms import blended_transform_factory  # noqa: E402

from modes.diagnostics import dominant_mode, t_star, t_star_warning  # noqa: E402
from modes.geometry import shape_from_modes  # noqa: E402


def _key_index(result) -> int:  # noqa: ANN001
    rev = result.reversal_times
    if len(rev) and result.t[-1] >= rev[0]:
        return t_star(result.t, result.p, float(rev[0]))[1]
    return int(np.argmax(np.nan_to_num(dominant_mode(result.p))))


def _t_star_note(result) -> str | None:  # noqa: ANN001
    """The warning of diagnostics.t_star_warning for this run (None: t* is a real dip)."""
    rev = result.reversal_times
    if len(rev) and result.t[-1] >= rev[0]:
        return t_star_warning(result.t, result.p, float(rev[0]))
    return None


def mark_times(result, ax, *, color: str = "k", text: bool = True,  # noqa: ANN001
               star_color: str = "r") -> None:  # fmt: skip
    """Vertical lines at the reversal time(s) (dotted) and at t* (dashed, red), labelled at the
    top of the axes; t* is labelled "not a dip" when diagnostics.t_star_warning says so."""
    rev = result.reversal_times
    tr_ = blended_transform_factory(ax.transData, ax.transAxes)
    for k, tr in enumerate(rev):
        ax.axvline(tr, color=color, lw=0.8, ls=":", label="reversal" if k == 0 else None)
        if text and k < 3:
            ax.text(tr, 1.01, f"reversal {tr:.3g} ", transform=tr_, rotation=0, ha="right",
                    va="bottom", fontsize=6.5, color="k")  # fmt: skip
    if len(rev) and result.t[-1] >= rev[0]:
        i = _key_index(result)
        ts = result.t[i]
        bad = _t_star_note(result) is not None
        lab = "t* (not a dip: see warning)" if bad else "t* (smallest |p_2| after reversal)"
        ax.axvline(ts, color=star_color, lw=0.9, ls="--", label=lab)
        if text:
            ax.text(ts, 1.01, f" t* {ts:.3g}" + (" (?)" if bad else ""), transform=tr_,
                    ha="left", va="bottom", fontsize=6.5, color="r")  # fmt: skip


def plot_modes(result, ax=None, modes=(2, 3, 4)):  # noqa: ANN001, ANN201
    """|p_m|(t) for the low modes and the dominant mode at t* (thesis Fig. 3.4)."""
    ax = ax or plt.subplots(figsize=(6, 4))[1]
    i = _key_index(result)
    mstar = dominant_mode(result.p[i])
    mdom = int(np.rint(mstar)) if np.isfinite(mstar) else 2
    show = list(dict.fromkeys([*modes, mdom]))
    for m in show:
        if m <= result.m[-1]:
            lab = f"m = {m}" + (" (dominant at t*)" if m == mdom else "")
            ax.semilogy(result.t, np.abs(result.mode(m)) + 1e-300, label=lab)
    mark_times(result, ax)
    ax.set_xlabel(r"$t/\tau$")
    ax.set_ylabel(r"$|p_m|$")
    ax.set_ylim(max(1e-8, ax.get_ylim()[0]), 1.0)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # outside: no data hidden
    note = _t_star_note(result)
    if note:
        why = "|p_2| never dipped" if "never dipped" in note else "|p_2| still falling at t_end"
        ax.text(0.99, 0.02, f"warning: {why}, so t* and m* mean nothing", transform=ax.transAxes,
                ha="right", va="bottom", fontsize=6.5, color="r")  # fmt: skip
    return ax


def plot_spectrum(result, ax=None):  # noqa: ANN001, ANN201
    """Heat map of log10 |p_m| over (t, m)."""
    ax = ax or plt.subplots(figsize=(6, 4))[1]
    z = np.log10(np.abs(result.p).T + 1e-16)
    im = ax.pcolormesh(result.t, result.m, z, shading="nearest", vmin=max(z.min(), -8),
                       vmax=z.max(), cmap="viridis")  # fmt: skip
    plt.colorbar(im, ax=ax, label=r"$\log_{10}|p_m|$")
    mark_times(result, ax, color="w", star_color="#ff6060")
    ax.set_xlabel(r"$t/\tau$")
    ax.set_ylabel("m")
    return ax


def plot_tension(result, ax=None):  # noqa: ANN001, ANN201
    """sigma(t) of the state (and, with noise, the applied tension averaged per save)."""
    ax = ax or plt.subplots(figsize=(6, 4))[1]
    ax.plot(result.t, result.sigma, label=r"$\hat\sigma$ (state)")
    if result.scene.noise:
        ax.plot(result.t, result.sigma_avg, lw=0.5, alpha=0.6, label="applied, save-averaged")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel(r"$t/\tau$")
    ax.set_ylabel(r"$\hat\sigma = \sigma R^2/\kappa$")
    ax.set_yscale("symlog", linthresh=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # outside the data
    return ax


def plot_shapes(result, ax=None, n: int = 4):  # noqa: ANN001, ANN201
    """Shapes reconstructed from the modes at labelled times (offset for clarity)."""
    ax = ax or plt.subplots(figsize=(8, 2.6))[1]
    i = _key_index(result)
    idx = sorted({0, i // 2, i, (i + len(result.t) - 1) // 2, len(result.t) - 1})[: n + 1]
    unit = r"\tau_0" if result.R is not None else r"\tau"
    for k, j in enumerate(idx):
        R = 1.0 if result.R is None else float(result.R[j])
        x, y = shape_from_modes(result.p[j], 512, R=R)
        ax.plot(x + 2.6 * k, y, lw=1)
        m = dominant_mode(result.p[j])
        what = " (t*)" if j == i and len(result.reversal_times) else ""
        ax.text(2.6 * k, -1.5, f"$t = {result.t[j]:.3g}\\,{unit}${what}\nm* = {m:.1f}",
                ha="center", va="top", fontsize=7)  # fmt: skip
        _flow_axis_arrow(ax, 2.6 * k, float(result.chi[j]))
    ax.set_aspect("equal")
    ax.set_ylim(-2.3, 1.75)
    ax.axis("off")
    ax.text(0.0, 1.0, "arrows: extensional axis of the flow at that time", transform=ax.transAxes,
            fontsize=6.5, color="C3", va="top")  # fmt: skip
    return ax


def _flow_axis_arrow(ax, x0: float, chi: float) -> None:  # noqa: ANN001
    """Double arrow along the flow's extensional axis (u_inf = gamma_dot (x, -y) sign(chi),
    docs/model.md section 3: x for chi > 0, y for chi < 0); nothing for chi = 0."""
    if chi == 0:
        return
    kw = dict(arrowstyle="<|-|>", color="C3", lw=0.9, mutation_scale=7)
    if chi > 0:
        ax.annotate("", xy=(x0 + 1.25, 1.45), xytext=(x0 + 0.35, 1.45), arrowprops=kw)
    else:
        ax.annotate("", xy=(x0 + 1.15, 1.6), xytext=(x0 + 1.15, 0.8), arrowprops=kw)


def write_figures(result, out: str | Path) -> list[Path]:  # noqa: ANN001
    """Write modes.png, spectrum.png, tension.png, shapes.png into `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fn in [("modes", plot_modes), ("spectrum", plot_spectrum),
                     ("tension", plot_tension), ("shapes", plot_shapes)]:  # fmt: skip
        fig, ax = plt.subplots(figsize=(8, 2.8) if name == "shapes" else (7.6, 4.2))
        fn(result, ax=ax)
        ax.set_title(result.scene.name if name != "shapes" else "", fontsize=8, pad=12)
        fig.tight_layout()
        p = out / f"{name}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths
