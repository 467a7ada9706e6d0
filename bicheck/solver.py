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

# The plan's cost model (docs/bicheck.md 8.6), measured by `python benchmarks/bi_plan_model.py`
# (benchmarks/results/bi_plan_model.json, "fit"; the constants are copied from it by hand and
# the benchmark run again, so that its ratios show the code's model). Adaptive bdf2 at the
# default mode_rtol: accepted steps ~ (STEPS_PER_STRAIN, or STEPS_PER_STRAIN_ONE_REVERSAL for
# a single reversal) x the strain after the flow first reverses + STEPS_PER_STRAIN_STEADY x the
# strain before it (strain: the integral of |chi| dt), x max(1, N / 80)^STEPS_N_EXP, and at
# least STEPS_REST (a shape relaxing without flow).
#: accepted steps per unit strain once a threshold-reversal (or periodic, custom) flow has
#: reversed: the envelope (largest) of the reversal phases of the stored study runs (N = 80)
STEPS_PER_STRAIN = 1500.0
#: the same after the one reversal of a Reversal flow: the envelope of the thesis's two single
#: reversals timed by the benchmark (N = 160, scaled to N = 80 by STEPS_N_EXP)
STEPS_PER_STRAIN_ONE_REVERSAL = 620.0
#: accepted steps per unit strain of a flow that has not reversed: the envelope of the steady
#: phases (t' = 0..1) of the stored study runs
STEPS_PER_STRAIN_STEADY = 170.0
#: accepted steps of a shape relaxing without flow: the envelope of no-flow runs of both
#: vesicles, t_end = 0.1..5 tau (nearly independent of t_end: the fast modes decay first)
STEPS_REST = 710.0
#: accepted steps grow with N (more Fourier coefficients under mode_rtol): x (N / 80)^
#: STEPS_N_EXP above N = 80 (fitted on N = 80..160, extrapolated beyond), x 1 below
STEPS_N_EXP = 0.78
#: seconds per accepted step (rejected attempts included) at N = 80, and its exponent in N:
#: STEP_COST_80 (N / 80)^STEP_COST_EXP, a least-squares power law of timed adaptive runs
STEP_COST_80 = 1.12e-3
STEP_COST_EXP = 1.17


def _keys() -> tuple[str, ...]:
    from bicheck.settings import BISettings

    return dataclass_keys(BISettings, EXCLUDED)


def strain_parts(scene: Scene, t_end: float | None = None) -> tuple[float, float]:
    """The strain of `scene`'s flow over [0, t_end] (the integral of |chi(t)| dt; docs/bicheck.md
    8.6), split into (before the flow first reverses, from then on): Steady all before;
    Reversal and ThresholdReversal before t0 / t_first; Periodic (square: |chi| t_end; sine:
    the integral of |chi sin(2 pi t / period)|, exactly) and Custom (trapezoid rule on 257
    points) all after."""
    from modes.flows import Custom, Periodic, Reversal, Steady, ThresholdReversal

    T = float(scene.t_end if t_end is None else t_end)
    f = scene.flow
    chi = abs(float(f.chi))
    if isinstance(f, Steady):
        return chi * T, 0.0
    if isinstance(f, Reversal | ThresholdReversal):
        t1 = min(T, float(f.t0 if isinstance(f, Reversal) else f.t_first))
        return chi * t1, chi * (T - t1)
    if isinstance(f, Periodic):
        if f.waveform == "square":
            return 0.0, chi * T
        # |sin| integrated: 2 P / pi per full period P, the rest exactly
        P = float(f.period)
        k, r = divmod(T, P / 2)
        rest = (P / (2 * math.pi)) * (1.0 - math.cos(2 * math.pi * r / P))
        return 0.0, chi * (k * P / math.pi + rest)
    if isinstance(f, Custom):
        t = np.linspace(0.0, T, 257)
        v = np.abs([float(f.chi_at(float(x))) for x in t])
        return 0.0, float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)))
    return 0.0, chi * T  # an unknown protocol: its |chi| over the whole run, as reversing


def _n_factor(N: int) -> float:
    """The step count's factor for N nodes (docs/bicheck.md 8.6): max(1, N / 80)^STEPS_N_EXP."""
    return max(1.0, N / 80.0) ** STEPS_N_EXP


def step_seconds(N: int) -> float:
    """Predicted seconds per accepted step at N nodes (STEP_COST_80 (N / 80)^STEP_COST_EXP;
    docs/bicheck.md 8.6)."""
    return STEP_COST_80 * (N / 80.0) ** STEP_COST_EXP


