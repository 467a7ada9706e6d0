"""Linear vs nonlinear side by side (modes.compare, solver-neutral: the solvers come from the
registry): alignment, the small-amplitude limit, and that no module of `modes` imports
`ibcheck`."""

import ast
from pathlib import Path

import numpy as np

import modes
from modes.compare import compare, write_outputs
from modes.status import Status

ROOT = Path(__file__).resolve().parents[1]


def _scene(eps):
    p0 = np.zeros(5, complex)
    p0[1] = eps  # p_3
    return modes.Scene(params=modes.ModelParams(tension=2.0),
                       shape=modes.FromArray(values=tuple(p0)), M=6, t_end=0.05)  # fmt: skip


def test_relative_difference_shrinks_with_amplitude(tmp_path):
    """A pre-tensioned circle (sigma = 2) with one mode p_3 = eps relaxing, IB at n = 64,
    N = 128, box 8 R. Per-mode relative difference max_t |p_IB - p_modes| / max_t |p_modes| for
    eps = 0.1 .. 0.0125: it falls monotonically, like eps^1 (fitted slope in [0.6, 1.5]: the
    leading nonlinear terms are O(eps)), to below 6 % at eps = 0.0125 (measured: 27, 20, 9.3,
    4.7 %)."""
    eps = np.array([0.1, 0.05, 0.025, 0.0125])
    d = []
    for e in eps:
        c = compare(_scene(e), "ib", n=64, N=128, box=8.0, save_every=10)
        # the IB's springs give up ~4e-3 of excess length in the start-up transient of its
        # tension (min sigma ~ -7; docs/ibcheck.md 2 caveat (a)): 5 % of Delta_0 at eps = 0.1,
        # 18 % at 0.05, more below; such a run is INACCURATE by the excess-length rule
        # (docs/ibcheck.md 3), and says so
        assert c.ref.status is Status.OK
        assert c.other.status is Status.OK or (
            c.other.status is Status.INACCURATE and "excess length drifted" in c.other.message
        ), c.other.message
        assert c.info["alignment"] == "exact" and c.info["max_time_offset"] < 1e-12
        assert np.allclose(c.t, c.ref.t[np.searchsorted(c.ref.t, c.t - 1e-12)])
        d.append(c.relative_difference()[:, 1].max())
    d = np.array(d)
    assert np.all(np.diff(d) < 0)
    slope = np.polyfit(np.log(eps), np.log(d), 1)[0]
    assert 0.6 < slope < 1.5, slope
    assert d[-1] < 0.06
    paths = write_outputs(c, tmp_path)
    assert all(p.exists() for p in paths)
    s = c.summary()
    assert list(s.solver) == ["linear", "ib"]


def test_modes_never_imports_ibcheck():
    """Arrows one way: parse every module of modes/ (ast, so lazy imports inside functions
    count too) and list its imports of ibcheck: none (the comparison, the sweeps and the
    command line reach the IB only through the solver registry, by entry point)."""
    found = []
    for path in sorted((ROOT / "modes").rglob("*.py")):
        tree = ast.parse(path.read_text())
        funcs = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef):
                for sub in ast.walk(node):
                    funcs.setdefault(id(sub), node.name)
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            if any(n == "ibcheck" or n.startswith("ibcheck.") for n in names):
                found.append((path.relative_to(ROOT).as_posix(), funcs.get(id(node))))
    assert found == [], found


def test_startup_time_and_the_transient_warning():
    """startup_time on hand-made series: the model's tension is 2 throughout, the IB's rises
    from -5 and is within 10 % (0.2) of 2 from t = 0.3 on. A min_sigma taken at t = 0 lies in
    the transient and is flagged; an IB tension that matches from the start is not."""
    import dataclasses

    from modes.compare import startup_time

    t = np.linspace(0.0, 1.0, 11)
    ref = np.full(t.size, 2.0)
    ib = np.where(t < 0.3, -5.0 + 20.0 * t, 2.05)
    assert startup_time(t, ib, ref, 0.1) == t[3]
    assert startup_time(t, np.full(t.size, 9.0), ref, 0.1) == t[-1]  # never catches up
    # delta_tol=None: at n = 32 this relaxation from the springs' start-up tension loses 15 %
    # of its small Delta (the rule of tests/test_ib_delta_drift.py), whose status warning
    # would join the one judged here
    c = compare(_scene(0.05), "ib", n=32, N=64, box=8.0, save_every=10, delta_tol=None)
    n = len(c.t)
    tt = np.linspace(0.0, float(c.t[-1]), n)
    ramp = dataclasses.replace(
        c,
        sigma_ref=np.full(n, 2.0),
        sigma_other=np.where(tt < 0.3 * tt[-1], -5 + 7 * tt / tt[-1], 2.0),
    )
    w = ramp.warnings()
    assert len(w) == 1 and "start-up transient" in w[0] and "-5" in w[0]
    assert ramp.summary().min_sigma_after_startup.iloc[1] == 2.0
    flat = dataclasses.replace(ramp, sigma_other=np.full(n, 2.0))
    assert flat.warnings() == []


def test_figures_keep_legends_off_the_data_and_ticks_apart():
    """Every legend of the comparison's figures hides no plotted point (no line vertex inside
    the legend's box, display coordinates), and the time-axis tick labels do not overlap."""
    from modes.compare import make_figures

    c = compare(_scene(0.05), "ib", n=32, N=64, box=8.0, save_every=10)
    figs = make_figures(c)
    for name, fig in figs.items():
        fig.canvas.draw()
        for ax in fig.axes:
            leg = ax.get_legend()
            if leg is not None:
                box = leg.get_window_extent()
                for ln in ax.get_lines():
                    xy = ln.get_transform().transform(ln.get_xydata())
                    inside = ((xy[:, 0] > box.x0) & (xy[:, 0] < box.x1) & (xy[:, 1] > box.y0)
                              & (xy[:, 1] < box.y1))  # fmt: skip
                    assert not inside.any(), (name, ln.get_label())
            if ax.xaxis.get_visible() and ax.axison:
                boxes = [lab.get_window_extent() for lab in ax.get_xticklabels()
                         if lab.get_visible() and lab.get_text()]  # fmt: skip
                boxes = [b for b in boxes if ax.get_window_extent().x0 - 5 <= b.x0]
                for a, b in zip(boxes, boxes[1:], strict=False):
                    assert a.x1 < b.x0, (name, a, b)
    import matplotlib.pyplot as plt

    plt.close("all")
