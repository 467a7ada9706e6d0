"""Model no more than a scene needs: the coarsest immersed-boundary grid for a tolerance
(docs/speed_accuracy.md section 5; the error model is the measured table of docs/ibcheck.md 6).

`choose_grid(scene, tol)` -> (n, N, box):

1. A `modes` pilot run gives the modes the scene needs: every m whose share of the excess length
   (m^2 - 1)|p_m|^2 / sum_k (k^2 - 1)|p_k|^2 (docs/model.md 2, "Excess length") reaches
   `content_tol` at some saved time, and the unstable band m^2 < 3/2 - sigma_min of the pilot's
   most negative tension (docs/model.md 4). m_top is the highest of them.
2. The relaxation-rate error of the IB is predicted from the table of docs/ibcheck.md 6 (box 8,
   m = 3..8, h = R/8, R/16, R/32): the kernel error is a function of x = m h alone to ~5 %
   (e.g. m = 3 at h = R/8 and m = 6 at R/16: 12.4 % and 12.6 %; m = 4 at R/16 and m = 8 at
   R/32: 6.4 % and 6.3 %), so the table collapses to one curve err_h(m h), interpolated in
   log-log and extended below m h = 3/32 with the observed order 2 (docs/ibcheck.md 6: "order
   ~1.6 -> 2"). The m = 2 rate also carries the periodic-image error b (R/L)^2, b = 6.1
   (docs/ibcheck.md 6), so a scene that needs m = 2 needs a box L/R >= sqrt(b / tol).
   m >= 3 show no box effect for L >= 8 R (docs/ibcheck.md 6), so 8 R is the smallest box.
3. Over n = 16, 32, ..., n_max (powers of two: the FFT sizes of the table), the smallest n with a
   feasible h, and for it the coarsest h: err_h(m_top h) <= margin * tol and, if m = 2 is needed,
   err_h(2 h) + b (R / (n h))^2 <= margin * tol; h <= R/4 and n h > extent + 8 h (the solver's
   checks, docs/ibcheck.md 2). box = n h.
4. N: the smallest multiple of 8 with node spacing <= node_ratio * h on the initial shape (the
   solver's leak check, docs/ibcheck.md 2) and M = m_top <= N / 4 (docs/ibcheck.md 5).

Steady Stokes always: the solver has no inertia option (docs/ibcheck.md 1).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from modes.scene import FromArray, Scene

# docs/ibcheck.md 6, relaxation-rate table, box 8 (no image effect for m >= 3): |relative error|
TABLE_H: tuple[float, ...] = (0.125, 0.0625, 0.03125)
TABLE_ERR: dict[int, tuple[float, float, float]] = {
    3: (0.124, 0.040, 0.0096),
    4: (0.200, 0.064, 0.0175),
    5: (0.288, 0.093, 0.026),
    6: (0.378, 0.126, 0.037),
    7: (0.471, 0.164, 0.049),
    8: (0.559, 0.203, 0.063),
}
BOX_COEFF_M2 = 6.1  # docs/ibcheck.md 6: m = 2 carries err_box ~ -b (R/L)^2, b ~ 6.1
MIN_BOX = 8.0  # docs/ibcheck.md 6: m >= 3 rates agree between boxes 8, 16, 32 to 1e-5
ORDER_H = 2.0  # docs/ibcheck.md 6: the kernel error falls with h at order ~1.6 -> 2


def _collapsed_curve() -> tuple[np.ndarray, np.ndarray]:
    """(x = m h, err) of the table, sorted, the larger error kept where two m share an x, made
    non-decreasing (a conservative envelope)."""
    pts: dict[float, float] = {}
    for m, errs in TABLE_ERR.items():
        for h, e in zip(TABLE_H, errs, strict=True):
            x = round(m * h, 12)
            pts[x] = max(pts.get(x, 0.0), e)
    x = np.array(sorted(pts))
    e = np.maximum.accumulate(np.array([pts[k] for k in x]))
    return x, e


_X, _E = _collapsed_curve()


def kernel_rate_error(mh: float | np.ndarray) -> float | np.ndarray:
    """Predicted |relative rate error| of mode m at grid spacing h from the kernel width alone, as
    a function of x = m h / R (docs/ibcheck.md 6 table, collapsed; order 2 below the table)."""
    x = np.asarray(mh, dtype=float)
    if np.any(~np.isfinite(x)) or np.any(x <= 0):
        raise ValueError(f"m h must be finite and > 0, got {mh!r}")
    lx, le = np.log(_X), np.log(_E)
    inside = np.exp(np.interp(np.log(x), lx, le))
    below = _E[0] * (x / _X[0]) ** ORDER_H
    slope = (le[-1] - le[-2]) / (lx[-1] - lx[-2])
    above = _E[-1] * (x / _X[-1]) ** slope
    out = np.where(x < _X[0], below, np.where(x > _X[-1], above, inside))
    return float(out) if out.ndim == 0 else out


def predicted_rate_error(m: int, h: float, box: float) -> float:
    """Predicted |relative error| of the IB relaxation rate of mode m (docs/ibcheck.md 6): the
    kernel error err_h(m h), plus b (R/L)^2 for m = 2 (periodic images; m >= 3 have none for
    L >= 8 R). Both errors make the IB slower, so they add."""
    if int(m) != m or m < 2:
        raise ValueError(f"m must be an integer >= 2, got {m!r}")
    if not (math.isfinite(box) and box > 0):
        raise ValueError(f"box must be finite and > 0, got {box!r}")
    e = float(kernel_rate_error(m * h))
    if m == 2:
        e += BOX_COEFF_M2 / box**2
    return e


@dataclass(frozen=True)
class GridPlan:
    """The chosen grid and why: n, N, box, h = box / n; m_top (highest needed mode), needs_m2,
    band_top (top of the pilot's unstable band), shares (max over time of each mode's share of
    the excess length, m = 2..M), predicted rate errors of m_top and of m = 2, the pilot's M."""

    n: int
    N: int
    box: float
    h: float
    tol: float
    m_top: int
    needs_m2: bool
    band_top: int
    predicted_error_top: float
    predicted_error_m2: float
    pilot_M: int
    sigma_min: float
    shares: tuple[float, ...]

    def as_tuple(self) -> tuple[int, int, float]:
        return self.n, self.N, self.box

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def needed_modes(
    scene: Scene, content_tol: float = 0.02, pilot_M: int | None = None, seed: int = 0
) -> tuple[int, bool, int, float, int, tuple[float, ...]]:
    """(m_top, needs_m2, band_top, sigma_min, M, shares) from a `modes` pilot run (rk4, or
    stochastic heun with noise, at `modes.suggest_dt`). M: pilot_M, else scene.M for a
    `FromArray` shape (its length fixes M), else `modes.autotune.choose_M(scene).M`."""
    from modes.autotune import band_top, choose_M
    from modes.solve import simulate, suggest_dt

    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a modes.scene.Scene, got {type(scene).__name__}")
    if abs(scene.params.lam - 1.0) > 1e-12:
        raise ValueError(
            f"scene.params.lam = {scene.params.lam}: ibcheck's single-viscosity FFT Stokes solver "
            "needs viscosity ratio lambda = 1 (docs/ibcheck.md 1)"
        )
    if not (math.isfinite(content_tol) and 0 < content_tol < 1):
        raise ValueError(f"content_tol must be in (0, 1), got {content_tol!r}")
    if pilot_M is not None:
        M = int(pilot_M)
    elif isinstance(scene.shape, FromArray):
        M = scene.M
    else:
        M = max(scene.M, choose_M(scene, seed=seed).M)
    sc = scene.replace(M=M)
    method = "heun" if sc.noise else "rk4"
    r = simulate(sc, method, suggest_dt(sc, method), save_every=10, seed=seed)
    if not r.success:
        raise ValueError(f"the modes pilot run failed (status {r.status}): cannot size the grid")
    m = np.arange(2, M + 1)
    w = (m * m - 1.0) * np.abs(r.p) ** 2  # docs/model.md 2: Delta = sum (m^2 - 1)|p_m|^2
    tot = w.sum(axis=-1, keepdims=True)
    share = np.max(np.where(tot > 0, w / np.where(tot > 0, tot, 1.0), 0.0), axis=0)
    sigma_min = float(np.min(r.sigma))
    band = band_top(sigma_min)  # docs/model.md 4: unstable while m^2 < 3/2 - sigma
    unstable_2 = 4.0 < 1.5 - sigma_min
    big = m[share >= content_tol]
    m_top = int(max(band, big.max() if big.size else 2))
    needs_m2 = bool(share[0] >= content_tol or unstable_2)
    return m_top, needs_m2, band, sigma_min, M, tuple(float(s) for s in share)


