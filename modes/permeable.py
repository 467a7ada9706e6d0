"""Permeable vesicle with a shrinking (or growing) radius R(t) under osmotic pressure: the
permeation terms of the mode model as data for the one kernel (modes/_kernels.py), the checks
of what the modes can resolve, and the failure message of a permeable run. The scipy and sdeint
peers run the same terms from the one equation object (modes/equation.py, `Permeation`);
modes/driver.py and modes/peers.py run all of them.

Physics: docs/model.md section 6 (derivation, sympy-checked) and docs/permeable.md (the model
as implemented, SI conversion, measured numbers). Thesis (Wang 2019) chapter 5, eqs.
5.4, 5.9-5.10, 5.15-5.24; where the printed equations differ, docs/model.md 10 says why.

Units (docs/model.md 6, "Units with a shrinking R"): time in tau0 = eta_out R0^3 / kappa of
the initial equal-area radius R0; rho = R / R0; psi0 = eta_out psi / R0; Pi in kappa / R0^3;
sigma_hat = sigma R^2 / kappa in the *current* R (so E_m and the unstable band
m^2 - 3/2 + sigma_hat < 0 read as in the impermeable model). With psi = psi0 / rho:

    tau0 drho/dt = psi0 [rho^-3 (1/2 - sigma) - Pi]                   (m = 0; model.md 6)
    tau0 dp_m    = [chi0 f_chi delta_m2 - g p_m - rho^-3 A_m F_m (m^2 - 3/2 + sigma) p_m] dt
                   + rho^-1 sqrt(2 beta_m F_m Theta0) dW_m               (m >= 2)

with g = tau0 rho'/rho, A_m = m / (2(1+lam)) and the permeable mobility factor F_m(psi):
"exact"    F_m = (1 + c m)/(1 + c/m),  c = 2(1+lam) psi  (docs/model.md 6, exact linear rate),
           f_chi = (1 + c)/(1 + c/2)                       (docs/model.md 6, flow forcing);
"additive" F_m = 1 + c (m^2 - 1)/m, i.e. (beta_m + psi) E_m (thesis 5.19-5.20), f_chi = 1.
The noise uses the same mobility (fluctuation-dissipation with beta_m F_m; docs/permeable.md 2,
a modelling choice: the thesis's 5.24 gives no amplitude), so it follows R(t) as rho^-1.
The tension sigma solves the one linear equation d[rho (2 pi + Delta)] = 0 at every stage
(docs/model.md 6, "Length conservation"; replaces the thesis's 5.22-5.23).

At psi0 = 0 every formula reduces, operation by operation, to the impermeable one, so a
psi = 0 run on the permeable branch of the kernel reproduces modes.simulate
(tests/test_permeable.py).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from modes import _kernels as K
from modes.equation import mobility_factor
from modes.geometry import excess_length
from modes.integrators import Scheme
from modes.model import Coefficients
from modes.osmosis import LAW_NONE, LAW_VANTHOFF
from modes.scene import Scene

TWO_PI = 2.0 * math.pi
MAX_SLOPE = 0.3  # quasi-circular bound on the slope |r_phi / r| one mode may reach (docs 5)


# --------------------------------------------------------------------------------------------
# physics helpers
# --------------------------------------------------------------------------------------------
def permeable_rates(M: int, lam: float, sigma: float, psi: float, mobility: str) -> np.ndarray:
    """tau rate_m = beta^psi_m E_m for m = 2..M in the current units (docs/model.md 6)."""
    m = np.arange(2, M + 1, dtype=float)
    return m / (2.0 * (1.0 + lam)) * mobility_factor(m, psi, lam, mobility) * (m * m - 1.5 + sigma)


def per_mode_excess(max_slope: float = MAX_SLOPE) -> float:
    """Largest Delta one mode can hold while its slope |r_phi/r| = 2 m |p_m| / sqrt(2 pi)
    stays below max_slope: (m^2 - 1)|p_m|^2 < (max_slope sqrt(2 pi) / 2)^2 for every m
    (docs/permeable.md 5; a quasi-circular guard, not physics)."""
    return (max_slope * math.sqrt(2.0 * math.pi) / 2.0) ** 2


def predicted_shrinkage(scene: Scene) -> tuple[float, float]:
    """(rho_min, Delta needed) for the scene's osmosis (docs/permeable.md 5): rho_min from
    tau0 drho/dt >= -psi0 Pi (the bending and tension terms dropped), bounded below by the
    van 't Hoff equilibrium; Delta needed = (2 pi + Delta0) / rho_min - 2 pi."""
    d0 = float(excess_length(scene.initial_modes()))
    law = scene.osmosis
    if law is None:
        return 1.0, d0
    rho = 1.0 - scene.params.psi * law.integral_bound(scene.t_end)
    eq = law.equilibrium_rho()
    if eq is not None:
        rho = max(rho, min(eq, 1.0))
    if rho <= 0.0:
        return rho, math.inf
    return rho, (TWO_PI + d0) / rho - TWO_PI


def check_resolvable(scene: Scene, max_slope: float = MAX_SLOPE) -> float:
    """Raise ValueError if the predicted shrinkage needs more excess length than the M - 1
    modes hold under the slope bound (docs/permeable.md 5). Returns the Delta needed."""
    rho, need = predicted_shrinkage(scene)
    cap = (scene.M - 1) * per_mode_excess(max_slope)
    if need > cap:
        m_need = math.ceil(need / per_mode_excess(max_slope)) + 1 if math.isfinite(need) else None
        law = scene.osmosis
        arg = "c_out" if law is not None and law.code == LAW_VANTHOFF else "Pi0"
        more = f"use M >= {m_need} modes" if m_need is not None else "the radius would reach 0"
        raise ValueError(
            f"osmosis ({arg} = {getattr(law, arg)!r}, psi = {scene.params.psi!r}) would shrink "
            f"R to {rho:.4g} R0, which needs Delta = {need:.4g}, more excess length than "
            f"M = {scene.M} modes resolve ({cap:.4g} at slope <= {max_slope} per mode): "
            f"{more}, or reduce {arg}, psi or t_end"
        )
    return need


