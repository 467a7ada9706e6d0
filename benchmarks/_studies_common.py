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

IB_128 = {"n": 128, "N": 256, "box": 6.0}
IB_TOY = {"n": 32, "N": 64, "box": 6.0, "stretch_tol": 3e-3, "time_tol": 1e-4}
# sizes of the nonlinear solvers' runs (merged over SIZES by `sizes_for`): shorter windows and
# fewer realizations (the IB costs ~1e4-1e5 times a linear run; docs/studies.md "Cost"); their
# solver settings ("settings") are overridden by the command's --setting
#: the rule-unit study's toy size for a nonlinear solver (deterministic periods, one pair)
RULE_UNIT_TOY: dict[str, Any] = {
    "M": 16, "tp_period": 1.3, "tp_final": 1.3, "n_sto": 0,
    "rules": ("re",), "units": ("ch-share",), "ch": (100,),
}  # fmt: skip
#: the IB grid check's window at every C_h (docs/studies.md 4c; sizes grid and grid-all)
IB_GRID_ALL: dict[str, Any] = {
    "M": 64, "tp_end": 6.0, "n_sto": 5, "settings": {**IB_128, "save_dt_prime": 0.005},
}  # fmt: skip
SIZES_NL: dict[str, dict[str, dict[str, dict[str, Any]]]] = {
    # the IB at n = 128 (N = 256, box 6 R; docs/studies.md "The nonlinear runs"): stochastic
    # runs over the linear windows, deterministic ones a cross-check on a shorter window
    # (bicheck is the deterministic reference); toy: the tests' (a coarse grid whose springs
    # need stretch_tol 3e-3 to carry the steady tension, looser steps; every toy study shares the
    # one deterministic run of the elongated vesicle at C_h = 100, so the tests run it once)
    "ib": {
        "threshold": {
            "toy": {
                "M": 16,
                "tp_end": 1.3,
                "n_sto": 1,
                "cases": ("elong",),
                "asym": (),
                "settings": IB_TOY,
            },
            # the grid check (n = 128 against --setting n=256 N=512 --suffix n256); 9
            # realizations: 2 of the first 7 elongated ones lost their star shape just after
            # the first reversal (SHAPE_LOST, not counted), so 9 to count >= 5 OK per vesicle
            # with a margin
            "short": {
                "M": 64,
                "tp_end": 10.0,
                "n_sto": 9,
                "asym": (),
                "settings": {**IB_128, "save_dt_prime": 0.01},
            },
            "default": {
                "M": 64,
                "tp_end": 300.0,
                "tp_end_det": 30.0,
                "n_sto": 5,
                "asym": ("quasi", "elong"),
                "settings": {**IB_128, "save_dt_prime": 0.02},
            },
        },
        "mstar-vs-chi": {
            "toy": {"M": 16, "tp_end": 1.3, "n_sto": 0, "strains": (4.0,), "settings": IB_TOY},
            "default": {
                "M": 64,
                "tp_end": 60.0,
                "n_sto": 5,
                "settings": {**IB_128, "save_dt_prime": 0.005},
            },
        },
        "period-vs-ch": {
            "toy": {"M": 16, "tp_end": 1.3, "n_sto": 0, "ch": (100,), "settings": IB_TOY},
            "default": {
                "M": 64,
                "tp_end": 30.0,
                "n_sto": 5,
                "settings": {**IB_128, "save_dt_prime": 0.005},
            },
            # the grid check (issue 19 item 3): C_h = 100 on t' <= 6 (periods read on
            # t' = 2..6, about 7 full cycles), 5 realizations, run at n = 128 (--suffix grid)
            # and with --setting n=256 N=512 --suffix n256_grid (docs/studies.md 4c;
            # benchmarks/ib_grid_check.py compares them)
            "grid": {**IB_GRID_ALL, "ch": (100,)},
            # the same window at every C_h (n = 128: --suffix grid_all; n = 256: --setting
            # n=256 N=512 --suffix n256_grid_all): the C_h = 100 runs are the grid size's own
            "grid-all": IB_GRID_ALL,
            # 10 realizations: 4 of the first 8 at C_h = 50 ended SHAPE_LOST after the first
            # reversal (not counted)
            "short": {
                "M": 64,
                "tp_end": 10.0,
                "n_sto": 10,
                "settings": {**IB_128, "save_dt_prime": 0.005},
            },
        },
        "rule-unit": {
            # deterministic periods only (the rules coincide while |p_2| falls below C_h
            # after each reversal, docs/studies.md 5): rule re, every unit
            "toy": {**RULE_UNIT_TOY, "settings": IB_TOY},
            "default": {
                "M": 64,
                "tp_period": 10.0,
                "tp_final": 30.0,
                "n_sto": 0,
                "rules": ("re",),
                "settings": {**IB_128, "save_dt_prime": 0.005},
            },
        },
    },
    # bicheck (deterministic only, M = 32: its default N = 80 nodes): both vesicles to
    # t' = 300, the chapter-4 sets; short: the same on t' <= 10 (the IB's grid-check window)
    "bi": {
        "threshold": {
            "toy": {"M": 16, "tp_end": 1.3, "n_sto": 0, "cases": ("elong",), "asym": ()},
            "short": {"M": 32, "tp_end": 10.0, "n_sto": 0, "asym": ("quasi", "elong")},
            "default": {"M": 32, "tp_end": 300.0, "n_sto": 0, "asym": ("quasi", "elong")},
        },
        "mstar-vs-chi": {
            "toy": {"M": 16, "tp_end": 1.3, "n_sto": 0, "strains": (4.0,)},
            "default": {"M": 32, "tp_end": 60.0, "n_sto": 0},
        },
        "period-vs-ch": {
            "toy": {"M": 16, "tp_end": 1.3, "n_sto": 0, "ch": (100,)},
            "short": {"M": 32, "tp_end": 10.0, "n_sto": 0},
            # the IB's grid-check window (C_h = 100, t' <= 6; docs/studies.md 4c)
            "grid": {"M": 32, "tp_end": 6.0, "n_sto": 0, "ch": (100,)},
            "grid-all": {"M": 32, "tp_end": 6.0, "n_sto": 0},
            # det_asym: the asymmetric seed (threshold's det_asym kind) on t' <= 300, long enough
            # for p_2 to take over at about 45 degrees (stage 3); at C_h = 100 it is the
            # threshold study's elongated det_asym run (the same key, stored once)
            "default": {"M": 32, "tp_end": 30.0, "n_sto": 0, "tp_end_asym": 300.0},
        },
        "rule-unit": {
            "toy": {**RULE_UNIT_TOY},
            "default": {
                "M": 32,
                "tp_period": 20.0,
                "tp_final": 150.0,
                "n_sto": 0,
                "rules": ("re",),
            },
        },
    },
}


