"""Shape movies of a run: `modes animate RUN` (docs/figures.md).

One frame per chosen saved time: the vesicle's shape with the flow's extensional axis drawn as
arrows (u_inf = gamma_dot (x, -y) for chi > 0, docs/model.md section 3: x stretches for chi > 0,
y for chi < 0), the time in tau and in t' = gamma_dot t (docs/model.md section 1: gamma_dot tau
= (1 + lambda) chi / sqrt(2 pi)), and the spectrum |p_m| beside it. Sources: a `modes run`
output folder (result.npz/.json), a saved modes result, an `ibcheck run` result (.npz), or two
of them side by side (linear model vs immersed boundary), or a stored result of any
registered solver (`modes.solvers.SolverResult`, e.g. a sweep's OUT/results/KEY.npz; in Python
any SolverResult, a plugin's included). GIF through pillow; MP4 through ffmpeg when it is on
the PATH.
"""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from modes.geometry import shape_from_modes


@dataclass(frozen=True, eq=False)
class Track:
    """What a movie needs of one run. t: saved times (tau or tau0); p: modes (len(t), M - 1);
    chi: the forcing at t; x, y: the membrane curve per time (len(t), n) in R0, centred;
    lam: viscosity ratio (for t'); label: the run's name in the movie."""

    t: np.ndarray
    p: np.ndarray
    chi: np.ndarray
    x: np.ndarray
    y: np.ndarray
    lam: float
    label: str
    time_unit: str = "tau"

    @property
    def m(self) -> np.ndarray:
        return np.arange(2, self.p.shape[1] + 2)


def _modes_track(res, n_phi: int = 256) -> Track:  # noqa: ANN001  (modes.Result)
    xs, ys = [], []
    for j in range(len(res.t)):
        R = 1.0 if res.R is None else float(res.R[j])
        x, y = shape_from_modes(res.p[j], n_phi, R=R)
        xs.append(x)
        ys.append(y)
    return Track(t=np.asarray(res.t), p=np.asarray(res.p), chi=np.asarray(res.chi),
                 x=np.array(xs), y=np.array(ys), lam=float(res.scene.params.lam),
                 label=f"modes ({res.method})",
                 time_unit="tau0" if res.R is not None else "tau")  # fmt: skip


def _ib_track(ib) -> Track:  # noqa: ANN001  (ibcheck.IBResult)
    lam = 1.0 if ib.scene is None else float(ib.scene.params.lam)
    return Track(t=np.asarray(ib.t), p=np.asarray(ib.modes), chi=np.asarray(ib.chi),
                 x=np.asarray(ib.X) - np.asarray(ib.cx)[:, None],
                 y=np.asarray(ib.Y) - np.asarray(ib.cy)[:, None], lam=lam,
                 label=f"ibcheck (n = {ib.settings.n}, N = {ib.settings.N})")  # fmt: skip


def solver_track(res, n_phi: int = 256) -> Track:  # noqa: ANN001  (modes.solvers.SolverResult)
    """The Track of any solver's shared result: its own membrane curve where it stored one
    (x, y about the centroid), else the shape of its modes (scaled by R where it shrinks)."""
    if res.x is not None and res.y is not None:
        x, y = np.asarray(res.x), np.asarray(res.y)
    else:
        xs, ys = [], []
        for j in range(len(res.t)):
            R = 1.0 if res.R is None else float(res.R[j])
            a, b = shape_from_modes(res.p[j], n_phi, R=R)
            xs.append(a)
            ys.append(b)
        x, y = np.array(xs), np.array(ys)
    return Track(t=np.asarray(res.t), p=np.asarray(res.p), chi=np.asarray(res.chi), x=x, y=y,
                 lam=float(res.scene.params.lam), label=res.label(),
                 time_unit="tau0" if res.R is not None else "tau")  # fmt: skip


def load_track(source: object) -> Track:
    """A Track from a SolverResult (any registered solver), a modes.Result, an
    ibcheck.IBResult, a `modes run` output folder (its result.npz/.json), a stored result path
    (.npz with a .json beside it: a SolverResult or a modes result) or an ibcheck result (.npz
    holding meta_json)."""
    if isinstance(source, Track):
        return source
    if hasattr(source, "solver") and hasattr(source, "extras"):
        return solver_track(source)
    if hasattr(source, "modes") and hasattr(source, "X"):
        return _ib_track(source)
    if hasattr(source, "p") and hasattr(source, "scene"):
        return _modes_track(source)
    if not isinstance(source, str | Path):
        raise TypeError(f"source must be a result or a path, got {type(source).__name__}")
    path = Path(source)
    if path.is_dir():
        if (path / "result.npz").exists():
            path = path / "result.npz"
        else:
            npz = sorted(path.glob("*.npz"))
            if len(npz) != 1:
                raise ValueError(f"run folder {source} holds no result.npz (and not exactly "
                                 f"one .npz: {[p.name for p in npz]})")  # fmt: skip
            path = npz[0]
    if not path.exists():
        raise ValueError(f"run {source!s} does not exist (a folder written by `modes run`, "
                         "or a result .npz)")  # fmt: skip
    with np.load(path, allow_pickle=False) as z:
        if "meta_json" in z.files:  # an ibcheck result: read its arrays, no ibcheck import
            meta = json.loads(str(z["meta_json"]))
            st = meta.get("settings") or {}
            lam = float(((meta.get("scene") or {}).get("params") or {}).get("lam", 1.0))
            return Track(t=z["t"], p=z["modes"], chi=z["chi"], x=z["X"] - z["cx"][:, None],
                         y=z["Y"] - z["cy"][:, None], lam=lam,
                         label=f"ibcheck (n = {st.get('n')}, N = {st.get('N')})")  # fmt: skip
    meta_path = path.with_suffix(".json")
    if meta_path.exists():
        from modes.solvers.result import FORMAT, SolverResult

        if json.loads(meta_path.read_text()).get("format") == FORMAT:
            return solver_track(SolverResult.load(path))
    from modes.result import Result

    return _modes_track(Result.load(path))


