"""Shared pieces of the thesis studies (benchmarks/studies.py and benchmarks/study_*.py):
scenes, runs, diagnostics, output helpers. The scenes and choices are described in
benchmarks/studies.py and docs/studies.md."""

from __future__ import annotations

import json
import math
import os
import platform
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import modes
from modes import diagnostics as D
from modes.geometry import excess_length
from modes.result import Result
from modes.status import Status

HERE = Path(__file__).resolve().parent  # benchmarks/
OUT = HERE / "results" / "studies"
SEED = 1e-6  # deterministic seed amplitude at the first reversal (even modes, real)
CH_THESIS = (20, 50, 100, 200)
STRAINS = (4.0, 8.0, 16.0, 32.0)
DT_FRACTION = 0.1  # dt = this times the explicit limit at the steady tension of the scene

# run sizes: default fits the 2-core machine (< 2 min each), full a bigger one, toy the tests
SIZES: dict[str, dict[str, dict[str, Any]]] = {
    "reversal": {
        "toy": {"n_sto": 2, "M_quasi": 48, "M_elong": 32, "tp_end": 2.5},
        "default": {"n_sto": 8, "M_quasi": 96, "M_elong": 48, "tp_end": 3.0},
        "full": {"n_sto": 32, "M_quasi": 128, "M_elong": 64, "tp_end": 3.0},
    },
    "threshold": {
        "toy": {"M": 32, "tp_end": 15.0, "n_sto": 2, "n_frames": 3000, "asym": ("quasi",)},
        "default": {"M": 64, "tp_end": 300.0, "n_sto": 6, "n_frames": 30_000, "asym": ("quasi",)},
        "full": {
            "M": 64,
            "tp_end": 600.0,
            "n_sto": 32,
            "n_frames": 60_000,
            "asym": ("quasi", "elong"),
        },
    },
    "mstar-vs-chi": {
        "toy": {"M": 32, "tp_end": 8.0, "n_sto": 1},
        "default": {"M": 64, "tp_end": 60.0, "n_sto": 4},
        "full": {"M": 96, "tp_end": 200.0, "n_sto": 16},
    },
    "period-vs-ch": {
        "toy": {"M": 32, "tp_end": 6.0, "n_sto": 1},
        "default": {"M": 48, "tp_end": 30.0, "n_sto": 8},
        "full": {"M": 64, "tp_end": 100.0, "n_sto": 16},
    },
    "rule-unit": {
        "toy": {
            "M": 24,
            "tp_period": 6.0,
            "tp_final": 12.0,
            "n_sto": 1,
            "units": ("ch-fraction", "ch-sq-2pi"),
        },  # fmt: skip
        "default": {"M": 32, "tp_period": 20.0, "tp_final": 150.0, "n_sto": 8},
        "full": {"M": 48, "tp_period": 40.0, "tp_final": 300.0, "n_sto": 16},
    },
}

# thesis numbers quoted in the JSON and docs/studies.md (sections 3.2.3, 3.3, 4.1, 4.2)
THESIS = {
    "reversal": {
        "quasi": {"m_star_ib": 22.0},
        "elong": {
            "det": {"t_star_prime": 1.73, "m_star": 10.14},
            "sto": {"t_star_prime": 1.53, "m_star": 9.64},
        },
    },
    "threshold": {
        "final_inclination_deg": 45.0,
        "inclination_oscillation_deg": [38.0, 51.0],
        "inclination_mean_deg": 44.99,
    },
    "mstar_vs_chi": {"det": "about 4, stable in S", "sto": "larger variation, grows slightly"},
    "period_vs_ch": {
        "C_h": [20, 50, 100, 200],
        "det": [0.272, 0.448, 0.64, 0.928],
        "sto": [0.256, 0.272, 0.496, 0.912],
    },
}


