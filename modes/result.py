"""Frozen results of the mode model: arrays, the scene and the numerical settings that made them.

Save/load without pickle: one .npz of arrays and one .json of metadata (the scene as a dict).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from modes.scene import Scene
from modes.status import Status

_ARRAYS = ("t", "m", "p", "sigma", "sigma_avg", "chi", "delta", "reversal_times")
_OPTIONAL = ("R", "area", "Pi")  # permeable runs only (modes/permeable.py)


@dataclass(frozen=True, eq=False)
class Result:
    """One run of `modes.simulate`.

    t: saved times (tau). m: mode numbers 2..M. p: complex modes, shape (len(t), M - 1).
    sigma: tension of the saved state (docs/model.md 4). sigma_avg: the tension the scheme
    applied, averaged over the steps since the previous save (with noise this includes the
    noisy part; its mean is the effective tension). chi: forcing at t. delta: quadratic excess
    length sum (m^2 - 1)|p_m|^2. reversal_times: when the flow changed sign.
    status (modes.status.Status): OK (finished, and the conserved length within drift_tol),
    UNSTABLE (numerical blow-up detected; arrays stop at the last good save), FAILED (a scipy
    solver failure), INACCURATE (finished but the length drifted by more than drift_tol;
    message: the drift and a step predicted to meet it), INTERRUPTED (Ctrl-C; arrays stop at
    the last save before it). message says which, with
    the predicted stable step for explicit schemes. drift_tol: the tolerance the run was
    judged against (None: not checked; see modes.simulate).
    R, area, Pi: permeable runs only (None otherwise; docs/permeable.md): R / R0, area / R0^2
    (= pi (R/R0)^2) and the osmotic pressure in kappa / R0^3 at t; then t is in tau0 and delta
    is Delta(t) = L / R(t) - 2 pi.
    """

    t: np.ndarray
    m: np.ndarray
    p: np.ndarray
    sigma: np.ndarray
    sigma_avg: np.ndarray
    chi: np.ndarray
    delta: np.ndarray
    reversal_times: np.ndarray
    status: Status
    message: str
    scene: Scene
    method: str
    dt: float | None
    save_every: int
    seed: int | None
    info: dict[str, Any] = field(default_factory=dict)
    R: np.ndarray | None = None
    area: np.ndarray | None = None
    Pi: np.ndarray | None = None
    drift_tol: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status.coerce(self.status))

    @property
    def success(self) -> bool:
        return self.status is Status.OK

    @property
    def delta_drift(self) -> float:
        """Drift of the conserved length: (max Delta - min Delta) / max Delta over the run (the
        thesis's Err, section 3.2.2); for a permeable run, where Delta changes while R shrinks,
        the same for the total length L / R0 = (R / R0)(2 pi + Delta) (docs/model.md 6)."""
        q = self.delta if self.R is None else self.R * (2 * np.pi + self.delta)
        return float((q.max() - q.min()) / q.max())

    # ---- the shared vocabulary of modes.Result and ibcheck.IBResult ------------------------
    # p (complex modes), sigma (tension), t, m, chi, status, message, wall_time_s, n_steps:
    # the same names on both results (ibcheck's older modes / tension / info["wall_time"] /
    # info["nsteps"] stay as deprecated aliases there).
    @property
    def wall_time_s(self) -> float | None:
        """Wall time of the integration in seconds (kernels only: compilation excluded when
        the kernels were warmed up, as the command line does, modes/warmup.py)."""
        v = self.info.get("wall_time_s")
        return None if v is None else float(v)

    @property
    def n_steps(self) -> int | None:
        """Number of time steps of the run (None for the adaptive scipy methods)."""
        v = self.info.get("n_steps")
        return None if v is None else int(v)

    def summary(self) -> Any:
        """The scalar diagnostics that `modes run` writes to summary.json
        (modes.diagnostics.Summary: t*, m* at t*, min sigma, Delta drift, ...;
        `.to_dict()` is the JSON)."""
        from modes.diagnostics import summarize

        return summarize(self)

    def __repr__(self) -> str:
        n = len(self.t)
        span = f"t = {self.t[0]:.4g}..{self.t[-1]:.4g}" if n else "no saves"
        dt = "adaptive" if self.dt is None else f"{self.dt:.3g}"
        return (f"<modes.Result {self.scene.name!r}: status {self.status.name} ({self.message}), "
                f"{self.method} dt = {dt}, {n} saves, {span}, M = {int(self.m[-1])}>")  # fmt: skip

    def mode(self, m: int) -> np.ndarray:
        if not 2 <= m <= int(self.m[-1]):
            raise ValueError(f"m must be in 2..{int(self.m[-1])}, got {m}")
        return self.p[:, m - 2]

    def to_frame(self) -> pd.DataFrame:
        """Tidy frame: one row per (t, m) with re, im, abs."""
        nt, nm = self.p.shape
        return pd.DataFrame(
            {
                "t": np.repeat(self.t, nm),
                "m": np.tile(self.m, nt),
                "re": self.p.real.ravel(),
                "im": self.p.imag.ravel(),
                "abs": np.abs(self.p).ravel(),
            }
        )

    def chi_at_saved(self) -> np.ndarray:
        """chi at each saved time itself (the right limit: the value in force from t on). The
        array `chi` holds the value applied over the step that ended at t (the left limit);
        they differ only at a save that falls on a reversal. From the flow protocol, the
        threshold protocol's sign from the recorded reversal times (docs/model.md 8)."""
        from modes.flows import Custom, ThresholdReversal

        flow = self.scene.flow
        if isinstance(flow, ThresholdReversal):
            n_rev = np.searchsorted(np.sort(self.reversal_times), self.t, side="right")
            return np.where(n_rev % 2 == 0, flow.chi, -flow.chi).astype(float)
        if isinstance(flow, Custom) and self.info.get("flow_note"):
            return self.chi.copy()  # a loaded custom flow is not restorable
        return np.array([flow.chi_at(float(t)) for t in self.t])

    def series_frame(self) -> pd.DataFrame:
        """One row per saved time: t, sigma, sigma_avg, chi (the value at t, `chi_at_saved`),
        chi_step (the value applied over the step that ended at t, the array `chi`), Delta."""
        cols = {
            "t": self.t,
            "sigma": self.sigma,
            "sigma_avg": self.sigma_avg,
            "chi": self.chi_at_saved(),
            "chi_step": self.chi,
            "delta": self.delta,
        }
        cols.update({k: getattr(self, k) for k in _OPTIONAL if getattr(self, k) is not None})
        return pd.DataFrame(cols)

    def metadata(self) -> dict[str, Any]:
        return {
            "format": "vesicle-modes result v1",
            "status": int(self.status),
            "status_name": self.status.name,
            "message": self.message,
            "method": self.method,
            "dt": self.dt,
            "save_every": self.save_every,
            "seed": self.seed,
            "drift_tol": self.drift_tol,
            "info": jsonable(self.info),
            "scene": self.scene.to_dict(),
        }

    def save(self, path: str | Path) -> Path:
        """Write path.npz (arrays) and path.json (metadata). Returns the .npz path."""
        arrays = {k: getattr(self, k) for k in _ARRAYS}
        arrays.update({k: getattr(self, k) for k in _OPTIONAL if getattr(self, k) is not None})
        return save_npz_json(path, arrays, self.metadata(), indent=2)

    @classmethod
    def load(cls, path: str | Path) -> Result:
        base = result_base(path)
        meta = json.loads(base.with_suffix(".json").read_text())
        with np.load(base.with_suffix(".npz"), allow_pickle=False) as z:
            arrays = {k: z[k] for k in _ARRAYS}
            arrays.update({k: z[k] for k in _OPTIONAL if k in z.files})
        scene, note = stored_scene(meta["scene"])
        if note:
            meta["info"]["flow_note"] = note
        return cls(
            **arrays,
            status=meta["status"],
            message=meta["message"],
            scene=scene,
            method=meta["method"],
            dt=meta["dt"],
            save_every=meta["save_every"],
            seed=meta["seed"],
            info=meta["info"],
            drift_tol=meta.get("drift_tol"),
        )


@dataclass(frozen=True, eq=False)
class Ensemble:
    """Realizations of one scene, each with its own SeedSequence stream."""

    results: tuple[Result, ...]

    def __len__(self) -> int:
        return len(self.results)

    def __repr__(self) -> str:
        if not self.results:
            return "<modes.Ensemble: empty>"
        r0 = self.results[0]
        ok = int(np.sum(self.status == Status.OK))
        return (f"<modes.Ensemble {r0.scene.name!r}: {len(self)} realizations ({ok} OK), "
                f"{r0.method}, {len(r0.t)} saves each>")  # fmt: skip

    def __getitem__(self, i: int) -> Result:
        return self.results[i]

    @property
    def t(self) -> np.ndarray:
        return self.results[0].t

    @property
    def p(self) -> np.ndarray:
        """(n_realizations, n_t, M - 1)."""
        return np.stack([r.p for r in self.results])

    @property
    def sigma(self) -> np.ndarray:
        return np.stack([r.sigma for r in self.results])

    @property
    def delta(self) -> np.ndarray:
        return np.stack([r.delta for r in self.results])

    @property
    def status(self) -> np.ndarray:
        return np.array([r.status for r in self.results])

    def to_frame(self) -> pd.DataFrame:
        frames = []
        for i, r in enumerate(self.results):
            f = r.to_frame()
            f.insert(0, "realization", i)
            frames.append(f)
        return pd.concat(frames, ignore_index=True)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary name next to `path`; when the block ends without error, rename it to
    `path` (os.replace, atomic on one file system), else remove it. A reader never sees a
    half-written file, and an interrupted write leaves the previous file in place."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def result_base(path: str | Path) -> Path:
    """The stem of a stored result (path.npz + path.json): `path` without .npz/.json."""
    path = Path(path)
    return path.with_suffix("") if path.suffix in (".npz", ".json") else path


def save_npz_json(path: str | Path, arrays: dict[str, Any], meta: dict[str, Any], *,
                  indent: int) -> Path:  # fmt: skip
    """Write `arrays` to path.npz and `meta` to path.json, each atomically (a stored result:
    `Result.save`, `SolverResult.save`). Returns the .npz path."""
    base = result_base(path)
    with atomic_path(base.with_suffix(".npz")) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    write_text_atomic(base.with_suffix(".json"), json.dumps(meta, indent=indent))
    return base.with_suffix(".npz")


def save_npz_meta(path: str | Path, arrays: dict[str, Any], meta: dict[str, Any],
                  extra: dict[str, np.ndarray] | None = None) -> None:  # fmt: skip
    """One .npz of `arrays` (and `extra`) with `meta` as a JSON string "meta_json" inside it, no
    pickles: the native result files of ibcheck and bicheck."""
    arrays = {**arrays, "meta_json": np.array(json.dumps(meta))}
    if extra:
        arrays.update(extra)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def stored_scene(d: dict[str, Any]) -> tuple[Scene, str | None]:
    """The Scene of a stored scene dict and a note: a Custom flow (a callable) cannot be
    stored, so it comes back as a steady chi = 0 flow, and the note says so."""
    if d["flow"].get("kind") == "custom":
        d = dict(d, flow={"kind": "steady", "chi": 0.0})
        return Scene.from_dict(d), "custom flow not restorable; replaced by steady chi=0"
    return Scene.from_dict(d), None


def jsonable(x: Any) -> Any:
    """x with numpy scalars and arrays as Python numbers and lists, tuples as lists, enum
    members (a Status) as their name and non-finite floats as None: strict JSON."""
    from enum import Enum

    if isinstance(x, Enum):
        return x.name
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