def sizes_for(study: str, size: str, solver: str) -> dict[str, Any]:
    """The sizes of `study` at `size` for `solver`: SIZES, with the solver's SIZES_NL on top
    (ValueError naming the size if the solver has none there)."""
    nl = SIZES_NL.get(solver, {}).get(study, {}) if solver != "linear" else {}
    if size not in SIZES[study] and size not in nl:
        raise ValueError(f"--size {size}: study {study!r} has no size {size!r} for solver "
                         f"{solver!r} (it has {sorted(set(SIZES[study]) | set(nl))})")  # fmt: skip
    z = dict(SIZES[study].get(size, SIZES[study]["default"]))
    if solver != "linear":
        if size not in nl:
            raise ValueError(f"--size {size}: no size {size!r} of study {study!r} for solver "
                             f"{solver!r} (it has {sorted(nl) or 'none'}; SIZES_NL in "
                             "benchmarks/_studies_common.py)")  # fmt: skip
        z.update(nl[size])
    return z


def fname(ctx: Any, name: str) -> str:
    """The output file of the context's solver: NAME.ext for the linear model (the files the
    docs always quoted), NAME_SOLVER.ext for the others; the command's --suffix X appends _X
    (a second grid of the same solver: NAME_ib_n256.ext)."""
    stem, _, ext = name.rpartition(".")
    if ctx.solver != "linear":
        stem += f"_{ctx.solver}"
    if getattr(ctx, "suffix", ""):
        stem += f"_{ctx.suffix}"
    return f"{stem}.{ext}"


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
    if np.size(tp) < 2:  # nothing to smooth (a window shorter than two saves)
        return np.asarray(y, dtype=float)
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


