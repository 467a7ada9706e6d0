"""The |p_2|-threshold decision for the numba kernels: the twin of the pure-Python reference
modes.flows.ThresholdRule.update (rules and their meaning: modes/flows.py, RULES; docs/studies.md
section 5). Encoded in the flow parameter array fp of modes/_kernels.py as fp[3] = rule code
(0 rearm, 1 rising, 2 level) and fp[4] = dwell; the state is st[1] (armed) and the time of the
last reversal (the kernel keeps it in the last used slot of its reversal-time array)."""

from __future__ import annotations

from numba import njit

REARM, RISING, LEVEL = 0, 1, 2


@njit(cache=True)
def decide(rule, C, dwell, armed, t_last, t, a, a_prev):
    """Returns (reverse, armed after the step). a, a_prev: |p_2| at the end and the start of the
    step; t: the time the reversal would have (the end of the step or the located crossing)."""
    if rule == LEVEL:
        rev = a >= C
    elif armed == 0.0:
        if rule == REARM:
            return False, 1.0 if a < C else 0.0
        return False, 1.0 if a < a_prev else 0.0
    else:
        rev = a >= C and (rule == REARM or a > a_prev)
    if rev and t - t_last >= dwell:
        return True, 0.0
    return False, armed