# --------------------------------------------------------------------------------------------
# scenes
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """One of the thesis's two vesicles at one strain rate, in model units."""

    name: str
    axis_ratio: float
    si: modes.SIParameters

    @property
    def S(self) -> float:
        return self.si.strain_rate

    @property
    def t0(self) -> float:
        """The first reversal at t' = S t = 1, in tau."""
        return 1.0 / (self.S * self.si.tau)

    def tprime(self, t_hat: np.ndarray | float) -> np.ndarray | float:
        return np.asarray(t_hat) * self.si.tau * self.S

    def that(self, t_prime: float) -> float:
        return t_prime / (self.si.tau * self.S)

    def scene(
        self,
        flow: modes.flows.FlowProtocol,
        M: int,
        t_end: float,
        noise: bool,
        shape: modes.scene.InitialShape | None = None,
    ) -> modes.Scene:
        return modes.Scene(
            params=self.si.to_model(),
            shape=shape or modes.Ellipse(axis_ratio=self.axis_ratio),
            flow=flow,
            M=M,
            t_end=t_end,
            noise=noise,
            name=f"{self.name} S={self.S:g}",
        )

    def dt(self, M: int, method: str) -> float:
        """DT_FRACTION of the explicit limit at the steady tension that chi sets on the initial
        |p_2| (the largest tension these runs reach)."""
        sc = self.scene(modes.Steady(chi=self.si.chi), M, 1.0, False)
        p2 = abs(sc.initial_modes()[0])
        sig = (1 + sc.params.lam) * self.si.chi / p2
        return DT_FRACTION * modes.stable_dt(sc, method, sig)


def quasi(S: float = 4.0) -> Case:
    return Case("quasi", 0.8, modes.SIParameters.from_area(1.0053e-9, strain_rate=S))


def elong(S: float = 4.0) -> Case:
    return Case("elong", 0.4, modes.SIParameters(radius=math.sqrt(2e-5 * 0.8e-5), strain_rate=S))


# --------------------------------------------------------------------------------------------
# runs
# --------------------------------------------------------------------------------------------
def _run(scene: modes.Scene, method: str, dt: float, **kw: Any) -> Result:
    """simulate, halving dt (up to 4 times) if an explicit scheme reports a blow-up."""
    for _ in range(5):
        r = modes.simulate(scene, method, dt, progress=False, **kw)
        if r.status is Status.OK:
            return r
        dt /= 2
    raise RuntimeError(f"{scene.name} [{method}]: {r.message}")


def seed_even(p: np.ndarray, amplitude: float = SEED, rng: int = 0) -> np.ndarray:
    """Add a real seed of the given modulus, random sign, to every even mode; keep Delta."""
    m = np.arange(2, p.size + 2)
    sign = np.random.default_rng(rng).choice([-1.0, 1.0], p.size)
    q = p + np.where(m % 2 == 0, amplitude * sign, 0.0)
    return q * math.sqrt(excess_length(p) / excess_length(q))


def seed_all(p: np.ndarray, amplitude: float = SEED, rng: int = 0) -> np.ndarray:
    """Add a complex seed of the given modulus, random phase, to every mode (no symmetry kept:
    odd modes and Im p_2 are seeded too); keep Delta."""
    phase = np.random.default_rng(rng).uniform(0.0, 2 * np.pi, p.size)
    q = p + amplitude * np.exp(1j * phase)
    return q * math.sqrt(excess_length(p) / excess_length(q))


def run_deterministic(
    case: Case,
    protocol: Callable[[float], modes.flows.FlowProtocol],
    M: int,
    t_end: float,
    save_every: int,
    method: str = "rk2",
    symmetric: bool = True,
) -> tuple[Result, Result, float]:
    """Steady flow until t0 (t' = 1), then the seed (seed_even; seed_all if not symmetric),
    then `protocol(chi)` (which must reverse at its own t = 0). Returns (steady part, protocol
    part, t0); the protocol part's times are shifted by t0 in `stitch`."""
    dt = case.dt(M, method)
    chi = case.si.chi
    pre = _run(
        case.scene(modes.Steady(chi=chi), M, case.t0, False), method, dt, save_every=save_every
    )
    p0 = seed_even(pre.p[-1]) if symmetric else seed_all(pre.p[-1])
    shape = modes.FromArray(values=tuple(p0))
    post = _run(
        case.scene(protocol(chi), M, t_end - case.t0, False, shape),
        method,
        dt,
        save_every=save_every,
    )
    return pre, post, case.t0