#: the readings of the thesis's "period, the time between two peaks of surface tension"
#: (docs/studies.md 4b): the interval between reversals, between successive tension peaks,
#: between every second peak ("like" peaks when they alternate), between successive peaks of
#: the higher class when the peaks alternate with the flow's sign ("high": the peaks while
#: chi has the sign whose peaks are higher on average), and the flow's full cycle (between
#: two reversals in the same direction)
PERIOD_READINGS = ("reversal_interval", "peak_every", "peak_like", "peak_high", "full_cycle")


def tension_peaks(case: Case, s: Series, skip_prime: float) -> tuple[np.ndarray, np.ndarray]:
    """Times (t') and heights of the tension peaks over t' > skip_prime, found as `periods`
    finds them (smoothed sigma_avg, prominence a tenth of its range)."""
    from scipy.signal import find_peaks

    tp = np.asarray(case.tprime(s.t))
    keep = tp > skip_prime
    ys = smooth(tp[keep], s.sigma_avg[keep])
    if ys.size < 3:
        return np.array([]), np.array([])
    idx, _ = find_peaks(ys, prominence=0.1 * float(np.ptp(ys)))
    return tp[keep][idx], ys[idx]


def period_readings(case: Case, s: Series, skip_prime: float) -> dict[str, Any]:
    """Every reading of the period over t' > skip_prime (PERIOD_READINGS, means in t'), and
    whether consecutive tension peaks are alike or alternate: alt_ratio = median |h_{k+1} -
    h_k| / median |h_{k+2} - h_k| over the peak heights h (about 1 for alike peaks, >> 1 for
    peaks alternating high/low), alt_rel = median |h_{k+1} - h_k| / median |h| (0 for equal
    peaks), peaks_per_reversal = peaks / reversal intervals in the window, and the mean peak
    height while the flow is positive and negative (chi > 0, < 0 at the peak)."""
    tk, hk = tension_peaks(case, s, skip_prime)
    rev = np.asarray(case.tprime(s.reversals))
    rev = rev[rev > skip_prime]
    tp = np.asarray(case.tprime(s.t))
    nan = float("nan")

    def mean(x: np.ndarray) -> float:
        return float(np.mean(x)) if x.size else nan

    d1 = np.abs(np.diff(hk))
    d2 = np.abs(hk[2:] - hk[:-2])
    m1 = float(np.median(d1)) if d1.size else nan
    m2 = float(np.median(d2)) if d2.size else nan
    chi_at = np.sign(s.chi[np.clip(np.searchsorted(tp, tk), 0, tp.size - 1)]) if tk.size else tk
    hi_sign = 0.0
    if (chi_at > 0).any() and (chi_at < 0).any():
        hi_sign = 1.0 if hk[chi_at > 0].mean() >= hk[chi_at < 0].mean() else -1.0
    th = tk[chi_at == hi_sign] if hi_sign else tk
    return {
        "reversal_interval": mean(np.diff(rev)),
        "full_cycle": mean(rev[2:] - rev[:-2]),
        "peak_every": mean(np.diff(tk)),
        "peak_like": mean(tk[2:] - tk[:-2]),
        "peak_high": mean(np.diff(th)),
        "n_tension_peaks": int(tk.size),
        "peaks_per_reversal": float(tk.size / (rev.size - 1)) if rev.size > 1 else nan,
        "alt_ratio": m1 / m2 if m2 > 0 else (nan if not np.isfinite(m1) else math.inf),
        "alt_rel": m1 / float(np.median(np.abs(hk))) if hk.size > 1 else nan,
        "peak_height_mean": mean(hk),
        "peak_height_chi_pos": mean(hk[chi_at > 0]),
        "peak_height_chi_neg": mean(hk[chi_at < 0]),
    }


def period_events(case: Case, s: Series, skip_prime: float) -> list[dict[str, Any]]:
    """The tension peaks (t', height, sign of chi) and reversals (t') behind period_readings,
    one row each: what the committed tables keep to recompute every reading."""
    tk, hk = tension_peaks(case, s, skip_prime)
    tp = np.asarray(case.tprime(s.t))
    rows = [{"event": "peak", "t_prime": float(a), "sigma": float(h),
             "chi_sign": int(np.sign(s.chi[min(int(np.searchsorted(tp, a)), tp.size - 1)]))}
            for a, h in zip(tk, hk, strict=True)]  # fmt: skip
    rev = np.asarray(case.tprime(s.reversals))
    rows += [{"event": "reversal", "t_prime": float(a), "sigma": float("nan"), "chi_sign": 0}
             for a in rev[rev > skip_prime]]  # fmt: skip
    return rows