def _nodes_for(scene: Scene, h: float, box: float, m_top: int, node_ratio: float) -> int:
    from ibcheck.membrane import edge_lengths
    from ibcheck.solve import initial_nodes

    N = max(16, 8 * math.ceil(4 * m_top / 8))
    while True:
        X, Y = initial_nodes(scene, N, box)
        if float(np.max(edge_lengths(X, Y))) <= node_ratio * h:
            return N
        N += 8


def plan_grid(
    scene: Scene,
    tol: float = 0.02,
    *,
    margin: float = 0.8,
    content_tol: float | None = None,
    node_ratio: float = 0.9,
    n_max: int = 4096,
    pilot_M: int | None = None,
    seed: int = 0,
) -> GridPlan:
    """The coarsest IB grid whose predicted relaxation-rate error is below margin * tol for every
    mode the scene needs (module docstring). content_tol: share of the excess length that makes a
    mode needed (default tol). Raises ValueError if no n <= n_max is enough."""
    if not (isinstance(tol, int | float) and math.isfinite(tol) and 0 < tol < 0.5):
        raise ValueError(f"tol must be in (0, 0.5), got {tol!r}")
    if not 0 < margin <= 1:
        raise ValueError(f"margin must be in (0, 1], got {margin!r}")
    if not 0 < node_ratio <= 1:
        raise ValueError(f"node_ratio must be in (0, 1] (node spacing <= h), got {node_ratio!r}")
    m_top, needs_m2, band, smin, M, shares = needed_modes(
        scene, content_tol if content_tol is not None else tol, pilot_M, seed
    )
    n, N, box_, h = grid_for_mode(
        scene, m_top, tol, needs_m2=needs_m2, margin=margin, node_ratio=node_ratio, n_max=n_max
    )
    return GridPlan(
        n=n,
        N=N,
        box=box_,
        h=h,
        tol=float(tol),
        m_top=m_top,
        needs_m2=needs_m2,
        band_top=band,
        predicted_error_top=predicted_rate_error(m_top, h, box_),
        predicted_error_m2=predicted_rate_error(2, h, box_),
        pilot_M=M,
        sigma_min=smin,
        shares=shares,
    )


