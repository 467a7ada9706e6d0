"""The linear system of one semi-implicit step (docs/bicheck.md 3-4).

Unknowns: the step velocity v (2N: [v_x, v_y]) and the tension sigma_V (N) of the force
    f = -kappa X_ssss + (sigma_V X_s)_s                     (docs/bicheck.md 3.1)
whose tension sigma_V differs from the Helfrich multiplier of the thesis's eq. (3.5) by
sigma_H = sigma_V + (3/2) kappa H^2 (docs/bicheck.md 3.2; reported as sigma_H).

A step of the schemes of bicheck.schemes writes the new positions as xi = (b + dt v) / a (IMEX
Euler: a = 1, b = X^n; IMEX BDF2: a, b of the variable-step formula), with the geometry (the
operators S, D, d/ds, the tangent) taken at the extrapolated curve X* and the bending, the
tension and the applied flow at the new positions (docs/bicheck.md 4):
    (alpha I - (1 - lam) D*) v = gdot E xi + S*[-kappa B* xi + T* sigma]     (Rahimian et al.
        2010, eq. 2.5, with alpha = (1 + lam) / 2; docs/bicheck.md 2.3)
    t* . d xi / d alpha = s0                                                 (docs/bicheck.md 3.3)
with B* = (d/ds*)^4, T* sigma = d/ds*(sigma t*), E = diag(1, -1) (u_inf = gdot (x, -y)) and s0
the metric |X_alpha| of the initial nodes (equally spaced in arclength, bicheck.geometry): the
constraint is local inextensibility on the positions -- every material element keeps its
length -- t* . v_s = (a s0 / |X*_a| - t* . b_s) / dt, which also returns any drift of the
metric to s0 (so the nodes stay equally spaced).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sla

from bicheck.geometry import Curve, diff_matrix, irfft_rows, rfft_rows
from bicheck.stokes import double_layer, single_layer

if TYPE_CHECKING:
    from bicheck.krylov import KrylovSolver

KAPPA = 1.0  # bending modulus: the unit of energy (docs/model.md 1)


class StepSystem:
    """Assembles and solves the step system for one lagged geometry (docs/bicheck.md 4)."""

    def __init__(self, N: int, lam: float, s0: float | np.ndarray) -> None:
        self.N = N
        self.lam = float(lam)
        self.alpha = 0.5 * (1.0 + self.lam)
        self.s0 = np.broadcast_to(np.asarray(s0, dtype=float), (N,)).copy()
        self.Da = diff_matrix(N)
        k = np.arange(N // 2 + 1, dtype=float)
        self._ik = 1j * k
        self._ik[N // 2] = 0.0  # the Nyquist coefficient of an odd derivative (as Da)
        self._e = np.concatenate([np.ones(N), -np.ones(N)])
        self._DaT = np.ascontiguousarray(self.Da.T) if N <= 192 else None

    def operators(self, Xs: np.ndarray, free: dict | None = None) -> dict[str, np.ndarray]:
        """S*, S* B*, S* T*, Div* and (lam != 1) D* on the lagged curve X* = (x*, y*); free:
        `operators_free` of the same X* if the caller has it (its curve, S*, D* reused)."""
        N = self.N
        c = Curve(Xs[:N], Xs[N:]) if free is None else free["curve"]
        S = single_layer(c) if free is None else free["S"]
        Ds = self.Da / c.sa[:, None]
        B = Ds @ Ds
        B = B @ B
        SB = np.empty_like(S)
        SB[:, :N] = S[:, :N] @ B
        SB[:, N:] = S[:, N:] @ B
        ST = S[:, :N] @ (Ds * c.tx[None, :]) + S[:, N:] @ (Ds * c.ty[None, :])
        Div = np.concatenate([c.tx[:, None] * Ds, c.ty[:, None] * Ds], axis=1)
        ops = {"curve": c, "S": S, "SB": SB, "ST": ST, "Div": Div}
        if self.lam != 1.0:
            ops["D"] = double_layer(c) if free is None else free["D"]
        return ops

    def operators_free(self, Xs: np.ndarray, curve: Curve | None = None) -> dict[str, np.ndarray]:
        """What the matrix-free step needs on the lagged curve X*: the curve, S* and (lam != 1)
        D* (docs/bicheck.md 3.5); no O(N^3) products. curve: X*'s Curve if the caller has it."""
        N = self.N
        c = Curve(Xs[:N], Xs[N:]) if curve is None else curve
        ops = {"curve": c, "S": single_layer(c), "Xs": Xs}
        if self.lam != 1.0:
            ops["D"] = double_layer(c)
        return ops

    def _ds(self, c: Curve, f: np.ndarray) -> np.ndarray:
        """d/ds* of the rows of f (k, N): the spectral d/dalpha (Nyquist dropped, as Da) over
        |X*_alpha|; by the matrix Da for N <= 192 (faster than a transform pair there when it
        was chosen, measured: 6 us against 13 us at N = 96 through scipy.fft; the transform
        pair now calls pocketfft directly, bicheck.geometry.rfft_rows, and is cheaper than then;
        the split is kept, since moving it would change the round-off of the N = 96..192 runs),
        by FFT above."""
        if self._DaT is not None:
            return (f @ self._DaT) / c.sa
        return irfft_rows(rfft_rows(f) * self._ik, self.N) / c.sa

    def apply_free(self, ops: dict, a: float, dt: float, gdot: float, x: np.ndarray) -> np.ndarray:
        """A [v; sigma_V] of `assemble` without forming A (docs/bicheck.md 3.5): with
        f = (kappa dt / a) B* v - T* sigma,
        [alpha v + S* f - (1 - lam) D* v - (gdot dt / a) E v;  t* . d v / ds*]."""
        N = self.N
        c = ops["curve"]
        v = x[: 2 * N].reshape(2, N)
        sig = x[2 * N :]
        g = np.empty((4, N))  # [v_x, v_y, sigma t*_x, sigma t*_y], as np.stack would
        g[:2] = v
        np.multiply(sig, c.tx, out=g[2])
        np.multiply(sig, c.ty, out=g[3])
        d1 = self._ds(c, g)
        b4 = self._ds(c, self._ds(c, self._ds(c, d1[:2])))
        f = ((KAPPA * dt / a) * b4 - d1[2:]).ravel()
        out = np.empty(3 * N)
        vv = x[: 2 * N]
        out[: 2 * N] = ops["S"] @ f + self.alpha * vv - (gdot * dt / a) * self._e * vv
        if "D" in ops:
            out[: 2 * N] -= (1.0 - self.lam) * (ops["D"] @ vv)
        out[2 * N :] = c.tx * d1[0] + c.ty * d1[1]
        return out

    def rhs_free(self, ops: dict, a: float, b: np.ndarray, dt: float, gdot: float) -> np.ndarray:
        """The right-hand side of `assemble` without forming S* B* (docs/bicheck.md 3.5)."""
        N = self.N
        c = ops["curve"]
        bb = b.reshape(2, N)
        d1 = self._ds(c, bb)
        b4 = self._ds(c, self._ds(c, self._ds(c, d1)))
        rhs = np.empty(3 * N)
        rhs[: 2 * N] = -(KAPPA / a) * (ops["S"] @ b4.ravel()) + (gdot / a) * self._e * b
        rhs[2 * N :] = (a * self.s0 / c.sa - (c.tx * d1[0] + c.ty * d1[1])) / dt
        return rhs

    def assemble(
        self, ops: dict, a: float, b: np.ndarray, dt: float, gdot: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The (3N x 3N) matrix and right-hand side of the step for v, sigma_V."""
        N = self.N
        c = ops["curve"]
        A = np.zeros((3 * N, 3 * N))
        A11 = A[: 2 * N, : 2 * N]
        A11[...] = (KAPPA * dt / a) * ops["SB"]
        A11[np.arange(2 * N), np.arange(2 * N)] += self.alpha
        if "D" in ops:
            A11 -= (1.0 - self.lam) * ops["D"]
        e = np.concatenate([np.ones(N), -np.ones(N)])
        A11[np.arange(2 * N), np.arange(2 * N)] -= gdot * dt / a * e
        A[: 2 * N, 2 * N :] = -ops["ST"]
        A[2 * N :, : 2 * N] = ops["Div"]
        rhs = np.empty(3 * N)
        rhs[: 2 * N] = -(KAPPA / a) * (ops["SB"] @ b) + (gdot / a) * e * b
        rhs[2 * N :] = (a * self.s0 / c.sa - ops["Div"] @ b) / dt
        return A, rhs

    def assemble_instant(
        self, ops: dict, X: np.ndarray, gdot: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The dt -> 0 limit: the velocity v and tension sigma_V of the shape X itself,
        (alpha I - (1 - lam) D) v = gdot E X + S[-kappa B X + T sigma], Div v = 0
        (docs/bicheck.md 2.3, 3.3): the instantaneous dynamics of a given shape."""
        N = self.N
        A = np.zeros((3 * N, 3 * N))
        A11 = A[: 2 * N, : 2 * N]
        A11[np.arange(2 * N), np.arange(2 * N)] = self.alpha
        if "D" in ops:
            A11 -= (1.0 - self.lam) * ops["D"]
        A[: 2 * N, 2 * N :] = -ops["ST"]
        A[2 * N :, : 2 * N] = ops["Div"]
        e = np.concatenate([np.ones(N), -np.ones(N)])
        rhs = np.zeros(3 * N)
        rhs[: 2 * N] = -KAPPA * (ops["SB"] @ X) + gdot * e * X
        return A, rhs

    def instant(self, X: np.ndarray, gdot: float) -> tuple[np.ndarray, np.ndarray]:
        """(v, sigma_V) of `assemble_instant` on the curve X (dense LU)."""
        ops = self.operators(X)
        A, rhs = self.assemble_instant(ops, X, gdot)
        sol = sla.solve(A, rhs, check_finite=False)
        return sol[: 2 * self.N], sol[2 * self.N :]

    def solve(
        self, ops: dict, a: float, b: np.ndarray, dt: float, gdot: float,
        krylov: KrylovSolver | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """New positions xi (2N) and tension sigma_V (N) of one step: dense LU of `assemble`
        (ops of `operators`), or with `krylov` (a bicheck.krylov.KrylovSolver; ops of
        `operators_free`) preconditioned GMRES on `apply_free` (docs/bicheck.md 3.5)."""
        if krylov is not None:
            sol = krylov.solve(self, ops, a, b, dt, gdot)
        else:
            A, rhs = self.assemble(ops, a, b, dt, gdot)
            sol = sla.solve(A, rhs, overwrite_a=True, overwrite_b=True, check_finite=False)
        N = self.N
        v = sol[: 2 * N]
        return (b + dt * v) / a, sol[2 * N :]


def helfrich_tension(sigma_v: np.ndarray, c: Curve) -> np.ndarray:
    """sigma_H = sigma_V + (3/2) kappa H^2: the Helfrich Lagrange multiplier of the thesis's eq.
    (3.5) (docs/bicheck.md 3.2) from the tension of -kappa X_ssss + (sigma_V X_s)_s."""
    return sigma_v + 1.5 * KAPPA * c.H**2


def membrane_force(c: Curve, sigma_h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Helfrich force of the thesis's eq. (3.5), (kappa H_ss + kappa H^3 / 2 - sigma H) n +
    sigma_s t (docs/model.md 3), evaluated directly (for tests and diagnostics)."""
    H = c.H
    Hss = c.ds(c.ds(H))
    fn = KAPPA * (Hss + 0.5 * H**3) - sigma_h * H
    ft = c.ds(sigma_h)
    return fn * c.nx + ft * c.tx, fn * c.ny + ft * c.ty
