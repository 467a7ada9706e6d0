"""Osmotic pressure laws Pi(t) for a permeable vesicle, and the SI input of chapter 5.

Physics: docs/permeable.md section 3 and docs/model.md section 6. Pi > 0 pushes inward (the
outside is the more concentrated side). Everything here is in the units of a shrinking
vesicle (docs/model.md 6, "Units with a shrinking R"): time in tau0 = eta_out R0^3 / kappa,
pressure in kappa / R0^3 (Pi_hat0 = Pi R0^3 / kappa), area ratio rho^2 = A / A0 with
rho = R / R0.

Two laws:

* `ExponentialDecay(Pi0, k)` -- the thesis's Pi(t) = Pi0 exp(-k t) (eqs. 5.9-5.10) with
  k = k0 psi; `ExponentialDecay.thesis(Pi0, k0, psi)` builds it from the decay constant k0.
  It does not know the area: the vesicle stops shrinking only because Pi decays.
* `VantHoff(c_out, c_in0)` -- solute-conserving van 't Hoff (eq. 5.6 with the inside solute
  number fixed): Pi = kB T (c_out - c_in0 A0 / A(t)). Concentrations are nondimensional,
  c_hat = kB T c R0^3 / kappa, so Pi_hat0 = c_out - c_in0 / rho^2; it vanishes at the
  osmotic equilibrium A / A0 = c_in0 / c_out, where the shrinkage stops by itself.

`PermeableSI` converts the thesis's dimensional input (psi in m^3/(N s), Pi0 in Pa or the
thesis's F_p, c in mol/m^3) to (psi_hat0, law); docs/permeable.md section 4 lists the
conversions and the printed-unit inconsistencies.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from modes.flows import _check_finite, _check_positive

K_BOLTZMANN = 1.380649e-23  # J/K
N_AVOGADRO = 6.02214076e23  # 1/mol

LAW_NONE, LAW_EXP, LAW_VANTHOFF = 0, 1, 2  # codes read by the kernel (modes/permeable.py)


_finite = _check_finite
_positive = _check_positive


def _nonneg(name: str, value: float) -> float:
    value = _finite(name, value)
    if value < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return value


@dataclass(frozen=True)
class OsmoticLaw:
    """Base of the osmotic laws. `code` and `kernel_params()` are what the kernel reads."""

    code: int = field(default=LAW_NONE, init=False, repr=False)

    def pi_at(self, t: float | np.ndarray, rho: float | np.ndarray) -> float | np.ndarray:
        """Pi_hat0 (in kappa / R0^3) at time t (tau0) and radius ratio rho = R / R0."""
        raise NotImplementedError

    def kernel_params(self) -> np.ndarray:
        raise NotImplementedError

    def integral_bound(self, t_end: float) -> float:
        """An upper bound of int_0^t_end Pi_hat0 dt (used to predict the shrinkage)."""
        raise NotImplementedError

    def equilibrium_rho(self) -> float | None:
        """rho at which Pi = 0 (None if the law has no such state)."""
        return None

    def to_dict(self) -> dict[str, Any]:
        d = {k: v for k, v in asdict(self).items() if k != "code"}
        d["kind"] = next(k for k, v in LAWS.items() if type(self) is v)
        return d


@dataclass(frozen=True)
class ExponentialDecay(OsmoticLaw):
    """Pi_hat0(t) = Pi0 exp(-k t) (thesis eqs. 5.9-5.10; docs/permeable.md 3).

    Pi0: initial osmotic pressure in kappa / R0^3 (>= 0). k: decay rate in 1 / tau0 (>= 0;
    0 is a constant pressure)."""

    Pi0: float = 0.0
    k: float = 0.0
    code: int = field(default=LAW_EXP, init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "Pi0", _nonneg("Pi0 (initial osmotic pressure)", self.Pi0))
        object.__setattr__(self, "k", _nonneg("k (osmotic decay rate)", self.k))

    @classmethod
    def thesis(cls, Pi0: float, k0: float, psi: float) -> ExponentialDecay:
        """The thesis's k = k0 psi (eq. 5.10), all nondimensional (k0 = k / psi_hat0)."""
        return cls(Pi0=Pi0, k=_nonneg("k0", k0) * _nonneg("psi", psi))

    def pi_at(self, t: float | np.ndarray, rho: float | np.ndarray) -> float | np.ndarray:
        return self.Pi0 * np.exp(-self.k * np.asarray(t, dtype=float)) + 0.0 * np.asarray(rho)

    def kernel_params(self) -> np.ndarray:
        return np.array([self.Pi0, self.k])

    def integral_bound(self, t_end: float) -> float:
        if self.k * t_end < 1e-12:
            return self.Pi0 * t_end
        return self.Pi0 * (-math.expm1(-self.k * t_end)) / self.k


@dataclass(frozen=True)
class VantHoff(OsmoticLaw):
    """Pi_hat0 = c_out - c_in0 / rho^2: van 't Hoff with the inside solute conserved,
    Pi = kB T (c_out - c_in0 A0 / A) (thesis eq. 5.6; docs/permeable.md 3).

    c_out, c_in0: kB T c R0^3 / kappa of the outside and initial inside concentrations (the
    osmotic pressure each would exert alone, in kappa / R0^3). c_out > 0, c_in0 >= 0."""

    c_out: float = 1.0
    c_in0: float = 1.0
    code: int = field(default=LAW_VANTHOFF, init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "c_out", _positive("c_out (outside concentration)", self.c_out))
        object.__setattr__(self, "c_in0", _nonneg("c_in0 (inside concentration)", self.c_in0))

    def pi_at(self, t: float | np.ndarray, rho: float | np.ndarray) -> float | np.ndarray:
        rho = np.asarray(rho, dtype=float)
        return self.c_out - self.c_in0 / (rho * rho) + 0.0 * np.asarray(t, dtype=float)

    def kernel_params(self) -> np.ndarray:
        return np.array([self.c_out, self.c_in0])

    def integral_bound(self, t_end: float) -> float:
        return max(self.c_out - self.c_in0, 0.0) * t_end

    def equilibrium_rho(self) -> float | None:
        return math.sqrt(self.c_in0 / self.c_out)


