"""Flow protocols chi(t) for the applied extensional flow u = gamma_dot(t) (x, -y)
(docs/model.md sections 4 and 8; thesis sections 3.2-3.3 and chapter 4).

chi(t) is the forcing of p_2 per tau, chi = sqrt(2 pi) gamma_dot tau / (1 + lambda). Each
protocol is encoded for the numba kernels as (code, params); see modes/_kernels.py.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


def _check_finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def _check_positive(name: str, value: float) -> float:
    value = _check_finite(name, value)
    if value <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return value


# --------------------------------------------------------------------------------------------
# Protocols
# --------------------------------------------------------------------------------------------
FLOW_STEADY, FLOW_REVERSAL, FLOW_THRESHOLD, FLOW_SQUARE, FLOW_SINE, FLOW_TABLE = range(6)


@dataclass(frozen=True)
class FlowProtocol:
    chi: float = 0.0

    code: int = field(default=FLOW_STEADY, init=False, repr=False)

    def __post_init__(self) -> None:
        _check_finite("chi", self.chi)

    def chi_at(self, t: float) -> float:
        raise NotImplementedError

    def kernel_params(self, delta0: float) -> np.ndarray:
        """Float array read by the numba kernels for this protocol."""
        return np.array([self.chi, 0.0, 0.0, 0.0])

    def known_reversals(self, t_end: float) -> list[float]:
        return []


@dataclass(frozen=True)
class Steady(FlowProtocol):
    """chi(t) = chi."""

    code: int = field(default=FLOW_STEADY, init=False, repr=False)

    def chi_at(self, t: float) -> float:
        return self.chi


@dataclass(frozen=True)
class Reversal(FlowProtocol):
    """chi for t < t0, -chi from t0 on (thesis: reversal at t' = S t = 1)."""

    t0: float = 0.0
    code: int = field(default=FLOW_REVERSAL, init=False, repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if _check_finite("t0", self.t0) < 0:
            raise ValueError(f"t0 must be >= 0, got {self.t0}")

    def chi_at(self, t: float) -> float:
        return self.chi if t < self.t0 else -self.chi

    def kernel_params(self, delta0: float) -> np.ndarray:
        return np.array([self.chi, self.t0, 0.0, 0.0])

    def known_reversals(self, t_end: float) -> list[float]:
        return [self.t0] if self.t0 < t_end else []


@dataclass(frozen=True)
class ThresholdReversal(FlowProtocol):
    """chi until t_first, reversed at t_first, then reversed again each time |p_2| rises
    through the threshold C_h after having fallen below it.

    threshold: C_h as |p_2| (relative=False) or as a fraction of sqrt(Delta/3), the |p_2| that
    holds all the excess length (relative=True)."""

    threshold: float = 0.5
    relative: bool = True
    t_first: float = 0.0
    code: int = field(default=FLOW_THRESHOLD, init=False, repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if _check_finite("threshold", self.threshold) <= 0:
            raise ValueError(f"threshold must be > 0, got {self.threshold}")
        if _check_finite("t_first", self.t_first) < 0:
            raise ValueError(f"t_first must be >= 0, got {self.t_first}")

    def absolute_threshold(self, delta0: float) -> float:
        return self.threshold * math.sqrt(delta0 / 3.0) if self.relative else self.threshold

    def chi_at(self, t: float) -> float:  # the time-only part; the kernel flips the sign
        return self.chi if t < self.t_first else -self.chi

    def kernel_params(self, delta0: float) -> np.ndarray:
        return np.array([self.chi, self.t_first, self.absolute_threshold(delta0), 0.0])


@dataclass(frozen=True)
class Periodic(FlowProtocol):
    """Periodic in time: 'square' (chi for the first half period, -chi for the second) or
    'sine' (chi sin(2 pi t / period))."""

    period: float = 1.0
    waveform: str = "square"
    code: int = field(default=FLOW_SQUARE, init=False, repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_positive("period", self.period)
        if self.waveform not in ("square", "sine"):
            raise ValueError(f"waveform must be 'square' or 'sine', got {self.waveform!r}")
        object.__setattr__(self, "code", FLOW_SQUARE if self.waveform == "square" else FLOW_SINE)

    def chi_at(self, t: float) -> float:
        if self.waveform == "sine":
            return self.chi * math.sin(2 * math.pi * t / self.period)
        return self.chi if (t / self.period) % 1.0 < 0.5 else -self.chi

    def kernel_params(self, delta0: float) -> np.ndarray:
        return np.array([self.chi, self.period, 0.0, 0.0])

    def known_reversals(self, t_end: float) -> list[float]:
        if self.waveform != "square":
            return []
        n = int(math.floor(2 * t_end / self.period + 1e-12))
        return [k * self.period / 2 for k in range(1, n + 1) if k * self.period / 2 < t_end]


@dataclass(frozen=True)
class Custom(FlowProtocol):
    """Any callable chi(t) (nondimensional time in, chi out). The solver tabulates it at every
    stage time of the run. Not serializable to TOML/JSON (its repr is stored)."""

    func: Callable[[float], float] | None = None
    code: int = field(default=FLOW_TABLE, init=False, repr=False)

    def __post_init__(self) -> None:
        if not callable(self.func):
            raise ValueError("Custom flow needs a callable func(t) -> chi")

    def chi_at(self, t: float) -> float:
        return float(self.func(t))  # type: ignore[misc]


FLOWS: dict[str, type[FlowProtocol]] = {
    "steady": Steady,
    "reversal": Reversal,
    "threshold": ThresholdReversal,
    "periodic": Periodic,
}
