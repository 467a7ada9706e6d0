"""The boundary-integral solver as a registered solver ("bi"; docs/architecture.md "Solvers",
docs/bicheck.md): `run` is `bicheck.simulate`, `from_bi_result` the one adapter from a
`BIResult` to the shared `modes.solvers.SolverResult`.

Deterministic scenes pick it by default (rank above the IB's); it refuses noise, permeation,
a fixed tension and lambda <= 0, each in one line naming the scene field.
"""

from __future__ import annotations  # noqa: I001  (modes.solvers: first-party on main)

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from modes.scene import Scene
from modes.solvers.protocol import (
    RUN_FILE_FIELDS,
    Capabilities,
    Plan,
    check_keys,
    dataclass_keys,
    resolve_dataclass,
    run_with_interrupt_path,
    settings_of,
)
from modes.solvers.result import SolverResult

#: BISettings fields a plan or a sweep does not take (one run's files: `run` places them)
EXCLUDED = RUN_FILE_FIELDS


def _keys() -> tuple[str, ...]:
    from bicheck.settings import BISettings

    return dataclass_keys(BISettings, EXCLUDED)


def from_bi_result(bi: Any) -> SolverResult:
    """The shared vocabulary of one `BIResult`: p, sigma (the arclength mean of the Helfrich
    tension, docs/bicheck.md 3.2), chi (the flow of the step that ended at t), delta = L / R -
    2 pi of the spectral curve, the nodes about the area centroid; area, length, R, centroid,
    angle, spacing (and sigma_field when stored) and the run's scalar info in extras."""
    if bi.scene is None:
        raise ValueError("from_bi_result needs a BIResult with its scene")
    settings = {k: v for k, v in dataclasses.asdict(bi.settings).items() if k not in EXCLUDED}
    extras: dict[str, Any] = {k: np.asarray(getattr(bi, k)) for k in
                              ("area", "length", "R", "cx", "cy", "angle", "spacing")}  # fmt: skip
    if bi.sigma_field is not None:
        extras["sigma_field"] = np.asarray(bi.sigma_field)
    extras.update({k: v for k, v in bi.info.items()
                   if isinstance(v, int | float | str | bool) and v is not None})  # fmt: skip
    return SolverResult(
        solver="bi", scene=bi.scene, t=np.asarray(bi.t), m=bi.m, p=np.asarray(bi.p),
        sigma=np.asarray(bi.sigma), chi=np.asarray(bi.chi), delta=np.asarray(bi.delta),
        reversal_times=np.asarray(bi.reversal_times), status=bi.status, message=bi.message,
        method=bi.settings.scheme, settings=settings, seed=None,
        wall_time_s=bi.wall_time_s, n_steps=bi.n_steps,
        x=np.asarray(bi.X) - np.asarray(bi.cx)[:, None],
        y=np.asarray(bi.Y) - np.asarray(bi.cy)[:, None], extras=extras, native=bi,
    )  # fmt: skip


