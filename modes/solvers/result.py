"""`SolverResult`: the one result vocabulary of every solver (docs/architecture.md).

A comparison, a sweep row and a movie need the same few things of a run, whichever solver made
it: the saved times `t`, the mode numbers `m`, the complex modes `p` (m = 2..M, the
normalization of docs/model.md "Shape", measured about the area centroid), the tension `sigma`
(kappa / R0^2: the linear model's Lagrange multiplier, the mean membrane tension of a nonlinear
solver), the flow strength `chi` in force at t, the excess length `delta`, the reversal times,
the `status` (modes.status.Status) and its `message`, the scene, the solver's registry name,
its settings, the seed, the wall time and the number of steps. Each solver produces it through
one adapter (`modes.solvers.linear.from_modes_result`, `ibcheck.solver.from_ib_result`, ...).

What only one solver has (the IB's node stretch, the linear model's step-averaged tension, a
boundary-integral run's local tension) goes into `extras`, a dict of named arrays and numbers
in the solver's own vocabulary; the solver's own result object, when it was made in this
process, is `native` (not stored).

Storage: `save(path)` writes path.npz (arrays, `extras` arrays prefixed "extras.") and
path.json (everything else); `load(path)` reads them back, without pickle.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from modes.result import jsonable, result_base, save_npz_json, stored_scene
from modes.scene import Scene
from modes.status import Status

FORMAT = "vesicle-modes solver result v1"
_ARRAYS = ("t", "m", "p", "sigma", "chi", "delta", "reversal_times")
_OPTIONAL = ("x", "y", "R", "area", "Pi")


@dataclass(frozen=True, eq=False)
class SolverResult:
    """One run of one solver, in the shared vocabulary.

    t (n_t,): saved times in tau (tau0 for a permeable scene). m (M - 1,): 2..M.
    p (n_t, M - 1): complex modes. sigma (n_t,): tension (kappa / R0^2). chi (n_t,): flow
    strength in force over the step that ended at t, sign included. delta (n_t,): excess
    length Delta = L / R - 2 pi (quadratic for the linear model, measured for a nonlinear one).
    reversal_times: when the flow changed sign. x, y (n_t, n_pts) or None: the membrane curve
    in R0 about the area centroid (nonlinear solvers; a linear result draws it from p).
    R, area, Pi: permeable runs (R / R0, area / R0^2, osmotic pressure), None otherwise.
    status, message: how the run ended (modes.status.Status; OK only within every stated
    tolerance). solver: the registry name ("linear", "ib", "bi", ...); method: its time stepper;
    settings: the solver's settings (JSON-able), seed: the noise seed (None: deterministic or
    unseeded); wall_time_s, n_steps: cost of the integration; extras: solver-specific arrays
    and numbers; native: the solver's own result object (not stored)."""

    solver: str
    scene: Scene
    t: np.ndarray
    m: np.ndarray
    p: np.ndarray
    sigma: np.ndarray
    chi: np.ndarray
    delta: np.ndarray
    reversal_times: np.ndarray
    status: Status
    message: str
    method: str
    settings: Mapping[str, Any] = field(default_factory=dict)
    seed: int | None = None
    wall_time_s: float | None = None
    n_steps: int | None = None
    x: np.ndarray | None = None
    y: np.ndarray | None = None
    R: np.ndarray | None = None
    area: np.ndarray | None = None
    Pi: np.ndarray | None = None
    extras: Mapping[str, Any] = field(default_factory=dict)
    native: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status.coerce(self.status))
        nt = len(self.t)
        if self.p.shape != (nt, len(self.m)):
            raise ValueError(f"p must have shape (len(t), len(m)) = ({nt}, {len(self.m)}), "
                             f"got {self.p.shape}")  # fmt: skip
        for k in ("sigma", "chi", "delta"):
            if len(getattr(self, k)) != nt:
                raise ValueError(f"{k} must have len(t) = {nt} entries, got "
                                 f"{len(getattr(self, k))}")  # fmt: skip

    # ---- derived -------------------------------------------------------------------------------
    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def M(self) -> int:
        return int(self.m[-1]) if len(self.m) else 1

    @property
    def dt(self) -> float | None:
        """The (initial) time step of the run, from its settings (None: adaptive)."""
        v = self.settings.get("dt")
        return None if v is None else float(v)

    @property
    def drift_tol(self) -> float | None:
        v = self.settings.get("drift_tol")
        return None if v is None else float(v)

    @property
    def delta_drift(self) -> float:
        """(max - min) / max of the conserved length over the run: Delta, or for a permeable
        run the total length L / R0 = (R / R0)(2 pi + Delta) (docs/model.md 6)."""
        q = self.delta if self.R is None else self.R * (2 * np.pi + self.delta)
        return float((q.max() - q.min()) / q.max()) if len(q) else math.nan

    @property
    def info(self) -> dict[str, Any]:
        """What modes.diagnostics reads of a result (wall_time_s, fixman)."""
        return {"wall_time_s": self.wall_time_s, "n_steps": self.n_steps,
                "fixman": bool(self.settings.get("fixman", False))}  # fmt: skip

    def mode(self, m: int) -> np.ndarray:
        if not 2 <= m <= self.M:
            raise ValueError(f"m must be in 2..{self.M}, got {m}")
        return self.p[:, m - 2]

    def label(self) -> str:
        """What a figure legend calls this run: solver, method and the settings that matter."""
        keys = [k for k in ("n", "N", "box") if k in self.settings]
        extra = ", ".join(f"{k} = {self.settings[k]}" for k in keys)
        return f"{self.solver} ({self.method}{', ' + extra if extra else ''})"

    def summary(self) -> Any:
        """modes.diagnostics.summarize of this run (t*, m* at t*, min sigma, ...)."""
        from modes.diagnostics import summarize

        return summarize(self)

    def __repr__(self) -> str:
        n = len(self.t)
        span = f"t = {self.t[0]:.4g}..{self.t[-1]:.4g}" if n else "no saves"
        head = f"<SolverResult {self.solver} {self.scene.name!r}: {self.status.name}"
        return f"{head} ({self.message[:80]}), {self.method}, {n} saves, {span}, M = {self.M}>"

    # ---- tables --------------------------------------------------------------------------------
    def to_frame(self) -> pd.DataFrame:
        """Tidy: one row per (t, m) with re, im, abs of p_m, and the solver's name."""
        nt, nm = self.p.shape
        return pd.DataFrame({
            "solver": self.solver, "t": np.repeat(self.t, nm), "m": np.tile(self.m, nt),
            "re": self.p.real.ravel(), "im": self.p.imag.ravel(), "abs": np.abs(self.p).ravel(),
        })  # fmt: skip

    def series_frame(self) -> pd.DataFrame:
        """One row per saved time: t, sigma, chi, delta (and R, area, Pi where present)."""
        cols: dict[str, Any] = {"t": self.t, "sigma": self.sigma, "chi": self.chi,
                                "delta": self.delta}  # fmt: skip
        cols.update({k: getattr(self, k) for k in ("R", "area", "Pi")
                     if getattr(self, k) is not None})  # fmt: skip
        return pd.DataFrame(cols)

    # ---- storage -------------------------------------------------------------------------------
    def metadata(self) -> dict[str, Any]:
        scalars = {k: v for k, v in self.extras.items() if not isinstance(v, np.ndarray)}
        return {
            "format": FORMAT,
            "solver": self.solver,
            "status": self.status.name,
            "message": self.message,
            "method": self.method,
            "settings": jsonable(dict(self.settings)),
            "seed": self.seed,
            "wall_time_s": self.wall_time_s,
            "n_steps": self.n_steps,
            "extras": jsonable(scalars),
            "scene": self.scene.to_dict(),
        }

    def save(self, path: str | Path) -> Path:
        """Write path.npz (arrays) and path.json (metadata). Returns the .npz path."""
        arrays = {k: np.asarray(getattr(self, k)) for k in _ARRAYS}
        arrays.update({k: getattr(self, k) for k in _OPTIONAL if getattr(self, k) is not None})
        arrays.update({f"extras.{k}": v for k, v in self.extras.items()
                       if isinstance(v, np.ndarray)})  # fmt: skip
        return save_npz_json(path, arrays, self.metadata(), indent=1)

    @classmethod
    def load(cls, path: str | Path) -> SolverResult:
        base = result_base(path)
        meta = json.loads(base.with_suffix(".json").read_text())
        if meta.get("format") != FORMAT:
            raise ValueError(f"{base.with_suffix('.json')} is not a {FORMAT!r} file "
                             f"(format {meta.get('format')!r})")  # fmt: skip
        with np.load(base.with_suffix(".npz"), allow_pickle=False) as z:
            arrays = {k: z[k] for k in _ARRAYS}
            arrays.update({k: z[k] for k in _OPTIONAL if k in z.files})
            extras: dict[str, Any] = dict(meta.get("extras") or {})
            extras.update({k[7:]: z[k] for k in z.files if k.startswith("extras.")})
        return cls(
            solver=meta["solver"], scene=stored_scene(meta["scene"])[0], **arrays,
            status=Status.coerce(meta["status"]), message=meta["message"],
            method=meta["method"], settings=meta["settings"], seed=meta["seed"],
            wall_time_s=meta["wall_time_s"], n_steps=meta["n_steps"], extras=extras,
        )  # fmt: skip
