"""Time steppers of bicheck: a registry of semi-implicit schemes that declare their order
(docs/bicheck.md 4; tests/test_bi_schemes.py fits every scheme's order from measured errors).

Both treat the bending, the tension and the applied flow implicitly at the new positions and
lag the geometry (the layer potentials, d/ds, the tangent) to an explicit extrapolation X*
(Veerapaneni, Gueyffier, Zorin & Biros 2009, section 3.3; docs/bicheck.md 4):

- "euler": IMEX Euler, xi - X^n = dt v, X* = X^n. Order 1.
- "bdf2": IMEX BDF2 with variable steps (ratio w = dt_n / dt_{n-1}),
  ((1 + 2w) / (1 + w)) xi - (1 + w) X^n + (w^2 / (1 + w)) X^{n-1} = dt v,
  X* = (1 + w) X^n - w X^{n-1}. Order 2; zero-stable for w < 1 + sqrt 2, so steps at most
  double.

A (re)start -- the first step and the first steps after a discontinuity of the flow (a
reversal) -- has no smooth history: it is a Richardson-extrapolated IMEX Euler step
(2 X_{dt/2, dt/2} - X_dt, local error O(dt^3)), `restart_steps` of them (one for euler, two
for bdf2, so that the error estimate of the next step has smooth history points).

Local error estimates (docs/bicheck.md 4.3), in R0 (max over nodes of the position error):
euler: (dt^2 / 2) |X''| ~ dt^2 |X[t_{n+1}, t_n, t_{n-1}]| (second divided difference);
bdf2: the leading term of the variable-step BDF2 truncation error,
(1/6) (1 + w)^2 / (w (1 + 2w)) dt^3 |X'''|, with X''' ~ 6 X[t_{n+1}, .., t_{n-2}];
restart steps: |X_{dt/2, dt/2} - X_dt| (the error of the un-extrapolated pair: conservative).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SchemeInfo:
    """What a scheme declares: its name, order in dt, how many Richardson-Euler steps start it
    (and restart it after a flow discontinuity), and one line of description."""

    name: str
    order: int
    restart_steps: int
    description: str


SCHEMES: dict[str, SchemeInfo] = {
    "euler": SchemeInfo("euler", 1, 1, "IMEX Euler: bending, tension, flow implicit; geometry "
                        "at X^n (docs/bicheck.md 4.1)"),
    "bdf2": SchemeInfo("bdf2", 2, 2, "IMEX BDF2, variable step: bending, tension, flow "
                       "implicit; geometry extrapolated (docs/bicheck.md 4.2)"),
}  # fmt: skip


def check_scheme(name: str) -> SchemeInfo:
    if name not in SCHEMES:
        raise ValueError(f"scheme must be one of {sorted(SCHEMES)}, got {name!r}")
    return SCHEMES[name]


def coefficients(
    scheme: str, X: np.ndarray, hist: list[tuple[float, np.ndarray]], t: float, dt: float
) -> tuple[float, np.ndarray, np.ndarray]:
    """(a, b, X*) of a step from (t, X) of size dt: xi = (b + dt v) / a, geometry at X*.
    hist: earlier (time, positions), newest first (docs/bicheck.md 4.1-4.2)."""
    if scheme == "euler" or not hist:
        return 1.0, X, X
    t1, X1 = hist[0]
    w = dt / (t - t1)
    a = (1.0 + 2.0 * w) / (1.0 + w)
    b = (1.0 + w) * X - (w * w / (1.0 + w)) * X1
    Xs = (1.0 + w) * X - w * X1
    return a, b, Xs


def _divided(ts: list[float], Xs: list[np.ndarray]) -> np.ndarray:
    """The highest divided difference X[t_0, .., t_k]."""
    d = [x.copy() for x in Xs]
    k = len(ts)
    for lev in range(1, k):
        d = [(d[i] - d[i + 1]) / (ts[i] - ts[i + lev]) for i in range(k - lev)]
    return d[0]


def _pos_norm(dX: np.ndarray) -> float:
    N = dX.size // 2
    return float(np.max(np.hypot(dX[:N], dX[N:])))


def local_error_vector(
    scheme: str, t_new: float, xi: np.ndarray, t: float, X: np.ndarray,
    hist: list[tuple[float, np.ndarray]],
) -> np.ndarray | None:  # fmt: skip
    """The scheme's estimate of the local error of each coordinate of the step (t, X) ->
    (t_new, xi) (module doc); None when the history is too short (never after the restart
    steps)."""
    dt = t_new - t
    if scheme == "euler":
        if len(hist) < 1:
            return None
        return dt * dt * _divided([t_new, t, hist[0][0]], [xi, X, hist[0][1]])
    if len(hist) < 2:
        return None
    w = dt / (t - hist[0][0])
    dd = _divided([t_new, t, hist[0][0], hist[1][0]], [xi, X, hist[0][1], hist[1][1]])
    return (1.0 + w) ** 2 / (w * (1.0 + 2.0 * w)) * dt**3 * dd


def local_error(
    scheme: str, t_new: float, xi: np.ndarray, t: float, X: np.ndarray,
    hist: list[tuple[float, np.ndarray]],
) -> float:  # fmt: skip
    """max over the nodes of |local_error_vector| (R0); NaN without enough history."""
    e = local_error_vector(scheme, t_new, xi, t, X, hist)
    return float("nan") if e is None else _pos_norm(e)


def coefficient_sizes(X: np.ndarray) -> np.ndarray:
    """|z_k| / N: the moduli of the Fourier coefficients of the curve z = x + i y of positions X
    (2N: [x, y]), the sizes `mode_ratio` measures errors against (docs/bicheck.md 4.3)."""
    N = X.size // 2
    return np.abs(np.fft.fft(X[:N] + 1j * X[N:])) / N


def mode_ratio(
    err: np.ndarray, xi: np.ndarray, rtol: float, atol: float,
    others: tuple[np.ndarray, ...] = (), sizes: tuple[np.ndarray, ...] = (),
) -> float:  # fmt: skip
    """max_k |e_k| / (atol + rtol s_k): the error of every Fourier coefficient z_k of the curve
    z = x + i y relative to that coefficient's size (docs/bicheck.md 4.3), so that small
    growing modes are resolved relative to their own size. s_k = max |z_k| over xi and the
    curves `others` (the states the error estimate is formed from): a coefficient passing
    through zero inside the stencil (a harmonic changing sign as the shape turns over) keeps
    the size it had, instead of a tolerance that collapses to atol at the crossing. sizes:
    `coefficient_sizes` of further states, already computed (a run computes them once per
    accepted state; the same numbers as passing those states in `others`)."""
    N = xi.size // 2
    ek = np.abs(np.fft.fft(err[:N] + 1j * err[N:])) / N
    zk = coefficient_sizes(xi)
    for X in others:
        zk = np.maximum(zk, coefficient_sizes(X))
    for z in sizes:
        zk = np.maximum(zk, z)
    return float(np.max(ek / (atol + rtol * zk)))