def t_prime(t: np.ndarray | float, chi: float, lam: float) -> np.ndarray | float:
    """t' = gamma_dot t with gamma_dot tau = (1 + lambda) chi / sqrt(2 pi) (docs/model.md 1)."""
    return (1.0 + lam) * abs(chi) / math.sqrt(2.0 * math.pi) * np.asarray(t)


def frame_times(tracks: list[Track], n_frames: int) -> np.ndarray:
    """n_frames times spread evenly over the range the tracks share (fewer if a track has
    fewer saves)."""
    if n_frames < 1:
        raise ValueError(f"n_frames must be >= 1, got {n_frames}")
    t0 = max(float(tr.t[0]) for tr in tracks)
    t1 = min(float(tr.t[-1]) for tr in tracks)
    if t1 < t0:
        raise ValueError(f"the runs share no time: [{t0:.4g}, {t1:.4g}]")
    n = min(n_frames, *(len(tr.t) for tr in tracks))
    return np.linspace(t0, t1, n)


def _nearest(t: np.ndarray, tf: float) -> int:
    i = int(np.clip(np.searchsorted(t, tf), 0, len(t) - 1))
    if i > 0 and abs(t[i - 1] - tf) <= abs(t[i] - tf):
        i -= 1
    return i


def flow_arrows(ax, chi: float, reach: float = 1.55) -> list:  # noqa: ANN001
    """Arrows of the extensional (outward) and compressional (inward) axes of
    u_inf = gamma_dot (x, -y) sign(chi) (docs/model.md section 3); none for chi = 0."""
    arts: list = []
    if chi == 0:
        arts.append(ax.text(0, -reach, "no flow", ha="center", fontsize=7, color="0.4"))
        return arts
    ext = np.array([1.0, 0.0]) if chi > 0 else np.array([0.0, 1.0])
    com = ext[::-1]
    kw = dict(arrowstyle="-|>", color="C3", lw=1.2, mutation_scale=10)
    ckw = dict(kw, color="0.45")
    for s in (1, -1):
        arts.append(ax.annotate("", xy=s * reach * ext, xytext=s * 1.2 * ext, arrowprops=kw))
        arts.append(ax.annotate("", xy=s * 1.2 * com, xytext=s * reach * com, arrowprops=ckw))
    arts.append(ax.text(*(reach * ext + 0.08 * com), "extension", color="C3", fontsize=7,
                        ha="center", va="bottom"))  # fmt: skip
    return arts


