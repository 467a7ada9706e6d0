"""The result of `bicheck.simulate` and its storage: one .npz of arrays with the metadata as a
JSON string inside it (no pickle; docs/bicheck.md 6)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np
import pandas as pd

from modes.result import save_npz_meta
from modes.scene import Scene
from modes.status import Status

#: the saved arrays, in this order
ARRAYS = ("t", "p", "sigma", "area", "length", "R", "cx", "cy", "angle", "chi", "X", "Y",
          "spacing", "reversal_times")  # fmt: skip
OPTIONAL = ("sigma_field",)


@dataclass(frozen=True, eq=False)
class BIResult:
    """Saved states of a boundary-integral run (docs/bicheck.md 6), in the units of modes (R0,
    tau, kappa / R0^2).

    t: times (tau). p: complex modes p_m, m = 2..M (n_save, M - 1), by
    modes.geometry.modes_from_curve about the area centroid (docs/model.md 2). sigma: the
    arclength mean of the Helfrich tension sigma_H (docs/bicheck.md 3.2). area, length, R =
    sqrt(area / pi), cx, cy (area centroid) of the spectral curve; angle: inclination
    (modes.geometry.inclination_angle of the nodes); chi: the flow the step that ended at t
    felt (sign included; at t = 0 the initial chi), the convention of modes.solvers; X, Y:
    node positions (n_save, N); spacing: max |(|X_alpha|) / mean - 1| (the
    departure from equal arclength); reversal_times: when the flow changed sign.
    sigma_field: sigma_H at the nodes (n_save, N) when settings.store_sigma.
    status: a modes.status.Status; message: what it means for this run.
    """

    t: np.ndarray
    p: np.ndarray
    sigma: np.ndarray
    area: np.ndarray
    length: np.ndarray
    R: np.ndarray
    cx: np.ndarray
    cy: np.ndarray
    angle: np.ndarray
    chi: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    spacing: np.ndarray
    reversal_times: np.ndarray
    status: Status
    message: str
    scene: Scene | None
    settings: Any
    info: dict[str, Any] = field(default_factory=dict)
    sigma_field: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def m(self) -> np.ndarray:
        return np.arange(2, self.p.shape[1] + 2)

    @property
    def delta(self) -> np.ndarray:
        """Excess length L / R - 2 pi of the spectral curve (docs/model.md 2, exact)."""
        return self.length / self.R - 2.0 * np.pi

    @property
    def wall_time_s(self) -> float | None:
        v = self.info.get("wall_time_s")
        return None if v is None else float(v)

    @property
    def n_steps(self) -> int | None:
        v = self.info.get("n_steps")
        return None if v is None else int(v)

    def mode(self, m: int) -> np.ndarray:
        if not 2 <= m <= int(self.m[-1]):
            raise ValueError(f"m must be in 2..{int(self.m[-1])}, got {m}")
        return self.p[:, m - 2]

    def __repr__(self) -> str:
        name = "no scene" if self.scene is None else repr(self.scene.name)
        n = len(self.t)
        span = f"t = {self.t[0]:.4g}..{self.t[-1]:.4g}" if n else "no saves"
        return (f"<bicheck.BIResult {name}: {self.status.name} ({self.message}), {n} saves, "
                f"{span}, N = {self.X.shape[-1]}>")  # fmt: skip

    def to_frame(self, kind: str = "scalars") -> pd.DataFrame:
        """Tidy tables: kind="scalars" (one row per saved time) or "modes" (one row per time
        and mode m: re, im, abs, arg of p_m)."""
        if kind == "scalars":
            return pd.DataFrame({
                "t": self.t, "sigma": self.sigma, "area": self.area, "length": self.length,
                "R": self.R, "delta": self.delta, "cx": self.cx, "cy": self.cy,
                "angle": self.angle, "chi": self.chi, "spacing": self.spacing,
                "p2_abs": np.abs(self.p[:, 0]),
            })  # fmt: skip
        if kind == "modes":
            nt, nm = self.p.shape
            q = self.p.ravel()
            return pd.DataFrame({"t": np.repeat(self.t, nm), "m": np.tile(self.m, nt),
                                 "re": q.real, "im": q.imag, "abs": np.abs(q),
                                 "arg": np.angle(q)})  # fmt: skip
        raise ValueError(f"kind must be 'scalars' or 'modes', got {kind!r}")

    # ---- storage --------------------------------------------------------------------------
    def meta(self) -> dict[str, Any]:
        return {
            "solver": "bicheck",
            "status": self.status.name,
            "message": self.message,
            "scene": None if self.scene is None else _scene_dict(self.scene),
            "settings": asdict(self.settings),
            "info": self.info,
        }

    def save(self, path: str, extra: dict[str, np.ndarray] | None = None) -> None:
        """Write the arrays and the metadata (JSON inside the .npz; no pickle)."""
        arrays = {k: np.asarray(getattr(self, k)) for k in ARRAYS}
        if self.sigma_field is not None:
            arrays["sigma_field"] = np.asarray(self.sigma_field)
        save_npz_meta(path, arrays, self.meta(), extra)

    @classmethod
    def load(cls, path: str) -> BIResult:
        from bicheck.settings import BISettings

        with np.load(path, allow_pickle=False) as z:
            if "meta_json" not in z.files or "p" not in z.files:
                raise ValueError(f"{path!r} is not a bicheck result (.npz)")
            arrays = {k: z[k] for k in ARRAYS}
            sf = z["sigma_field"] if "sigma_field" in z.files else None
            meta = json.loads(str(z["meta_json"]))
        if meta.get("solver") != "bicheck":
            raise ValueError(f"{path!r} is not a bicheck result (solver {meta.get('solver')!r})")
        try:
            scene = None if meta["scene"] is None else Scene.from_dict(meta["scene"])
        except (ValueError, TypeError):  # a Custom flow is stored by repr only
            scene = None
        names = {f.name for f in fields(BISettings)}
        from bicheck.settings import LEGACY

        kw = {k: v for k, v in meta["settings"].items() if k in names}
        for k, v in LEGACY.items():  # stored before the field existed
            kw.setdefault(k, v)
        settings = BISettings(**kw)
        return cls(**arrays, status=Status.coerce(meta["status"]), message=meta["message"],
                   scene=scene, settings=settings, info=meta["info"], sigma_field=sf)  # fmt: skip


def _scene_dict(scene: Scene) -> dict[str, Any]:
    return json.loads(json.dumps(scene.to_dict()))
