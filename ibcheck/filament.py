"""The filament test of thesis section 2.2 (docs/ibcheck.md 8; docs/model.md "The filament test").

An open chain of N_s springs (eq. A.7-A.8, rest length L0 / N_s, constant lambda_L) with the
discrete bending energy of eq. (2.23) (H = 0 at the two end nodes), pulled by forces -F e_x and
+F e_x at its first and last node, fluctuating in the periodic Stokes fluid with the same
overdamped stochastic midpoint scheme as the vesicle (ibcheck/solve.py). Odijk's mean length
    <L> = L0 (1 - c kT / sqrt(kappa F)) + F N_s / lambda_L
has c = 1/4 for one transverse direction (the 2D simulation) and c = 1/2 in 3D.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ibcheck.fluid import PeriodicStokes
from ibcheck.kernel import interpolate, spread
from ibcheck.membrane import membrane_forces


@dataclass(frozen=True)
class FilamentResult:
    """t, the end-to-end length projected on the force direction x, L(t) = x_N - x_0 (the L of
    Odijk's formula; |X_N - X_0| would add the rigid-rotation term kT / (2F)), and the run's
    parameters; means over t >= t_burn."""

    t: np.ndarray
    L: np.ndarray
    L0: float
    F: float
    k_spring: float
    theta: float
    Ns: int
    dt: float
    t_burn: float
    shapes: np.ndarray | None = None

    @property
    def mean_length(self) -> float:
        return float(np.mean(self.L[self.t >= self.t_burn]))

    @property
    def L_hook(self) -> float:
        """L0 + F N_s / lambda_L (thesis eq. 2.15, the spring part)."""
        return self.L0 + self.F * self.Ns / self.k_spring

    def odijk_deficit(self, c: float) -> float:
        """L0 c kT / sqrt(kappa F), kappa = 1 (thesis eq. 2.15 with c = 1/2; 1/4 in 2D)."""
        return self.L0 * c * self.theta / math.sqrt(self.F)

    def measured_c(self) -> float:
        """c fitted from <L> - L_hook = -L0 c kT / sqrt(kappa F)."""
        return (self.L_hook - self.mean_length) * math.sqrt(self.F) / (self.L0 * self.theta)


def simulate_filament(
    *,
    L0: float = 2.0,
    Ns: int = 40,
    F: float = 25.0,
    k_spring: float = 2e4,
    theta: float = 0.2,
    n: int = 64,
    box: float = 4.0,
    dt: float = 1e-4,
    t_end: float = 2.0,
    t_burn: float = 0.3,
    sample_every: int = 10,
    seed: int = 0,
    keep_shapes: bool = False,
) -> FilamentResult:
    """Run the fluctuating filament (kappa = eta = 1, kT_2D = theta)."""
    for name, v in (("L0", L0), ("F", F), ("k_spring", k_spring), ("box", box), ("dt", dt)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    if theta < 0 or not math.isfinite(theta):
        raise ValueError(f"theta must be finite and >= 0, got {theta!r}")
    if Ns < 4:
        raise ValueError(f"Ns (number of springs) must be >= 4, got {Ns}")
    h = box / n
    if L0 / Ns > h:
        raise ValueError(f"Ns = {Ns}: node spacing {L0 / Ns:.3g} exceeds h = {h:.3g}")
    if L0 + 8 * h >= box:
        raise ValueError(f"box = {box} must exceed the filament length {L0} + 8 h")
    fl = PeriodicStokes(n, box)
    dL = L0 / Ns
    X = 0.5 * box + (np.arange(Ns + 1) - Ns / 2) * (dL + F / k_spring)
    Y = np.full(Ns + 1, 0.5 * box)
    rng = np.random.default_rng(seed)
    amp = math.sqrt(2.0 * theta) / h

    def vel(X, Y, wh):  # noqa: ANN001, ANN202
        FX, FY = membrane_forces(X, Y, dL, k_spring, 1.0, False)
        FX[0] -= F
        FX[-1] += F
        uh = fl.apply_G(fl.fft(spread(X, Y, FX, FY, n, h)))
        if wh is not None:
            uh += wh
        return interpolate(fl.ifft(uh), X, Y, h)

    nsteps = int(round(t_end / dt))
    ts, Ls, shapes = [], [], []
    for k in range(nsteps):
        w1 = w2 = None
        if theta > 0:
            xi = rng.standard_normal((2, 2, n, n)) * math.sqrt(0.5 * dt)
            b1, b2 = fl.fft(xi[0]), fl.fft(xi[1])
            w1 = fl.apply_sqrtG(b1) * (amp / (0.5 * dt))
            w2 = fl.apply_sqrtG(b1 + b2) * (amp / dt)
        ux, uy = vel(X, Y, w1)
        Xm, Ym = X + 0.5 * dt * ux, Y + 0.5 * dt * uy
        ux, uy = vel(Xm, Ym, w2)
        X, Y = X + dt * ux, Y + dt * uy
        if not np.all(np.isfinite(X)):
            raise FloatingPointError(f"filament unstable at step {k}: reduce dt = {dt}")
        if (k + 1) % sample_every == 0:
            ts.append((k + 1) * dt)
            Ls.append(X[-1] - X[0])  # length projected on the force direction (Odijk's L)
            if keep_shapes:
                shapes.append(np.stack([X, Y]))
    return FilamentResult(
        t=np.array(ts),
        L=np.array(Ls),
        L0=L0,
        F=F,
        k_spring=k_spring,
        theta=theta,
        Ns=Ns,
        dt=dt,
        t_burn=t_burn,
        shapes=np.array(shapes) if keep_shapes else None,
    )
