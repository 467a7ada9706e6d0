"""Permeation physics of the immersed-boundary solver (docs/ibcheck_permeable.md).

The permeation velocity and noise are terms of `ibcheck.dynamics.Dynamics`; this module holds
their kernels and the osmotic-pressure helpers, and imports nothing else of ibcheck.

Node velocity (docs/ibcheck_permeable.md 1; docs/permeable.md 8; docs/model.md 6):

    dX_i/dt = J(X) G S(X) F + u_inf(X_i, t) + V_perm,i
    V_perm,i = psi [ (F_i . n_i) / ds_i - Pi(t, A) ] n_i          ("normal", the default)
    V_perm,i = psi [  F_i / ds_i        - Pi(t, A)   n_i ]        ("full", thesis eq. 5.4)

F_i is the nodal membrane force (springs + bending, the force that is spread to the fluid),
so F_i / ds_i is the force density; Pi > 0 pushes inward and drives permeation only (it is
not spread to the fluid). n_i is the outward unit normal of the chord X_{i+1} - X_{i-1} and
ds_i = |X_{i+1} - X_{i-1}| / 2, so that n_i ds_i = grad_{X_i} A exactly (A the polygon area):
the osmotic nodal force -Pi n_i ds_i is -Pi grad A, and the permeation flux changes the
area by exactly sum_i n_i ds_i . V_perm,i. The tangential part of the "full" option then
contributes nothing to dA/dt (docs/ibcheck_permeable.md 2).

Thermal noise (docs/ibcheck_permeable.md 3): the permeation is an extra mobility
P_ii = (psi / ds_i) n_i n_i^T ("full": (psi / ds_i) I) acting on the nodal force, so
fluctuation-dissipation adds the independent per-node noise sqrt(2 kT psi / ds_i) dW_i n_i
(dW_i scalar; "full": a 2-vector). P_ii depends on X_{i-1}, X_{i+1} only, never on X_i, so
div_X P = 0 and Ito = Stratonovich: no drift correction. In the midpoint rule of
ibcheck/schemes.py the increments are used as the fluid's: B1 over dt/2 in the half step, B1 + B2
in the whole step.

Units (docs/permeable.md 1, 8): kappa = eta = R0 = 1, so psi = psi_hat0 = eta_out psi / R0
(scene.params.psi) and Pi = Pi_hat0 = Pi R0^3 / kappa (scene.osmosis). The initial polygon
has area pi (ibcheck.solve.initial_nodes), so rho = R / R0 = sqrt(A / pi) for the van 't
Hoff law Pi = c_out - c_in0 / rho^2 (modes/osmosis.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from modes.osmosis import OsmoticLaw
from modes.scene import Scene

PERMEATION = ("normal", "full")


@njit(cache=True)
def chord_frame(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(nx, ny, ds): outward unit normal of the chord X_{i+1} - X_{i-1} (counter-clockwise
    nodes) and ds_i = |X_{i+1} - X_{i-1}| / 2, so that (nx, ny) ds = grad_{X_i} A of the
    polygon area (shoelace formula)."""
    N = X.shape[0]
    nx = np.empty(N)
    ny = np.empty(N)
    ds = np.empty(N)
    for i in range(N):
        a = (i - 1) % N
        b = (i + 1) % N
        tx = X[b] - X[a]
        ty = Y[b] - Y[a]
        le = math.sqrt(tx * tx + ty * ty)
        nx[i] = ty / le
        ny[i] = -tx / le
        ds[i] = 0.5 * le
    return nx, ny, ds


@njit(cache=True)
def permeation_velocity(
    X: np.ndarray,
    Y: np.ndarray,
    FX: np.ndarray,
    FY: np.ndarray,
    psi: float,
    Pi: float,
    full: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """V_perm of the module docstring: psi [(F.n)/ds - Pi] n (full=False) or
    psi [F/ds - Pi n] (full=True, thesis eq. 5.4 with the whole force vector)."""
    nx, ny, ds = chord_frame(X, Y)
    N = X.shape[0]
    VX = np.empty(N)
    VY = np.empty(N)
    for i in range(N):
        if full:
            VX[i] = psi * (FX[i] / ds[i] - Pi * nx[i])
            VY[i] = psi * (FY[i] / ds[i] - Pi * ny[i])
        else:
            fn = (FX[i] * nx[i] + FY[i] * ny[i]) / ds[i] - Pi
            VX[i] = psi * fn * nx[i]
            VY[i] = psi * fn * ny[i]
    return VX, VY


@njit(cache=True)
def permeation_noise(
    X: np.ndarray, Y: np.ndarray, z: np.ndarray, amp: float, full: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Displacement sqrt(2 kT psi / ds_i) z_i n_i (full: sqrt(2 kT psi / ds_i) (z_x, z_y)) for
    Brownian increments z (shape (1, N) or (2, N)); amp = sqrt(2 kT psi)."""
    nx, ny, ds = chord_frame(X, Y)
    N = X.shape[0]
    DX = np.empty(N)
    DY = np.empty(N)
    for i in range(N):
        b = amp / math.sqrt(ds[i])
        if full:
            DX[i] = b * z[0, i]
            DY[i] = b * z[1, i]
        else:
            DX[i] = b * z[0, i] * nx[i]
            DY[i] = b * z[0, i] * ny[i]
    return DX, DY


def polygon_area(X: np.ndarray, Y: np.ndarray) -> float:
    """|A| of the node polygon (shoelace)."""
    return abs(0.5 * float(np.sum(X * np.roll(Y, -1) - np.roll(X, -1) * Y)))


def osmotic_pressure(law: OsmoticLaw | None, t: float, area: float) -> float:
    """Pi_hat0 (kappa / R0^3) at time t and polygon area A, rho = sqrt(A / pi) (A0 = pi)."""
    if law is None:
        return 0.0
    return float(law.pi_at(t, math.sqrt(area / math.pi)))


def osmotic_tension_scale(scene: Scene, p2: float, delta0: float) -> float:
    """|sigma_hat| the springs must carry at the start of an osmotic run: the length-constraint
    tension of docs/model.md 6, sigma_hat ~ -P Pi / (P + 2B), with P = psi (2 pi - Delta),
    B = (m^2 - 1)^2 (beta_2 + psi) |p_2|^2 of m = 2 only (lambda = 1, beta_2 = 1/6), Pi the
    initial pressure. Used only to choose the spring constant (ibcheck.solve.spring_constant)."""
    psi = scene.params.psi
    if psi <= 0.0 or scene.osmosis is None:
        return 0.0
    Pi = max(osmotic_pressure(scene.osmosis, 0.0, math.pi), 0.0)
    P = psi * (2.0 * math.pi - delta0)
    B = 9.0 * (1.0 / 6.0 + psi) * p2 * p2
    return Pi * P / (P + 2.0 * B)


def check_permeation(scene: Scene, permeation: str) -> None:
    """ValueError naming the argument (docs/ibcheck_permeable.md 5)."""
    if permeation not in PERMEATION:
        raise ValueError(f"permeation must be one of {PERMEATION}, got {permeation!r}")
    if not isinstance(scene, Scene):
        raise ValueError(f"scene must be a modes.scene.Scene, got {type(scene).__name__}")
    psi = float(scene.params.psi)
    if not math.isfinite(psi) or psi < 0.0:
        raise ValueError(f"scene.params.psi (permeability psi_hat0) must be >= 0, got {psi!r}")
    if scene.osmosis is not None and not isinstance(scene.osmosis, OsmoticLaw):
        raise ValueError(f"scene.osmosis must be a modes.osmosis law, got {scene.osmosis!r}")
