"""Thermal noise of the mode model (docs/model.md section 5; thesis eqs 3.29-3.32).

tau dp_m = ... dt + sqrt(2 beta_m Theta) dW_m with complex dW_m, <|dW_m|^2> = dt (real and
imaginary parts each of variance dt/2). Equilibrium: <|p_m|^2> = Theta / E_m(sigma).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from modes.geometry import mode_numbers
from modes.model import beta_coef, elastic_coef, weights


def noise_amplitude(M: int, lam: float, theta: float) -> np.ndarray:
    """sqrt(2 beta_m Theta), m = 2..M (docs 5)."""
    return np.sqrt(2.0 * beta_coef(M, lam) * theta)


def mean_field_tension(M: int, delta: float, theta: float) -> float:
    """sigma_bar solving Delta = sum_{m=2}^M (m^2 - 1) Theta / E_m(sigma_bar) (docs 5).
    The right side decreases from +inf (sigma -> -5/2) to 0, so the root is unique."""
    if delta <= 0 or theta <= 0:
        raise ValueError("delta and theta must be > 0")
    w = weights(M)

    def f(s: float) -> float:
        return float(np.sum(w * theta / elastic_coef(M, s))) - delta

    lo = -2.5 + 1e-12
    hi = 1.0
    while f(hi) > 0:
        hi *= 4.0
    return brentq(f, lo, hi, xtol=1e-14, rtol=1e-14)


def equilibrium_variance(M: int, delta: float, theta: float) -> np.ndarray:
    """<|p_m|^2> = Theta / E_m(sigma_bar), sigma_bar the mean-field tension (docs 5)."""
    return theta / elastic_coef(M, mean_field_tension(M, delta, theta))


def sample_constrained_boltzmann(
    M: int,
    delta: float,
    theta: float,
    n_samples: int,
    rng: np.random.Generator,
    rel_width: float = 0.01,
    batch: int = 200_000,
    max_batches: int = 2000,
) -> np.ndarray:
    """Direct samples of the constrained Boltzmann distribution
    P(p) ~ exp(-(1/Theta) sum_{m>=2} E_m(0) |p_m|^2) delta(Delta(p) - delta) (docs 5):
    draw independent Gaussians at the mean-field tension (which only reweights along the
    constraint, so it leaves the conditional law unchanged) and keep the draws whose Delta lies
    within rel_width of delta. Returns |p_m|^2 of the accepted draws, shape (n, M - 1)."""
    var = equilibrium_variance(M, delta, theta)
    w = weights(M)
    out = []
    n = 0
    for _ in range(max_batches):
        a2 = rng.exponential(var, size=(batch, M - 1))  # |p_m|^2 of a complex Gaussian
        d = a2 @ w
        keep = np.abs(d - delta) <= rel_width * delta
        out.append(a2[keep])
        n += int(keep.sum())
        if n >= n_samples:
            break
    res = np.concatenate(out)[:n_samples]
    if res.shape[0] < n_samples:
        raise RuntimeError(f"only {res.shape[0]} of {n_samples} samples accepted")
    return res


__all__ = [
    "noise_amplitude",
    "mean_field_tension",
    "equilibrium_variance",
    "sample_constrained_boltzmann",
    "mode_numbers",
]
