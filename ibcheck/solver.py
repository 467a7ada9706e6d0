"""The immersed-boundary solver as a registered solver ("ib"; docs/architecture.md "Solvers").

`plan` picks the grid that resolves the scene for a rate tolerance (`ibcheck.plan`: the
linear model's m* first, then `ibcheck.autogrid`), the scheme, and predicts the cost;
`run` is `ibcheck.simulate`; `from_ib_result` is the one adapter from an `IBResult` to the
shared `modes.solvers.SolverResult`.
"""

from __future__ import annotations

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

#: IBSettings fields a plan or a sweep does not take (the checkpoint files of one run: the
#: solver's `run` places them)
EXCLUDED = RUN_FILE_FIELDS
#: accepted steps of a deterministic adaptive run (default time_tol) per step of the fixed
#: default dt: 91,513 against 28,132 on the elongated threshold run to t' = 30 (n = 128, ros2;
#: rejected 0.4 %; benchmarks/results/ib_adaptive_elongated.json, `python
#: benchmarks/ib_adaptive.py elongated`). An envelope: the studies' deterministic runs to
#: t' <= 10 take 0.18-0.81 of it (benchmarks/results/ib_adaptive_steps.json).
ADAPTIVE_STEPS = 3.3
#: accepted steps of a noisy adaptive run per t_end / dt_max (the controller's largest step,
#: `ibcheck.solve.adaptive_bounds`): 1.28-2.02 on the 21 stochastic threshold runs of the
#: studies (n = 128, trap; `python benchmarks/ib_adaptive_steps.py`,
#: benchmarks/results/ib_adaptive_steps.json), their envelope. The fixed default dt is no
#: measure of these runs: they took 0.19-0.30 of its steps (the plan said 3.3, 11-17x over).
ADAPTIVE_STEPS_NOISY = 2.0
#: default tolerance of `plan`: the predicted relative error of the relaxation rate of the
#: mode the grid must resolve (ibcheck.autogrid, docs/ibcheck.md 11)
DEFAULT_RATE_TOL = 0.1


def _adaptive_dt_max(scene: Scene, ss: Any) -> float:
    """The largest step of an adaptive run of `scene` with settings `ss`
    (`ibcheck.solve.adaptive_bounds`, docs/ibcheck.md 3d)."""
    from ibcheck.schemes import make_scheme
    from ibcheck.setup import make_dynamics
    from ibcheck.solve import adaptive_bounds

    dyn, X, Y, (_, _, tscale), _ = make_dynamics(scene, ss)
    dt_stable, _ = dyn.stable_dt(X, Y)
    scheme = make_scheme(ss.scheme, dyn, X, Y, **(ss.scheme_options or {}))
    return float(adaptive_bounds(scene, ss, scheme, dt_stable, tscale, dyn.kT)["dt_max"])


def _keys() -> tuple[str, ...]:
    from ibcheck.setup import IBSettings

    return dataclass_keys(IBSettings, EXCLUDED)


def reversal_times(ib: Any) -> np.ndarray:
    """When the flow of the IB run changed sign: the run's own record (IBResult.reversal_times,
    located inside the step), else (a file written before it) a flow's known reversal times up
    to t_end, or for a threshold flow the first saved time after each sign change of the
    recorded chi."""
    rec = getattr(ib, "reversal_times", None)  # recorded by the run (files before: empty)
    if rec is not None and len(rec):
        return np.asarray(rec, dtype=float)
    from modes.flows import ThresholdReversal

    flow = ib.scene.flow
    if isinstance(flow, ThresholdReversal):
        chi = np.asarray(ib.chi)
        return np.asarray(ib.t)[1:][np.sign(chi[1:]) != np.sign(chi[:-1])]
    t_end = ib.settings.t_end if ib.settings.t_end is not None else ib.scene.t_end
    return np.array(flow.known_reversals(t_end), dtype=float)


def from_ib_result(ib: Any) -> SolverResult:
    """The shared vocabulary of one `IBResult`: p (the measured polygon's modes), sigma (the
    mean spring tension, thesis eq. A.12), chi, delta = L / R - 2 pi of the polygon
    (ibcheck.extract.excess_length), the membrane curve about the area centroid; the polygon's
    area, length, R, centroid, stretch and angle in extras (R, area and the osmotic pressure
    also as the shared fields for a permeable scene)."""
    from ibcheck.extract import excess_length

    if ib.scene is None:
        raise ValueError("from_ib_result needs an IBResult with its scene")
    sc = ib.scene
    delta = np.array([excess_length(L, R) for L, R in zip(ib.length, ib.R, strict=True)])
    permeable = sc.permeable or sc.osmosis is not None
    pi = ib.info.get("Pi") if permeable else None
    settings = {k: v for k, v in dataclasses.asdict(ib.settings).items() if k not in EXCLUDED}
    settings["dt"] = float(ib.info["dt"]) if "dt" in ib.info else settings.get("dt")
    extras: dict[str, Any] = {k: np.asarray(getattr(ib, k)) for k in
                              ("area", "length", "R", "cx", "cy", "stretch", "angle")}  # fmt: skip
    extras.update({k: v for k, v in ib.info.items() if _scalar_or_numbers(v)})
    return SolverResult(
        solver="ib", scene=sc, t=np.asarray(ib.t), m=ib.m, p=np.asarray(ib.p),
        sigma=np.asarray(ib.sigma), chi=np.asarray(ib.chi), delta=delta,
        reversal_times=reversal_times(ib), status=ib.status, message=ib.message,
        method=ib.settings.scheme, settings=settings, seed=int(ib.settings.seed),
        wall_time_s=ib.wall_time_s, n_steps=ib.n_steps,
        x=np.asarray(ib.X) - np.asarray(ib.cx)[:, None],
        y=np.asarray(ib.Y) - np.asarray(ib.cy)[:, None],
        R=np.asarray(ib.R) if permeable else None,
        area=np.asarray(ib.area) if permeable else None,
        Pi=None if pi is None else np.asarray(pi, dtype=float), extras=extras, native=ib,
    )  # fmt: skip


