"""Figures of a mode-model run (matplotlib, Agg backend; written to files)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from modes.diagnostics import dominant_mode, t_star  # noqa: E402
from modes.geometry import shape_from_modes  # noqa: E402


def _key_index(result) -> int:  # noqa: ANN001
    rev = result.reversal_times
    if len(rev) and result.t[-1] >= rev[0]:
        return t_star(result.t, result.p, float(rev[0]))[1]
    return int(np.argmax(np.nan_to_num(dominant_mode(result.p))))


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
    for tr in result.reversal_times:
        ax.axvline(tr, color="k", lw=0.6, ls=":")
    ax.axvline(result.t[i], color="r", lw=0.6, ls="--", label="t*")
    ax.set_xlabel(r"$t/\tau$")
    ax.set_ylabel(r"$|p_m|$")
    ax.set_ylim(max(1e-8, ax.get_ylim()[0]), 1.0)
    ax.legend(fontsize=8)
    return ax


def plot_spectrum(result, ax=None):  # noqa: ANN001, ANN201
    """Heat map of log10 |p_m| over (t, m)."""
    ax = ax or plt.subplots(figsize=(6, 4))[1]
    z = np.log10(np.abs(result.p).T + 1e-16)
    im = ax.pcolormesh(result.t, result.m, z, shading="nearest", vmin=max(z.min(), -8),
                       vmax=z.max(), cmap="viridis")  # fmt: skip
    plt.colorbar(im, ax=ax, label=r"$\log_{10}|p_m|$")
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
    ax.legend(fontsize=8)
    return ax


def plot_shapes(result, ax=None, n: int = 4):  # noqa: ANN001, ANN201
    """Shapes reconstructed from the modes at labelled times (offset for clarity)."""
    ax = ax or plt.subplots(figsize=(8, 2.6))[1]
    i = _key_index(result)
    idx = sorted({0, i // 2, i, (i + len(result.t) - 1) // 2, len(result.t) - 1})[: n + 1]
    for k, j in enumerate(idx):
        x, y = shape_from_modes(result.p[j], 512)
        ax.plot(x + 2.6 * k, y, lw=1)
        m = dominant_mode(result.p[j])
        ax.text(2.6 * k, -1.45, f"t={result.t[j]:.3g}\nm*={m:.1f}", ha="center", fontsize=7)
    ax.set_aspect("equal")
    ax.axis("off")
    return ax


def write_figures(result, out: str | Path) -> list[Path]:  # noqa: ANN001
    """Write modes.png, spectrum.png, tension.png, shapes.png into `out`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, fn in [("modes", plot_modes), ("spectrum", plot_spectrum),
                     ("tension", plot_tension), ("shapes", plot_shapes)]:  # fmt: skip
        fig, ax = plt.subplots(figsize=(8, 2.8) if name == "shapes" else (6.4, 4.2))
        fn(result, ax=ax)
        ax.set_title(result.scene.name if name != "shapes" else "", fontsize=8)
        fig.tight_layout()
        p = out / f"{name}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths
