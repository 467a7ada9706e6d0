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
# The |p_2|-threshold rule (thesis section 3.3 and chapter 4; docs/studies.md "threshold rule")
# --------------------------------------------------------------------------------------------
# Three readings of "when |p_2| is greater than some constant C_h, the direction of the flow is
# reversed" / "reverse the direction of the flow as |p_2| reaches the threshold C_h". Each is
# evaluated once per time step on the measured amplitude x before and after the step
# (x_prev, x):
#   "rearm"  (a) x = |p_2|: reverse when armed and x >= C; armed again only once x < C.
#   "rising" (b) x = |p_2|: reverse when armed, x >= C and x rose in the step (x > x_prev);
#                armed again once x has fallen in a step (x < x_prev): at most once per rise.
#   "re"     (c) x = |Re p_2|, the deformation along the flow's axes (the only part of p_2 the
#                flow forces, docs/model.md 4; equal to |p_2| in the thesis's mirror-symmetric
#                deterministic runs, where Im p_2 = 0): as "rearm", on x.
# `dwell` (>= 0, model time tau) is a refractory time for all three: no reversal within dwell
# of the previous one. A step that arms the rule does not reverse. (The literal "reverse
# whenever |p_2| > C_h" is not offered: |p_2| is above every C_h right after the first
# reversal, so it would undo that reversal at the next step.)
RULES: tuple[str, ...] = ("rearm", "rising", "re")
RULE_CODES: dict[str, int] = {name: k for k, name in enumerate(RULES)}


@dataclass(frozen=True)
class RuleState:
    """State of the threshold rule: armed, and the time of the last reversal."""

    armed: bool = False
    t_last: float = -math.inf


@dataclass(frozen=True)
class ThresholdRule:
    """Pure-Python reference of the threshold decision (the numba kernel's twin is
    modes._threshold.decide; tests/test_threshold_rule.py checks that they agree).

    Use: ``state = rule.start(t_first)`` at the first (timed) reversal, then after every step
    ``reverse, state = rule.update(state, t, p2, p2_prev)`` with the complex p_2 (docs/model.md
    2 normalization; Re p_2 > 0: long axis along the flow's stretching axis x) at the end and at
    the start of the step, and t the time the reversal would have (the end of the step, or a
    located crossing); flip the flow's sign when ``reverse`` is True."""

    rule: str = "rearm"
    threshold: float = 0.1  # C, on the rule's amplitude (|p_2|, or |Re p_2| for "re")
    dwell: float = 0.0

    def __post_init__(self) -> None:
        check_rule(self.rule)
        _check_positive("threshold", self.threshold)
        check_dwell(self.dwell)

    def start(self, t_first: float) -> RuleState:
        """State right after the first (timed) reversal at t_first: not armed."""
        return RuleState(armed=False, t_last=float(t_first))

    def amplitude(self, p2: complex) -> float:
        """The amplitude the rule compares with C: |Re p_2| for "re", |p_2| otherwise."""
        return abs(complex(p2).real) if self.rule == "re" else abs(complex(p2))

    def update(
        self, state: RuleState, t: float, p2: complex, p2_prev: complex
    ) -> tuple[bool, RuleState]:
        C = self.threshold
        x, x_prev = self.amplitude(p2), self.amplitude(p2_prev)
        if not state.armed:
            arm = x < x_prev if self.rule == "rising" else x < C
            return False, RuleState(armed=bool(arm), t_last=state.t_last)
        if x >= C and (self.rule != "rising" or x > x_prev) and t - state.t_last >= self.dwell:
            return True, RuleState(armed=False, t_last=float(t))
        return False, state


def check_rule(rule: str) -> str:
    if rule not in RULE_CODES:
        raise ValueError(f"rule must be one of {', '.join(RULES)}; got {rule!r}")
    return rule


def check_dwell(dwell: float) -> float:
    d = _check_finite("dwell", dwell)
    if d < 0:
        raise ValueError(f"dwell must be >= 0 (model time tau, admissible [0, inf)), got {dwell!r}")
    return d


# Units of the threshold value. Each maps the given value c to the |p_2| threshold, given the
# run's excess length Delta (docs/model.md 2: Delta = sum (m^2 - 1)|p_m|^2, so |p_2| <=
# sqrt(Delta/3), the value at which p_2 holds all of it). "thesis" units read the thesis's
# C_h = 20..200 (its unit is never stated; docs/studies.md section 5 tests each against its
# chapter-4 table). The thesis's printed eq. (3.15), Delta = (1/4pi) sum_{m!=0} (m^2-1)|p_m|^2,
# holds for its stated Delta values only with p_m^thesis = sqrt(2 pi) p_m (docs/model.md 10):
# the "-2pi" units read C_h in that normalization.
_SQ2PI = math.sqrt(2.0 * math.pi)


@dataclass(frozen=True)
class ThresholdUnit:
    name: str
    label: str
    to_p2: Callable[[float, float], float]  # (value, Delta) -> |p_2|


def _unit(name: str, label: str, f: Callable[[float, float], float]) -> ThresholdUnit:
    return ThresholdUnit(name, label, f)


