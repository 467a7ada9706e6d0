"""Diagnostics of a run (docs/model.md section 8; thesis sections 3.2-3.3 and chapter 4).

They work on arrays (t, p) so that `ibcheck` results, whose p_m come from the same geometry
functions, use the same code.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.signal import find_peaks

from modes.geometry import inclination_angle as _incl
from modes.geometry import mode_numbers, shape_from_modes


def dominant_mode(p: np.ndarray, floor: float = 1e-5) -> np.ndarray | float:
    """m* = sum_{m=2}^{N0} m |p_m|^2 / sum_{m=2}^{N0} |p_m|^2 (thesis eq. 3.2), N0 the largest
    m with |p_m| > floor. p: (..., M - 1). NaN where no mode exceeds the floor."""
    p = np.asarray(p)
    m = mode_numbers(p.shape[-1] + 1)
    a = np.abs(p)
    above = a > floor
    # N0 per row: largest m above the floor
    idx = np.where(above, m, 0).max(axis=-1)
    keep = m <= np.asarray(idx)[..., None]
    a2 = np.where(keep, a * a, 0.0)
    num = np.sum(m * a2, axis=-1)
    den = np.sum(a2, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(den > 0, num / den, np.nan)
    return out if out.ndim else float(out)


def t_star(t: np.ndarray, p: np.ndarray, t_reversal: float) -> tuple[float, int]:
    """Time of the smallest |p_2| after the reversal at t_reversal (thesis section 3.2.1).
    Returns (t*, index)."""
    t = np.asarray(t)
    after = np.nonzero(t >= t_reversal)[0]
    if after.size == 0:
        raise ValueError(f"no saved time at or after the reversal t = {t_reversal}")
    a2 = np.abs(np.asarray(p)[after, 0])
    i = int(after[np.argmin(a2)])
    return float(t[i]), i


def inclination(p: np.ndarray, n_phi: int = 256) -> np.ndarray | float:
    """Inclination angle (radians) of the major axis of the gyration tensor of the shape
    reconstructed from its modes (thesis eqs. 3.34-3.35). p: (M - 1,) or (nt, M - 1)."""
    p = np.asarray(p)
    if p.ndim == 1:
        x, y = shape_from_modes(p, n_phi)
        return _incl(x, y)
    return np.array([inclination(q, n_phi) for q in p])


def tension_peak_periods(
    t: np.ndarray, sigma: np.ndarray, prominence: float | None = None
) -> np.ndarray:
    """Intervals between successive peaks of sigma(t) (thesis chapter 4). Peaks by
    scipy.signal.find_peaks with a prominence (default: a tenth of the range of sigma)."""
    sigma = np.asarray(sigma)
    if prominence is None:
        prominence = 0.1 * float(np.ptp(sigma)) if sigma.size else 0.0
    idx, _ = find_peaks(sigma, prominence=prominence)
    return np.diff(np.asarray(t)[idx])


@dataclass(frozen=True)
class Summary:
    """Scalar diagnostics of one run (what `modes demo` writes to summary.json).

    theta: the effective temperature of the run (params.theta with noise on, 0 without);
    theta_scene: the scene's params.theta. delta_drift: relative drift of the conserved
    length (Result.delta_drift), drift_tol: the tolerance it was judged against (None: not
    checked, e.g. at fixed tension). fixman: whether the run added the metric (Fixman) drift
    (Result.info["fixman"]; docs/stochastic.md 1), so whether it sampled the plain constrained
    law (heun/sdeint_strat with it) or the metric-weighted one (without it)."""

    chi: float
    lam: float
    theta: float
    theta_scene: float
    noise: bool
    M: int
    method: str
    dt: float | None
    status: int
    message: str
    t_reversal: float | None
    t_star: float | None
    m_star_at_t_star: float | None
    min_sigma: float
    t_min_sigma: float
    delta0: float
    delta_drift: float
    drift_tol: float | None
    wall_time_s: float | None
    fixman: bool = False

    def to_dict(self) -> dict:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, float) and not math.isfinite(v):
                d[k] = None
        return d


def summarize(result, floor: float = 1e-5) -> Summary:  # noqa: ANN001  (modes.Result)
    sc = result.scene
    rev = result.reversal_times
    t_rev = float(rev[0]) if len(rev) else None
    ts = ms = None
    if t_rev is not None and result.t[-1] >= t_rev:
        ts, i = t_star(result.t, result.p, t_rev)
        ms = float(dominant_mode(result.p[i], floor))
    j = int(np.argmin(result.sigma))
    return Summary(
        chi=float(sc.flow.chi),
        lam=sc.params.lam,
        theta=float(sc.params.theta) if sc.noise else 0.0,
        theta_scene=float(sc.params.theta),
        noise=sc.noise,
        M=sc.M,
        method=result.method,
        dt=result.dt,
        status=result.status,
        message=result.message,
        t_reversal=t_rev,
        t_star=ts,
        m_star_at_t_star=ms,
        min_sigma=float(result.sigma[j]),
        t_min_sigma=float(result.t[j]),
        delta0=float(result.delta[0]),
        delta_drift=result.delta_drift,
        drift_tol=getattr(result, "drift_tol", None),
        wall_time_s=result.info.get("wall_time_s"),
        fixman=bool(result.info.get("fixman", False)),
    )


def t_star_warning(
    t: np.ndarray, p: np.ndarray, t_reversal: float, min_dip: float = 0.1
) -> str | None:
    """Why t* (thesis section 3.2.1, `t_star`) may mean nothing, or None when it is a real dip.

    t* is the time of the smallest |p_2| after the reversal. It marks the wrinkling only when
    |p_2| actually fell there: a warning is returned when that smallest value is at the last
    saved time (|p_2| still falling at t_end, so the run ends before the dip) or when |p_2|
    fell by less than `min_dip` (a fraction) from its value at the reversal, e.g. a run without
    noise or seed, where the length constraint holds |p_2| = sqrt(Delta/3) and nothing dips."""
    ts, i = t_star(t, p, t_reversal)
    t = np.asarray(t)
    a = np.abs(np.asarray(p)[:, 0])
    i0 = int(np.nonzero(t >= t_reversal)[0][0])
    fell = 1.0 - a[i] / a[i0] if a[i0] > 0 else 0.0
    if fell < min_dip:
        return (f"t* = {ts:.4g} means nothing: |p_2| never dipped after the reversal at "
                f"{t_reversal:.4g} (it fell by {100 * fell:.1f} % at most): no wrinkles grew "
                "to take up length (no noise, or a seed damped away before the reversal), or "
                "the run ends too soon; m* there is not the wrinkles' mode")  # fmt: skip
    if i == len(t) - 1:
        return (f"t* = t_end = {ts:.4g}: |p_2| was still falling when the run ended, so the dip "
                "and m* at t* lie beyond t_end; run longer")  # fmt: skip
    return None


def summary_warnings(result) -> list[str]:  # noqa: ANN001  (modes.Result)
    """Warnings for the numbers of `summarize(result)` that mean nothing (t* without a dip)."""
    out = []
    if result.info.get("outside_model"):
        out.append(result.info["outside_model"])
    rev = result.reversal_times
    if len(rev) and result.t[-1] >= rev[0]:
        w = t_star_warning(result.t, result.p, float(rev[0]))
        if w:
            out.append(w)
    return out
