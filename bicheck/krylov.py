"""The step system solved matrix-free by GMRES, preconditioned by the LU of an earlier step's
system (docs/bicheck.md 3.5).

One step of bicheck solves A(X*, a, dt, gdot) [v; sigma_V] = rhs (bicheck.system). Forming A
densely costs the products S* B*, S* T* (O(N^3)) and its LU another O(N^3); both change only
slowly from step to step (the geometry X* moves by dt v, dt varies smoothly). So the system is
applied matrix-free -- S* (the Kress matrix, O(N^2) entries) times a force assembled from FFT
derivatives -- and solved by GMRES (Saad & Schultz 1986) with right preconditioner P^{-1} =
the LU of the dense A of a reference step (Veerapaneni et al. 2009 and Rahimian et al. 2010
precondition GMRES with the circle's spectral inverse; the frozen LU is exact at its own step
and close for the steps after it). The reference is refreshed (a new dense A and LU) when GMRES
needs more than `refresh_iters` iterations, when the flow's sign changed (a reversal) and when
dt / a has moved by more than a factor `refresh_dt` from the reference's; every solve is
converged to a relative residual `rtol` (near round-off: the mode tolerance of the step
control, docs/bicheck.md 4.3, resolves coefficients down to 1e-12 R0).

Determinism: the reference is a function of the run's own history (the step at which it was
refreshed), stored in checkpoints as its (X*, a, dt, gdot) and rebuilt on resume, so a resumed
run is bit-identical to an uninterrupted one.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg as sla

__all__ = ["KrylovSolver", "gmres"]


def gmres(
    apply_a,  # noqa: ANN001
    apply_p,  # noqa: ANN001
    b: np.ndarray,
    x0: np.ndarray,
    rtol: float,
    maxiter: int,
) -> tuple[np.ndarray, int, float]:
    """Right-preconditioned GMRES without restarts: x with |b - A x| <= rtol |b| (or after
    maxiter iterations). Arnoldi with classical Gram-Schmidt applied twice; the small least
    squares problem by Givens rotations. Returns (x, iterations, relative residual)."""
    bn = float(np.linalg.norm(b))
    if bn == 0.0:
        return np.zeros_like(b), 0, 0.0
    r = b - apply_a(x0)
    beta = float(np.linalg.norm(r))
    if beta <= rtol * bn:
        return x0, 0, beta / bn
    n = b.size
    V = np.empty((maxiter + 1, n))
    Z = np.empty((maxiter, n))
    H = np.zeros((maxiter + 1, maxiter))
    # the rotations and the rotated right side as Python floats (the same IEEE arithmetic as
    # numpy scalars, without their per-element overhead)
    cs, sn = [0.0] * maxiter, [0.0] * maxiter
    g = [0.0] * (maxiter + 1)
    g[0] = beta
    V[0] = r / beta
    k = 0
    res = beta
    for j in range(maxiter):
        Z[j] = apply_p(V[j])
        w = apply_a(Z[j])
        h = V[: j + 1] @ w
        w = w - h @ V[: j + 1]
        h2 = V[: j + 1] @ w
        w = w - h2 @ V[: j + 1]
        h = h + h2
        hn = math.sqrt(w.dot(w))  # np.linalg.norm(w)
        col = [*h.tolist(), hn]
        for i in range(j):  # the earlier rotations on the new column
            a, c = col[i], col[i + 1]
            col[i], col[i + 1] = cs[i] * a + sn[i] * c, -sn[i] * a + cs[i] * c
        d = math.hypot(col[j], col[j + 1])
        cs[j], sn[j] = col[j] / d, col[j + 1] / d
        col[j], col[j + 1] = d, 0.0
        H[: j + 2, j] = col
        g[j + 1] = -sn[j] * g[j]
        g[j] = cs[j] * g[j]
        res = abs(g[j + 1])
        k = j + 1
        if res <= rtol * bn or hn == 0.0:
            break
        V[j + 1] = w / hn
    y = sla.solve_triangular(H[:k, :k], np.array(g[:k]), check_finite=False)
    return x0 + y @ Z[:k], k, res / bn


def _lu_solve(getrs, lu: np.ndarray, piv: np.ndarray, y: np.ndarray) -> np.ndarray:  # noqa: ANN001
    """scipy.linalg.lu_solve((lu, piv), y, check_finite=False) for a 1-d y: LAPACK getrs."""
    x, info = getrs(lu, piv, y, trans=0, overwrite_b=False)
    if info:
        raise ValueError(f"illegal value in argument {-info} of LAPACK getrs")
    return x


class KrylovSolver:
    """The preconditioner (the LU of a reference step's dense system) and its refresh policy
    (module doc). `solve(system, ops, a, b, dt, gdot)` returns the solution [v; sigma_V]."""

    def __init__(self, rtol: float = 1e-13, refresh_iters: int = 8, refresh_dt: float = 1.5,
                 maxiter: int = 40) -> None:  # fmt: skip
        self.rtol, self.refresh_iters, self.refresh_dt = rtol, refresh_iters, refresh_dt
        self.maxiter = maxiter
        self.lu: tuple[np.ndarray, np.ndarray] | None = None
        self.ref: dict[str, Any] | None = None
        self.stale = False
        self.n_refresh = 0
        self.n_iter = 0
        self.n_solves = 0
        self.max_res = 0.0

    # ---- the reference -----------------------------------------------------------------
    def _refresh(self, system, Xs: np.ndarray, a: float, dt: float, gdot: float,  # noqa: ANN001
                 free: dict | None = None) -> None:  # fmt: skip
        dense = system.operators(Xs, free)
        A, _ = system.assemble(dense, a, np.zeros(2 * system.N), dt, gdot)
        self.lu = sla.lu_factor(A, overwrite_a=True, check_finite=False)
        # LAPACK's getrs for these factors: what scipy.linalg.lu_solve calls, without its
        # per-call checks (the same numbers)
        self._getrs = sla.get_lapack_funcs(("getrs",), (self.lu[0],))[0]
        self.ref = {"Xs": Xs.copy(), "a": float(a), "dt": float(dt), "gdot": float(gdot)}
        self.stale = False
        self.n_refresh += 1

    def _needs_refresh(self, a: float, dt: float, gdot: float) -> bool:
        if self.lu is None or self.stale:
            return True
        r = self.ref
        if (gdot > 0.0) != (r["gdot"] > 0.0) and (gdot != 0.0 or r["gdot"] != 0.0):
            return True
        q = (dt / a) / (r["dt"] / r["a"])
        return not (1.0 / self.refresh_dt <= q <= self.refresh_dt)

    def get_state(self) -> dict[str, Any] | None:
        if self.ref is None:
            return None
        r = self.ref
        return {"Xs": r["Xs"].tolist(), "a": r["a"], "dt": r["dt"], "gdot": r["gdot"],
                "stale": self.stale}  # fmt: skip

    def set_state(self, system, st: dict[str, Any] | None) -> None:  # noqa: ANN001
        if st is None:
            self.lu, self.ref, self.stale = None, None, False
            return
        self._refresh(system, np.asarray(st["Xs"], dtype=float), st["a"], st["dt"], st["gdot"])
        self.n_refresh -= 1  # a rebuild, not a refresh of the run
        self.stale = bool(st["stale"])

    # ---- one solve ---------------------------------------------------------------------
    def solve(self, system, ops: dict, a: float, b: np.ndarray, dt: float, gdot: float):  # noqa: ANN001, ANN201
        if self._needs_refresh(a, dt, gdot):
            self._refresh(system, ops["Xs"], a, dt, gdot, ops)
        rhs = system.rhs_free(ops, a, b, dt, gdot)

        def apply_a(x: np.ndarray) -> np.ndarray:
            return system.apply_free(ops, a, dt, gdot, x)

        def apply_p(y: np.ndarray) -> np.ndarray:  # the current reference (it may refresh)
            return _lu_solve(self._getrs, self.lu[0], self.lu[1], y)

        x0 = apply_p(rhs)
        x, k, res = gmres(apply_a, apply_p, rhs, x0, self.rtol, self.maxiter)
        if res > self.rtol:  # not converged with this reference: refresh and solve again
            self._refresh(system, ops["Xs"], a, dt, gdot, ops)
            x0 = apply_p(rhs)
            x, k2, res = gmres(apply_a, apply_p, rhs, x0, self.rtol, self.maxiter)
            k += k2
        self.n_iter += k
        self.n_solves += 1
        self.max_res = max(self.max_res, res)
        if k > self.refresh_iters:
            self.stale = True  # the next solve refreshes
        return x

    def stats(self) -> dict[str, Any]:
        return {"linear_solver": "gmres", "gmres_iterations": self.n_iter,
                "gmres_mean_iterations": self.n_iter / max(self.n_solves, 1),
                "preconditioner_refreshes": self.n_refresh,
                "gmres_max_relative_residual": self.max_res}  # fmt: skip
