"""Linear vs nonlinear side by side (modes.compare): alignment and the small-amplitude limit."""

import numpy as np

import modes
from modes.compare import compare, write_figures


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
        c = compare(_scene(e), n=64, N=128, box=8.0, save_every=10)
        assert c.info["ib_status"] == 0 and c.info["modes_status"] == 0
        assert np.allclose(c.t, c.modes_result.t[np.searchsorted(c.modes_result.t, c.t - 1e-12)])
        d.append(c.relative_difference()[:, 1].max())
    d = np.array(d)
    assert np.all(np.diff(d) < 0)
    slope = np.polyfit(np.log(eps), np.log(d), 1)[0]
    assert 0.6 < slope < 1.5, slope
    assert d[-1] < 0.06
    paths = write_figures(c, tmp_path)
    assert all(p.exists() for p in paths)
    s = c.summary()
    assert list(s.solver) == ["modes", "ibcheck"]
