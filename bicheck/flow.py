"""The flow protocol of a bicheck run (docs/bicheck.md 5): chi(t) of the scene's
modes.flows protocol, its known discontinuities, and the threshold reversals of a
ThresholdReversal decided by the protocol's own modes.flows.ThresholdRule on the measured p_2
-- the rule object that modes' kernel (its numba twin) and ibcheck's `_Flow` apply.

A thin equivalent of ibcheck.solve._Flow (not an import of it: that would load the IB's
kernels, and moving it into modes would touch both packages): the same rule, the same state
(armed, time of the last reversal), the same decision per step; in addition the crossing of
the threshold is located inside the step by linear interpolation of the rule's amplitude, as
modes' kernel does (modes/_kernels.py), and the solver redoes the step in two parts.
"""

from __future__ import annotations

import math
from typing import Any

from modes import geometry as mgeo
from modes.flows import Periodic, Reversal, ThresholdReversal
from modes.scene import Scene

SQRT2PI = math.sqrt(2.0 * math.pi)


class FlowState:
    """chi(t), the applied strain rate gdot(t) and the threshold rule of one run."""

    def __init__(self, scene: Scene, delta0: float) -> None:
        self.flow = scene.flow
        self.lam = scene.params.lam
        thr = isinstance(self.flow, ThresholdReversal)
        self.rule = self.flow.reference_rule(delta0) if thr else None
        self.state = self.rule.start(self.flow.t_first) if thr else None
        self.flip = 1.0
        self.p2_prev: complex | None = None

    # ---- the flow -------------------------------------------------------------------------
    def chi(self, t: float) -> float:
        """chi at t (the value from t on: a reversal at t0 gives -chi at t0)."""
        return self.flip * float(self.flow.chi_at(t))

    def chi_step(self, t0: float, t1: float) -> float:
        """The chi a step (t0, t1] feels: its left limit at t1 (steps end on every known
        discontinuity, so a piecewise-constant protocol is constant on each step)."""
        return self.chi(t1 - 1e-9 * (t1 - t0))

    def gdot(self, chi: float) -> float:
        """Strain rate of u = gdot (x, -y): gdot tau = (1 + lam) chi / sqrt(2 pi)
        (docs/model.md 4)."""
        return (1.0 + self.lam) * chi / SQRT2PI

    def breaks(self, t_end: float) -> list[float]:
        """Known discontinuities of chi in (0, t_end): every step ends on them and the scheme
        restarts after them (docs/bicheck.md 5)."""
        f = self.flow
        if isinstance(f, Reversal | Periodic):
            out = list(f.known_reversals(t_end))
        elif isinstance(f, ThresholdReversal):
            out = [f.t_first]
        else:
            out = []
        return sorted(t for t in out if 0.0 < t < t_end)

    # ---- the threshold rule ----------------------------------------------------------------
    @property
    def active(self) -> bool:
        return self.rule is not None

    def p2(self, x: Any, y: Any) -> complex:
        return complex(mgeo.modes_from_curve(x, y, 3)[0][0])

    def crossing(self, t0: float, t1: float, p2_old: complex, p2_new: complex) -> float | None:
        """The fraction theta in (0, 1) of the step at which the rule's amplitude rises through
        its threshold (linear interpolation, as modes' kernel), or None."""
        if self.rule is None or t1 < self.flow.t_first:
            return None
        C = self.rule.threshold
        a0, a1 = self.rule.amplitude(p2_old), self.rule.amplitude(p2_new)
        if a1 > a0 and a0 < C <= a1:
            th = (C - a0) / (a1 - a0)
            if 1e-12 < th < 1.0 - 1e-12:
                return th
        return None

    def decide(self, t: float, p2_new: complex, p2_old: complex) -> bool:
        """One decision of the rule (modes.flows.ThresholdRule.update) at time t (the end of
        the step or the located crossing); flips the flow and returns True on a reversal."""
        if self.rule is None or t < self.flow.t_first:
            return False
        reverse, self.state = self.rule.update(self.state, t, p2_new, p2_old)
        if reverse:
            self.flip = -self.flip
        return bool(reverse)

    # ---- checkpoints ----------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        st = self.state
        return {
            "flip": self.flip,
            "armed": bool(st.armed) if st is not None else False,
            "t_last": float(st.t_last) if st is not None else None,
        }

    def set_state(self, d: dict[str, Any]) -> None:
        self.flip = float(d["flip"])
        if self.state is not None:
            self.state = type(self.state)(armed=bool(d["armed"]), t_last=float(d["t_last"]))
