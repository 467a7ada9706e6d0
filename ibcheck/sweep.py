"""ibcheck on the sweep engine: `solver = "ibcheck"` in a SWEEP.toml (docs/sweeps.md 7).

Each point of the sweep runs `ibcheck.simulate` on the point's scene with the settings of the
[ibcheck] table (the fields of `ibcheck.IBSettings`) and the point's seed; its result is stored
as OUT/results/KEY.npz (`IBResult.save`, `IBResult.load`), and its row of the table comes from
the same functions as a modes point's (modes.diagnostics.summarize, tension_peak_periods),
applied to `as_modes_result(result)`, the one adapter from an IBResult to a modes.Result.

Like ibcheck/compare.py this module is the layer above both packages: it imports modes.sweep,
and modes.sweep finds it by name (modes.sweep.SOLVER_PLUGINS, `SWEEP_SOLVER` below) without an
import of ibcheck (docs/architecture.md).
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ibcheck.extract import excess_length
from ibcheck.result import STATUS_INTERRUPTED, IBResult
from ibcheck.setup import IBSettings
from ibcheck.solve import simulate
from modes.flows import ThresholdReversal
from modes.result import Result
from modes.scene import Scene
from modes.sweep import SweepSolver

#: IBSettings fields a sweep does not take: the checkpoint files of one run (a sweep resumes
#: by points, docs/sweeps.md 3)
EXCLUDED = ("checkpoint_every", "checkpoint_path", "interrupt_path")
#: the keys of [ibcheck] (and of the axes ibcheck.KEY)
KEYS = tuple(f.name for f in dataclasses.fields(IBSettings) if f.init and f.name not in EXCLUDED)


def resolve(table: Mapping[str, Any]) -> dict[str, Any]:
    """The settings of every point from the [ibcheck] table: all of KEYS, the IBSettings
    defaults filled in. ValueError for an unknown key (listing KEYS) or a value IBSettings
    rejects (naming the argument)."""
    if not isinstance(table, Mapping):
        raise ValueError(f"[ibcheck] must be a table of settings, got {table!r}")
    unknown = set(table) - set(KEYS)
    if unknown:
        raise ValueError(f"unknown [ibcheck] keys {sorted(unknown)}; known: {list(KEYS)}")
    s = IBSettings(**dict(table))
    return {k: v for k, v in dataclasses.asdict(s).items() if k in KEYS}


def run(scene: dict[str, Any], settings: dict[str, Any]) -> tuple[Result, IBResult]:
    """One point: ibcheck.simulate(Scene.from_dict(scene), IBSettings(**settings)). Returns
    (as_modes_result of it, the IBResult). A run interrupted by Ctrl-C (INTERRUPTED) raises
    KeyboardInterrupt, so the point is not recorded and a rerun computes it; the checkpoint
    ibcheck writes on Ctrl-C goes to a temporary folder, removed at once (not into the current
    folder: a sweep resumes by points)."""
    s = IBSettings(**settings)
    with tempfile.TemporaryDirectory(prefix="ibcheck-sweep-") as tmp:
        where = dataclasses.replace(s, interrupt_path=os.path.join(tmp, "interrupted.npz"))
        res = simulate(Scene.from_dict(scene), where)
    if res.status == STATUS_INTERRUPTED:
        raise KeyboardInterrupt(res.message)
    res = dataclasses.replace(res, settings=s)  # the settings as given, without the tmp path
    return as_modes_result(res), res


def reversal_times(ib: IBResult) -> np.ndarray:
    """When the flow of the IB run changed sign. A flow with known reversal times (reversal,
    square wave) gives them, as modes.simulate records them (FlowProtocol.known_reversals up to
    the run's t_end); a threshold flow, whose reversals the run decides on its shape, gives the
    first saved time after each sign change of the recorded chi (to save_every steps)."""
    flow = ib.scene.flow
    if isinstance(flow, ThresholdReversal):
        chi = np.asarray(ib.chi)
        return np.asarray(ib.t)[1:][np.sign(chi[1:]) != np.sign(chi[:-1])]
    t_end = ib.settings.t_end if ib.settings.t_end is not None else ib.scene.t_end
    return np.array(flow.known_reversals(t_end), dtype=float)


def as_modes_result(ib: IBResult) -> Result:
    """The IB run as a modes.Result, for modes.diagnostics: t, p (m = 2..M of the measured
    polygon), sigma (the mean spring tension, thesis eq. A.12; also as sigma_avg, the IB has no
    step average), chi, status and message (IBResult's: 0 ok, 1 unstable, 3 shape lost, 4 time
    step too coarse), method = the IB scheme, dt and wall_time_s of the run, drift_tol None (the
    IB is not judged on its length). delta is the measured Delta = L / R - 2 pi of the polygon
    (ibcheck.extract.excess_length, docs/model.md "Shape"), so delta0 and delta_drift are those
    of the polygon. For a permeable scene R and the osmotic pressure Pi come along, and
    delta_drift is that of the total length, as for modes (docs/model.md 6)."""
    if ib.scene is None:
        raise ValueError("as_modes_result needs an IBResult with its scene")
    sc = ib.scene
    delta = np.array([excess_length(L, R) for L, R in zip(ib.length, ib.R, strict=True)])
    permeable = sc.permeable or sc.osmosis is not None
    extra: dict[str, Any] = {}
    if permeable:
        pi = ib.info.get("Pi")
        extra = {"R": np.asarray(ib.R), "area": np.asarray(ib.area),
                 "Pi": None if pi is None else np.asarray(pi, dtype=float)}  # fmt: skip
    info = dict(ib.info)
    info.update(wall_time_s=ib.wall_time_s, n_steps=ib.n_steps, solver="ibcheck")
    return Result(
        t=np.asarray(ib.t),
        m=ib.m,
        p=np.asarray(ib.p),
        sigma=np.asarray(ib.sigma),
        sigma_avg=np.asarray(ib.sigma),
        chi=np.asarray(ib.chi),
        delta=delta,
        reversal_times=reversal_times(ib),
        status=int(ib.status),
        message=ib.message,
        scene=sc,
        method=ib.settings.scheme,
        dt=float(ib.info["dt"]),
        save_every=int(ib.settings.save_every),
        seed=int(ib.settings.seed),
        info=info,
        drift_tol=None,
        **extra,
    )


def save(result: IBResult, stem: Path) -> Path:
    """Write the IBResult to STEM.npz (IBResult.save: arrays + JSON metadata, no pickle)."""
    path = Path(stem).with_name(Path(stem).name + ".npz")
    result.save(str(path))
    return path


def label(settings: Mapping[str, Any]) -> str:
    dt = settings.get("dt")
    step = "default dt" if dt is None or not math.isfinite(float(dt)) else f"dt = {dt:g}"
    return (f"ibcheck.simulate ({settings['scheme']}, n = {settings['n']}, N = {settings['N']}, "
            f"box = {settings['box']:g}, {step})")  # fmt: skip


SWEEP_SOLVER = SweepSolver(name="ibcheck", keys=KEYS, resolve=resolve, run=run, save=save,
                           label=label)  # fmt: skip

__all__ = ["KEYS", "SWEEP_SOLVER", "as_modes_result", "resolve", "reversal_times", "run"]
