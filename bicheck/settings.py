"""Numerical settings of a bicheck run and the checks of a scene against them (docs/bicheck.md
6). Every refusal is a ValueError of one line naming the argument."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from bicheck.schemes import check_scheme

#: default local time-step error tolerance per step, R0 (docs/bicheck.md 4.3)
DEFAULT_TIME_TOL = 1e-6
#: default relative local error per step of every Fourier coefficient of the curve
#: (docs/bicheck.md 4.3)
DEFAULT_MODE_RTOL = 1e-4
#: the linear solvers of the step system (docs/bicheck.md 3.4-3.5)
LINEAR_SOLVERS = ("gmres", "lu")
#: the values of settings added later that reproduce the results stored before them
LEGACY = {"linear_solver": "lu"}
#: default tolerance on the relative drift of area and length over a run (docs/bicheck.md 6)
DEFAULT_CONSERVATION_TOL = 1e-6


@dataclass(frozen=True)
class BISettings:
    """Numerical settings of `bicheck.simulate` (docs/bicheck.md 6).

    N: membrane nodes (even; >= 2 (M + 2) for the recorded modes, see `check`), None: from the
    scene, max(64, 2 (M + 2)) rounded up to a multiple of 16.
    scheme: a name of bicheck.schemes.SCHEMES ("bdf2", order 2, default; "euler", order 1).
    dt: None (default): adaptive steps controlled by the local error estimate (time_tol),
    starting from the accuracy bound's 1 %; a number: fixed steps of that size (refused above
    the scheme's accuracy bound, `dt_bound`), status INACCURATE if the estimate exceeds
    time_tol (the message names a dt that would meet it). adaptive: None = (dt is None).
    t_end: None = scene.t_end. save_every: save every this many accepted steps (and the end);
    save_dt: save at multiples of save_dt instead (steps end on them).
    M: highest mode recorded (None: scene.M). time_tol: local error per step, R0.
    mode_rtol, mode_atol: with mode_rtol set, every Fourier coefficient z_k of the curve must
    also have a local error <= mode_atol + mode_rtol |z_k| (docs/bicheck.md 4.3): small
    growing wrinkles are then resolved relative to their own size.
    conservation_tol: relative drift of area and length above which the run is INACCURATE.
    constraint: "metric" (default: t*.xi_alpha = L0 / 2 pi, local inextensibility with its drift
    returned; docs/bicheck.md 3.3) or "velocity" (Div v = 0 only: the drift accumulates; kept
    to measure the correction). area_correction: after every step restore the area by a
    normal offset of the curve (docs/bicheck.md 4.5; the corrections are reported in info;
    False to measure the scheme's own drift). store_sigma: keep the tension field sigma_H at
    every save.
    checkpoint_every / checkpoint_path: checkpoints every this many steps; Ctrl-C writes one
    to checkpoint_path or interrupt_path (default "bicheck_interrupted.npz").
    bound_factor: the accuracy bound is bound_factor / rate (docs/bicheck.md 4.4).
    max_steps: refuse to run more steps than this (adaptive runs stop FAILED).
    linear_solver: "gmres" (default: the step system applied matrix-free and solved by GMRES,
    preconditioned by the LU of an earlier step's system, docs/bicheck.md 3.5) or "lu" (a dense
    system and its LU at every step, the method of the results made before it existed);
    constraint="velocity" always uses "lu".
    blas_threads: OpenBLAS threads during the run (default 1: the step's small dense algebra
    is fastest on one thread, and many times slower on two on a busy machine; bicheck._blas,
    docs/bicheck.md 7); None leaves the process's setting.
    """

    N: int | None = None
    scheme: str = "bdf2"
    dt: float | None = None
    adaptive: bool | None = None
    t_end: float | None = None
    save_every: int = 10
    save_dt: float | None = None
    M: int | None = None
    time_tol: float = DEFAULT_TIME_TOL
    mode_rtol: float | None = DEFAULT_MODE_RTOL
    mode_atol: float = 1e-12
    conservation_tol: float = DEFAULT_CONSERVATION_TOL
    constraint: str = "metric"
    area_correction: bool = True
    store_sigma: bool = False
    checkpoint_every: int = 0
    checkpoint_path: str | None = None
    interrupt_path: str | None = None
    bound_factor: float = 1.0
    max_steps: int = 1_000_000
    linear_solver: str = "gmres"
    blas_threads: int | None = 1

    def __post_init__(self) -> None:
        check_scheme(self.scheme)
        if self.N is not None:
            bad = isinstance(self.N, bool) or int(self.N) != self.N
            if bad or self.N < 16 or self.N % 2:
                raise ValueError(f"N (membrane nodes) must be an even integer >= 16, got "
                                 f"{self.N!r}")  # fmt: skip
            object.__setattr__(self, "N", int(self.N))
        for name in ("dt", "t_end", "save_dt"):
            v = getattr(self, name)
            if v is not None and not (_finite(name, v) > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if self.mode_rtol is not None and not (float(self.mode_rtol) > 0):
            raise ValueError(f"mode_rtol must be > 0 or None, got {self.mode_rtol!r}")
        for name in ("time_tol", "conservation_tol", "bound_factor", "mode_atol"):
            v = getattr(self, name)
            if not (float(v) > 0) or math.isnan(float(v)):
                raise ValueError(f"{name} must be > 0, got {v!r}")
        for name in ("save_every", "max_steps"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if self.checkpoint_every < 0 or int(self.checkpoint_every) != self.checkpoint_every:
            raise ValueError(f"checkpoint_every must be an integer >= 0, got "
                             f"{self.checkpoint_every!r}")  # fmt: skip
        if self.M is not None and (isinstance(self.M, bool) or int(self.M) != self.M or self.M < 2):
            raise ValueError(f"M (recorded modes) must be an integer >= 2, got {self.M!r}")
        if not isinstance(self.area_correction, bool):
            raise ValueError(f"area_correction must be true or false, got {self.area_correction!r}")
        if self.constraint not in ("metric", "velocity"):
            raise ValueError(f"constraint must be 'metric' or 'velocity', got {self.constraint!r}")
        bt = self.blas_threads
        if bt is not None and (isinstance(bt, bool) or int(bt) != bt or bt < 1):
            raise ValueError(f"blas_threads must be a positive integer or None, got {bt!r}")
        if self.linear_solver not in LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {LINEAR_SOLVERS}, got "
                             f"{self.linear_solver!r}")  # fmt: skip
        if self.adaptive is True and self.dt is not None:
            raise ValueError("adaptive=True takes no dt (it sets its own steps); give dt=None")

    @property
    def is_adaptive(self) -> bool:
        return self.dt is None if self.adaptive is None else bool(self.adaptive)


def _finite(name: str, v: Any) -> float:
    if isinstance(v, bool):
        raise ValueError(f"{name} must be a number, got {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
    return v


def default_N(M: int) -> int:
    """max(64, 2 (M + 2)) rounded up to a multiple of 16 (docs/bicheck.md 6)."""
    n = max(64, 2 * (M + 2))
    return int(16 * math.ceil(n / 16))


def min_N(M: int) -> int:
    """The fewest nodes that record modes up to M: 2 (M + 2) (modes_from_curve measures p_m
    from N nodes for m <= N/2 - 2, ibcheck.extract.max_extractable_mode)."""
    return 2 * (M + 2)
