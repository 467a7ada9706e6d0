"""Model no more than a scene needs: choose the number of modes, and the method and step for a
requested tolerance (docs/performance.md section "Model no more than a scene needs").

`choose_M`: from the most negative tension a pilot run reaches, the unstable band
m^2 < 3/2 - sigma (docs/model.md 4) must fit with a margin, and the excess length held in the
top quarter of the modes must be a small fraction of Delta (a spectral tail criterion);
otherwise M is doubled and the pilot repeated.

`choose_method`: for each candidate scheme, halve dt until the Richardson estimate of the
run's error, |p_dt - p_dt/2| / (1 - 2^-order) relative to max|p|, is below `tol`; time the
accepted run and pick the cheapest. Deterministic scenes only.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from modes.flows import ThresholdReversal
from modes.integrators import get_scheme
from modes.result import Result
from modes.scene import Scene
from modes.solve import simulate, suggest_dt


@dataclass(frozen=True)
class MChoice:
    M: int
    sigma_min: float
    band_top: int
    tail_fraction: float
    history: tuple[dict[str, Any], ...] = field(default_factory=tuple)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def band_top(sigma_min: float) -> int:
    """Largest unstable mode, m^2 < 3/2 - sigma (docs/model.md 4); 2 if none is unstable."""
    return max(2, int(math.floor(math.sqrt(max(1.5 - sigma_min, 0.0)) - 1e-12)))


def tail_fraction(p: np.ndarray) -> float:
    """max over time of sum_{m > 3M/4} (m^2 - 1)|p_m|^2 / sum_m (m^2 - 1)|p_m|^2."""
    M = p.shape[-1] + 1
    m = np.arange(2, M + 1)
    w = (m * m - 1.0) * np.abs(p) ** 2
    top = m > 0.75 * M
    return float(np.max(w[..., top].sum(-1) / w.sum(-1)))


def choose_M(
    scene: Scene,
    tol: float = 1e-3,
    M_start: int = 16,
    M_max: int = 512,
    margin: float = 1.25,
    seed: int = 0,
) -> MChoice:
    """Smallest M (doubling from M_start) whose pilot run has its unstable band inside
    M / margin and a tail fraction below tol. Pilot: rk4 (or stochastic heun with noise) at
    the suggested step. Raises if M_max is not enough."""
    M = max(3, int(M_start))
    hist = []
    while True:
        sc = scene.replace(M=M)
        method = "heun" if sc.noise else "rk4"
        r = simulate(sc, method, suggest_dt(sc, method), save_every=10, seed=seed)
        smin = float(np.min(r.sigma)) if r.success else -math.inf
        band = band_top(smin)
        tail = tail_fraction(r.p) if r.success else 1.0
        ok = r.success and band * margin <= M and tail < tol
        hist.append({"M": M, "sigma_min": smin, "band_top": band, "tail": tail,
                     "status": r.status})  # fmt: skip
        if ok:
            return MChoice(M, smin, band, tail, tuple(hist))
        if M >= M_max:
            raise ValueError(f"choose_M: M_max = {M_max} is not enough (last pilot: {hist[-1]})")
        need = int(math.ceil(band * margin)) + 2 if math.isfinite(smin) else 2 * M
        # the band alone is short: go to what it needs; a heavy tail: double
        M = min(M_max, need if (tail < tol and r.success) else max(2 * M, need))


@dataclass(frozen=True)
class MethodChoice:
    method: str
    dt: float
    estimated_error: float
    wall_s: float
    candidates: tuple[dict[str, Any], ...]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _effective_order(scene: Scene, order: int, n: int) -> int:
    """The order the run can show: threshold reversals are located by linear interpolation
    (second order, modes/_kernels.py); a known reversal off the step grid makes it first
    order."""
    if isinstance(scene.flow, ThresholdReversal):
        return min(order, 2)
    dt = scene.t_end / n
    for tr in scene.flow.known_reversals(scene.t_end):
        if abs(tr / dt - round(tr / dt)) > 1e-6:
            return 1
    return order


def choose_method(
    scene: Scene,
    tol: float,
    candidates: tuple[str, ...] = ("rk2", "rk4", "etd2"),
    n_save: int = 50,
    max_halvings: int = 14,
) -> MethodChoice:
    """The cheapest candidate (wall time of the accepted run) whose Richardson error estimate
    is below tol (relative max-norm over n_save saved states)."""
    if scene.noise:
        raise ValueError("choose_method handles deterministic scenes only (noise is on)")
    if not tol > 0:
        raise ValueError(f"tol must be > 0, got {tol!r}")
    rows = []
    for name in candidates:
        s = get_scheme(name)
        dt0 = suggest_dt(scene, name) if s.explicit else scene.t_end / n_save
        n = n_save * max(1, int(math.ceil(scene.t_end / (dt0 * n_save))))
        prev = simulate(scene, name, scene.t_end / n, save_every=n // n_save)
        accepted = None
        for _ in range(max_halvings):
            n2 = 2 * n
            nxt = simulate(scene, name, scene.t_end / n2, save_every=n2 // n_save)
            if prev.success and nxt.success and prev.p.shape == nxt.p.shape:
                est = _rel(prev.p, nxt.p) / (1.0 - 2.0 ** (-_effective_order(scene, s.order, n)))
                if est < tol:
                    walls = []
                    for _rep in range(3):  # best of three: the machine is shared
                        t0 = time.perf_counter()
                        simulate(scene, name, scene.t_end / n, save_every=n // n_save)
                        walls.append(time.perf_counter() - t0)
                    accepted = {"method": name, "dt": scene.t_end / n, "est": est,
                                "wall_s": min(walls)}  # fmt: skip
                    break
            prev, n = nxt, n2
        rows.append(accepted or {"method": name, "dt": None, "est": None, "wall_s": math.inf})
    ok = [r for r in rows if r["dt"] is not None]
    if not ok:
        raise ValueError(f"no candidate reached tol = {tol} within {max_halvings} halvings")
    best = min(ok, key=lambda r: r["wall_s"])
    return MethodChoice(best["method"], best["dt"], best["est"], best["wall_s"], tuple(rows))


def simulate_auto(scene: Scene, tol: float = 1e-4, *, auto_M: bool = False, **kw: Any) -> Result:
    """Choose M (optional) and the method/dt for tol, run, and record the choices in
    result.info['auto']."""
    info: dict[str, Any] = {}
    if auto_M:
        mc = choose_M(scene)
        scene = scene.replace(M=mc.M)
        info["M"] = mc.to_dict()
    ch = choose_method(scene, tol)
    n_save = 50
    r = simulate(scene, ch.method, ch.dt, save_every=max(1, round(scene.t_end / ch.dt) // n_save),
                 **kw)  # fmt: skip
    info["method"] = ch.to_dict()
    r.info["auto"] = info
    return r
