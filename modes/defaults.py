"""The steps and options a run of `modes.simulate` takes when they are not given: the predicted
stability limit of an explicit scheme and the default step (docs/model.md 7, docs/numerics.md
5), whether the run projects onto the length constraint and whether it adds the Fixman drift
(docs/stochastic.md 1 and 7)."""

from __future__ import annotations

import math

import numpy as np

from modes import _kernels as K
from modes.integrators import get_scheme
from modes.model import Coefficients, rates, steady_tension
from modes.scene import Scene


def max_rate(scene: Scene, sigma: float) -> float:
    """Largest linear rate A_m sigma + Gamma_m over m = 2..M (docs/model.md 7)."""
    return float(np.max(rates(scene.M, scene.params.lam, sigma)))


def stable_dt(scene: Scene, method: str, sigma: float) -> float:
    """Predicted stability limit of an explicit scheme on the linear part at tension sigma:
    dt < stability / max rate (docs/model.md 7). inf for schemes without a limit."""
    s = get_scheme(method)
    if s.stability is None:
        return math.inf
    return s.stability / max(max_rate(scene, sigma), 1e-300)


def suggest_dt(scene: Scene, method: str) -> float:
    """A default step: half the predicted explicit limit at the largest tension the scene is
    expected to reach (the initial one, or the steady tension |chi| sets on the initial |p_2|).

    Exponential schemes (etd2, expou) are stable for any step but accurate only while the step
    resolves the fastest rate that the tension feeds back on: they integrate the linear part
    exactly with the tension frozen over the step, and the error of that freezing in mode m
    grows with (A_m sigma + Gamma_m) dt. Their default is the accuracy criterion
    dt * max_m |A_m sigma_hi + Gamma_m| = 1 (docs/numerics.md), the same rate bound as the
    explicit schemes' stability. Measured on ExcessInP2(0.0587, seed_amplitude=0.06), steady
    chi = 5, M = 32, t_end = 2: etd2 drifts by 43 % at the former default dt = 1e-3, by 0.11 %
    at this one (3.7e-5; tests/test_drift.py::test_default_etd2_meets_drift_tolerance).
    At most t_end / 10 in every case (at least ten steps)."""
    s = get_scheme(method)
    p0 = scene.initial_modes()
    chi0 = abs(scene.flow.chi)
    sig0 = _initial_tension(scene, p0)
    sig_hi = max(sig0, steady_tension(chi0, max(abs(p0[0]), 1e-12), scene.params.lam))
    if s.stability is not None:
        dt = 0.5 * stable_dt(scene, method, sig_hi)
    else:
        dt = 1.0 / max(max_rate(scene, sig_hi), 1e-300)
    return min(dt, scene.t_end / 10)


def default_project(scene: Scene, method: str) -> bool:
    """Whether `simulate` projects onto the length constraint when project=None: yes for the
    stochastic kernel schemes em and heun on an impermeable scene with the length constraint
    (their noise drifts Delta off at O(dt) per unit time: without it heun at dt = 2e-4, M = 24,
    Theta = 1e-3 triples Delta by t = 20); expou always projects; deterministic schemes keep
    Delta to their order of accuracy and are not projected."""
    s = get_scheme(method)
    return bool(
        scene.noise and s.kind == "stochastic" and s.code is not None
        and scene.params.tension is None and not scene.permeable
    )  # fmt: skip


def default_fixman(scene: Scene, method: str, perm: bool = False) -> bool:
    """Whether the metric (Fixman) drift applies, and so whether `simulate` adds it when
    fixman=None (docs/stochastic.md 1): the Stratonovich schemes heun and sdeint_strat on an
    impermeable scene with noise and the length constraint (perm: the permeation terms on, as
    in `simulate_permeable`). Elsewhere there is no metric weight to cancel (no noise, fixed
    tension) or the correction is not derived (em is Ito; expou samples the plain law without
    it; permeable scenes)."""
    return bool(
        method in ("heun", "sdeint_strat") and scene.noise and not perm
        and not scene.permeable and scene.params.tension is None
    )  # fmt: skip


def _initial_tension(scene: Scene, p0: np.ndarray) -> float:
    """The tension at t = 0: the fixed one, or from the length constraint (docs/model.md 4),
    by the kernels' own `_tension_state` (the default step is what the kernel sees)."""
    if scene.params.tension is not None:
        return float(scene.params.tension)
    c = Coefficients.build(scene.M, scene.params.lam)
    return float(K._tension_state(p0, scene.flow.chi_at(0.0), c.A, c.Gamma, c.w, False, 0.0))
