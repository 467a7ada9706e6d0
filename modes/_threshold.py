"""The threshold decision for the numba kernels: the twin of the pure-Python reference
modes.flows.ThresholdRule.update (rules and their meaning: modes/flows.py, RULES; docs/studies.md
section 5). Encoded in the flow parameter array fp of modes/_kernels.py as fp[3] = rule code
(0 rearm, 1 rising, 2 re) and fp[4] = dwell; the state is st[1] (armed) and the time of the
last reversal (the kernel keeps it in the last used slot of its reversal-time array).

numba's on-disk cache of modes._kernels.integrate_chunk is keyed on _kernels.py, not on this
file: after editing this file, touch modes/_kernels.py (or clear its __pycache__) so that the
kernel is recompiled with the new decision."""

from __future__ import annotations

import math

from numba import njit

REARM, RISING, RE = 0, 1, 2


@njit(cache=True)
def amplitude(rule, pr, pi):
    """The amplitude the rule compares with C: |Re p_2| for "re", |p_2| otherwise."""
    if rule == RE:
        return abs(pr)
    return math.sqrt(pr * pr + pi * pi)


@njit(cache=True)
def decide(rule, C, dwell, armed, t_last, t, x, x_prev):
    """Returns (reverse, armed after the step). x, x_prev: the rule's amplitude at the end and
    the start of the step; t: the time the reversal would have (the end of the step or the
    located crossing)."""
    if armed == 0.0:
        if rule == RISING:
            return False, 1.0 if x < x_prev else 0.0
        return False, 1.0 if x < C else 0.0
    if x >= C and (rule != RISING or x > x_prev) and t - t_last >= dwell:
        return True, 0.0
    return False, armed
