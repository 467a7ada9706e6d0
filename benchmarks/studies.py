"""The thesis's chapter 3 and 4 studies (Wang 2019), one subcommand each (docs/studies.md).

    python benchmarks/studies.py reversal      [--full] [--ib]   # Figs 3.3-3.5
    python benchmarks/studies.py threshold     [--full]          # Figs 3.6-3.25
    python benchmarks/studies.py mstar-vs-chi  [--full]          # Fig 4.5
    python benchmarks/studies.py period-vs-ch  [--full]          # Fig 4.10

Each writes CSV + PNG + JSON (with runtimes) to benchmarks/results/studies/ (or --out). The
default sizes run in well under 2 minutes each on the project's 2-core machine with the linear
mode model (`modes`); `--full` is a bigger size for a bigger machine; `--ib` adds a small
immersed-boundary run (ibcheck, n = 64, N = 128, box 6) where it is affordable (only the single
reversal: the periodic studies would need millions of IB steps).

Scenes (thesis sections 3.2-3.3 and chapter 4): kappa = 1e-19 J, eta = 1e-3 Pa s (lambda = 1),
T = 293 K, L_d = 4e-4 m; quasi-circular: axis ratio 0.8, A = 1.0053e-9 m^2; elongated: a = 2e-5 m,
b = 0.8e-5 m (R = sqrt(a b), axis ratio 0.4; the mode model conserves the quadratic Delta of the
exact ellipse spectrum, 1.425, not the exact 0.994 -- far outside its quasi-circular range).
Time is reported as t' = S t (S the strain rate in 1/s, t in s). The thesis's thresholds
C_h = 20, 50, 100, 200 are in a unit it never states; here C_h is a fraction f of sqrt(Delta/3)
(the |p_2| holding all the excess length; modes.ThresholdReversal(relative=True)) with
f = F_MAX * C_h / 200, F_MAX = 0.9: the thesis's ratios are kept and the largest is just below the
largest reachable |p_2|. This mapping is a choice, not a reconstruction.

Deterministic runs (no noise) of the linear model from the exact ellipse have nothing to amplify
(the ellipse holds even modes only, and the steady flow before the reversal damps them), so every
deterministic run here is seeded **at the first reversal**: the state reached under the steady
flow gets SEED = 1e-6 added to every even mode, real with random signs (the shape keeps both
mirror symmetries, as the thesis's deterministic IB shapes do), then rescaled to keep Delta.
Stochastic runs start from the exact ellipse at t = 0 with thermal noise on.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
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

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "studies"
SEED = 1e-6  # deterministic seed amplitude at the first reversal (even modes, real)
F_MAX = 0.9  # C_h = 200 <-> |p_2| = 0.9 sqrt(Delta / 3)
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
        "default": {"M": 48, "tp_end": 30.0, "n_sto": 5},
        "full": {"M": 64, "tp_end": 100.0, "n_sto": 16},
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


def ch_fraction(ch: float) -> float:
    return F_MAX * ch / 200.0


# --------------------------------------------------------------------------------------------
# runs
# --------------------------------------------------------------------------------------------
def _run(scene: modes.Scene, method: str, dt: float, **kw: Any) -> Result:
    """simulate, halving dt (up to 4 times) if an explicit scheme reports a blow-up."""
    for _ in range(5):
        r = modes.simulate(scene, method, dt, progress=False, **kw)
        if r.status == 0:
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
    r = _run(sc, "heun", case.dt(M, "heun"), save_every=save_every, seed=seed, project=True)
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
# study 1: one reversal (Figs 3.3-3.5)
# --------------------------------------------------------------------------------------------
def study_reversal(out: Path, size: str, ib: bool) -> dict[str, Any]:
    z = SIZES["reversal"][size]
    n_sto, M, tp_end = z["n_sto"], {"quasi": z["M_quasi"], "elong": z["M_elong"]}, z["tp_end"]
    rows, series, spectra, timing = [], [], [], {}
    cases = (quasi(), elong())
    for case in cases:
        Mc = M[case.name]
        t_end = case.that(tp_end)
        se = _save_every(case, Mc, "rk2", t_end, 1500)
        t1 = time.perf_counter()
        pre, post, t0 = run_deterministic(
            case, lambda chi: modes.Reversal(chi=chi, t0=0.0), Mc, t_end, se
        )
        s = stitch(pre, post, t0)
        st = star(case, s, t0)
        rows.append(
            {
                "case": case.name,
                "kind": "det",
                "realization": 0,
                "M": Mc,
                "method": "rk2",
                "dt": post.dt,
                **st,
                "wall_s": s.wall,
            }
        )
        det_series = s
        timing[f"{case.name}_det_s"] = time.perf_counter() - t1
        t1 = time.perf_counter()
        flow = modes.Reversal(chi=case.si.chi, t0=t0)
        sto = []
        for k in range(n_sto):
            s = run_stochastic(
                case, flow, Mc, t_end, _save_every(case, Mc, "heun", t_end, 1500), seed=1000 + k
            )
            st = star(case, s, t0)
            rows.append(
                {
                    "case": case.name,
                    "kind": "sto",
                    "realization": k,
                    "M": Mc,
                    "method": "heun",
                    "dt": case.dt(Mc, "heun"),
                    **st,
                    "wall_s": s.wall,
                }
            )
            sto.append(s)
        timing[f"{case.name}_sto_s"] = time.perf_counter() - t1
        for kind, s in (("det", det_series), ("sto", sto[0])):
            ms = rows[-n_sto - 1]["m_star"] if kind == "det" else rows[-n_sto]["m_star"]
            mk = int(round(ms))
            idx = _thin(s.t.size, 1500)
            series.append(
                pd.DataFrame(
                    {
                        "case": case.name,
                        "kind": kind,
                        "t_prime": case.tprime(s.t[idx]),
                        "p2": np.abs(s.p[idx, 0]),
                        "m_round": mk,
                        "p_mstar": np.abs(s.p[idx, mk - 2]),
                        "sigma": s.sigma[idx],
                        "m_star": D.dominant_mode(s.p[idx]),
                    }
                )
            )
        _, i = D.t_star(det_series.t, det_series.p, t0)
        spec = {"case": case.name, "m": np.arange(2, Mc + 1), "det": np.abs(det_series.p[i])}
        a2 = [np.abs(s.p[D.t_star(s.t, s.p, t0)[1]]) ** 2 for s in sto]
        spec["sto_rms"] = np.sqrt(np.mean(a2, axis=0))
        spectra.append(pd.DataFrame(spec))
    ib_rows, ib_series = [], []
    if ib:
        ib_rows, ib_series = _reversal_ib(cases, tp_end, timing)
    df = pd.DataFrame(rows + ib_rows)
    df.to_csv(out / "reversal.csv", index=False)
    ser = pd.concat(series + ib_series, ignore_index=True)
    ser.to_csv(out / "reversal_series.csv", index=False)
    spc = pd.concat(spectra, ignore_index=True)
    spc.to_csv(out / "reversal_spectra.csv", index=False)
    summary = df.groupby(["case", "kind"])[["t_star_prime", "m_star", "min_sigma"]].agg(
        ["mean", "std", "min", "max"]
    )
    _plot_reversal(out / "reversal.png", ser, spc, df)
    return {
        "sizes": {
            "n_stochastic": n_sto,
            "M": M,
            "t_prime_end": tp_end,
            "seed": SEED,
            "dt_fraction_of_explicit_limit": DT_FRACTION,
            "ib": ib,
        },
        "timing_s": timing,
        "summary": {
            f"{c}/{k}": {f"{q}_{a}": summary.loc[(c, k), (q, a)] for q, a in summary}
            for c, k in summary.index
        },
    }


def _reversal_ib(
    cases: tuple[Case, ...],
    tp_end: float,
    timing: dict[str, float],
) -> tuple[list[dict], list[pd.DataFrame]]:
    """Small IB runs (n = 64, N = 128, box 6): deterministic and stochastic, both vesicles."""
    import ibcheck

    rows, series = [], []
    for case in cases:
        for noise in (False, True):
            t1 = time.perf_counter()
            sc = case.scene(
                modes.Reversal(chi=case.si.chi, t0=case.t0), 64, case.that(tp_end), noise
            )
            st = ibcheck.IBSettings(n=64, N=128, box=6.0, save_every=10, seed=7)
            r = ibcheck.simulate(sc, st)
            kind = "ib_sto" if noise else "ib_det"
            wall = time.perf_counter() - t1
            timing[f"{case.name}_{kind}_s"] = wall
            s = Series(r.t, r.modes, r.tension, r.tension, r.chi, np.array([case.t0]), wall)
            st_ = star(case, s, case.t0) if r.t[-1] >= case.t0 else {}
            rows.append(
                {
                    "case": case.name,
                    "kind": kind,
                    "realization": 0,
                    "M": r.modes.shape[1] + 1,
                    "method": "ibcheck",
                    "dt": r.info["dt"],
                    **st_,
                    "wall_s": wall,
                    "status": r.status,
                    "steps": r.info["steps_done"],
                }
            )
            mk = int(round(st_.get("m_star", 2)))
            mk = min(max(mk, 2), r.modes.shape[1] + 1)
            series.append(
                pd.DataFrame(
                    {
                        "case": case.name,
                        "kind": kind,
                        "t_prime": case.tprime(r.t),
                        "p2": np.abs(r.modes[:, 0]),
                        "m_round": mk,
                        "p_mstar": np.abs(r.modes[:, mk - 2]),
                        "sigma": r.tension,
                        "m_star": D.dominant_mode(r.modes),
                    }
                )
            )
    return rows, series


def _plot_reversal(path: Path, ser: pd.DataFrame, spc: pd.DataFrame, df: pd.DataFrame) -> None:
    plt = _plt()
    fig, ax = plt.subplots(2, 4, figsize=(17, 7.5))
    colors = {"det": "C0", "sto": "C3", "ib_det": "C2", "ib_sto": "C1"}
    for row, case in enumerate(("quasi", "elong")):
        title = "quasi-circular (0.8)" if case == "quasi" else "elongated (0.4)"
        for kind, g in ser[ser.case == case].groupby("kind"):
            c = colors[kind]
            mk = int(g.m_round.iloc[0])
            ax[row, 0].semilogy(g.t_prime, g.p2, color=c, label=f"{kind} |p2|")
            ax[row, 0].semilogy(g.t_prime, g.p_mstar, color=c, ls="--", label=f"{kind} |p{mk}|")
            ax[row, 1].plot(g.t_prime, g.sigma, color=c, label=kind)
            ax[row, 2].plot(g.t_prime, g.m_star, color=c, label=kind)
        sp = spc[spc.case == case]
        ax[row, 3].semilogy(sp.m, sp.det, "o-", ms=3, color="C0", label="det at t*")
        ax[row, 3].semilogy(sp.m, sp.sto_rms, "s-", ms=3, color="C3", label="sto rms at t*")
        d = df[df.case == case]
        for kind, g in d.groupby("kind"):
            ax[row, 2].plot(g.t_star_prime, g.m_star, "x", color=colors[kind], ms=8)
        ax[row, 0].set_ylim(1e-12, 2)
        ax[row, 3].set_ylim(1e-12, 2)
        ax[row, 0].set_title(f"{title}: |p2| and |p_m*|")
        ax[row, 1].set_title("tension sigma (kappa/R^2)")
        ax[row, 1].set_yscale("symlog", linthresh=10)
        ax[row, 2].set_title("m*(t') (x: t'*, m* at t'*)")
        ax[row, 3].set_title("spectrum |p_m| at t'*")
        for a in ax[row]:
            a.legend(fontsize=7)
        for a in ax[row, :3]:
            a.set_xlabel("t' = S t")
            a.axvline(1.0, color="k", lw=0.5)
        ax[row, 3].set_xlabel("m")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------------------------
# study 2: periodic threshold reversals (Figs 3.6-3.25)
# --------------------------------------------------------------------------------------------
def _thr(frac: float) -> Callable[[float], modes.flows.FlowProtocol]:
    return lambda chi: modes.ThresholdReversal(chi=chi, threshold=frac, relative=True, t_first=0.0)


def threshold_runs(
    case: Case,
    frac: float,
    M: int,
    tp_end: float,
    n_sto: int,
    n_frames: int,
    seed0: int,
    symmetric: bool = True,
) -> tuple[Series, list[Series]]:
    t_end = case.that(tp_end)
    se = _save_every(case, M, "rk2", t_end, n_frames)
    pre, post, t0 = run_deterministic(case, _thr(frac), M, t_end, se, symmetric=symmetric)
    det = stitch(pre, post, t0)
    flow = modes.ThresholdReversal(chi=case.si.chi, threshold=frac, relative=True, t_first=t0)
    se = _save_every(case, M, "heun", t_end, n_frames)
    sto = [run_stochastic(case, flow, M, t_end, se, seed0 + k) for k in range(n_sto)]
    return det, sto


def study_threshold(out: Path, size: str) -> dict[str, Any]:
    frac = ch_fraction(100)
    z = SIZES["threshold"][size]
    M, tp_end, n_sto, n_frames = z["M"], z["tp_end"], z["n_sto"], z["n_frames"]
    rows, incl_rows, series, timing = [], [], [], {}
    for case in (quasi(), elong()):
        t1 = time.perf_counter()
        det, sto = threshold_runs(case, frac, M, tp_end, n_sto, n_frames, 2000)
        runs = [("det", 0, det)]
        if case.name in z["asym"]:  # deterministic, asymmetric seed (odd modes, Im p_2)
            runs.append(
                (
                    "det_asym",
                    0,
                    threshold_runs(case, frac, M, tp_end, 0, n_frames, 0, symmetric=False)[0],
                )
            )
        timing[f"{case.name}_s"] = time.perf_counter() - t1
        for kind, k, s in runs + [("sto", k, s) for k, s in enumerate(sto)]:
            tp = np.asarray(case.tprime(s.t))
            stg = stages(case, s, window_prime=2.0)
            last = tp >= 0.9 * tp_end
            idx_last = np.nonzero(last)[0][:: max(1, last.sum() // 400)]
            ang = inclination_deg(s.p[idx_last])
            ms = D.dominant_mode(s.p)
            # the angle over the 5 t' before the last reversal: the p_2-dominated reversing
            # stage, before |p_2| locks above C_h and the flow stops reversing
            t_last = float(case.tprime(s.reversals[-1])) if s.reversals.size else tp[-1]
            w = np.nonzero((tp > t_last - 5.0) & (tp <= t_last))[0]
            ang_rev = inclination_deg(s.p[w[:: max(1, w.size // 200)]])
            drift = excess_length(s.p)
            row = {
                "case": case.name,
                "kind": kind,
                "realization": k,
                "C_h_thesis": 100,
                "threshold_fraction": frac,
                "M": M,
                **{q: v for q, v in stg.items() if q != "dominant"},
                "n_reversals": int(s.reversals.size),
                "t_prime_last_reversal": float(case.tprime(s.reversals[-1]))
                if s.reversals.size
                else float("nan"),
                "final_p2_over_max": float(abs(s.p[-1, 0]) / math.sqrt(excess_length(s.p[0]) / 3)),
                "m_star_t1_5": float(ms[np.searchsorted(tp, 1.5)]),
                **{f"m_star_tp{x:g}": window_mean(tp, ms, x) for x in THESIS_MSTAR_TP},
                **{
                    f"mean_abs_p{m}_reversing": reversing_mean(tp, s.p[:, m - 2], t_last)
                    for m in (2, 3, 4)
                },
                "m_star_final": float(ms[-1]),
                "incl_final_deg": float(ang[-1]),
                "incl_last10pct_mean_deg": float(np.mean(ang)),
                "incl_last10pct_min_deg": float(np.min(ang)),
                "incl_last10pct_max_deg": float(np.max(ang)),
                "incl_before_last_rev_mean_deg": float(np.mean(ang_rev)),
                "incl_before_last_rev_axial_deg": axial(ang_rev)[0],
                "incl_before_last_rev_axial_R": axial(ang_rev)[1],
                "incl_before_last_rev_min_deg": float(np.min(ang_rev)),
                "incl_before_last_rev_max_deg": float(np.max(ang_rev)),
                "locked": bool(t_last < 0.95 * tp_end),
                "delta_drift": float((drift.max() - drift.min()) / drift.max()),
                "wall_s": s.wall,
            }
            rows.append(row)
            incl_rows.append(
                {
                    "case": case.name,
                    "kind": kind,
                    "realization": k,
                    "incl_final_deg": row["incl_final_deg"],
                    "abs_incl_final_deg": abs(row["incl_final_deg"]),
                    "incl_before_last_rev_deg": row["incl_before_last_rev_axial_deg"],
                    "incl_before_last_rev_R": row["incl_before_last_rev_axial_R"],
                    "locked": row["locked"],
                }
            )
            if k == 0:
                idx = _thin(s.t.size, 3000)
                series.append(
                    pd.DataFrame(
                        {
                            "case": case.name,
                            "kind": kind,
                            "t_prime": tp[idx],
                            "p2": np.abs(s.p[idx, 0]),
                            "p3": np.abs(s.p[idx, 1]),
                            "p4": np.abs(s.p[idx, 2]),
                            "sigma": s.sigma[idx],
                            "chi": s.chi[idx],
                            "m_star": ms[idx],
                            "incl_deg": inclination_deg(s.p[idx]),
                            "dominant_low_mode": stg["dominant"][idx],
                        }
                    )
                )
    df = pd.DataFrame(rows)
    df.to_csv(out / "threshold.csv", index=False)
    inc = pd.DataFrame(incl_rows)
    inc.to_csv(out / "threshold_inclination.csv", index=False)
    ser = pd.concat(series, ignore_index=True)
    ser.to_csv(out / "threshold_series.csv", index=False)
    _plot_threshold(out / "threshold.png", ser, inc)
    agg = {}
    for (c, k), g in inc.groupby(["case", "kind"]):
        b = g.incl_before_last_rev_deg
        agg[f"{c}/{k}"] = {
            "n": len(g),
            "n_locked": int(g.locked.sum()),
            "final_mean_deg": g.incl_final_deg.mean(),
            "final_std_deg": g.incl_final_deg.std(),
            "final_mean_abs_deg": g.abs_incl_final_deg.mean(),
            "before_last_rev_axial_mean_abs_deg": b.abs().mean(),
            "before_last_rev_axial_std_abs_deg": b.abs().std(),
            "before_last_rev_R_mean": g.incl_before_last_rev_R.mean(),
        }
    return {
        "sizes": {
            "M": M,
            "t_prime_end": tp_end,
            "n_stochastic": n_sto,
            "C_h_thesis": 100,
            "threshold_fraction": frac,
            "seed": SEED,
        },
        "timing_s": timing,
        "final_inclination": agg,
    }


def _wrap(deg: pd.Series | np.ndarray) -> np.ndarray:
    """Angles of an axis (period 180 deg) shown in [-45, 135): +-90 are the same axis."""
    return (np.asarray(deg) + 45.0) % 180.0 - 45.0


def _plot_threshold(path: Path, ser: pd.DataFrame, inc: pd.DataFrame) -> None:
    plt = _plt()
    panels = [
        ("quasi", "det"),
        ("quasi", "det_asym"),
        ("quasi", "sto"),
        ("elong", "det"),
        ("elong", "det_asym"),
    ]
    panels = [(c, k) for c, k in panels if ((ser.case == c) & (ser.kind == k)).any()]
    fig, ax = plt.subplots(4, len(panels), figsize=(5.6 * len(panels), 13), squeeze=False)
    for col, (case, kind) in enumerate(panels):
        g = ser[(ser.case == case) & (ser.kind == kind)]
        for m, c in ((2, "C0"), (3, "C1"), (4, "C2")):
            ax[0, col].semilogy(g.t_prime, g[f"p{m}"], color=c, lw=0.6, label=f"|p{m}|")
        ax[0, col].set_ylim(1e-12, 2)
        ax[0, col].set_title(f"{case} {kind}: low modes (C_h = 100 -> f = {ch_fraction(100)})")
        ax[1, col].plot(g.t_prime, g.sigma, lw=0.4)
        ax[1, col].set_yscale("symlog", linthresh=10)
        ax[1, col].set_title("tension sigma")
        ax[2, col].plot(g.t_prime, g.m_star, lw=0.6)
        ax[2, col].set_title("m*(t')")
        ax[3, col].plot(g.t_prime, _wrap(g.incl_deg), lw=0.6)
        ax[3, col].axhline(45, color="k", lw=0.5, ls="--")
        ax[3, col].axhline(-45, color="k", lw=0.5, ls="--")
        ax[3, col].set_title("inclination angle (deg, axis: shown in [-45, 135))")
        ax[0, col].legend(fontsize=7)
        for a in ax[:, col]:
            a.set_xlabel("t' = S t")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(2, 3, figsize=(15, 7))
    g = ser[(ser.case == "elong") & (ser.kind == "sto")]
    for m, c in ((2, "C0"), (3, "C1"), (4, "C2")):
        ax[0, 0].semilogy(g.t_prime, g[f"p{m}"], color=c, lw=0.6, label=f"|p{m}|")
    ax[0, 0].legend(fontsize=7)
    ax[0, 0].set_title("elong sto: low modes")
    ax[0, 1].plot(g.t_prime, g.sigma, lw=0.4)
    ax[0, 1].set_yscale("symlog", linthresh=10)
    ax[0, 1].set_title("elong sto: tension")
    ax[0, 2].plot(g.t_prime, g.m_star, lw=0.6)
    ax[0, 2].set_title("elong sto: m*(t') (thesis Fig 3.24)")
    ax[1, 0].plot(g.t_prime, _wrap(g.incl_deg), lw=0.6)
    ax[1, 0].axhline(45, color="k", lw=0.5, ls="--")
    ax[1, 0].axhline(-45, color="k", lw=0.5, ls="--")
    ax[1, 0].set_title("elong sto: inclination (deg) (thesis Fig 3.25a)")
    for j, case in enumerate(("quasi", "elong")):
        g = inc[(inc.case == case) & (inc.kind == "sto")]
        v = _wrap(g.incl_final_deg)
        bins = np.arange(-45, 136, 7.5)
        ax[1, 1 + j].hist(v, bins=bins, color="C3", alpha=0.6, label="at the end of the run")
        ax[1, 1 + j].hist(
            _wrap(g.incl_before_last_rev_deg),
            bins=bins,
            color="C0",
            alpha=0.6,
            label="mean over 5 t' before the last reversal",
        )
        ax[1, 1 + j].legend(fontsize=7)
        ax[1, 1 + j].axvline(45, color="k", ls="--", lw=0.7)
        ax[1, 1 + j].axvline(-45, color="k", ls="--", lw=0.7)
        ax[1, 1 + j].set_title(f"{case}: final inclination over {len(v)} realizations")
        ax[1, 1 + j].set_xlabel("deg")
    fig.tight_layout()
    fig.savefig(path.with_name("threshold_inclination.png"), dpi=100)
    plt.close(fig)


# --------------------------------------------------------------------------------------------
# study 3: m* against flow strength (Fig 4.5)
# --------------------------------------------------------------------------------------------
def mstar_last_period(case: Case, s: Series) -> dict[str, float]:
    """m* at the smallest |p_2| within the last complete interval between two reversals that
    holds at least 3 saved states (thesis section 4.1: "when p_2 reaches its minimum during the
    last period")."""
    rev = s.reversals
    idx = np.nonzero(s.t >= (rev[-1] if rev.size else 0.0))[0]
    for k in range(rev.size - 2, -1, -1):  # the last complete interval holding >= 3 states
        cand = np.nonzero((s.t >= rev[k]) & (s.t <= rev[k + 1]))[0]
        if cand.size >= 3:
            idx = cand
            break
    i = int(idx[np.argmin(np.abs(s.p[idx, 0]))])
    return {
        "t_prime": float(case.tprime(s.t[i])),
        "m_star": float(D.dominant_mode(s.p[i])),
        "n_reversals": int(rev.size),
    }


def study_mstar(out: Path, size: str) -> dict[str, Any]:
    frac = ch_fraction(100)
    z = SIZES["mstar-vs-chi"][size]
    M, tp_end, n_sto = z["M"], z["tp_end"], z["n_sto"]
    rows, timing = [], {}
    for S in STRAINS:
        case = elong(S)
        t1 = time.perf_counter()
        det, sto = threshold_runs(case, frac, M, tp_end, n_sto, 8000, 3000 + int(S))
        timing[f"S={S:g}_s"] = time.perf_counter() - t1
        for kind, k, s in [("det", 0, det)] + [("sto", k, s) for k, s in enumerate(sto)]:
            rows.append(
                {
                    "S": S,
                    "chi": case.si.chi,
                    "kind": kind,
                    "realization": k,
                    "M": M,
                    **mstar_last_period(case, s),
                    "wall_s": s.wall,
                }
            )
    df = pd.DataFrame(rows)
    df.to_csv(out / "mstar_vs_chi.csv", index=False)
    agg = df.groupby(["S", "kind"]).m_star.agg(["mean", "std", "min", "max"]).reset_index()
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4.2))
    d = agg[agg.kind == "det"]
    ax.plot(d.S, d["mean"], "o-.", label="deterministic (seeded)")
    s_ = agg[agg.kind == "sto"]
    ax.errorbar(
        s_.S,
        s_["mean"],
        yerr=[s_["mean"] - s_["min"], s_["max"] - s_["mean"]],
        fmt="s",
        color="C3",
        capsize=3,
        label=f"stochastic, mean and range of {n_sto}",
    )
    ax.set_xscale("log", base=2)
    ax.set_xlabel("strain rate S (1/s)")
    ax.set_ylabel("m* at min |p2| of the last period")
    ax.set_title(f"elongated, C_h = 100 (f = {frac}), linear model")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "mstar_vs_chi.png", dpi=110)
    plt.close(fig)
    return {
        "sizes": {"M": M, "t_prime_end": tp_end, "n_stochastic": n_sto, "threshold_fraction": frac},
        "timing_s": timing,
        "table": agg.to_dict(orient="records"),
    }