# --------------------------------------------------------------------------------------------
# the permeation term as data for the kernel (modes/_kernels.py, module doc)
# --------------------------------------------------------------------------------------------
def validate(scene: Scene, max_slope: float = MAX_SLOPE) -> float:
    """Refuse what the permeable model cannot run (a fixed tension; more shrinkage than the
    modes hold, `check_resolvable`). Returns the Delta the predicted shrinkage needs."""
    if scene.params.tension is not None:
        raise ValueError("a permeable scene needs the length constraint: params.tension=None")
    return check_resolvable(scene, max_slope)


def kernel_data(
    scene: Scene, coef: Coefficients, delta0: float, dmax: float, n_save: int
) -> tuple[np.ndarray, ...]:
    """The kernel's `pm` tuple (modes/_kernels.py): (pmf, mm, wk, rs, save_rho, save_pi, b),
    rho = 1 at t = 0, L0 = 2 pi + Delta0 (in R0), saves of R and Pi with the t = 0 values."""
    par = scene.params
    law = scene.osmosis
    pmf = np.zeros(K.PM_SIZE)
    pmf[K.PM_PSI] = float(par.psi)
    pmf[K.PM_LAM] = float(par.lam)
    pmf[K.PM_EXACT] = 1.0 if par.mobility == "exact" else 0.0
    pmf[K.PM_LAWC] = float(LAW_NONE if law is None else law.code)
    if law is not None:
        pmf[K.PM_LAWP0], pmf[K.PM_LAWP1] = law.kernel_params()
    pmf[K.PM_L0] = TWO_PI + delta0
    pmf[K.PM_DMAX] = dmax
    nm = scene.M - 1
    save_rho, save_pi = np.empty(n_save), np.empty(n_save)
    pm = (pmf, scene.m.astype(float), np.zeros((4, nm)), np.array([1.0, 1.0]), save_rho,
          save_pi, np.ascontiguousarray(coef.b, dtype=np.float64))  # fmt: skip
    save_rho[0] = 1.0
    save_pi[0] = K._pm_pi(pm, 0.0, 1.0)
    return pm


def initial_tension(p0: np.ndarray, chi0: float, coef: Coefficients, pm: tuple) -> float:
    """sigma at t = 0 from the length conservation (docs/model.md 6)."""
    sig, _g = K._tension_g(p0, 1.0, 0.0, chi0, coef.A, coef.Gamma, coef.w, False, 0.0, pm)
    return float(sig)


def failure_message(
    scene: Scene, scheme: Scheme, st: np.ndarray, rho_f: float, dt: float, dmax: float
) -> tuple[str, dict[str, Any]]:
    """Status message and info of a permeable run stopped at st[4] (docs/permeable.md 5):
    for explicit schemes the predicted stable step at the largest tension of the run and the
    radius there (rates in tau0: rho^-3 beta^psi_m E_m)."""
    par = scene.params
    t_fail = float(st[4])
    sig_max = float(st[6])
    rate = float(np.max(permeable_rates(scene.M, par.lam, sig_max, par.psi / rho_f,
                                        par.mobility))) / rho_f**3  # fmt: skip
    info: dict[str, Any] = {"t_fail": t_fail, "sigma_max": sig_max, "R_fail": rho_f}
    if scheme.explicit:
        pred = scheme.stability / max(rate, 1e-300)
        info["predicted_stable_dt"] = pred
        return (
            f"numerical instability: explicit {scheme.name} blew up at t = {t_fail:.6g} tau0 "
            f"with dt = {dt:.4g} (R = {rho_f:.5g} R0); at the largest tension of the "
            f"run (sigma = {sig_max:.4g}) the largest linear rate is {rate:.4g}, so the "
            f"predicted stable step is dt < {scheme.stability:.4g}/rate = {pred:.4g}"
        ), info
    return (
        f"amplitudes left the model's range at t = {t_fail:.6g} tau0 (Delta > "
        f"{dmax:.4g}, or R outside (0, 10) R0); R = {rho_f:.5g} R0"
    ), info


def result_arrays(R: np.ndarray, Pi: np.ndarray) -> dict[str, np.ndarray]:
    """The saved arrays a permeable Result carries beside p: R (in R0), the area pi rho^2 (in
    R0^2) and Pi (in kappa/R0^3) (docs/permeable.md 1)."""
    return {"R": R, "area": math.pi * R * R, "Pi": Pi}


INFO = {
    "permeable": True,
    "units": "t in tau0, R in R0, area in R0^2, Pi in kappa/R0^3, sigma in kappa/R(t)^2",
}


def length_ratio(res: Any) -> np.ndarray:
    """L(t) / L(0) = R (2 pi + Delta) / (2 pi + Delta0) (conserved; docs/model.md 6)."""
    if res.R is None:
        raise ValueError("not a permeable result (R is None)")
    return res.R * (TWO_PI + res.delta) / (TWO_PI + res.delta[0])


__all__ = [
    "check_resolvable",
    "length_ratio",
    "mobility_factor",
    "per_mode_excess",
    "permeable_rates",
    "predicted_shrinkage",
]
