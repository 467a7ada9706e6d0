"""The matrix-free step solve (GMRES preconditioned by an earlier step's LU) against the dense
LU of the same system, and the step control's mode scale (docs/bicheck.md 3.5, 4.3)."""

from __future__ import annotations

import numpy as np
import pytest

import bicheck
import modes
from bicheck.geometry import Curve
from bicheck.krylov import KrylovSolver, gmres
from bicheck.schemes import mode_ratio
from bicheck.system import StepSystem


def _curve(N: int) -> np.ndarray:
    a = 2 * np.pi * np.arange(N) / N
    x = 1.3 * np.cos(a) + 0.05 * np.cos(3 * a) + 0.01 * np.sin(7 * a)
    y = 0.7 * np.sin(a) + 0.02 * np.sin(5 * a)
    return np.concatenate([x, y])


@pytest.mark.parametrize("lam", [1.0, 0.2, 5.0])
def test_matrix_free_operator_and_gmres_agree_with_the_dense_lu(lam):
    N = 64
    X = _curve(N)
    s = StepSystem(N, lam, Curve(X[:N], X[N:]).sa)
    dense, free = s.operators(X), s.operators_free(X)
    a, dt, gdot = 1.5, 2e-4, -3.0
    b = X + 1e-3 * np.random.default_rng(0).standard_normal(2 * N)
    A, rhs = s.assemble(dense, a, b, dt, gdot)
    x = np.random.default_rng(1).standard_normal(3 * N)
    y = A @ x
    assert np.max(np.abs(s.apply_free(free, a, dt, gdot, x) - y)) < 1e-13 * np.max(np.abs(y))
    assert np.max(np.abs(s.rhs_free(free, a, b, dt, gdot) - rhs)) < 1e-11 * np.max(np.abs(rhs))
    ref = np.linalg.solve(A, rhs)
    # the preconditioner from another geometry and step (the stale reference of a run)
    k = KrylovSolver()
    k._refresh(s, X * (1 + 2e-3), a, 1.3 * dt, gdot)
    sol = k.solve(s, free, a, b, dt, gdot)
    assert k.n_refresh == 1  # the stale reference was used, not rebuilt
    assert np.max(np.abs(sol - ref)) < 1e-11 * np.max(np.abs(ref))
    assert 1 <= k.n_iter <= k.refresh_iters


def test_gmres_solves_a_nonsymmetric_system_to_its_tolerance():
    rng = np.random.default_rng(3)
    n = 40
    A = np.eye(n) * 4 + rng.standard_normal((n, n)) / np.sqrt(n)
    b = rng.standard_normal(n)
    x, k, res = gmres(lambda v: A @ v, lambda v: v, b, np.zeros(n), 1e-12, n)
    assert res <= 1e-12 and k < n
    assert np.max(np.abs(A @ x - b)) <= 1e-11 * np.max(np.abs(b))


def test_gmres_and_lu_runs_agree_to_round_off():
    # fixed bdf2 steps through a reversal (the preconditioner is refreshed at the sign change
    # and reused in between): the two solvers' positions agree to far below time_tol
    shape = modes.scene.FromArray(values=tuple([0.1, 0.05j] + [1e-3] * 9))
    sc = modes.Scene(shape=shape, flow=modes.Reversal(chi=3.0, t0=0.001), M=12, t_end=0.002)
    kw = dict(N=48, dt=0.002 / 16, save_every=10**6, conservation_tol=1.0)
    g = bicheck.simulate(sc, **kw)
    lu = bicheck.simulate(sc, linear_solver="lu", **kw)
    assert g.info["linear_solver"] == "gmres" and lu.info["linear_solver"] == "lu"
    assert g.info["gmres_max_relative_residual"] <= 1e-13
    assert 1 <= g.info["preconditioner_refreshes"] < g.info["n_solves"]
    assert np.max(np.abs(g.X[-1] - lu.X[-1])) < 1e-11
    assert abs(g.sigma[-1] - lu.sigma[-1]) < 1e-8 * abs(lu.sigma[-1])


def test_mode_scale_keeps_a_coefficient_crossing_zero_at_the_size_it_had():
    N = 32
    a = 2 * np.pi * np.arange(N) / N
    z_old = np.exp(1j * a) + 1e-3 * np.exp(5j * a)  # a harmonic of size 1e-3 ...
    z_new = np.exp(1j * a) + 1e-9 * np.exp(5j * a)  # ... passing through zero in the step
    X = np.concatenate([z_old.real, z_old.imag])
    xi = np.concatenate([z_new.real, z_new.imag])
    e = 1e-8 * np.concatenate([np.cos(5 * a), np.sin(5 * a)])  # an error of 1e-8 in it
    # against its own (momentary) size the error is 1e4 x the tolerance; against the size it
    # had over the estimate's states it is within it
    assert mode_ratio(e, xi, 1e-4, 1e-12) > 1e3
    assert mode_ratio(e, xi, 1e-4, 1e-12, (X,)) < 1.0


def test_blas_threads_are_limited_during_a_run_and_restored():
    from bicheck import _blas

    libs = _blas._openblas()
    if not libs:
        pytest.skip("no OpenBLAS loaded in this process")
    before = [get() for get, _ in libs]
    with _blas.blas_threads(1):
        assert [get() for get, _ in libs] == [1] * len(libs)
    assert [get() for get, _ in libs] == before
    with pytest.raises(ValueError, match="blas_threads"):
        bicheck.BISettings(blas_threads=0)
