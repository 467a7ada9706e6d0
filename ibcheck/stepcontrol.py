"""Step-size control of ibcheck's adaptive runs from the schemes' embedded error estimate
(docs/ibcheck.md 3d).

The controller is the PI controller of Hairer & Wanner (1996, IV.2, eq. 2.43c) and Gustafsson
(1991), in the form of diffrax's `PIDController` (Soderlind 2002): with r_n = err_n / tol the
scaled local error estimate of step n (err: the scheme's `last_error`, max over the nodes of
the difference to its embedded first-order solution, in R0) and k the power of dt it scales
with (`SchemeInfo.error_order`: the embedded solution's order + 1 = 2 for midpoint, ros2 and
trap),

    accept step n if r_n <= 1, and propose  h_{n+1} = h_n * clip(safety * r_n^(-(i + p)/k)
                                                              * r_{n-1}^(p/k), f_min, f_max),
    reject it if r_n > 1, and retry with     h = h_n * max(f_min, safety * r_n^(-1/k)),

after a rejection the next accepted step does not grow (Hairer & Wanner II.4: f_max = 1 right
after a rejection). p = 0 is the I controller; the defaults p = 0.4, i = 0.3 are one of the
PI choices diffrax lists for mildly stiff problems whose estimate does not vary smoothly
(an IB run's estimate jumps at every flow reversal, where the springs' tension turns within a
few explicit steps).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["CONTROLLER_OPTIONS", "PIController"]


@dataclass(frozen=True)
class PIController:
    """The PI step-size controller (module docstring). error_order: k; safety; pcoeff,
    icoeff: p, i; factor_min, factor_max: the bounds of h_new / h."""

    error_order: float = 2.0
    safety: float = 0.9
    pcoeff: float = 0.4
    icoeff: float = 0.3
    factor_min: float = 0.2
    factor_max: float = 5.0

    def __post_init__(self) -> None:
        for name in ("error_order", "safety", "factor_max"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"controller option {name} must be finite and > 0, got {v!r}")
        if not 0 < self.safety <= 1:
            raise ValueError(f"controller option safety must be in (0, 1], got {self.safety}")
        if not 0 < self.factor_min < 1 < self.factor_max:
            raise ValueError(
                "controller options need 0 < factor_min < 1 < factor_max, got "
                f"factor_min = {self.factor_min!r}, factor_max = {self.factor_max!r}"
            )
        for name in ("pcoeff", "icoeff"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"controller option {name} must be finite and >= 0, got {v!r}")
        if self.pcoeff + self.icoeff <= 0:
            raise ValueError("controller options need pcoeff + icoeff > 0")

    def state(self) -> ControllerState:
        return ControllerState()

    def on_accept(self, st: ControllerState, h: float, r: float) -> float:
        """The next step after accepting a step h with scaled error r (updates st)."""
        k = self.error_order
        r = max(float(r), 1e-10) if math.isfinite(r) else 1.0
        fac = self.safety * r ** (-(self.icoeff + self.pcoeff) / k) * st.r_prev ** (self.pcoeff / k)
        fac = min(max(fac, self.factor_min), self.factor_max)
        if st.rejected:
            fac = min(fac, 1.0)
        st.r_prev = r
        st.rejected = False
        return h * fac

    def on_reject(self, st: ControllerState, h: float, r: float) -> float:
        """The retry after rejecting a step h with scaled error r > 1 (updates st)."""
        fac = self.safety * r ** (-1.0 / self.error_order) if math.isfinite(r) else 0.0
        st.rejected = True
        return h * max(self.factor_min, min(fac, 1.0))


@dataclass
class ControllerState:
    """The controller's memory: the previous accepted step's scaled error and whether the last
    attempt was rejected (kept in checkpoints)."""

    r_prev: float = 1.0
    rejected: bool = False

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ControllerState:
        return cls(float(d["r_prev"]), bool(d["rejected"]))


#: the keys IBSettings.controller_options accepts (PIController's fields but error_order,
#: which the scheme declares)
CONTROLLER_OPTIONS = ("safety", "pcoeff", "icoeff", "factor_min", "factor_max")
