"""The equation of motion of the IB membrane nodes: its terms, not its time stepping
(docs/ibcheck.md 3; docs/ibcheck_permeable.md 1).

    dX/dt = J(X) G [S(X) F(X) + u_th] + u_inf(X, t) + V_perm(X, t) + (permeation noise)

- fluid: the IB mobility J G S on the nodal spring + bending force F (thesis eq. 2.18-2.20,
  A.7-A.11) and the thermal grid velocity u_th (docs/ibcheck.md 4; ibcheck/fluid.py);
- applied flow: u_inf = gamma_dot (x - x_c, -(y - y_c)) about the box centre,
  gamma_dot = chi (1 + lambda) / sqrt(2 pi) (docs/model.md "Applied flow");
- permeation (only when scene.params.psi > 0): V_perm = psi [(F.n)/ds - Pi] n ("normal") or
  psi [F/ds - Pi n] ("full", thesis eq. 5.4), with the independent per-node noise
  sqrt(2 kT psi / ds) dW n (ibcheck/permeation.py; docs/ibcheck_permeable.md 1-3).
A time-stepping scheme (ibcheck/schemes.py) calls `drift` and `perm_displacement` and draws
the noise with `grid_noise` / `perm_increments`; `fluid=False` drops the fluid (permeation and
applied flow only). At psi = 0 every permeation term is skipped, not multiplied by zero.
"""

from __future__ import annotations

import math

import numpy as np

from ibcheck.fluid import PeriodicStokes, _fill_normals
from ibcheck.images import FreeSpaceStokes, NoisyImageCorrection, correction, image_setup
from ibcheck.kernel import interpolate, spread
from ibcheck.membrane import edge_lengths, membrane_forces
from ibcheck.permeation import (
    osmotic_pressure,
    permeation_noise,
    permeation_velocity,
    polygon_area,
)
from modes.scene import Scene

SQRT2PI = math.sqrt(2.0 * math.pi)
KAPPA = 1.0
ETA = 1.0