def _k_after(scene: Scene) -> float:
    """Steps per unit strain after the first reversal: STEPS_PER_STRAIN_ONE_REVERSAL for a
    Reversal flow, STEPS_PER_STRAIN otherwise (docs/bicheck.md 8.6)."""
    from modes.flows import Reversal

    return STEPS_PER_STRAIN_ONE_REVERSAL if isinstance(scene.flow, Reversal) else STEPS_PER_STRAIN


def predicted_steps(scene: Scene, N: int = 80, t_end: float | None = None) -> float:
    """Accepted steps of an adaptive bdf2 run at the default mode_rtol (docs/bicheck.md 8.6):
    (STEPS_PER_STRAIN_STEADY x the strain before the first reversal + STEPS_PER_STRAIN, or
    STEPS_PER_STRAIN_ONE_REVERSAL for a Reversal flow, x the strain after it) x
    max(1, N / 80)^STEPS_N_EXP, at least STEPS_REST."""
    before, after = strain_parts(scene, t_end)
    k = _k_after(scene)
    return max(STEPS_REST, (STEPS_PER_STRAIN_STEADY * before + k * after) * _n_factor(N))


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
        scene unless given) and the predicted cost (docs/bicheck.md 8.6): with a fixed dt its
        step count; adaptive bdf2, the measured steps-per-strain model (`predicted_steps`, an
        envelope of the stored study runs); wall time: steps x `step_seconds(N)`. Adaptive
        euler is not modelled (steps and wall time None)."""
        from bicheck.settings import DEFAULT_TIME_TOL
        from bicheck.solve import check, dt_bound

        if tolerance is None:  # a time_tol among the settings is the tolerance
            tolerance = settings.pop("time_tol", None)
        tol = DEFAULT_TIME_TOL if tolerance is None else tolerance
        if isinstance(tol, bool) or not isinstance(tol, int | float) or not 0 < tol < 1:
            raise ValueError(f"tolerance of solver 'bi' (local error per step, R0; time_tol) "
                             f"must be in (0, 1), got {tol!r}")  # fmt: skip
        s = self.resolve({**settings, "time_tol": float(tol)})
        from bicheck.settings import DEFAULT_MODE_RTOL, BISettings

        st = BISettings(**s)
        N, M = check(scene, st)
        s["N"] = N
        st = BISettings(**s)
        t_end = float(scene.t_end if st.t_end is None else st.t_end)
        acc = (f"local time-step error <= {tol:g} R0 per step (adaptive bdf2 unless dt is "
               "given) and area, length within conservation_tol (docs/bicheck.md 4.3)")  # fmt: skip
        notes = [f"N = {N} nodes, M = {M}; accuracy bound of a fixed step "
                 f"{dt_bound(scene, st, M):.3g} tau"]  # fmt: skip
        steps: int | None
        if st.dt is not None:
            steps = max(1, math.ceil(t_end / st.dt - 1e-9))
            notes.append(f"fixed steps: t_end / dt = {steps}")
        elif st.scheme == "bdf2":
            before, after = strain_parts(scene, t_end)
            k = _k_after(scene)
            steps = max(1, math.ceil(predicted_steps(scene, N, t_end)))
            notes.append(
                f"adaptive steps ~{k:g} per unit strain after the flow reverses ({after:.3g}) "
                f"+ {STEPS_PER_STRAIN_STEADY:g} before ({before:.3g}), x {_n_factor(N):.3g} "
                f"for N, at least {STEPS_REST:g}: an envelope of measured runs at the default "
                "mode_rtol (docs/bicheck.md 8.6)")  # fmt: skip
            if st.mode_rtol != DEFAULT_MODE_RTOL:
                notes.append(f"mode_rtol = {st.mode_rtol} is not the model's "
                             f"{DEFAULT_MODE_RTOL:g}: its step count is not modelled")  # fmt: skip
        else:
            steps = None
            notes.append(f"adaptive {st.scheme}: steps not modelled (measured for bdf2 only)")
        wall = None
        if steps is not None:
            wall = steps * step_seconds(N)
            notes.append(f"~{step_seconds(N) * 1e3:.3g} ms per step at N = {N} (timed on this "
                         "shared 2-core box; several times more under load)")  # fmt: skip
            if steps > st.max_steps:
                notes.append(f"more steps than max_steps = {st.max_steps}: the run would stop "
                             "FAILED")  # fmt: skip
        return Plan(solver=self.name, settings=s, steps=steps, wall_s=wall,
                    memory_bytes=float(8 * 9 * N * N * 2), tolerance=float(tol),
                    predicted_error=None, accuracy=acc, notes=tuple(notes))  # fmt: skip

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