def animate(
    sources: object | list[object],
    out: str | Path,
    *,
    n_frames: int = 60,
    fps: int = 12,
    dpi: int = 80,
    info: dict | None = None,
) -> Path:
    """Write a movie of one run, or of several side by side (e.g. modes and ibcheck of one
    scene), to `out` (.gif through pillow, .mp4 through ffmpeg). Each frame: the shape(s) with
    the flow's extensional axis, t in tau and t', and |p_m| of every run at that time. Returns
    the path written. info: a dict to fill with what was written: "frames" (drawn: n_frames,
    or fewer when a run has fewer saves), "saves" (of each run) and, for a GIF, "frames_written"
    (counted in the file: pillow merges a frame identical to the one before)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FFMpegWriter, FuncAnimation

    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"out must end in .gif or .mp4, got {out.name!r}")
    if suffix == ".mp4" and not ffmpeg_available():
        raise ValueError(f"out {out.name!r}: MP4 needs ffmpeg on the PATH; write a .gif instead")
    if fps < 1:
        raise ValueError(f"fps must be >= 1, got {fps}")
    srcs = sources if isinstance(sources, list | tuple) else [sources]
    tracks = [load_track(s) for s in srcs]
    times = frame_times(tracks, n_frames)
    nt = len(tracks)
    fig, axes = plt.subplots(1, nt + 1, figsize=(3.3 * nt + 3.8, 3.4),
                             gridspec_kw={"width_ratios": [1] * nt + [1.25]})  # fmt: skip
    shape_axes, spec_ax = axes[:-1], axes[-1]
    lim = 1.75
    amax = max(float(np.max(np.abs(tr.p))) for tr in tracks)
    amin = max(1e-8, min(float(np.min(np.abs(tr.p)[np.abs(tr.p) > 0], initial=1.0))
                         for tr in tracks))  # fmt: skip
    chi0 = next((float(np.max(np.abs(tr.chi))) for tr in tracks if np.any(tr.chi)), 0.0)
    lam = tracks[0].lam
    lines, specs, dyn = [], [], []
    for k, (ax, tr) in enumerate(zip(shape_axes, tracks, strict=True)):
        (ln,) = ax.plot([], [], color=f"C{k}", lw=1.2)
        ax.plot(np.cos(np.linspace(0, 2 * np.pi, 200)), np.sin(np.linspace(0, 2 * np.pi, 200)),
                color="0.85", lw=0.6, zorder=0)  # fmt: skip
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_xticks([-1, 0, 1])
        ax.set_yticks([-1, 0, 1])
        ax.set_xlabel(r"$x/R_0$", fontsize=8)
        ax.set_ylabel(r"$y/R_0$", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title(tr.label, fontsize=8, color=f"C{k}")
        lines.append(ln)
        (sp,) = spec_ax.semilogy(tr.m, np.ones(len(tr.m)), "o-" if k == 0 else "s--", ms=2.5,
                                 lw=0.8, color=f"C{k}", label=tr.label)  # fmt: skip
        specs.append(sp)
    spec_ax.set_xlabel("m", fontsize=8)
    spec_ax.set_ylabel(r"$|p_m|$", fontsize=8)
    spec_ax.set_ylim(amin / 2, 2 * amax)
    spec_ax.tick_params(labelsize=7)
    if nt > 1:  # no legend over the points: the colours are those of the shape panels' titles
        spec_ax.set_title("colours as the shape panels", fontsize=7)
    title = fig.suptitle("", fontsize=9)
    unit = tracks[0].time_unit

    def draw(f: int) -> list:
        for a in dyn:
            a.remove()
        dyn.clear()
        tf = times[f]
        chi_now = 0.0
        for ax, ln, sp, tr in zip(shape_axes, lines, specs, tracks, strict=True):
            j = _nearest(tr.t, tf)
            ln.set_data(np.r_[tr.x[j], tr.x[j][:1]], np.r_[tr.y[j], tr.y[j][:1]])
            sp.set_ydata(np.maximum(np.abs(tr.p[j]), amin / 4))
            chi_now = float(tr.chi[j])
            dyn.extend(flow_arrows(ax, chi_now))
        txt = f"t = {tf:.4g} {unit}"
        if chi0 > 0:
            txt += ",  t' = " + r"$\dot\gamma t$" + f" = {t_prime(tf, chi0, lam):.3g}"
        txt += f",  chi = {chi_now:.4g}"
        title.set_text(txt)
        return [*lines, *specs, title, *dyn]

    fig.tight_layout(rect=(0, 0, 1, 0.93))
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".mp4":
        anim = FuncAnimation(fig, draw, frames=len(times), blit=False)
        anim.save(str(out), writer=FFMpegWriter(fps=fps), dpi=dpi)
    else:
        _save_gif_blitted(fig, draw, len(times), out, fps, dpi)
    plt.close(fig)
    if info is not None:
        info.update(frames=len(times), saves=[len(tr.t) for tr in tracks])
        if suffix == ".gif":
            from PIL import Image

            with Image.open(out) as im:
                info["frames_written"] = int(im.n_frames)
    return out


def _save_gif_blitted(fig, draw, n: int, out: Path, fps: int, dpi: int) -> None:  # noqa: ANN001
    """A GIF through pillow, drawing the static parts (axes, ticks, labels) once and only the
    changing artists per frame: a full redraw per frame spends most of its time laying out
    tick labels."""
    from PIL import Image

    fig.set_dpi(dpi)
    artists = draw(0)
    for a in artists:
        a.set_visible(False)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    frames = []
    for f in range(n):
        fig.canvas.restore_region(background)
        for a in draw(f):
            a.set_visible(True)
            fig.draw_artist(a)
        rgba = np.asarray(fig.canvas.buffer_rgba())
        frames.append(Image.fromarray(rgba[..., :3].copy()))
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=int(1000 / fps),
                   loop=0)  # fmt: skip


def ffmpeg_available() -> bool:
    """True when an ffmpeg executable is on the PATH (MP4 output)."""
    return shutil.which("ffmpeg") is not None


def default_movie_path(run: str | Path) -> Path:
    """RUN/movie.mp4 when ffmpeg is present, else RUN/movie.gif (beside a result file when RUN
    is a file)."""
    run = Path(run)
    folder = run if run.is_dir() else run.parent
    return folder / ("movie.mp4" if ffmpeg_available() else "movie.gif")
