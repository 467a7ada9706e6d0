"""The |p_2|-threshold rules (modes.flows.RULES): the pure-Python reference ThresholdRule, its
numba twin modes._threshold.decide, the kernel and the scipy event path must take the same
decisions. Expected reversals on hand-built traces are worked out by hand from the rule's
definition (modes/flows.py) in the comments; nothing is computed by the package first."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import modes
from modes import _threshold
from modes.flows import RULE_CODES, RuleState, ThresholdRule
from modes.geometry import excess_length

C = 0.5
DT = 0.1  # trace sample spacing (time of sample k is k * DT)
# trace A: real p_2 (as in a mirror-symmetric run), |p_2| = p_2
TRACE_A = [0.9, 0.8, 0.6, 0.4, 0.45, 0.55, 0.7, 0.6, 0.65, 0.7, 0.3, 0.6]
# trace B: a 45-degree-like state: |p_2| = 0.7 > C throughout while Re p_2 swings
RE_B = [0.69, 0.6, 0.4, 0.2, 0.45, 0.55, 0.3, -0.3, -0.52, -0.4]
TRACE_B = [complex(r, math.sqrt(0.49 - r * r)) for r in RE_B]

CASES = [
    # rearm: arms at k = 3 (0.4 < C), reverses at k = 5 (0.55 >= C), arms at 10, reverses at 11
    ("rearm", TRACE_A, 0.0, [5, 11]),
    # rising: arms at 1 (0.8 < 0.9), k = 2 is >= C but falling, k = 5 rises to 0.55 -> reverse;
    # 6 rises (no arm), 7 falls (arm), 8 rises above C -> reverse; 9 rises, 10 falls, 11 -> reverse
    ("rising", TRACE_A, 0.0, [5, 8, 11]),
    # re on a real trace is rearm
    ("re", TRACE_A, 0.0, [5, 11]),
    # dwell 0.55: k = 5 (t = 0.5) is too early, the armed rule reverses at k = 6 (0.7 >= C);
    # k = 11 (t = 1.1, 0.5 after the last) is again too early, and the trace ends
    ("rearm", TRACE_A, 0.55, [6]),
    # dwell 0.35: both reversals of the plain rearm rule are late enough
    ("rearm", TRACE_A, 0.35, [5, 11]),
    # trace B: |p_2| never falls below C, so rearm never arms again: no reversal (the lock)
    ("rearm", TRACE_B, 0.0, []),
    # re on |Re p_2|: arms at 2 (0.4), reverses at 5 (0.55), arms at 6 (0.3), reverses at 8
    ("re", TRACE_B, 0.0, [5, 8]),
]


def _reference(rule: str, trace: list, dwell: float) -> list[int]:
    r = ThresholdRule(rule, C, dwell)
    state = r.start(0.0)
    out = []
    for k in range(1, len(trace)):
        rev, state = r.update(state, k * DT, trace[k], trace[k - 1])
        if rev:
            out.append(k)
    return out


def _twin(rule: str, trace: list, dwell: float) -> list[int]:
    """The kernel's threshold block, step by step, with the numba twin."""
    code = RULE_CODES[rule]
    armed, t_last, out = 0.0, 0.0, []
    for k in range(1, len(trace)):
        p, q = complex(trace[k]), complex(trace[k - 1])
        x = _threshold.amplitude(code, p.real, p.imag)
        xp = _threshold.amplitude(code, q.real, q.imag)
        rev, armed = _threshold.decide(code, C, dwell, armed, t_last, k * DT, x, xp)
        if rev:
            out.append(k)
            t_last = k * DT
    return out


@pytest.mark.parametrize("rule,trace,dwell,expected", CASES)
def test_rules_on_hand_built_traces(rule, trace, dwell, expected) -> None:  # noqa: ANN001
    assert _reference(rule, trace, dwell) == expected
    assert _twin(rule, trace, dwell) == expected


def test_rule_state_after_reversal() -> None:
    r = ThresholdRule("rising", C)
    rev, s = r.update(RuleState(armed=True, t_last=0.0), 1.0, 0.6, 0.55)
    assert rev and s == RuleState(armed=False, t_last=1.0)
    rev, s = r.update(s, 1.1, 0.7, 0.6)  # still rising: not armed, no reversal
    assert not rev and not s.armed


