"""ibcheck.autogrid: the coarsest grid for a tolerance (docs/speed_accuracy.md 5).

Expected rates come from the linear mode model (docs/model.md 3, lambda = 1:
|m| (m^2 - 3/2 + s0) / 4); the error model is tested against IB runs made in the test, never
against the table it embeds.
"""

import math

import numpy as np
import pytest

from ibcheck import simulate
from ibcheck.autogrid import choose_grid, kernel_rate_error, plan_grid, predicted_rate_error
from ibcheck.membrane import edge_lengths
from ibcheck.solve import initial_nodes
from modes.scene import Ellipse, FromArray, ModelParams, Scene


def linear_rate(m: int, s0: float) -> float:
    """docs/model.md "Forces and mobility": |m| (m^2 - 3/2 + s0) / (2 (1 + lambda)), lambda = 1."""
    return m * (m * m - 1.5 + s0) / 4.0


def pretensioned(m: int, s0: float = 2.0, amp: float = 1e-3) -> Scene:
    """The pre-tensioned circle of tests/test_ib_physics.py: one mode of amplitude 1e-3; the
    modes pilot holds sigma = s0 fixed (the IB holds it by the spring rest length)."""
    M = max(m + 2, 6)
    v = np.zeros(M - 1, complex)
    v[m - 2] = amp
    return Scene(
        params=ModelParams(tension=s0),
        shape=FromArray(values=tuple(v)),
        M=M,
        t_end=0.4 / linear_rate(m, s0),
    )


def fitted_rate(sc: Scene, m: int, n: int, N: int, box: float, s0: float = 2.0) -> float:
    """As tests/test_ib_physics.py::fitted_rate: log|p_m| fitted on t in [0.1 T, T]."""
    r = simulate(sc, n=n, N=N, box=box, pretension=s0, save_every=5)
    assert r.ok, r.message
    sel = r.t >= 0.1 * sc.t_end
    return -np.polyfit(r.t[sel], np.log(np.abs(r.modes[sel, m - 2])), 1)[0]


def test_error_model_against_fresh_ib_runs() -> None:
    """The error model against IB runs made here (not the table it embeds): the pre-tensioned
    circle (s0 = 2, one mode of amplitude 1e-3, box 8, N = n nodes), relaxation rate fitted from
    log|p_m| and compared with the linear rate |m| (m^2 - 3/2 + s0) / 4. Five small grids
    (n = 64, 128; 8 s in all): m = 2, 3, 4 at h = R/8 and m = 3, 6 at h = R/16.
    (a) measured / predicted error within 20 % (the model is the collapsed docs table, an
    envelope that keeps the larger of two errors at one m h; measured during development:
    0.142/0.159, 0.122/0.126, 0.204/0.203, 0.035/0.040, 0.129/0.126);
    (b) the collapse the model rests on: m = 3 at h = R/8 and m = 6 at h = R/16 (same m h)
    have errors within 15 % of each other; (c) refining h from R/8 to R/16 at m = 3 lowers
    the error by more than 3x (order > 1.6) and the model predicts a drop of the same size
    to 25 %."""
    meas = {}
    for m, n in ((2, 64), (3, 64), (4, 64), (3, 128), (6, 128)):
        sc = pretensioned(m)
        k = fitted_rate(sc, m, n, n, 8.0)
        meas[m, n] = abs(k / linear_rate(m, 2.0) - 1)
        pred = predicted_rate_error(m, 8.0 / n, 8.0)
        assert abs(meas[m, n] / pred - 1) < 0.2, (m, n, meas[m, n], pred)
    assert abs(meas[3, 64] / meas[6, 128] - 1) < 0.15, meas
    drop = meas[3, 64] / meas[3, 128]
    assert drop > 2**1.6, meas
    pdrop = predicted_rate_error(3, 0.125, 8.0) / predicted_rate_error(3, 0.0625, 8.0)
    assert abs(pdrop / drop - 1) < 0.25, (pdrop, drop)
    # the model's shape: increasing in m h, order 2 below the table
    x = np.geomspace(0.01, 2.0, 200)
    assert np.all(np.diff(kernel_rate_error(x)) > 0)
    assert kernel_rate_error(0.02) / kernel_rate_error(0.04) == pytest.approx(0.25, rel=1e-9)