class Dynamics:
    """The terms of one run's node velocity (module docstring) at fixed numerical settings:
    grid n x n of side `box`, spring rest length dL and constant k_s, noise_substeps, FFT
    workers, permeation kind and whether the fluid is present."""

    def __init__(
        self,
        scene: Scene,
        n: int,
        box: float,
        dL: float,
        k_s: float,
        noise_substeps: int = 1,
        fft_workers: int = 1,
        permeation: str = "normal",
        fluid: bool = True,
        images: str = "periodic",
        noise_draw: str = "grid",
        area_correction: str = "none",
    ) -> None:
        self.n, self.L = int(n), float(box)
        self.h = self.L / self.n
        self.fluid = PeriodicStokes(self.n, self.L, ETA, workers=fft_workers)
        self.dL, self.k_s = dL, k_s
        self.lam = scene.params.lam
        self.kT = scene.params.theta if scene.noise else 0.0
        self.centre = 0.5 * self.L
        self.K = int(noise_substeps)
        self.psi = float(scene.params.psi)
        self.law = scene.osmosis
        self.full = permeation == "full"
        self.with_fluid = bool(fluid)
        # periodic images (docs/ibcheck.md 10): "corrected" adds images.correction of the
        # spread nodal forces after interpolation; "free" replaces the periodic solve
        self.images = images
        self.img = image_setup(self.L, ETA) if images == "corrected" else None
        self.free = FreeSpaceStokes(self.n, self.L, ETA) if images == "free" else None
        # the explicit midpoint rule's noise draw (docs/ibcheck.md 4): "grid" (4 n^2 normals +
        # 2 forward rfft2, the draw of every result before issue 20) or "fourier"
        # (PeriodicStokes.increments_hat: the same distribution, half the normals, no FFT)
        self.noise_draw = noise_draw
        self._wbuf: tuple[np.ndarray, np.ndarray] | None = None
        self._whbuf: np.ndarray | None = None
        # the area projection of noisy runs (docs/ibcheck.md 4b): after each step the polygon is
        # dilated about its area centroid, to its initial area `area_ref` ("area": the
        # impermeable membrane's constraint; removes the stochastic schemes' time-step bias
        # and the thermal random walk of the IB's spatial leakage) or so that its area changes
        # by the step's quadrature of the continuous IB's area rate grad A(X) . U(X) ("flux":
        # the time-step bias only). Off for permeable runs (their area changes through the
        # membrane), without the fluid and without noise
        on = self.kT > 0.0 and self.psi == 0.0 and self.with_fluid
        self.area_fix = area_correction if on and area_correction != "none" else None
        self.area_ref = math.nan
        # images="corrected" with noise: the FDT-consistent form (docs/ibcheck.md 10.8), built
        # on the initial nodes by `setup_noisy_images`
        self.nimg: NoisyImageCorrection | None = None

    def setup_noisy_images(self, X: np.ndarray, Y: np.ndarray) -> None:
        """With images="corrected" and noise: drift and noise through the same corrected
        mobility (ibcheck.images.NoisyImageCorrection on the initial nodes X, Y)."""
        if self.img is not None and self.kT > 0.0 and self.with_fluid:
            self.nimg = NoisyImageCorrection(self.fluid, self.img, X, Y)

    def begin_step(self, X: np.ndarray, Y: np.ndarray) -> None:
        """Called by the schemes before a step's noise is drawn: re-centres the noisy image
        correction's window when the vesicle has drifted (NoisyImageCorrection.check)."""
        if self.nimg is not None:
            self.nimg.check(X, Y)

    # ---- forces and the fluid ---------------------------------------------------------------
    def forces(self, X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nodal spring + bending force (docs/ibcheck.md 2; thesis eq. A.7-A.11)."""
        return membrane_forces(X, Y, self.dL, self.k_s, KAPPA, True)

    def mobility(
        self, X: np.ndarray, Y: np.ndarray, FX: np.ndarray, FY: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """J G S F: node velocities of nodal forces F (thesis eq. 2.19-2.20), periodic."""
        return self.fluid.velocity(X, Y, FX, FY)

    def velocity(
        self, X: np.ndarray, Y: np.ndarray, chi: float, wh: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fluid velocity J (G S F + wh) of the membrane force plus the applied flow (one fused
        pass, ibcheck/fluid.py PeriodicStokes.velocity), with the image correction if set."""
        FX, FY = self.forces(X, Y)
        if self.free is not None:  # free-space reference solve (deterministic only)
            f = spread(X, Y, FX, FY, self.n, self.h)
            UX, UY = interpolate(self.free.solve(f), X, Y, self.h)
        else:
            UX, UY = self.fluid.velocity(X, Y, FX, FY, wh)
        if self.nimg is not None:  # the images of F, FDT-consistent with the filtered noise
            CX, CY = self.nimg.drift(X, Y, FX, FY)
            UX, UY = UX + CX, UY + CY
        elif self.img is not None:  # remove the periodic images of F
            CX, CY = correction(X, Y, FX, FY, self.img)
            UX, UY = UX + CX, UY + CY
        if chi != 0.0:
            # applied flow, docs/model.md "Applied flow": gamma_dot = chi (1 + lam) / sqrt(2 pi)
            g = chi * (1.0 + self.lam) / SQRT2PI
            UX = UX + g * (X - self.centre)
            UY = UY - g * (Y - self.centre)
        return UX, UY

    # ---- permeation -------------------------------------------------------------------------
    def pressure(self, t: float, X: np.ndarray, Y: np.ndarray) -> float:
        """Osmotic pressure Pi_hat0 at time t and the polygon's area (ibcheck/permeation.py)."""
        return osmotic_pressure(self.law, t, polygon_area(X, Y))

    def perm(self, X: np.ndarray, Y: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """V_perm (docs/ibcheck_permeable.md 1)."""
        FX, FY = self.forces(X, Y)
        return permeation_velocity(X, Y, FX, FY, self.psi, self.pressure(t, X, Y), self.full)

    def drift(
        self, X: np.ndarray, Y: np.ndarray, t: float, chi: float, wh: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fluid (+ thermal grid velocity wh) + applied flow + permeation velocity."""
        if self.with_fluid:
            UX, UY = self.velocity(X, Y, chi, wh)
        else:
            g = chi * (1.0 + self.lam) / SQRT2PI
            UX, UY = g * (X - self.centre), -g * (Y - self.centre)
        if self.psi > 0.0:
            VX, VY = self.perm(X, Y, t)
            UX, UY = UX + VX, UY + VY
        return UX, UY

    # ---- noise ------------------------------------------------------------------------------
    def grid_noise(
        self, rng: np.random.Generator, dt: float
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Transformed thermal grid velocities (w1, w2) of one step: w1 from the Brownian
        increment B1 over the first half step, w2 from B1 + B2 over the whole step,
        w = sqrt(2 kT) G^{1/2} B / (h dt_stage) (docs/ibcheck.md 4). (None, None) without noise
        or without the fluid."""
        if self.kT <= 0.0 or not self.with_fluid:
            return None, None
        if self.noise_draw == "fourier":
            # into arrays kept across steps (a step uses its w1, w2 before the next draw)
            if self._wbuf is None:
                shape = (2, self.n, self.fluid.m)
                self._wbuf = (np.empty(shape, dtype=complex), np.empty(shape, dtype=complex))
            w1, w2 = self.fluid.increments_hat(rng, self.kT, dt, self.K, out=self._wbuf)
            if self.nimg is not None:
                w1, w2 = self.nimg.filter(w1), self.nimg.filter(w2)
            return w1, w2
        K, n = self.K, self.n
        if isinstance(rng, np.random.Generator):  # the same normals, drawn by numba into the
            # fluid's workspace (ibcheck.fluid._fill_normals, PeriodicStokes.workspace)
            xi = self.fluid.workspace(((2 * K, 2, n, n), np.float64))[0]
            _fill_normals(rng, xi.reshape(-1), np.empty(0))
        else:
            xi = rng.standard_normal((2 * K, 2, n, n))
        sc = math.sqrt(0.5 * dt / K)
        b1 = self.fluid.fft(xi[:K].sum(axis=0) * sc)
        b2 = self.fluid.fft(xi[K:].sum(axis=0) * sc)
        amp = math.sqrt(2.0 * self.kT) / self.h
        w1 = self.fluid.apply_sqrtG(b1) * (amp / (0.5 * dt))
        w2 = self.fluid.apply_sqrtG(b1 + b2) * (amp / dt)
        if self.nimg is not None:
            w1, w2 = self.nimg.filter(w1), self.nimg.filter(w2)
        return w1, w2

    def whole_step_noise(self, rng: np.random.Generator, dt: float) -> np.ndarray | None:
        """Transformed thermal grid velocity of one whole-step Brownian increment B (variance
        dt per grid point and component), w = sqrt(2 kT) G^{1/2} B / (h dt), drawn directly as
        Fourier coefficients (PeriodicStokes.noise_hat: same distribution as the grid draw of
        `grid_noise`'s w2, half the normals, no forward FFT; docs/performance.md IB 2). None
        without noise or without the fluid."""
        if self.kT <= 0.0 or not self.with_fluid:
            return None
        if self._whbuf is None:  # kept across steps (a step uses its w before the next draw)
            self._whbuf = np.empty((2, self.n, self.fluid.m), dtype=complex)
        amp = math.sqrt(2.0 * self.kT) / (self.h * math.sqrt(dt))
        w = self.fluid.noise_hat(rng, amp, out=self._whbuf)
        return w if self.nimg is None else self.nimg.filter(w)

    def perm_increments(
        self, rng: np.random.Generator, dt: float, N: int
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Brownian increments (B1 over dt/2, B2 over the second half) of the permeation
        noise, each the sum of noise_substeps finer ones (as the fluid's)."""
        if self.kT <= 0.0 or self.psi <= 0.0:
            return None, None
        K = self.K
        xi = rng.standard_normal((2 * K, 2 if self.full else 1, N))
        sc = math.sqrt(0.5 * dt / K)
        return xi[:K].sum(axis=0) * sc, xi[K:].sum(axis=0) * sc

    def perm_displacement(
        self, X: np.ndarray, Y: np.ndarray, z: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Node displacement sqrt(2 kT psi / ds_i) z_i n_i of permeation increments z
        (docs/ibcheck_permeable.md 3)."""
        amp = math.sqrt(2.0 * self.kT * self.psi)
        return permeation_noise(X, Y, z, amp, self.full)

    # ---- the explicit scheme's stable step ------------------------------------------------
    def stable_dt(self, X: np.ndarray, Y: np.ndarray, iters: int = 60) -> tuple[float, float]:
        """Estimated stable step of the explicit midpoint rule (docs/ibcheck.md 3).

        Power iteration for the largest |eigenvalue| lam_max of the linearized deterministic
        operator M H (+ dV_perm/dX with permeation; M = J G S the IB mobility at X, H the
        Hessian of the spring + bending energy by a finite difference of the forces); the RK2
        stability interval on the negative real axis is dt lam_max <= 2, so
        dt_stable = 2 / lam_max. Also returns the cruder formula 2 / (mu0 (4 k_s +
        16 kappa / ds^3)) with mu0 the self-mobility of one node (the largest spring and
        bending Hessian eigenvalues of a zigzag; with permeation, the zigzag bound of the
        permeation part, psi (16 kappa / ds^3 [+ 4 k_s for "full"]) / ds)."""
        if self.psi == 0.0 and not self.with_fluid:
            return math.inf, math.inf  # only the applied flow moves nodes
        rng = np.random.default_rng(12345)
        F0x, F0y = self.forces(X, Y)
        V0x, V0y = self.perm(X, Y, 0.0) if self.psi > 0 else (0.0 * X, 0.0 * Y)
        vx, vy = rng.standard_normal(X.size), rng.standard_normal(X.size)
        lam = 0.0
        eps = 1e-6 * self.dL
        for _ in range(iters):
            nv = math.sqrt(np.sum(vx**2 + vy**2) / X.size)
            vx, vy = vx / nv, vy / nv
            Xe, Ye = X + eps * vx, Y + eps * vy
            if self.with_fluid:
                Fx, Fy = self.forces(Xe, Ye)
                ax, ay = self.mobility(X, Y, -(Fx - F0x) / eps, -(Fy - F0y) / eps)
            else:
                ax, ay = 0.0 * X, 0.0 * Y
            if self.psi > 0.0:
                Vx, Vy = self.perm(Xe, Ye, 0.0)
                ax, ay = ax - (Vx - V0x) / eps, ay - (Vy - V0y) / eps
            lam = math.sqrt(np.sum(ax**2 + ay**2) / X.size)
            vx, vy = ax, ay
        ds = float(np.mean(edge_lengths(X, Y)))
        if self.psi > 0.0:
            stiff = 16.0 * KAPPA / ds**3 + (4.0 * self.k_s if self.full else 0.0)
            formula = 2.0 / (self.psi * stiff / ds)
        else:
            ex = np.zeros(X.size)
            ex[0] = 1.0
            mu0 = float(self.mobility(X, Y, ex, np.zeros(X.size))[0][0])
            formula = 2.0 / (mu0 * (4.0 * self.k_s + 16.0 * KAPPA / ds**3))
        return 2.0 / lam, formula