# --------------------------------------------------------------------------------------------
# study 4: period between tension peaks against C_h (Fig 4.10)
# --------------------------------------------------------------------------------------------
def study_period(out: Path, size: str) -> dict[str, Any]:
    z = SIZES["period-vs-ch"][size]
    M, tp_end, n_sto = z["M"], z["tp_end"], z["n_sto"]
    case = elong(4.0)
    rows, trace, timing = [], [], {}
    for ch in CH_THESIS:
        frac = ch_fraction(ch)
        t1 = time.perf_counter()
        det, sto = threshold_runs(case, frac, M, tp_end, n_sto, 20_000, 4000 + ch)
        timing[f"C_h={ch}_s"] = time.perf_counter() - t1
        for kind, k, s in [("det", 0, det)] + [("sto", k, s) for k, s in enumerate(sto)]:
            pr = periods(case, s, skip_prime=tp_end / 3)
            rows.append(
                {
                    "C_h_thesis": ch,
                    "threshold_fraction": frac,
                    "kind": kind,
                    "realization": k,
                    "M": M,
                    **pr,
                    "wall_s": s.wall,
                }
            )
            tp = np.asarray(case.tprime(s.t))
            keep = tp > 1.5  # the trace (Fig 4.10 a-d) from just after the first reversal
            tpk = peak_times(tp[keep], s.sigma_avg[keep])
            for a, p in zip(tpk[1:], np.diff(tpk), strict=True):
                trace.append(
                    {"C_h_thesis": ch, "kind": kind, "realization": k, "t_prime": a, "period": p}
                )
    df = pd.DataFrame(rows)
    df.to_csv(out / "period_vs_ch.csv", index=False)
    tr = pd.DataFrame(trace)
    tr.to_csv(out / "period_vs_ch_trace.csv", index=False)
    agg = (
        df.groupby(["C_h_thesis", "kind"])
        .period_peaks_mean.agg(["mean", "min", "max"])
        .reset_index()
    )
    rev = df.groupby(["C_h_thesis", "kind"]).reversal_interval_mean.agg(["mean", "min", "max"])
    agg = agg.join(rev.add_prefix("rev_").reset_index(drop=True))
    plt = _plt()
    fig, ax = plt.subplots(1, 5, figsize=(20, 4))
    for j, ch in enumerate(CH_THESIS):
        g = tr[tr.C_h_thesis == ch]
        for (kind, _k), h in g.groupby(["kind", "realization"]):
            ax[j].plot(
                h.t_prime,
                h.period,
                ".",
                ms=2,
                color="C0" if kind == "det" else "C3",
                alpha=1 if kind == "det" else 0.4,
            )
        ax[j].set_title(f"C_h = {ch} (f = {ch_fraction(ch):.3g}): period vs t'")
        ax[j].set_xlabel("t'")
    th = THESIS["period_vs_ch"]
    d = agg[agg.kind == "det"]
    s_ = agg[agg.kind == "sto"]
    ax[4].plot(d.C_h_thesis, d["mean"], "o-", color="C0", label="linear det")
    ax[4].errorbar(
        s_.C_h_thesis,
        s_["mean"],
        yerr=[s_["mean"] - s_["min"], s_["max"] - s_["mean"]],
        fmt="s-",
        color="C3",
        capsize=3,
        label=f"linear sto ({n_sto})",
    )
    ax[4].plot(d.C_h_thesis, d["rev_mean"], "+:", color="C0", ms=10, label="linear det, reversals")
    ax[4].plot(s_.C_h_thesis, s_["rev_mean"], "x:", color="C3", ms=8, label="linear sto, reversals")
    ax[4].plot(th["C_h"], th["det"], "o--", color="C0", mfc="none", label="thesis det (IB)")
    ax[4].plot(th["C_h"], th["sto"], "s--", color="C3", mfc="none", label="thesis sto (IB)")
    ax[4].set_xlabel("C_h (thesis unit; here f = 0.9 C_h / 200 of sqrt(Delta/3))")
    ax[4].set_ylabel("period between tension peaks, t'")
    ax[4].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "period_vs_ch.png", dpi=100)
    plt.close(fig)
    return {
        "sizes": {
            "M": M,
            "t_prime_end": tp_end,
            "n_stochastic": n_sto,
            "fractions": [ch_fraction(c) for c in CH_THESIS],
        },
        "timing_s": timing,
        "table": agg.to_dict(orient="records"),
    }


# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------
STUDIES: dict[str, Callable[..., dict[str, Any]]] = {
    "reversal": study_reversal,
    "threshold": study_threshold,
    "mstar-vs-chi": study_mstar,
    "period-vs-ch": study_period,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("study", choices=sorted(STUDIES))
    ap.add_argument("--full", action="store_true", help="bigger sizes (a bigger machine)")
    ap.add_argument(
        "--size",
        choices=sorted(SIZES["reversal"]),
        default=None,
        help="explicit size (toy: the smoke test's; overrides --full)",
    )
    ap.add_argument("--ib", action="store_true", help="add small ibcheck runs where affordable")
    ap.add_argument("--out", type=Path, default=OUT, help=f"output folder (default {OUT})")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    fn = STUDIES[a.study]
    size = a.size or ("full" if a.full else "default")
    kw: dict[str, Any] = {"out": a.out, "size": size}
    if a.study == "reversal":
        kw["ib"] = a.ib
    elif a.ib:
        print(f"--ib: skipped for {a.study} (periodic reversals need ~1e6-1e7 IB steps)")
    payload = fn(**kw)
    payload["wall_time_s"] = time.perf_counter() - t
    payload["size"] = size
    payload["ib_skipped"] = a.ib and a.study != "reversal"
    path = write_json(a.out, a.study, payload)
    print(f"{a.study}: {payload['wall_time_s']:.1f} s -> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