def test_selection_logic_m3() -> None:
    sc = pretensioned(3)
    g = plan_grid(sc, tol=0.02)
    assert (g.m_top, g.needs_m2) == (3, False)
    assert g.as_tuple() == choose_grid(sc, tol=0.02)
    assert g.n & (g.n - 1) == 0 and g.box == pytest.approx(g.n * g.h)
    assert g.predicted_error_top <= 0.8 * 0.02 + 1e-12
    # one step coarser (n / 2, same box: h doubled) is predicted outside tol
    assert predicted_rate_error(3, 2 * g.h, g.box) > 0.02
    # a looser tolerance never asks for more
    assert plan_grid(sc, tol=0.1).n <= g.n
    # nodes: spacing <= h, M = m_top <= N / 4; box holds the kernel support
    X, Y = initial_nodes(sc, g.N, g.box)
    assert edge_lengths(X, Y).max() <= g.h
    assert g.N >= 4 * g.m_top and g.box >= 8.0


def test_selection_needs_m2_box() -> None:
    # an ellipse 0.9 holds its excess length in p_2 (share > 0.99): needs m = 2 and a box with
    # b (R/L)^2 below tol, b = 6.1 (docs/ibcheck.md 6)
    sc = Scene(shape=Ellipse(axis_ratio=0.9), M=16, t_end=0.05)
    g = plan_grid(sc, tol=0.05)
    assert g.needs_m2 and g.m_top == 2
    assert 6.1 / g.box**2 < 0.05
    assert g.predicted_error_m2 <= 0.8 * 0.05 + 1e-12


def test_bad_input() -> None:
    sc = pretensioned(3)
    for tol in (0.0, -0.1, math.nan, math.inf, 0.6):
        with pytest.raises(ValueError, match="tol"):
            plan_grid(sc, tol=tol)
    with pytest.raises(ValueError, match="scene"):
        plan_grid("not a scene", tol=0.02)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="lam"):
        plan_grid(Scene(params=ModelParams(lam=3.0), M=8, t_end=0.05), tol=0.02)
    with pytest.raises(ValueError, match="content_tol"):
        plan_grid(sc, tol=0.02, content_tol=0.0)
    with pytest.raises(ValueError, match="margin"):
        plan_grid(sc, tol=0.02, margin=1.5)
    with pytest.raises(ValueError, match="node_ratio"):
        plan_grid(sc, tol=0.02, node_ratio=2.0)
    with pytest.raises(ValueError, match="n_max"):
        plan_grid(sc, tol=0.001, n_max=64)
    with pytest.raises(ValueError, match="m h"):
        kernel_rate_error(-1.0)
    with pytest.raises(ValueError, match="m must"):
        predicted_rate_error(1, 0.1, 8.0)


def test_chosen_grid_meets_tol_and_coarser_does_not() -> None:
    # m = 3, tol = 2 %: chosen n = 256, h ~ R/25 (predicted 1.6 %); measured -1.47 % at
    # n = 256, box 10, N = 208 during development; n / 2 (h ~ R/12.5) is predicted ~6 %.
    tol = 0.02
    sc = pretensioned(3)
    n, N, box = choose_grid(sc, tol=tol)
    k = fitted_rate(sc, 3, n, N, box)
    assert abs(k / linear_rate(3, 2.0) - 1) < tol
    kc = fitted_rate(sc, 3, n // 2, N, box)
    assert abs(kc / linear_rate(3, 2.0) - 1) > tol


@pytest.mark.slow
def test_chosen_grid_m2_meets_tol_and_coarser_does_not() -> None:
    tol = 0.05
    sc = pretensioned(2)
    n, N, box = choose_grid(sc, tol=tol)
    k = fitted_rate(sc, 2, n, N, box)
    assert abs(k / linear_rate(2, 2.0) - 1) < tol
    kc = fitted_rate(sc, 2, n // 2, N, box)
    assert abs(kc / linear_rate(2, 2.0) - 1) > tol