def fit_table(ours: np.ndarray, thesis: np.ndarray) -> dict[str, float]:
    """How a reading fits a thesis row: max and mean relative error, the constant factor c
    with thesis ~ c x ours (geometric mean of the ratios) and the largest deviation from it
    (the shape error once the level is fitted)."""
    ours, thesis = np.asarray(ours, float), np.asarray(thesis, float)
    ok = np.isfinite(ours) & (ours > 0)
    if not ok.any():
        return {"max_rel_err": float("nan"), "mean_rel_err": float("nan"),
                "factor": float("nan"), "shape_err": float("nan")}  # fmt: skip
    rel = np.abs(ours[ok] / thesis[ok] - 1)
    lr = np.log(thesis[ok] / ours[ok])
    c = float(np.exp(lr.mean()))
    return {"max_rel_err": float(rel.max()) if ok.all() else float("inf"),
            "mean_rel_err": float(rel.mean()), "factor": c,
            "shape_err": float(np.max(np.abs(np.exp(lr - lr.mean()) - 1)))}  # fmt: skip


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
    # the study's name with underscores (period_vs_ch...), a --suffix as given: the stem of
    # the study's CSV and PNG files (fname)
    study, sep, rest = name.partition("_")
    path = out / f"{study.replace('-', '_')}{sep}{rest}.json"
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
    """Which reading of the thesis's threshold a study uses: the rule, the unit of C_h, a
    dwell (refractory time between reversals) in t' = S t, and which excess length converts
    C_h to a |p_2| threshold: "run" (each solver its own: the linear model its quadratic Delta,
    a nonlinear solver the measured one; the default) or "exact" (the exact Delta of the
    initial ellipse, given to every solver as an absolute |p_2| threshold: the linear model
    then reverses at the nonlinear solvers' |p_2|)."""

    rule: str = DEFAULT_RULE
    unit: str = DEFAULT_UNIT
    dwell_prime: float = 0.0
    ch_delta: str = "run"

    def __post_init__(self) -> None:
        modes.flows.check_rule(self.rule)
        modes.flows.check_unit(self.unit)
        if self.ch_delta not in ("run", "exact"):
            raise ValueError(f"ch_delta must be 'run' or 'exact', got {self.ch_delta!r}")
        if not (math.isfinite(self.dwell_prime) and self.dwell_prime >= 0):
            raise ValueError(f"dwell must be >= 0 in t' = S t (admissible [0, inf)), got "
                             f"{self.dwell_prime!r}")  # fmt: skip

    def flow(self, case: Case, ch: float, t_first: float) -> modes.ThresholdReversal:
        thr, unit = ch, self.unit
        if self.ch_delta == "exact":
            thr = modes.flows.threshold_p2(ch, self.unit, exact_delta(case))
            unit = "p2"
        return modes.ThresholdReversal(
            chi=case.si.chi,
            threshold=thr,
            unit=unit,
            rule=self.rule,
            dwell=case.that(self.dwell_prime),
            t_first=t_first,
        )

    def delta(self, case: Case, M: int) -> float:
        if self.ch_delta == "exact":
            return exact_delta(case)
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
                "dwell_prime": self.dwell_prime, "ch_delta": self.ch_delta}  # fmt: skip


def exact_delta(case: Case) -> float:
    """The exact excess length L / R - 2 pi of the case's initial ellipse (equal-area radius
    R = 1): the perimeter by the trapezoid rule on 4096 points, exponentially convergent for
    this smooth periodic integrand; 0.9942 for the 0.4 ellipse (the thesis's 0.994), 0.0587
    for the 0.8 one (its 0.0587)."""
    q = case.axis_ratio
    a, b = 1.0 / math.sqrt(q), math.sqrt(q)
    t = np.linspace(0.0, 2 * math.pi, 4096, endpoint=False)
    L = 2 * math.pi * float(np.mean(np.hypot(a * np.sin(t), b * np.cos(t))))
    return L - 2 * math.pi


