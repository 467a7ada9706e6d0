"""The run record of `ibcheck.simulate` and its npz + JSON storage (no pickle)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from modes.result import save_npz_meta
from modes.scene import Scene
from modes.status import Status

# ibcheck's names for the shared statuses (modes.status.Status; docs/architecture.md)
STATUS_OK = Status.OK
STATUS_UNSTABLE = Status.UNSTABLE
STATUS_INTERRUPTED = Status.INTERRUPTED
STATUS_GEOMETRY = Status.SHAPE_LOST
STATUS_INACCURATE = Status.INACCURATE

_ARRAYS = (
    "t",
    "X",
    "Y",
    "modes",
    "area",
    "length",
    "R",
    "cx",
    "cy",
    "tension",
    "stretch",
    "angle",
    "chi",
)


@dataclass(frozen=True)
class IBResult:
    """Saved snapshots of an immersed-boundary run (every `save_every` steps, and the end).

    t: times (tau); X, Y: node positions (n_save, N) in R0; modes: p_m, m = 2..M (n_save, M-1);
    area, length, R (equal-area radius), cx, cy (area centroid), tension (mean spring tension,
    thesis eq. A.12, kappa / R0^2), stretch (max local |ds/dL - 1|), angle (inclination, rad),
    chi (flow strength in force at that time, sign included).
    status (modes.status.Status): OK, UNSTABLE (stopped), INTERRUPTED (checkpoint written),
    SHAPE_LOST (not star-shaped about its centroid), INACCURATE (a deterministic run whose
    local time-step error estimate exceeded settings.time_tol, docs/ibcheck.md 3b; a thermal
    run past its scheme's thermal step limit; an adaptive run held at dt_min above time_tol,
    3d). Files written before the shared enum stored ibcheck's old codes (2 interrupted,
    3 shape lost, 4 inaccurate): `load` reads them.
    info: dt, dt_stable, k_spring, dL, steps, wall time; adaptive runs: steps_accepted,
    steps_rejected, dt_history, t_history (docs/ibcheck.md 3d).
    reversal_times: when the flow changed sign (known reversals of Reversal, Periodic and
    ThresholdReversal.t_first, and the threshold reversals at the end of the step that made
    them; an adaptive run locates those inside the step, 3d); files written before this field
    load with an empty array.
    """

    t: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    modes: np.ndarray
    area: np.ndarray
    length: np.ndarray
    R: np.ndarray
    cx: np.ndarray
    cy: np.ndarray
    tension: np.ndarray
    stretch: np.ndarray
    angle: np.ndarray
    chi: np.ndarray
    status: Status
    message: str
    scene: Scene | None
    settings: Any
    info: dict[str, Any] = field(default_factory=dict)
    reversal_times: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status.coerce(self.status))

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def m(self) -> np.ndarray:
        return np.arange(2, self.modes.shape[1] + 2)

    # ---- the shared vocabulary of modes.Result and IBResult (additive aliases) --------------
    # p, sigma, wall_time_s, n_steps are the names both results answer to; the fields modes and
    # tension and info["wall_time"] / info["nsteps"] are this class's older names, kept.
    @property
    def p(self) -> np.ndarray:
        """The complex modes p_m, m = 2..M (n_save, M - 1): the same array as `modes`."""
        return self.modes

    @property
    def sigma(self) -> np.ndarray:
        """The mean membrane tension (kappa / R0^2): the same array as `tension`."""
        return self.tension

    @property
    def wall_time_s(self) -> float | None:
        """Wall time of the stepping loop in seconds (info["wall_time"])."""
        v = self.info.get("wall_time_s", self.info.get("wall_time"))
        return None if v is None else float(v)

    @property
    def n_steps(self) -> int | None:
        """Number of time steps of the run (info["nsteps"])."""
        v = self.info.get("n_steps", self.info.get("nsteps"))
        return None if v is None else int(v)

    def __repr__(self) -> str:
        name = "no scene" if self.scene is None else repr(self.scene.name)
        n = len(self.t)
        span = f"t = {self.t[0]:.4g}..{self.t[-1]:.4g}" if n else "no saves"
        return (f"<ibcheck.IBResult {name}: status {self.status.name} ({self.message}), {n} saves, "
                f"{span}, N = {self.X.shape[-1] if self.X.ndim == 2 else '?'} nodes>")  # fmt: skip

    def to_frame(self, kind: str = "scalars") -> pd.DataFrame:
        """Tidy tables: kind='scalars' (one row per saved time) or 'modes' (one row per time
        and mode m, with re, im, abs, arg of p_m)."""
        if kind == "scalars":
            return pd.DataFrame(
                {
                    "t": self.t,
                    "area": self.area,
                    "length": self.length,
                    "R": self.R,
                    "delta": self.length / self.R - 2 * np.pi,
                    "cx": self.cx,
                    "cy": self.cy,
                    "tension": self.tension,
                    "stretch": self.stretch,
                    "angle": self.angle,
                    "chi": self.chi,
                }
            )
        if kind == "modes":
            nt, nm = self.modes.shape
            p = self.modes.ravel()
            return pd.DataFrame(
                {
                    "t": np.repeat(self.t, nm),
                    "m": np.tile(self.m, nt),
                    "re": p.real,
                    "im": p.imag,
                    "abs": np.abs(p),
                    "arg": np.angle(p),
                }
            )
        raise ValueError(f"kind must be 'scalars' or 'modes', got {kind!r}")

    # ---- storage -----------------------------------------------------------------------------
    def _meta(self) -> dict[str, Any]:
        return {
            "status": int(self.status),
            "status_name": self.status.name,
            "message": self.message,
            "scene": None if self.scene is None else self.scene.to_dict(),
            "settings": asdict(self.settings),
            "info": self.info,
        }

    def save(self, path: str, extra: dict[str, np.ndarray] | None = None) -> None:
        """Write arrays to an .npz and the metadata as a JSON string inside it (no pickle)."""
        arrays = {k: np.asarray(getattr(self, k)) for k in _ARRAYS}
        arrays["reversal_times"] = np.asarray(self.reversal_times, dtype=float)
        save_npz_meta(path, arrays, self._meta(), extra)

    @classmethod
    def load(cls, path: str) -> IBResult:
        from ibcheck.setup import settings_from_dict

        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in _ARRAYS}
            rev = z["reversal_times"] if "reversal_times" in z.files else np.zeros(0)
            meta = json.loads(str(z["meta_json"]))
        try:
            scene = None if meta["scene"] is None else Scene.from_dict(meta["scene"])
        except (ValueError, TypeError):  # e.g. a Custom flow, stored by repr only
            scene = None
        settings = settings_from_dict(meta["settings"])
        return cls(
            **arrays,
            status=(
                Status.coerce(meta["status_name"])
                if "status_name" in meta
                else Status.from_legacy_ib(meta["status"])
            ),
            message=meta["message"],
            scene=scene,
            settings=settings,
            info=meta["info"],
            reversal_times=np.asarray(rev, dtype=float),
        )