@dataclass
class Series:
    """Saved arrays of one run on the absolute time axis (tau)."""

    t: np.ndarray
    p: np.ndarray
    sigma: np.ndarray
    sigma_avg: np.ndarray
    chi: np.ndarray
    reversals: np.ndarray
    wall: float


def stitch(pre: Result, post: Result, t0: float) -> Series:
    return Series(
        t=np.r_[pre.t[:-1], post.t + t0],
        p=np.vstack([pre.p[:-1], post.p]),
        sigma=np.r_[pre.sigma[:-1], post.sigma],
        sigma_avg=np.r_[pre.sigma_avg[:-1], post.sigma_avg],
        chi=np.r_[pre.chi[:-1], post.chi],
        reversals=post.reversal_times + t0,
        wall=float(pre.info["wall_time_s"] + post.info["wall_time_s"]),
    )


def as_series(r: Result) -> Series:
    return Series(
        r.t, r.p, r.sigma, r.sigma_avg, r.chi, r.reversal_times, float(r.info["wall_time_s"])
    )


def run_stochastic(
    case: Case, flow: modes.flows.FlowProtocol, M: int, t_end: float, save_every: int, seed: int
) -> Series:
    sc = case.scene(flow, M, t_end, True)
    # fixman=False: the plain projected heun behind the committed study results (the default
    # adds the Fixman drift since issue 10, docs/stochastic.md 1; it changes the equilibrium
    # law by ~1.5 % in the high modes, not the wrinkling the studies measure)
    r = _run(sc, "heun", case.dt(M, "heun"), save_every=save_every, seed=seed, project=True,
             fixman=False)  # fmt: skip
    return as_series(r)


def _save_every(case: Case, M: int, method: str, t_end: float, n_frames: int) -> int:
    return max(1, int(t_end / case.dt(M, method) / n_frames))


# --------------------------------------------------------------------------------------------
# diagnostics on a Series
# --------------------------------------------------------------------------------------------
def star(case: Case, s: Series, t_rev: float) -> dict[str, float]:
    """t'* (smallest |p_2| after the reversal), m* there (thesis eq. 3.2), min sigma."""
    ts, i = D.t_star(s.t, s.p, t_rev)
    j = int(np.argmin(s.sigma))
    return {
        "t_star_prime": float(case.tprime(ts)),
        "m_star": float(D.dominant_mode(s.p[i])),
        "p2_min": float(abs(s.p[i, 0])),
        "min_sigma": float(s.sigma[j]),
        "t_prime_min_sigma": float(case.tprime(s.t[j])),
        # fastest-growing mode of the linear rates at the most negative tension (model.md 4)
        "m_fastest_at_min_sigma": float(math.sqrt(max(1.5 - s.sigma[j], 0.0) / 3.0)),
    }


def inclination_deg(p: np.ndarray) -> np.ndarray:
    return np.degrees(np.asarray(D.inclination(p, n_phi=64)))


def axial(deg: np.ndarray) -> tuple[float, float]:
    """Axial (doubled-angle) mean of angles in degrees and its resultant length R in [0, 1]:
    an angle flipping between 0 and 90 has R ~ 0 (no mean orientation), one held near 45 has
    R ~ 1. The plain mean of |angle| would call both 45."""
    z = np.mean(np.exp(2j * np.radians(deg)))
    return float(np.degrees(np.angle(z)) / 2), float(abs(z))


# times (t' = S t) at which the thesis quotes m* in the periodic runs (section 3.3): quasi-
# circular stochastic t = 1.2059 s and 40.205 s; elongated stochastic t = 0.385 s and 3.3835 s
THESIS_MSTAR_TP = (1.54, 4.82, 13.53, 160.82)


def window_mean(tp: np.ndarray, y: np.ndarray, at: float, half: float = 0.25) -> float:
    """Mean of y over |t' - at| <= half (m* oscillates within each reversal interval)."""
    w = np.abs(tp - at) <= half
    return float(np.mean(y[w])) if w.any() else float("nan")