def grid_for_mode(
    scene: Scene,
    m_top: int,
    tol: float,
    *,
    needs_m2: bool = False,
    margin: float = 0.8,
    node_ratio: float = 0.9,
    n_max: int = 4096,
) -> tuple[int, int, float, float]:
    """(n, N, box, h): steps 3-4 of the module docstring for a given highest mode m_top (and
    m = 2 with its image error if needs_m2), without the pilot run of `needed_modes`: the
    coarsest grid whose predicted relaxation-rate error of m_top is <= margin * tol. `plan_grid`
    calls it with the pilot's m_top; `ibcheck.plan` with the linear model's m* at t*.
    Raises ValueError if no n <= n_max is enough."""
    if not (isinstance(tol, int | float) and math.isfinite(tol) and 0 < tol < 0.5):
        raise ValueError(f"tol must be in (0, 0.5), got {tol!r}")
    if int(m_top) != m_top or m_top < 2:
        raise ValueError(f"m_top must be an integer >= 2, got {m_top!r}")
    if not 0 < margin <= 1:
        raise ValueError(f"margin must be in (0, 1], got {margin!r}")
    if not 0 < node_ratio <= 1:
        raise ValueError(f"node_ratio must be in (0, 1] (node spacing <= h), got {node_ratio!r}")
    m_top = int(m_top)
    budget = margin * tol
    from ibcheck.solve import initial_nodes

    X0, Y0 = initial_nodes(scene, 512, 0.0)  # the initial shape at area pi (R0 = 1)
    extent = float(max(np.ptp(X0), np.ptp(Y0)))
    hs = np.geomspace(0.25, 1e-4, 2000)
    ok_top = kernel_rate_error(m_top * hs) <= budget
    n = 16
    while n <= n_max:
        box = n * hs
        ok = ok_top & (box >= MIN_BOX) & (box > extent + 9 * hs)
        if needs_m2:
            ok &= kernel_rate_error(2 * hs) + BOX_COEFF_M2 / box**2 <= budget
        if np.any(ok):
            h = float(hs[np.argmax(ok)])  # hs decreasing: the first feasible is the coarsest
            box_ = n * h
            return n, _nodes_for(scene, h, box_, m_top, node_ratio), box_, h
        n *= 2
    raise ValueError(
        f"no grid with n <= n_max = {n_max} reaches tol = {tol} for m_top = {m_top}"
        f"{' and m = 2' if needs_m2 else ''}; raise n_max or tol"
    )


def choose_grid(scene: Scene, tol: float = 0.02, **kw: Any) -> tuple[int, int, float]:
    """(n, N, box) of `plan_grid(scene, tol, **kw)`: pass them to `ibcheck.simulate` (dt = None
    keeps the solver's stable-step estimate, docs/ibcheck.md 3). The IB extracts modes up to
    min(scene.M, N // 4) (docs/ibcheck.md 5): keep scene.M (or IBSettings.M) >= m_top."""
    return plan_grid(scene, tol, **kw).as_tuple()
