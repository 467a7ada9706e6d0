"""The p_m equations of a scene, written once: `Equation.of(scene)`.

One frozen object holds what the right-hand side of the mode model needs (docs/model.md 3-6):
the rates A_m sigma + Gamma_m (docs/model.md 3), the forcing chi delta_{m,2} and the tension
from the length constraint (docs/model.md 4), the noise amplitudes sqrt(2 beta_m Theta) and the
tension's projection of the noise (docs/model.md 5), the Fixman drift (docs/stochastic.md 1)
and, on a permeable scene, the permeation terms with the radius ratio rho = R / R0
(docs/model.md 6, docs/permeable.md 2). Its methods are the drift (complex, and in the real
form y = (Re p, Im p[, rho]) that scipy integrates), the tension and the noise matrix of the
real form for sdeint. The scipy and sdeint peers (modes/peers.py) run it; the numba kernels
(modes/_kernels.py) keep their fused loops, and tests/test_equation.py checks one kernel step
against p + dt * drift(p) on every kind of scene.

Operation for operation this is the numpy right-hand side the peers had before it was written
once (modes/solve.py `_drift_real` and `sdeint_functions`, modes/permeable.py `drift_real` and
`sdeint_functions`): the same sums in the same order, so the peers' results are bit-identical
(benchmarks/bitid_modes.py, results/bitid_issue17_split_modes.json).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from modes.model import Coefficients, tension_of
from modes.scene import Scene

TWO_PI = 2.0 * math.pi


def mobility_factor(m: np.ndarray | int, psi: float, lam: float, mobility: str) -> np.ndarray:
    """F_m(psi_hat) with tau rate_m = A_m F_m (m^2 - 3/2 + sigma) (docs/model.md 6):
    exact (1 + c m)/(1 + c/m), additive 1 + c (m^2-1)/m, c = 2 (1 + lam) psi_hat."""
    m = np.asarray(m, dtype=float)
    c = 2.0 * (1.0 + lam) * psi
    if mobility == "exact":
        return (1.0 + c * m) / (1.0 + c / m)
    if mobility == "additive":
        return 1.0 + c * (m * m - 1.0) / m
    raise ValueError(f"mobility must be 'exact' or 'additive', got {mobility!r}")


def forcing_factor(psi: float, lam: float, mobility: str) -> float:
    """f_chi with the flow forcing chi f_chi of a permeable membrane (docs/model.md 6, "Flow
    forcing with permeation"): exact (1 + c)/(1 + c/2), c = 2 (1 + lam) psi_hat; additive 1
    (the thesis's 5.19)."""
    if mobility == "exact":
        c = 2.0 * (1.0 + lam) * psi
        return (1.0 + c) / (1.0 + 0.5 * c)
    return 1.0


@dataclass(frozen=True, eq=False)
class Permeation:
    """The permeation terms of a scene (docs/model.md 6, "Units with a shrinking R"): the
    permeability psi0 (psi_hat0, in R0), the viscosity ratio, the mobility ("exact" or
    "additive") and the osmotic law (None: Pi = 0)."""

    psi: float
    lam: float
    mobility: str
    law: Any = None

    def terms(self, coef: Coefficients, m: np.ndarray, rho: float, t: float) -> tuple:
        """At radius rho and time t, per unit tau0 (docs/model.md 6; the numpy twin of
        modes/_kernels.py `_pm_coefs` / `_pm_a01`): (q, gam, bn, f_chi, a0, a1) with
        q_m = rho^-3 A_m F_m (tension part), gam_m = rho^-3 Gamma_m F_m (bending part),
        bn_m = b_m sqrt(F_m) / rho (noise amplitude), F_m = F_m(psi0 / rho), the forcing factor
        f_chi, and the m = 0 law tau0 rho'/rho = a0 - a1 sigma: a0 = psi0 (rho^-3/2 - Pi)/rho,
        a1 = psi0 rho^-4."""
        F = mobility_factor(m, self.psi / rho, self.lam, self.mobility)
        fchi = forcing_factor(self.psi / rho, self.lam, self.mobility)
        inv3 = rho**-3
        Pi = 0.0 if self.law is None else float(self.law.pi_at(t, rho))
        a0 = self.psi * (0.5 * inv3 - Pi) / rho
        a1 = self.psi * inv3 / rho
        return inv3 * coef.A * F, inv3 * coef.Gamma * F, coef.b * np.sqrt(F) / rho, fchi, a0, a1


@dataclass(frozen=True, eq=False)
class Equation:
    """The mode equations of one scene (docs/model.md 3-6), as the peers integrate them:

        tau dp_m = [chi f_chi delta_{m,2} - (q_m sigma + gam_m + g) p_m + fixman_m] dt
                   + bn_m dW_m - (projection of the noise by the tension)
        tau0 drho = rho g dt,  g = a0 - a1 sigma                     (permeable only)

    impermeable: q = A, gam = Gamma, bn = b, f_chi = 1, g = 0 and no rho. sigma is the fixed
    tension of the scene, or the one that conserves the length: d Delta = 0 (docs/model.md 4),
    d[rho (2 pi + Delta)] = 0 on a permeable scene (docs/model.md 6). fixman: the metric drift
    -(Theta/2) A_m^2 p_m / sum w A |p|^2, projected by the tension as the kernel projects it
    (docs/stochastic.md 1). Build it with `Equation.of(scene)`."""

    coef: Coefficients
    m: np.ndarray  # mode numbers 2..M (float)
    sigma_fixed: float | None = None
    theta: float = 0.0  # Theta of the Fixman drift
    fixman: bool = False
    permeation: Permeation | None = None

    @classmethod
    def of(cls, scene: Scene, *, permeable: bool | None = None, fixman: bool = False) -> Equation:
        """The equation of `scene`: the noise amplitudes are zero without noise; permeable
        None: the permeation terms on when the scene is permeable (psi > 0), True: on even at
        psi = 0 (`modes.solve.simulate_permeable`). fixman needs the length constraint on an
        impermeable scene (where the kernel applies it, docs/stochastic.md 1)."""
        par = scene.params
        perm = scene.permeable if permeable is None else bool(permeable)
        if perm and par.tension is not None:
            raise ValueError("a permeable scene needs the length constraint: params.tension=None")
        if fixman and (perm or par.tension is not None):
            raise ValueError("the Fixman drift applies under the length constraint of an "
                             "impermeable scene only (docs/stochastic.md 1)")  # fmt: skip
        coef = Coefficients.build(scene.M, par.lam, par.theta if scene.noise else 0.0)
        return cls(
            coef=coef,
            m=scene.m.astype(float),
            sigma_fixed=None if par.tension is None else float(par.tension),
            theta=float(par.theta),
            fixman=bool(fixman),
            permeation=Permeation(float(par.psi), float(par.lam), par.mobility, scene.osmosis)
            if perm else None,
        )  # fmt: skip

    # ---- the state ---------------------------------------------------------------------------
    @property
    def nm(self) -> int:
        """Number of complex modes, M - 1."""
        return self.coef.M - 1

    def state(self, p: np.ndarray, rho: float = 1.0) -> np.ndarray:
        """The real form y = (Re p, Im p) (and rho on a permeable scene)."""
        parts = [p.real, p.imag] + ([[rho]] if self.permeation is not None else [])
        return np.concatenate(parts)

    def split(self, y: np.ndarray) -> tuple[np.ndarray, float]:
        """(p, rho) of the real form (rho = 1 on an impermeable scene)."""
        nm = self.nm
        p = y[:nm] + 1j * y[nm : 2 * nm]
        return p, (float(y[2 * nm]) if self.permeation is not None else 1.0)

    def terms(self, rho: float = 1.0, t: float = 0.0) -> tuple:
        """(q, gam, bn, f_chi, a0, a1) at radius rho and time t (`Permeation.terms`);
        impermeable: (A, Gamma, b, 1, 0, 0)."""
        if self.permeation is None:
            return self.coef.A, self.coef.Gamma, self.coef.b, 1.0, 0.0, 0.0
        return self.permeation.terms(self.coef, self.m, rho, t)

    # ---- the tension -------------------------------------------------------------------------
    def tension(
        self, p: np.ndarray, chi: float | np.ndarray, rho: float = 1.0, t: float = 0.0
    ) -> Any:
        """The deterministic tension sigma of the state. Impermeable: the fixed one, or
        d Delta / dt = 0 (docs/model.md 4; `modes.model.tension_of`, over the leading axes of
        p and chi). Permeable: d[rho (2 pi + Delta)] / dt = 0 (docs/model.md 6),
        sigma = [a0 (2 pi - Delta) + 2 (3 chi f_chi Re p_2 - sum w gam |p|^2)] /
                [a1 (2 pi - Delta) + 2 sum w q |p|^2]  (one state)."""
        if self.permeation is not None:
            return self._permeable_tension(p, chi, rho, t)[0]
        if self.sigma_fixed is not None:
            return self.sigma_fixed
        return tension_of(p, chi, self.coef.A, self.coef.Gamma, self.coef.w)

    def _permeable_tension(self, p: np.ndarray, chi: float, rho: float, t: float) -> tuple:
        """(sigma, g, (q, gam, f_chi)) at one permeable state (docs/model.md 6)."""
        w = self.coef.w
        q, gam, _bn, fchi, a0, a1 = self.terms(rho, t)
        a2 = np.abs(p) ** 2
        lev = TWO_PI - float(np.sum(w * a2))
        num = 3.0 * chi * fchi * p[0].real - np.sum(w * gam * a2)
        sig = (a0 * lev + 2.0 * num) / (a1 * lev + 2.0 * np.sum(w * q * a2))
        return sig, a0 - a1 * sig, (q, gam, fchi)

    # ---- the drift ---------------------------------------------------------------------------
    def drift_real(self, y: np.ndarray, chi: float, t: float = 0.0) -> tuple[np.ndarray, Any]:
        """(dy/dt, sigma) of the real form y (docs/model.md 4 and 6): the forcing, the rates
        at the tension and, on a permeable scene, the dilation -g p_m and rho' = rho g; with
        fixman the projected Fixman drift (docs/stochastic.md 1) is added."""
        p, rho = self.split(y)
        if self.permeation is None:
            sig = self.tension(p, chi)
            d = -(self.coef.A * sig + self.coef.Gamma) * p
            d[0] += chi
            out = np.concatenate([d.real, d.imag])
        else:
            sig, g, (q, gam, fchi) = self._permeable_tension(p, chi, rho, t)
            d = -(q * sig + gam + g) * p
            d[0] += chi * fchi
            out = np.concatenate([d.real, d.imag, [rho * g]])
            sig = float(sig)
        if self.fixman:
            a, ww = self._a, self._ww
            ay = a * y
            wy = ww * y
            fxd = -0.5 * self.theta * a * ay / np.dot(wy, ay)
            out = out + fxd - ay * (np.dot(wy, fxd) / np.dot(wy, ay))
        return out, sig

    def drift(
        self, p: np.ndarray, chi: float, rho: float = 1.0, t: float = 0.0
    ) -> tuple[np.ndarray, float, Any]:
        """(dp/dt, drho/dt, sigma): `drift_real` in complex form (drho/dt = 0 impermeable)."""
        dy, sig = self.drift_real(self.state(p, rho), chi, t)
        dp, _ = self.split(dy)
        return dp, (float(dy[2 * self.nm]) if self.permeation is not None else 0.0), sig

    # ---- the noise (sdeint's form: dy = f dt + G dB, 2(M - 1) standard Brownian motions) ----
    def noise_matrix(self, y: np.ndarray, t: float = 0.0) -> np.ndarray:
        """G of dy = f dt + G dB (docs/model.md 5): the noise b_m dW_m (complex dW_m = (dB_j +
        i dB_k) / sqrt 2) projected by the tension it causes. Impermeable:
        G = (I - (A y)(w y)^T / sum w A y^2) diag(b / sqrt 2) (diag(b / sqrt 2) at a fixed
        tension). Permeable (docs/permeable.md 2): the noise bn_m dW_m gives the tension impulse
        s = 2 sum w Re(conj p bn dW) / D, D = a1 (2 pi - Delta) + 2 sum w q |p|^2, which moves
        p_m by -(q_m - a1) p_m s and rho by -rho a1 s."""
        if self.permeation is None:
            if self.sigma_fixed is not None:
                return np.diag(self._bb)
            ay = self._a * y
            wy = self._ww * y
            P = np.eye(2 * self.nm) - np.outer(ay, wy) / np.dot(wy, ay)
            return P * self._bb[None, :]
        nm, w = self.nm, self.coef.w
        p, rho = self.split(y)
        q, _gam, bn, _fchi, _a0, a1 = self.terms(rho, t)
        a2 = np.abs(p) ** 2
        D = a1 * (TWO_PI - float(np.sum(w * a2))) + 2.0 * float(np.sum(w * q * a2))
        amp = np.concatenate([bn, bn]) / math.sqrt(2.0)
        yp = y[: 2 * nm]
        qq = np.concatenate([q, q]) - a1
        s_row = 2.0 * self._ww * yp * amp / D  # impulse per unit dB_j
        out = np.zeros((2 * nm + 1, 2 * nm))
        out[: 2 * nm] = np.diag(amp) - np.outer(qq * yp, s_row)
        out[2 * nm] = -rho * a1 * s_row
        return out

    def sdeint_functions(self, chi_of: Callable[[float], float]) -> tuple[Callable, Callable]:
        """(f(y, t), G(y, t)) for sdeint, chi_of(t) the flow."""

        def f(y: np.ndarray, t: float) -> np.ndarray:
            return self.drift_real(y, chi_of(t), t)[0]

        return f, self.noise_matrix

    # the coefficients of the real form (A, w and b / sqrt 2 repeated for Re and Im)
    @cached_property
    def _a(self) -> np.ndarray:
        return np.concatenate([self.coef.A, self.coef.A])

    @cached_property
    def _ww(self) -> np.ndarray:
        return np.concatenate([self.coef.w, self.coef.w])

    @cached_property
    def _bb(self) -> np.ndarray:
        return np.concatenate([self.coef.b, self.coef.b]) / math.sqrt(2.0)


__all__ = ["Equation", "Permeation", "forcing_factor", "mobility_factor"]