def reversing_mean(tp: np.ndarray, p: np.ndarray, t_last: float) -> float:
    """Mean |p_m| over the reversing stage, 10 <= t' <= the last reversal."""
    w = (tp >= 10.0) & (tp <= t_last)
    return float(np.mean(np.abs(p[w]))) if w.any() else float("nan")


def envelope(x: np.ndarray, n: int) -> np.ndarray:
    """Running maximum over a centred window of n samples."""
    return pd.Series(x).rolling(max(1, n), center=True, min_periods=1).max().to_numpy()


def stages(case: Case, s: Series, window_prime: float) -> dict[str, Any]:
    """Which of |p_2|, |p_3|, |p_4| has the largest envelope (running max over window_prime of
    t') at each saved time after the first reversal, the time spent in each, the t' at which
    p_2 takes over for good, and m* at a few times. Definitions, not fits."""
    tp = np.asarray(case.tprime(s.t))
    after = tp >= 1.0
    dtp = float(np.median(np.diff(tp)))
    n = int(round(window_prime / dtp))
    env = np.stack([envelope(np.abs(s.p[:, k]), n) for k in range(3)], axis=1)
    dom = np.argmax(env, axis=1) + 2
    dom_after = dom[after]
    frac = {f"frac_p{m}_dominant": float(np.mean(dom_after == m)) for m in (2, 3, 4)}
    not2 = np.nonzero(after & (dom != 2))[0]
    t_take = float(tp[not2[-1] + 1]) if not2.size and not2[-1] + 1 < tp.size else float("nan")
    t_first34 = float(tp[not2[0]]) if not2.size else float("nan")
    counts = np.bincount(dom_after, minlength=5)
    main = int(counts[3:].argmax() + 3) if counts[3:].sum() else 2
    return {
        **frac,
        "stage2_mode": main,
        "t_prime_stage2_start": t_first34,
        "t_prime_p2_takes_over": t_take,
        "dominant": dom,
    }


SMOOTH_PRIME = 0.01  # moving-average width (t') applied to the tension before peak finding


def smooth(tp: np.ndarray, y: np.ndarray, width_prime: float = SMOOTH_PRIME) -> np.ndarray:
    n = max(1, int(round(width_prime / float(np.median(np.diff(tp))))))
    return pd.Series(y).rolling(n, center=True, min_periods=1).mean().to_numpy()


def peak_times(tp: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Times of the tension peaks: scipy find_peaks on the smoothed tension with a prominence of
    a tenth of its range (the default of modes.diagnostics.tension_peak_periods)."""
    from scipy.signal import find_peaks

    ys = smooth(tp, sigma)
    idx, _ = find_peaks(ys, prominence=0.1 * float(np.ptp(ys)) if ys.size else 0.0)
    return tp[idx]


def periods(case: Case, s: Series, skip_prime: float) -> dict[str, Any]:
    """Period between tension peaks (thesis chapter 4; on sigma_avg, the tension averaged over
    each save interval, smoothed over SMOOTH_PRIME, peaks by modes.diagnostics.
    tension_peak_periods) and the interval between reversals, both in t', over t' > skip_prime
    (the first reversal's transient would otherwise set the prominence)."""
    tp = np.asarray(case.tprime(s.t))
    keep = tp > skip_prime
    per = D.tension_peak_periods(tp[keep], smooth(tp[keep], s.sigma_avg[keep]))
    rev = np.asarray(case.tprime(s.reversals))
    rev = rev[rev > skip_prime]
    d = np.diff(rev)
    return {
        "period_peaks_mean": float(np.mean(per)) if per.size else float("nan"),
        "period_peaks_std": float(np.std(per)) if per.size else float("nan"),
        "n_peaks": int(per.size + 1) if per.size else 0,
        "reversal_interval_mean": float(np.mean(d)) if d.size else float("nan"),
        "reversal_interval_std": float(np.std(d)) if d.size else float("nan"),
        "n_reversals": int(rev.size),
    }


# --------------------------------------------------------------------------------------------
# output helpers
# --------------------------------------------------------------------------------------------
def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def write_json(out: Path, name: str, payload: dict[str, Any]) -> Path:
    payload = {
        "study": name,
        "command": "python benchmarks/studies.py " + " ".join(sys.argv[1:]),
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
        },
        "thesis": THESIS.get(name.replace("-", "_"), {}),
        **payload,
    }
    path = out / f"{name.replace('-', '_')}.json"
    path.write_text(json.dumps(_jsonable(payload), indent=2))
    return path


def _plt():  # noqa: ANN202
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _thin(n: int, k: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, min(n, k)).astype(int))