LAWS: dict[str, type[OsmoticLaw]] = {"exponential": ExponentialDecay, "vanthoff": VantHoff}


def law_from_dict(d: dict[str, Any]) -> OsmoticLaw:
    d = dict(d)
    kind = d.pop("kind", "exponential")
    if kind not in LAWS:
        raise ValueError(f"unknown osmosis kind {kind!r}; choose from {sorted(LAWS)}")
    return LAWS[kind](**d)


# --------------------------------------------------------------------------------------------
# SI input (docs/permeable.md section 4)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PermeableSI:
    """Dimensional input of the thesis's chapter 5, converted to the model's groups.

    kappa [J], eta_out [Pa s], R0 [m] (initial equal-area radius), temperature [K].
    psi [m^3/(N s)]: the permeability of V_n = u_n + psi (F_n - Pi) (thesis eq. 5.4; the
    thesis prints the unit also as m^3/(pN s) and m^2/(N s), both typos of m^3/(N s)).
    Osmotic pressure, one of: Pi0 [Pa]; or F_p, the thesis's nondimensional osmotic term of
    eq. (5.15) (in kappa / R0^3, i.e. Pi0 = F_p kappa / R0^3); or c_out, c_in0 [mol/m^3] for
    van 't Hoff (Pi = R_gas T c). k [1/s] is the decay rate of the exponential law, or k0
    [N s / m^4 ... i.e. 1/(s psi)] with k = k0 psi (eq. 5.10).
    """

    kappa: float = 1e-19
    eta_out: float = 1e-3
    R0: float = math.sqrt(1.0053e-9 / math.pi)
    temperature: float = 293.0
    psi: float = 5e-6
    Pi0: float | None = None
    F_p: float | None = None
    k: float | None = None
    k0: float | None = None
    c_out: float | None = None
    c_in0: float | None = None

    def __post_init__(self) -> None:
        for name in ("kappa", "eta_out", "R0", "temperature"):
            _positive(name, getattr(self, name))
        _nonneg("psi (permeability)", self.psi)
        if self.Pi0 is not None:
            _nonneg("Pi0 (initial osmotic pressure)", self.Pi0)
        if self.F_p is not None:
            _nonneg("F_p (initial osmotic pressure)", self.F_p)
        if self.Pi0 is not None and self.F_p is not None:
            raise ValueError("give Pi0 [Pa] or F_p [kappa/R0^3], not both")
        if self.k is not None:
            _nonneg("k (osmotic decay rate)", self.k)
        if self.k0 is not None:
            _nonneg("k0 (osmotic decay constant)", self.k0)
        if self.c_out is not None:
            _positive("c_out (outside concentration)", self.c_out)
        if self.c_in0 is not None:
            _nonneg("c_in0 (inside concentration)", self.c_in0)

    @property
    def tau0(self) -> float:
        """tau0 = eta_out R0^3 / kappa [s] (docs/model.md 1 and 6)."""
        return self.eta_out * self.R0**3 / self.kappa

    @property
    def pressure_unit(self) -> float:
        """kappa / R0^3 [Pa]: the unit of Pi_hat0 (docs/model.md 1)."""
        return self.kappa / self.R0**3

    @property
    def psi_hat(self) -> float:
        """psi_hat0 = eta_out psi / R0 (docs/model.md 1 and 6)."""
        return self.eta_out * self.psi / self.R0

    @property
    def Pi0_hat(self) -> float:
        """Pi0 R0^3 / kappa, from Pi0 [Pa] or F_p (already in kappa/R0^3, eq. 5.15)."""
        if self.F_p is not None:
            return float(self.F_p)
        if self.Pi0 is not None:
            return self.Pi0 / self.pressure_unit
        return 0.0

    @property
    def k_hat(self) -> float:
        """k tau0, from k [1/s] or k = k0 psi (eq. 5.10)."""
        if self.k is not None:
            return self.k * self.tau0
        if self.k0 is not None:
            return self.k0 * self.psi * self.tau0
        return 0.0

    def c_hat(self, c_mol_m3: float) -> float:
        """kB T c R0^3 / kappa for c in mol/m^3 (van 't Hoff Pi = R_gas T c)."""
        return K_BOLTZMANN * self.temperature * c_mol_m3 * N_AVOGADRO / self.pressure_unit

    def law(self) -> OsmoticLaw:
        """VantHoff if c_out is given, else ExponentialDecay(Pi0_hat, k_hat)."""
        if self.c_out is not None:
            c_in0 = self.c_out if self.c_in0 is None else self.c_in0
            return VantHoff(c_out=self.c_hat(self.c_out), c_in0=self.c_hat(c_in0))
        return ExponentialDecay(Pi0=self.Pi0_hat, k=self.k_hat)

    def seconds(self, t_hat: float | np.ndarray) -> float | np.ndarray:
        return t_hat * self.tau0

    def nondim_time(self, t_seconds: float | np.ndarray) -> float | np.ndarray:
        return t_seconds / self.tau0