def threshold_specs(
    ctx: Any,
    study: str,
    case: Case,
    ch: float,
    choice: ThresholdChoice,
    M: int,
    tp_end: float,
    n_sto: int,
    n_frames: int,
    seed0: int,
    symmetric: bool = True,
    det: bool = True,
    settings: dict[str, Any] | None = None,
    tag: str = "",
    tp_end_det: float | None = None,
) -> tuple[Any, list[Any]]:
    """The runs of one threshold point (benchmarks/_studies_engine.StudyRun): one seeded
    deterministic run (steady flow to t' = 1, seed, then the threshold protocol; None if not
    `det`) and n_sto stochastic runs (seeds seed0 + k; none if the solver has no noise), with
    the thesis's C_h = ch read by `choice`, for the context's solver and settings;
    tp_end_det: a shorter (or longer) window for the deterministic run (None: tp_end)."""
    from _studies_engine import StudyRun

    common = {"solver": ctx.solver, "case": case.name, "S": case.S, "C_h": float(ch),
              "M": int(M), "rule": choice.rule, "unit": choice.unit,
              "ch_delta": choice.ch_delta,
              "dwell_prime": float(choice.dwell_prime),
              # n_frames sets the linear model's save_every only (not in a nonlinear run's key)
              "n_frames": int(n_frames) if ctx.solver == "linear" else 0,
              "settings": ctx.settings_tuple(settings), "study": study, "tag": tag}  # fmt: skip
    tpd = float(tp_end if tp_end_det is None else tp_end_det)
    d = (StudyRun(kind="det" if symmetric else "det_asym", seed=0, tp_end=tpd, **common)
         if det else None)  # fmt: skip
    n = n_sto if ctx.has_noise else 0
    sto = [StudyRun(kind="sto", seed=seed0 + k, realization=k, tp_end=float(tp_end), **common)
           for k in range(n)]  # fmt: skip
    return d, sto


def series_of(res: Any) -> Series:
    """A stored run (modes.solvers.SolverResult) as the studies' Series: the linear model's
    step-averaged tension where it has one (extras["sigma_avg"]), the saved tension
    otherwise."""
    avg = res.extras.get("sigma_avg")
    avg = res.sigma if avg is None or len(avg) != len(res.t) else np.asarray(avg)
    return Series(t=res.t, p=res.p, sigma=res.sigma, sigma_avg=avg, chi=res.chi,
                  reversals=np.asarray(res.reversal_times),
                  wall=float(res.wall_time_s or 0.0))  # fmt: skip


def run_columns(run: Any, res: Any, ctx: Any) -> dict[str, Any]:
    """The columns every study table carries per run: solver, seed, grid and settings that
    matter, status, message, steps, wall time and CPU of the run."""
    rec = ctx.records.get(run.key, {})
    st = {} if res is None else dict(res.settings)
    # the excess length the run's threshold was converted with (docs/studies.md "Common
    # choices"): the linear model's quadratic Delta of its modes, a nonlinear solver's
    # measured L / R - 2 pi (0.994 for the 0.4 ellipse against the quadratic 1.425)
    d0 = None
    if getattr(run, "ch_delta", "run") == "exact":
        d0 = exact_delta(run.case_obj)
    elif res is not None and run.solver == "ib":  # the IB's own conversion: measured Delta
        d0 = float(res.extras.get("delta0", float("nan")))
    elif res is not None:  # the linear model's and bicheck's: the quadratic Delta of the modes
        d0 = float(res.extras.get("delta0_quadratic", excess_length(res.p[0])))
    try:
        p2_run = None if d0 is None else run.choice().flow(run.case_obj, run.C_h, 0.0
                                                           ).absolute_threshold(d0)  # fmt: skip
    except ValueError:
        p2_run = None
    return {
        "solver": run.solver,
        "seed": run.seed,
        "key": run.key,
        "status": res.status.name if res is not None else (rec.get("status") or "NOT_RUN"),
        "message": (
            res.message if res is not None else rec.get("error") or rec.get("message") or ""
        )[:200],  # fmt: skip
        "method": None if res is None else res.method,
        "n": st.get("n"),
        "N": st.get("N"),
        "box": st.get("box"),
        "dt": st.get("dt"),
        "n_steps": None if res is None else res.n_steps,
        "t_prime_end": run.tp_end,
        "t_prime_reached": None if res is None else float(run.case_obj.tprime(res.t[-1])),
        "cpu_s": rec.get("cpu_s_all"),
        "delta0_run": d0,
        "p2_threshold_run": p2_run,
    }