THRESHOLD_UNITS: dict[str, ThresholdUnit] = {
    u.name: u
    for u in (
        _unit("p2", "|p_2| = c", lambda c, d: c),
        _unit("fraction", "|p_2| = c sqrt(Delta/3)", lambda c, d: c * math.sqrt(d / 3)),
        _unit("ch-fraction", "(i) |p_2| = 0.9 (C_h/200) sqrt(Delta/3)",
              lambda c, d: 0.9 * c / 200 * math.sqrt(d / 3)),
        _unit("ch-milli", "(ii) |p_2| = 1e-3 C_h", lambda c, d: 1e-3 * c),
        _unit("ch-milli-2pi", "(ii') sqrt(2 pi)|p_2| = 1e-3 C_h", lambda c, d: 1e-3 * c / _SQ2PI),
        _unit("ch-sq", "(iii) |p_2|^2 = 1e-4 C_h", lambda c, d: math.sqrt(1e-4 * c)),
        _unit("ch-sq-2pi", "(iii') 2 pi |p_2|^2 = 1e-3 C_h",
              lambda c, d: math.sqrt(1e-3 * c) / _SQ2PI),
        _unit("ch-share", "(iii'') 3|p_2|^2/Delta = 1e-3 C_h",
              lambda c, d: math.sqrt(1e-3 * c * d / 3)),
        _unit("ch-share-200", "(iii''') 3|p_2|^2/Delta = 0.9 C_h/200",
              lambda c, d: math.sqrt(0.9 * c / 200 * d / 3)),
    )
}  # fmt: skip


def check_unit(unit: str) -> str:
    if unit not in THRESHOLD_UNITS:
        raise ValueError(f"unit must be one of {', '.join(THRESHOLD_UNITS)}; got {unit!r}")
    return unit


def max_threshold(unit: str, delta0: float) -> float:
    """The largest admissible value in `unit`: the one that maps to |p_2| = sqrt(Delta/3) (every
    unit is increasing in c; found by bisection)."""
    f = THRESHOLD_UNITS[check_unit(unit)].to_p2
    top = math.sqrt(delta0 / 3.0)
    lo, hi = 0.0, 1.0
    while f(hi, delta0) < top:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid, delta0) < top else (lo, mid)
    return hi


def threshold_p2(value: float, unit: str, delta0: float) -> float:
    """|p_2| threshold of `value` in `unit` for a run with excess length delta0; ValueError
    naming the admissible range (0, max] if it is <= 0 or can never be reached."""
    u = THRESHOLD_UNITS[check_unit(unit)]
    a = u.to_p2(float(value), float(delta0))
    top = math.sqrt(delta0 / 3.0)
    if not value > 0 or a > top * (1 + 1e-12):
        raise ValueError(
            f"threshold = {value!r} in unit {unit!r} ({u.label}) maps to |p_2| = {a:.4g}, but "
            f"|p_2| <= sqrt(Delta/3) = {top:.4g} at Delta = {delta0:.4g}: admissible threshold "
            f"range (0, {max_threshold(unit, delta0):.6g}]"
        )
    return a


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
    """chi until t_first, reversed at t_first, then reversed by the threshold `rule` (see RULES
    above: "re", the default, the only reading that keeps the thesis's 45-degree final state
    with the flow still reversing (docs/studies.md 5); "rearm", the rule used before; "rising";
    `dwell` >= 0 a refractory time in tau).

    threshold: the value C_h in `unit` (THRESHOLD_UNITS: "fraction", a fraction of
    sqrt(Delta/3), the |p_2| that holds all the excess length; "p2", |p_2| itself; the "ch-*"
    readings of the thesis's C_h). `relative=False` is the old spelling of unit="p2". The value
    must map into (0, sqrt(Delta/3)] (checked by absolute_threshold at the start of a run)."""

    threshold: float = 0.5
    relative: bool = True
    t_first: float = 0.0
    rule: str = "re"
    unit: str = "fraction"
    dwell: float = 0.0
    code: int = field(default=FLOW_THRESHOLD, init=False, repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not _check_finite("threshold", self.threshold) > 0:
            raise ValueError(f"threshold must be > 0, got {self.threshold}")
        if _check_finite("t_first", self.t_first) < 0:
            raise ValueError(f"t_first must be >= 0, got {self.t_first}")
        check_rule(self.rule)
        check_unit(self.unit)
        check_dwell(self.dwell)
        if not self.relative and self.unit == "fraction":
            object.__setattr__(self, "unit", "p2")
        object.__setattr__(self, "relative", self.unit == "fraction")
        if self.unit == "fraction" and self.threshold > 1.0:
            raise ValueError(
                f"threshold = {self.threshold} as a fraction of sqrt(Delta/3) can never be "
                "reached: admissible range (0, 1]"
            )

    def absolute_threshold(self, delta0: float) -> float:
        """The |p_2| threshold for a run with excess length delta0 (ValueError if it is out of
        reach)."""
        return threshold_p2(self.threshold, self.unit, delta0)

    def reference_rule(self, delta0: float) -> ThresholdRule:
        """The pure-Python rule (ThresholdRule) this flow applies after t_first."""
        return ThresholdRule(self.rule, self.absolute_threshold(delta0), self.dwell)

    def chi_at(self, t: float) -> float:  # the time-only part; the kernel flips the sign
        return self.chi if t < self.t_first else -self.chi

    def kernel_params(self, delta0: float) -> np.ndarray:
        """[chi, t_first, |p_2| threshold, rule code (RULE_CODES), dwell]."""
        return np.array([self.chi, self.t_first, self.absolute_threshold(delta0),
                         float(RULE_CODES[self.rule]), self.dwell])  # fmt: skip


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