@dataclass(frozen=True)
class BISolver:
    """bicheck.simulate behind the Solver protocol."""

    name: str = "bi"
    kind: str = "nonlinear"
    rank: int = 20
    description: str = ("the boundary-integral solver (bicheck.simulate): free-space Stokes, "
                        "Kress single layer and double layer, exact local inextensibility, "
                        "any viscosity ratio, deterministic")  # fmt: skip
    capabilities: Capabilities = field(default_factory=lambda: Capabilities(
        noise=False, permeation=False, lam="any", fixed_tension=False))  # fmt: skip

    def refusal(self, scene: Scene) -> str | None:
        why = self.capabilities.refusal(self.name, scene)
        if why is None and not (math.isfinite(scene.params.lam) and scene.params.lam > 0):
            why = f"solver 'bi' needs params.lam > 0, got {scene.params.lam:g}"
        return why

    def settings_keys(self) -> tuple[str, ...]:
        return _keys()

    def resolve(self, table: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Every BISettings field (defaults filled in) from `table`; ValueError for an unknown
        key (listing the known ones) or a value BISettings refuses (naming it)."""
        from bicheck.settings import BISettings

        return resolve_dataclass(self.name, BISettings, table, _keys())

    def plan(
        self,
        scene: Scene,
        tolerance: float | None = None,
        *,
        seeds: tuple[int, ...] = (0,),
        **settings: Any,
    ) -> Plan:
        """The settings (tolerance: the local error per step in R0, time_tol; N from the
        scene unless given) and what is known before the run: the step is adaptive, so the
        number of steps and the wall time are not predicted."""
        from bicheck.settings import DEFAULT_TIME_TOL
        from bicheck.solve import check, dt_bound

        tol = DEFAULT_TIME_TOL if tolerance is None else tolerance
        if isinstance(tol, bool) or not isinstance(tol, int | float) or not 0 < tol < 1:
            raise ValueError(f"tolerance of solver 'bi' (local error per step, R0; time_tol) "
                             f"must be in (0, 1), got {tol!r}")  # fmt: skip
        s = self.resolve({**settings, "time_tol": float(tol)})
        from bicheck.settings import BISettings

        st = BISettings(**s)
        N, M = check(scene, st)
        s["N"] = N
        acc = (f"local time-step error <= {tol:g} R0 per step (adaptive bdf2 unless dt is "
               "given) and area, length within conservation_tol (docs/bicheck.md 4.3)")  # fmt: skip
        notes = (f"N = {N} nodes, M = {M}; accuracy bound of a fixed step "
                 f"{dt_bound(scene, st, M):.3g} tau",)  # fmt: skip
        return Plan(solver=self.name, settings=s, steps=None, wall_s=None,
                    memory_bytes=float(8 * 9 * N * N * 2), tolerance=float(tol),
                    predicted_error=None, accuracy=acc, notes=notes)  # fmt: skip

    def run(
        self,
        scene: Scene,
        settings: Mapping[str, Any] | Plan | None = None,
        *,
        seed: int | None = None,
        progress: bool = False,
        checkpoint: str | Path | None = None,
    ) -> SolverResult:
        """bicheck.simulate(scene, BISettings(**settings)) (deterministic: `seed` is not
        used); Ctrl-C gives INTERRUPTED with the checkpoint at `checkpoint` (a temporary file
        when None, removed)."""

        from bicheck.settings import BISettings
        from bicheck.solve import simulate

        s = dict(settings_of(settings))
        check_keys(self.name, s, _keys())
        st = BISettings(**s)
        res = run_with_interrupt_path(simulate, scene, st, checkpoint, progress=progress,
                                      prefix="bicheck-run-")  # fmt: skip
        return from_bi_result(dataclasses.replace(res, settings=st))

    def resume(self, checkpoint: str | Path, *, progress: bool = False) -> SolverResult:
        from bicheck.solve import resume

        return from_bi_result(resume(str(checkpoint), progress=progress))

    def refined(self, result: SolverResult) -> dict[str, Any] | None:
        """Settings for a rerun that would meet the tolerance a run missed: for a fixed-step
        run INACCURATE on its error estimate, the step its message names (0.5 dt time_tol /
        max estimate, docs/bicheck.md 4.3); for an adaptive run INACCURATE on the area or
        length drift, time_tol / 10. None otherwise."""
        from modes.status import Status

        if result.status is not Status.INACCURATE:
            return None
        ex, st = result.extras, dict(result.settings)
        err, tol = ex.get("local_error_max"), st.get("time_tol")
        if st.get("dt") is not None and err is not None and tol is not None and err > tol:
            return {**st, "dt": 0.5 * float(st["dt"]) * float(tol) / float(err)}
        if st.get("dt") is None and tol is not None:
            return {**st, "time_tol": float(tol) / 10.0}
        return None

    def warm_up(self, scene: Scene) -> None:
        """Compile (or load from numba's cache) the layer-potential kernels with a tiny run."""
        import time

        import modes
        from bicheck.solve import simulate

        print("preparing the BI solver (numba compiles its kernels on the first run only) ...",
              flush=True)  # fmt: skip
        t0 = time.perf_counter()
        simulate(modes.Scene(M=3, t_end=1e-4), N=16)
        print(f"  ready in {time.perf_counter() - t0:.1f} s")

    def describe(self, settings: Mapping[str, Any]) -> str:
        dt = settings.get("dt")
        step = (f"adaptive, time_tol = {settings.get('time_tol'):g}" if dt is None
                else f"dt = {dt:g}")  # fmt: skip
        return f"bicheck.simulate ({settings.get('scheme')}, N = {settings.get('N')}, {step})"


SOLVER = BISolver()