def _scalar_or_numbers(v: Any) -> bool:
    """A number, string or flag, or a list of numbers (the info values a SolverResult keeps)."""
    if isinstance(v, int | float | str | bool):
        return True
    return isinstance(v, list | tuple) and all(isinstance(x, int | float) for x in v)


@dataclass(frozen=True)
class IBSolver:
    """ibcheck.simulate behind the Solver protocol."""

    name: str = "ib"
    kind: str = "nonlinear"
    rank: int = 10
    description: str = ("the immersed-boundary solver (ibcheck.simulate): periodic box, FFT "
                        "Stokes, Peskin 4-point kernel, springs and bending, thermal noise, "
                        "permeation; viscosity ratio 1")  # fmt: skip
    capabilities: Capabilities = field(default_factory=lambda: Capabilities(lam="1"))

    def refusal(self, scene: Scene) -> str | None:
        return self.capabilities.refusal(self.name, scene)

    def settings_keys(self) -> tuple[str, ...]:
        return _keys()

    def resolve(self, table: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Every IBSettings field (defaults filled in) from `table`; ValueError for an unknown
        key (listing the known ones) or a value IBSettings refuses (naming it)."""
        from ibcheck.setup import IBSettings

        return resolve_dataclass(self.name, IBSettings, table, _keys())

    def plan(
        self,
        scene: Scene,
        tolerance: float | None = None,
        *,
        seeds: tuple[int, ...] = (0,),
        **settings: Any,
    ) -> Plan:
        """The grid (given n/N/box, or `ibcheck.plan.plan_comparison_grid` for the rate
        tolerance `tolerance`: the linear model runs first, once per seed of `seeds` with
        noise), the scheme ("auto" unless given),
        the default step and the predicted cost (`ibcheck.plan.predicted_step_seconds`)."""
        from ibcheck import plan as ibplan
        from ibcheck.setup import IBSettings, make_dynamics
        from ibcheck.solve import default_dt

        tol = DEFAULT_RATE_TOL if tolerance is None else tolerance
        if isinstance(tol, bool) or not isinstance(tol, int | float) or not 0 < tol < 0.5:
            raise ValueError(
                f"tolerance of solver 'ib' (the predicted relative error of the "
                f"rate of the mode to resolve) must be in (0, 0.5), got {tol!r}"
            )
        tol = float(tol)
        given = dict(settings)
        seeds = tuple(int(s) for s in seeds)
        scheme = given.pop("scheme", "auto")
        g = ibplan.plan_comparison_grid(scene, tol, seeds=seeds, n=given.pop("n", None),
                                        N=given.pop("N", None), box=given.pop("box", None),
                                        scheme=scheme)  # fmt: skip
        s = self.resolve({**given, "n": g.n, "N": g.N, "box": g.box, "scheme": g.scheme})
        if scene.params.tension is not None and "pretension" not in settings:
            s["pretension"] = float(scene.params.tension)  # the springs carry that tension
        dt = s.get("dt")
        if dt is None:
            ss = IBSettings(**s)
            dyn, X, Y, (_, _, tscale), _ = make_dynamics(scene, ss)
            dt_stable, _ = dyn.stable_dt(X, Y)
            dt = default_dt(scene, ss, dt_stable, tscale)
        t_end = s["t_end"] if s.get("t_end") is not None else scene.t_end
        steps = max(1, math.ceil(t_end / dt - 1e-9))
        notes_ad: tuple[str, ...] = ()
        ss = IBSettings(**s)
        from ibcheck.schemes import SCHEMES
        from ibcheck.solve import use_adaptive

        if use_adaptive(ss, SCHEMES[ss.scheme].info):
            # the step control of docs/ibcheck.md 3d, and it saves on a time grid (save_dt)
            # that every realization and the other solver of a comparison share. Its accepted
            # steps (measured): deterministic ADAPTIVE_STEPS x the fixed default's count,
            # noisy ADAPTIVE_STEPS_NOISY x t_end / dt_max (the controller's largest step)
            if s.get("save_dt") is None:
                k = max(1, round(t_end / (int(s["save_every"]) * dt)))
                s["save_dt"] = t_end / k
            if scene.noise:
                dt_max = _adaptive_dt_max(scene, ss)
                steps = max(1, math.ceil(ADAPTIVE_STEPS_NOISY * t_end / dt_max))
                how = (f"{ADAPTIVE_STEPS_NOISY:g} x t_end / dt_max (dt_max = {dt_max:.4g}, "
                       "the controller's largest step)")  # fmt: skip
            else:
                steps = max(1, math.ceil(ADAPTIVE_STEPS * steps))
                how = f"{ADAPTIVE_STEPS:g} x the fixed default step's count (an envelope)"
            notes_ad = (f"adaptive steps (time_tol {ss.time_tol or 'default'}): ~{how}, saves "
                        f"every {s['save_dt']:.4g} tau",)  # fmt: skip
        M = s["M"] if s.get("M") is not None else min(scene.M, s["N"] // 4)
        n_save = steps // int(s["save_every"]) + 2
        wall = steps * ibplan.predicted_step_seconds(g.n, g.scheme, scene.noise)
        acc = (f"predicted relative error of the m = {g.m_resolve} relaxation rate "
               f"{g.predicted_error:.3g} (tolerance {tol:g}; ibcheck.autogrid, "
               "docs/ibcheck.md 11)")  # fmt: skip
        notes = (g.line(), f"scheme: {g.scheme_reason}", *notes_ad)
        return Plan(solver=self.name, settings=s, steps=int(steps), wall_s=wall,
                    memory_bytes=ibplan.predicted_memory_bytes(g.n, g.N, n_save, M),
                    tolerance=tol, predicted_error=g.predicted_error, accuracy=acc,
                    notes=notes, extras={"grid": g.to_dict(), "dt": dt})  # fmt: skip

    def run(
        self,
        scene: Scene,
        settings: Mapping[str, Any] | Plan | None = None,
        *,
        seed: int | None = None,
        progress: bool = False,
        checkpoint: str | Path | None = None,
    ) -> SolverResult:
        """ibcheck.simulate(scene, IBSettings(**settings), seed=seed); Ctrl-C gives status
        INTERRUPTED with the checkpoint at `checkpoint` (a temporary file when None, removed)."""

        from ibcheck.setup import IBSettings
        from ibcheck.solve import simulate

        s = dict(settings_of(settings))
        check_keys(self.name, s, _keys())
        if seed is not None:
            s["seed"] = int(seed)
        if scene.params.tension is not None and "pretension" not in s:
            s["pretension"] = float(scene.params.tension)
        st = IBSettings(**s)
        res = run_with_interrupt_path(simulate, scene, st, checkpoint, progress=progress,
                                      prefix="ibcheck-run-")  # fmt: skip
        return from_ib_result(dataclasses.replace(res, settings=st))

    def resume(self, checkpoint: str | Path, *, progress: bool = False) -> SolverResult:
        from ibcheck.solve import resume

        return from_ib_result(resume(str(checkpoint), progress=progress))

    def refined(self, result: SolverResult) -> dict[str, Any] | None:
        """Settings for a rerun that would meet the time tolerance, for a deterministic run
        that ended INACCURATE on its local time-step error estimate (the step its message
        names, 0.5 dt time_tol / max error; docs/ibcheck.md 3b); None otherwise (also when it
        ended INACCURATE on its excess-length drift, which a smaller step does not cure)."""
        from modes.status import Status

        ex = result.extras
        err, tol, dt = ex.get("local_error_max"), ex.get("time_tol"), ex.get("dt")
        if (result.status is not Status.INACCURATE or result.scene.noise or err is None
                or tol is None or dt is None or not math.isfinite(err) or err <= 0
                or err <= tol):  # fmt: skip
            return None  # err <= tol: INACCURATE for another reason (the excess-length drift)
        return {**result.settings, "dt": 0.5 * float(dt) * float(tol) / float(err)}

    def warm_up(self, scene: Scene) -> None:
        """Compile (or load from numba's cache) the IB kernels with a run of a few steps on a
        coarse grid, saying how long it took."""
        import time

        from ibcheck.solve import simulate

        print("preparing the IB solver (numba compiles its kernels on the first run only) ...",
              flush=True)  # fmt: skip
        t0 = time.perf_counter()
        simulate(scene.replace(noise=False), n=32, N=64, box=8.0,
                 t_end=min(1e-7, scene.t_end / 100))  # fmt: skip
        print(f"  ready in {time.perf_counter() - t0:.1f} s")

    def describe(self, settings: Mapping[str, Any]) -> str:
        dt = settings.get("dt")
        step = "default dt" if dt is None or not math.isfinite(float(dt)) else f"dt = {dt:g}"
        return (f"ibcheck.simulate ({settings.get('scheme')}, n = {settings.get('n')}, "
                f"N = {settings.get('N')}, box = {settings.get('box'):g}, {step})")  # fmt: skip


SOLVER = IBSolver()
