"""Forces, mobility and linear rates of the quasi-circular vesicle (docs/model.md section 3),
and the tension from the length constraint (docs/model.md section 4).

All quantities nondimensional: time in tau, tension sigma_hat in kappa / R^2. Arrays over modes
hold m = 2..M. Equation numbers refer to the thesis (Wang 2019).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from modes.geometry import mode_numbers


def A_coef(M: int, lam: float) -> np.ndarray:
    """A_m = |m| / (2 (1 + lam)): the tension part of the rate (thesis 3.27; docs 3)."""
    m = mode_numbers(M).astype(float)
    return m / (2.0 * (1.0 + lam))


def Gamma_coef(M: int, lam: float) -> np.ndarray:
    """Gamma_m = |m| (m^2 - 3/2) / (2 (1 + lam)): the bending part (thesis 3.27; docs 3)."""
    m = mode_numbers(M).astype(float)
    return m * (m * m - 1.5) / (2.0 * (1.0 + lam))


def beta_coef(M: int, lam: float) -> np.ndarray:
    """Mobility beta_m = |m| / (2 (1 + lam)(m^2 - 1)) (thesis 3.29; docs 3)."""
    m = mode_numbers(M).astype(float)
    return m / (2.0 * (1.0 + lam) * (m * m - 1.0))


def elastic_coef(M: int, sigma: float | np.ndarray) -> np.ndarray:
    """E_m(sigma) = (m^2 - 1)(m^2 - 3/2 + sigma) (thesis 3.29; docs 3)."""
    m = mode_numbers(M).astype(float)
    return (m * m - 1.0) * (m * m - 1.5 + np.asarray(sigma)[..., None])


def rates(M: int, lam: float, sigma: float | np.ndarray) -> np.ndarray:
    """Linear relaxation rates rate_m = A_m sigma + Gamma_m = beta_m E_m (per tau; docs 3)."""
    return A_coef(M, lam) * np.asarray(sigma)[..., None] + Gamma_coef(M, lam)


def weights(M: int) -> np.ndarray:
    """m^2 - 1, the weights of the excess length (docs 2)."""
    m = mode_numbers(M).astype(float)
    return m * m - 1.0


def tension(p: np.ndarray, chi: float | np.ndarray, lam: float) -> np.ndarray | float:
    """sigma_hat from d Delta / dt = 0 (docs/model.md 4; thesis 3.28 with 3 chi, not 6 chi):
    sigma = (3 chi Re p_2 - sum (m^2-1) Gamma_m |p_m|^2) / sum (m^2-1) A_m |p_m|^2."""
    p = np.asarray(p)
    M = p.shape[-1] + 1
    return tension_of(p, chi, A_coef(M, lam), Gamma_coef(M, lam), weights(M))


def tension_of(
    p: np.ndarray, chi: float | np.ndarray, A: np.ndarray, Gamma: np.ndarray, w: np.ndarray
) -> np.ndarray | float:
    """The tension of `tension` from the coefficient arrays (docs/model.md 4), over the
    leading axes of p and chi: (3 chi Re p_2 - sum w Gamma |p|^2) / sum w A |p|^2. The one
    numpy form of the formula (`tension`, modes.equation.Equation.tension); the numba kernels
    have theirs (modes/_kernels.py `_tension_state`)."""
    p = np.asarray(p)
    a2 = np.abs(p) ** 2
    num = 3.0 * np.asarray(chi) * p[..., 0].real - np.sum(w * Gamma * a2, axis=-1)
    return num / np.sum(w * A * a2, axis=-1)


def steady_tension(chi: float, p2_abs: float, lam: float) -> float:
    """Steady state with all excess in p_2: sigma = (1 + lam) chi / |p_2| - 5/2 (docs 4)."""
    return (1.0 + lam) * chi / p2_abs - 2.5


def unstable_band(sigma: float, M: int | None = None) -> np.ndarray:
    """Modes m >= 2 with m^2 - 3/2 + sigma < 0, which grow (docs 4)."""
    mmax = math.floor(math.sqrt(max(1.5 - sigma, 0.0)) - 1e-12) if sigma < -2.5 else 1
    if M is not None:
        mmax = min(mmax, M)
    return np.arange(2, mmax + 1)


def fastest_mode(sigma: float) -> float:
    """Mode of largest growth rate for sigma < -2.5: m = sqrt((3/2 - sigma)/3) (docs 4)."""
    return math.sqrt(max((1.5 - sigma) / 3.0, 0.0))


@dataclass(frozen=True)
class Coefficients:
    """The coefficient arrays the kernels use, for one scene."""

    M: int
    lam: float
    A: np.ndarray
    Gamma: np.ndarray
    w: np.ndarray
    b: np.ndarray  # noise amplitudes sqrt(2 beta_m Theta) (docs 5), zeros without noise

    @classmethod
    def build(cls, M: int, lam: float, theta: float = 0.0) -> Coefficients:
        b = np.sqrt(2.0 * beta_coef(M, lam) * theta)
        return cls(M, lam, A_coef(M, lam), Gamma_coef(M, lam), weights(M), b)