def _noisy_scene(rule: str, p2_imag: bool = False) -> modes.Scene:
    """A small stochastic scene that reverses often (no in-step splitting with noise, so the
    kernel's decisions use exactly the saved states)."""
    flow = modes.ThresholdReversal(chi=10.0, threshold=0.6, t_first=0.0, rule=rule)
    return modes.Scene(
        params=modes.ModelParams(theta=1e-5),
        shape=modes.ExcessInP2(delta=0.06, seed_amplitude=1e-3),
        flow=flow,
        M=8,
        t_end=0.08,
        noise=True,
    )


@pytest.mark.parametrize("rule", ["rearm", "rising", "re"])
def test_kernel_agrees_with_reference_replay(rule: str) -> None:
    """Replay the reference rule on the saved p_2 of a stochastic kernel run (save_every = 1):
    it reverses at exactly the steps where the kernel did."""
    r = modes.simulate(_noisy_scene(rule), "heun", 2e-5, save_every=1, seed=4, progress=False)
    assert r.success
    ref = modes.ThresholdReversal(chi=10.0, threshold=0.6, rule=rule).reference_rule(
        float(r.info["delta0"])
    )
    p2 = r.p[:, 0]
    state = ref.start(0.0)
    predicted = [0.0]
    for k in range(1, r.t.size):
        rev, state = ref.update(state, r.t[k], p2[k], p2[k - 1])
        if rev:
            predicted.append(r.t[k])
    assert len(predicted) >= 4
    assert np.array_equal(np.array(predicted), r.reversal_times)


@pytest.mark.parametrize("rule", ["rearm", "rising", "re"])
def test_scipy_events_agree_with_kernel(rule: str) -> None:
    """Deterministic: radau with terminal events and rk4 with the in-step crossing find the same
    reversal times. Tolerance 1e-7 tau: rk4's error at dt = 2e-6 plus the linear interpolation of
    |p_2| within a step (O(dt^2 |p''|) ~ 1e-9 here); observed ~1e-9."""
    flow = modes.ThresholdReversal(chi=10.0, threshold=0.6, t_first=0.0, rule=rule)
    sc = modes.Scene(shape=modes.ExcessInP2(delta=0.06, seed_amplitude=1e-3), flow=flow, M=8,
                     t_end=0.1)  # fmt: skip
    a = modes.simulate(sc, "rk4", 2e-6, save_every=50, progress=False)
    b = modes.simulate(sc, "radau", 1e-3, rtol=1e-10, atol=1e-12)
    assert a.success and b.status == 0
    assert len(a.reversal_times) == len(b.reversal_times) >= 4
    assert np.max(np.abs(a.reversal_times - b.reversal_times)) < 1e-7


def _state45(delta: float = 0.06, M: int = 10) -> modes.FromArray:
    """p_2 holds almost all the excess length with its long axis at 45 deg (Im p_2 >> Re p_2)."""
    top = math.sqrt(delta / 3)
    p = np.zeros(M - 1, complex)
    p[0] = complex(0.05 * top, 0.99 * top)
    p[2] = 1e-3
    p *= math.sqrt(delta / excess_length(p))
    return modes.FromArray(values=tuple(p))


@pytest.mark.parametrize("rule", ["rearm", "re"])
def test_the_45_degree_state(rule: str) -> None:
    """Theory (docs/studies.md 5): in the 45-degree state |p_2| ~ sqrt(Delta/3) > C whatever the
    orientation (rotating p_2 does not change |p_2|), so "rearm" never re-arms: one reversal
    (t_first), then the steady flow aligns the vesicle (|Re p_2| -> |p_2|). "re" watches
    |Re p_2|, which the flow drives through C in both directions: it keeps reversing and holds
    |Re p_2| <= C, i.e. the angle within 45 +- asin(C/|p_2|)/2 deg."""
    M = 10
    flow = modes.ThresholdReversal(chi=10.0, threshold=0.5, t_first=0.0, rule=rule)
    sc = modes.Scene(shape=_state45(M=M), flow=flow, M=M, t_end=0.4)
    r = modes.simulate(sc, "rk2", 2e-6, save_every=100, progress=False)
    assert r.success
    top = math.sqrt(0.06 / 3)
    late = r.t > 0.2
    re = np.abs(r.p[late, 0].real)
    ang = np.degrees(0.5 * np.angle(r.p[late, 0]))
    if rule == "rearm":
        assert list(r.reversal_times) == [0.0]
        assert re.min() > 0.99 * top  # aligned with the (reversed, steady) flow
    else:
        assert r.reversal_times[-1] > 0.38 and len(r.reversal_times) > 10
        assert re.max() <= 0.5 * top * 1.01
        half = math.degrees(math.asin(0.5)) / 2 * 1.05
        assert np.all(np.abs(np.abs(ang) - 45.0) <= half)