# --------------------------------------------------------------------------------------------
# threshold runs (shared by threshold, mstar-vs-chi, period-vs-ch)
# --------------------------------------------------------------------------------------------
# the threshold rule and the unit of the thesis's C_h (modes.flows RULES and THRESHOLD_UNITS;
# docs/studies.md section 5 compares every pair with the thesis's chapter-4 table)
DEFAULT_RULE = "re"
DEFAULT_UNIT = "ch-share"


@dataclass(frozen=True)
class ThresholdChoice:
    """Which reading of the thesis's threshold a study uses: the rule, the unit of C_h and a
    dwell (refractory time between reversals) in t' = S t."""

    rule: str = DEFAULT_RULE
    unit: str = DEFAULT_UNIT
    dwell_prime: float = 0.0

    def __post_init__(self) -> None:
        modes.flows.check_rule(self.rule)
        modes.flows.check_unit(self.unit)
        if not (math.isfinite(self.dwell_prime) and self.dwell_prime >= 0):
            raise ValueError(f"dwell must be >= 0 in t' = S t (admissible [0, inf)), got "
                             f"{self.dwell_prime!r}")  # fmt: skip

    def flow(self, case: Case, ch: float, t_first: float) -> modes.ThresholdReversal:
        return modes.ThresholdReversal(
            chi=case.si.chi,
            threshold=ch,
            unit=self.unit,
            rule=self.rule,
            dwell=case.that(self.dwell_prime),
            t_first=t_first,
        )

    def delta(self, case: Case, M: int) -> float:
        sc = case.scene(modes.Steady(chi=case.si.chi), M, 1.0, False)
        return float(excess_length(sc.initial_modes()))

    def p2(self, case: Case, ch: float, M: int) -> float:
        """The |p_2| threshold of C_h = ch (ValueError if out of reach)."""
        return self.flow(case, ch, 0.0).absolute_threshold(self.delta(case, M))

    def fraction(self, case: Case, ch: float, M: int) -> float:
        """The threshold as a fraction of sqrt(Delta/3)."""
        return self.p2(case, ch, M) / math.sqrt(self.delta(case, M) / 3.0)

    def describe(self) -> dict[str, Any]:
        u = modes.flows.THRESHOLD_UNITS[self.unit]
        return {"rule": self.rule, "unit": self.unit, "unit_meaning": u.label,
                "dwell_prime": self.dwell_prime}  # fmt: skip


def threshold_runs(
    case: Case,
    ch: float,
    choice: ThresholdChoice,
    M: int,
    tp_end: float,
    n_sto: int,
    n_frames: int,
    seed0: int,
    symmetric: bool = True,
) -> tuple[Series, list[Series]]:
    """One seeded deterministic run (steady flow to t' = 1, seed, then the threshold protocol)
    and n_sto stochastic runs, with the thesis's C_h = ch read by `choice`."""
    t_end = case.that(tp_end)
    se = _save_every(case, M, "rk2", t_end, n_frames)
    pre, post, t0 = run_deterministic(
        case, lambda chi: choice.flow(case, ch, 0.0), M, t_end, se, symmetric=symmetric
    )
    det = stitch(pre, post, t0)
    flow = choice.flow(case, ch, t0)
    se = _save_every(case, M, "heun", t_end, n_frames)
    sto = [run_stochastic(case, flow, M, t_end, se, seed0 + k) for k in range(n_sto)]
    return det, sto
