"""Figures of a run (modes/plotting.py) and the warnings where a number means nothing
(modes.diagnostics.t_star_warning): reversal and t* marked and labelled, tau on the shape
labels, the flow's extensional axis drawn, legends outside the data."""

from __future__ import annotations

import numpy as np
import pytest

import modes
from modes.diagnostics import summary_warnings, t_star_warning
from modes.plotting import plot_modes, plot_shapes, plot_spectrum, write_figures

plt = pytest.importorskip("matplotlib.pyplot")


def _t(n=50):
    return np.linspace(0.0, 1.0, n)


def _p(a2):
    p = np.zeros((a2.size, 3), complex)
    p[:, 0] = a2
    return p


def test_t_star_warning_on_synthetic_series():
    """|p_2| of hand-made series, reversal at t = 0.5: a V-shaped dip is a real t*; a constant
    |p_2| never dipped; |p_2| falling to the end puts t* at t_end."""
    t = _t()
    assert t_star_warning(t, _p(0.1 + np.abs(t - 0.7)), 0.5) is None
    w = t_star_warning(t, _p(np.full(t.size, 0.14)), 0.5)
    assert w is not None and "never dipped" in w
    w = t_star_warning(t, _p(np.where(t < 0.5, 1.0, 1.5 - t)), 0.5)
    assert w is not None and "t_end" in w


@pytest.fixture(scope="module")
def runs():
    """The thesis scene at M = 16 without noise (|p_2| = sqrt(Delta/3) is held by the
    constraint: no dip) and with noise (a dip near t0 + 7e-4)."""
    sc = modes.thesis_scene(noise=False, M=16)
    quiet = modes.simulate(sc, "etd2", 1e-5, save_every=4)
    noisy = modes.simulate(sc.replace(noise=True, t_end=sc.flow.t0 + 0.0015), "heun", 2e-6,
                           seed=3, save_every=10)  # fmt: skip
    return quiet, noisy


def test_summary_warnings_of_runs(runs):
    quiet, noisy = runs
    assert any("never dipped" in w for w in summary_warnings(quiet))
    assert summary_warnings(noisy) == []


def _vlines(ax):
    return [ln.get_xdata()[0] for ln in ax.get_lines() if len(set(ln.get_xdata())) == 1]


def test_modes_and_spectrum_mark_reversal_and_t_star(runs):
    quiet, noisy = runs
    t0 = noisy.scene.flow.t0
    ts = modes.diagnostics.summarize(noisy).t_star
    for fn in (plot_modes, plot_spectrum):
        fig, ax = plt.subplots()
        fn(noisy, ax=ax)
        xs = _vlines(ax)
        assert any(abs(x - t0) < 1e-12 for x in xs) and any(abs(x - ts) < 1e-12 for x in xs)
        texts = " ".join(t.get_text() for t in ax.texts)
        assert "reversal" in texts and "t*" in texts
        plt.close(fig)
    fig, ax = plt.subplots()
    plot_modes(quiet, ax=ax)
    assert any("never dipped" in t.get_text() for t in ax.texts)
    fig.canvas.draw()  # the legend sits outside the axes: it hides no data
    lb = ax.get_legend().get_window_extent()
    assert lb.x0 >= ax.get_window_extent().x1
    plt.close(fig)


def test_shapes_have_tau_labels_and_flow_arrows(runs):
    """One extensional-axis arrow per shape with chi != 0, horizontal (x) before the
    reversal (chi > 0) and vertical after it (u_inf = gamma_dot (x, -y) sign chi)."""
    _, noisy = runs
    fig, ax = plt.subplots()
    plot_shapes(noisy, ax=ax)
    labels = [t.get_text() for t in ax.texts if "t =" in t.get_text()]
    assert labels and all(r"\tau" in s for s in labels)
    arrows = [a for a in ax.texts if hasattr(a, "arrow_patch")]
    assert len(arrows) == len(labels)
    dirs = [abs(a.xy[0] - a.xyann[0]) > abs(a.xy[1] - a.xyann[1]) for a in arrows]
    assert dirs[0] and not dirs[-1]  # x-axis first (chi > 0), y-axis at the end (chi < 0)
    plt.close(fig)


def test_write_figures(tmp_path, runs):
    paths = write_figures(runs[1], tmp_path)
    assert [p.name for p in paths] == ["modes.png", "spectrum.png", "tension.png", "shapes.png"]
    assert all(p.stat().st_size > 1000 for p in paths)


def test_stability_map_legend_hides_no_point(tmp_path, monkeypatch):
    """stability_map.png redrawn from the committed JSON (what `benchmarks/stability_map.py
    --replot` does): no plotted point lies inside a legend's box, and the legend's claim that
    Euler shares RK2's limit holds in the data (measured limits equal to 1e-12)."""
    import json
    from pathlib import Path

    from modes.bench import plot_stability_map

    data = json.loads((Path(__file__).resolve().parents[1] / "benchmarks" / "results"
                       / "stability_map.json").read_text())  # fmt: skip
    for key in ("vs_M", "vs_sigma"):
        for r in data[key]:
            assert abs(r["euler"] / r["rk2"] - 1) < 1e-12
    figs = []
    monkeypatch.setattr(plt, "close", lambda fig=None: figs.append(fig))
    plot_stability_map(data, str(tmp_path / "s.png"))
    fig = figs[0]
    fig.canvas.draw()
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    assert legends
    for leg in legends:
        box = leg.get_window_extent()
        for ax in fig.axes:
            for ln in ax.get_lines():
                xy = ln.get_transform().transform(ln.get_xydata())
                inside = ((xy[:, 0] > box.x0) & (xy[:, 0] < box.x1) & (xy[:, 1] > box.y0)
                          & (xy[:, 1] < box.y1))  # fmt: skip
                assert not inside.any(), ln.get_label()
    labels = [t.get_text() for leg in legends for t in leg.get_texts()]
    assert any("euler" in s and "rk2" in s for s in labels)
    monkeypatch.undo()
    plt.close(fig)