def test_rising_keeps_reversing_in_the_45_degree_state() -> None:
    """ "rising" in the 45-degree state: |p_2| stays above C, and the small rises and falls of
    |p_2| (exchange with the other modes) re-arm it: it keeps reversing to the end."""
    M = 10
    flow = modes.ThresholdReversal(chi=10.0, threshold=0.5, t_first=0.0, rule="rising")
    sc = modes.Scene(shape=_state45(M=M), flow=flow, M=M, t_end=0.2)
    r = modes.simulate(sc, "rk2", 2e-6, save_every=100, progress=False)
    assert r.success and r.reversal_times[-1] > 0.19


# ---------------------------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kw,word",
    [
        ({"rule": "bogus"}, "rule must be one of rearm, rising, re"),
        ({"unit": "furlong"}, "unit must be one of"),
        ({"dwell": -1.0}, "dwell must be >= 0"),
        ({"threshold": 1.5}, "admissible range (0, 1]"),
        ({"threshold": 0.0}, "threshold must be > 0"),
    ],
)
def test_bad_threshold_input(kw: dict, word: str) -> None:
    with pytest.raises(ValueError, match=word.replace("(", r"\(").replace(")", r"\)")):
        modes.ThresholdReversal(chi=1.0, **kw)


def test_threshold_out_of_reach_names_the_range() -> None:
    f = modes.ThresholdReversal(chi=1.0, threshold=200.0, unit="ch-milli")
    with pytest.raises(ValueError, match=r"admissible threshold range \(0, 141\.42"):
        f.absolute_threshold(0.06)  # sqrt(0.06 / 3) = 0.1414 = 1e-3 * 141.42
    assert f.absolute_threshold(1.425) == pytest.approx(0.2)
    with pytest.raises(ValueError, match="dwell"):
        ThresholdRule("rearm", 0.1, -0.5)


@pytest.mark.parametrize(
    "args,word",
    [
        (["--rule", "bogus"], "rule must be one of"),
        (["--ch-unit", "zz"], "unit must be one of"),
        (["--dwell", "-1"], "dwell must be >= 0"),
        (["--ch-unit", "ch-milli", "--threshold", "500"], "admissible threshold range"),
    ],
)
def test_cli_bad_threshold_input(args: list[str], word: str) -> None:
    cmd = [sys.executable, "-m", "modes.cli", "run", "--flow", "threshold", "--chi", "10",
           "--t-end", "1e-4", "--delta", "0.06", "--no-noise", *args]  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 2
    err = p.stderr.strip().splitlines()
    assert len(err) == 1 and word in err[0] and "Traceback" not in p.stderr


@pytest.mark.parametrize("rule", ["re", "rising"])
def test_permeable_scene_applies_the_rule(rule: str) -> None:
    """Permeable scenes run on the same kernel (issue 12), threshold blocks included: at a
    vanishing permeability (psi = 1e-12) every rule reverses at the impermeable run's times
    (within one step; the permeable branch differs from the impermeable one by round-off)."""
    flow = modes.ThresholdReversal(chi=10.0, threshold=0.6, rule=rule)
    base = modes.Scene(shape=modes.ExcessInP2(delta=0.06, seed_amplitude=1e-3), flow=flow, M=8,
                       t_end=0.3)  # fmt: skip
    imp = modes.simulate(base, "rk2", 1e-4)
    per = modes.simulate(base.replace(params=modes.ModelParams(psi=1e-12)), "rk2", 1e-4,
                         drift_tol=None)  # fmt: skip
    assert len(imp.reversal_times) >= 3
    assert len(per.reversal_times) == len(imp.reversal_times)
    assert np.max(np.abs(np.asarray(per.reversal_times) - imp.reversal_times)) <= 1e-4


def test_run_summary_names_the_rule_and_unit(tmp_path) -> None:  # noqa: ANN001
    """`modes run` with a threshold flow writes its reading into summary.json (issue 13)."""
    import json

    from modes import cli

    out = tmp_path / "run"
    argv = ["run", "--flow", "threshold", "--chi", "50", "--t-end", "0.002", "--M", "16",
            "--no-noise", "--rule", "rearm", "--ch-unit", "p2", "--threshold", "0.05",
            "--out", str(out)]  # fmt: skip
    assert cli.main(argv) in (0, 1)
    s = json.loads((out / "summary.json").read_text())
    assert s["threshold_rule"] == "rearm" and s["threshold_unit"] == "p2"
