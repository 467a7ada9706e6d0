"""The linear mode model as a registered solver ("linear"; docs/architecture.md "Solvers").

`run` is `modes.simulate` with the settings of `plan`; `from_modes_result` is the one adapter
from a `modes.Result` to the shared `SolverResult`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from modes.scene import Scene
from modes.solvers.protocol import Capabilities, Plan, check_keys, settings_of
from modes.solvers.result import SolverResult

#: the settings of a linear run (arguments of modes.simulate)
KEYS = ("method", "dt", "save_every", "project", "fixman", "drift_tol", "rtol", "atol")

#: per-step wall time of the numba kernels, seconds = c0 + c1 (M - 1), deterministic (rk4) and
#: noisy (default heun: projection + Fixman): the fits of `python benchmarks/plan_costs.py`
#: (benchmarks/results/plan_costs.json "fit", M = 32..512, load average 2.4-4.2; misfit
#: <= 37 %); the other kernel schemes cost less per step than rk4 (deterministic) or about as
#: much as heun (noisy). The scipy references (bdf, radau) and the sdeint peers run in Python:
#: ~100x (docs/performance.md, bench_peers).
STEP_COST_DET = (3.7e-7, 1.33e-8)
STEP_COST_NOISE = (2.5e-7, 6.3e-8)
PYTHON_FACTOR = 100.0


def default_method(scene: Scene) -> str:
    """rk4 for a deterministic scene, heun (Stratonovich, the Fixman drift on) with noise."""
    return "heun" if scene.noise else "rk4"


def from_modes_result(res: Any, seed: int | None = None) -> SolverResult:
    """The shared vocabulary of one `modes.Result`: p, sigma, chi, delta and the reversal
    times as they are; sigma_avg (the step-averaged applied tension) in extras."""
    settings = {"method": res.method, "dt": res.dt, "save_every": res.save_every,
                "drift_tol": res.drift_tol, "fixman": bool(res.info.get("fixman", False)),
                "project": res.info.get("project")}  # fmt: skip
    return SolverResult(
        solver="linear", scene=res.scene, t=res.t, m=res.m, p=res.p, sigma=res.sigma,
        chi=res.chi, delta=res.delta, reversal_times=res.reversal_times, status=res.status,
        message=res.message, method=res.method, settings=settings,
        seed=res.seed if seed is None else seed, wall_time_s=res.wall_time_s,
        n_steps=res.n_steps, R=res.R, area=res.area, Pi=res.Pi,
        extras={"sigma_avg": res.sigma_avg}, native=res,
    )  # fmt: skip


@dataclass(frozen=True)
class LinearSolver:
    """modes.simulate behind the Solver protocol."""

    name: str = "linear"
    kind: str = "linear"
    rank: int = 0
    description: str = ("the linear Fourier-mode model (modes.simulate): m = 2..M, tension "
                        "from the length constraint at every instant")  # fmt: skip
    capabilities: Capabilities = field(default_factory=Capabilities)

    def refusal(self, scene: Scene) -> str | None:
        return self.capabilities.refusal(self.name, scene)

    def settings_keys(self) -> tuple[str, ...]:
        return KEYS

    def resolve(self, table: Mapping[str, Any] | None = None) -> dict[str, Any]:
        t = dict(table or {})
        check_keys(self.name, t, KEYS)
        return {"method": t.get("method"), "dt": t.get("dt"),
                "save_every": int(t.get("save_every", 1)), "project": t.get("project"),
                "fixman": t.get("fixman"), "drift_tol": t.get("drift_tol", _drift_tol()),
                "rtol": t.get("rtol", 1e-8), "atol": t.get("atol", 1e-12)}  # fmt: skip

    def plan(
        self,
        scene: Scene,
        tolerance: float | None = None,
        *,
        seeds: tuple[int, ...] = (0,),
        **settings: Any,
    ) -> Plan:
        """Method (rk4, or heun with noise), step (`modes.suggest_dt`), predicted cost from the
        kernels' per-step cost; tolerance: the drift tolerance on the conserved length that
        the run is judged against (default modes.solve.DRIFT_TOL)."""
        from modes.integrators import get_scheme
        from modes.solve import estimate_resources

        s = self.resolve(settings)
        if tolerance is not None:
            s["drift_tol"] = float(tolerance)
        s["method"] = s["method"] or default_method(scene)
        scheme = get_scheme(s["method"])
        est = estimate_resources(scene, s["method"], s["dt"], s["save_every"])
        if s["dt"] is None and scheme.code is not None:
            s["dt"] = est["dt"]
        steps = int(est["n_steps"])
        c0, c1 = STEP_COST_NOISE if scene.noise else STEP_COST_DET
        per = c0 + c1 * (scene.M - 1)
        if scheme.code is None:
            per *= PYTHON_FACTOR
        tol = s["drift_tol"]
        acc = (f"judged on the drift of the conserved length (tolerance {tol:g}); the linear "
               "model's own error against the nonlinear dynamics is O(|p|^2), not predicted"
               if tol is not None else "not judged (drift_tol None)")  # fmt: skip
        return Plan(solver=self.name, settings=s, steps=steps, wall_s=steps * per,
                    memory_bytes=est["array_bytes"], tolerance=tol, accuracy=acc)  # fmt: skip

    def run(
        self,
        scene: Scene,
        settings: Mapping[str, Any] | Plan | None = None,
        *,
        seed: int | None = None,
        progress: bool = False,
        checkpoint: str | Path | None = None,
    ) -> SolverResult:
        from modes.solve import simulate

        s = self.resolve(settings_of(settings))
        meth = s["method"] or default_method(scene)
        ck = None if checkpoint is None else str(checkpoint)
        res = simulate(scene, meth, s["dt"], save_every=s["save_every"], seed=seed,
                       project=s["project"], fixman=s["fixman"], drift_tol=s["drift_tol"],
                       rtol=s["rtol"], atol=s["atol"], progress=progress,
                       checkpoint=ck if ck and _kernel(meth) else None)  # fmt: skip
        return from_modes_result(res, seed)

    def resume(self, checkpoint: str | Path, *, progress: bool = False) -> SolverResult:
        from modes.solve import read_checkpoint_meta, simulate

        meta = read_checkpoint_meta(checkpoint)
        sc = Scene.from_dict(meta["scene"])
        res = simulate(sc, meta["method"], meta["dt"], save_every=int(meta["save_every"]),
                       seed=meta.get("seed"), resume_from=checkpoint, progress=progress,
                       checkpoint=checkpoint)  # fmt: skip
        return from_modes_result(res)

    def warm_up(self, scene: Scene) -> None:
        """Compile (or load) the kernels this scene's default method needs, saying so
        (modes.warmup), so that a timed run measures integration only."""
        from modes.warmup import warm_up

        warm_up(scene, default_method(scene), min(1e-6, scene.t_end / 4))

    def describe(self, settings: Mapping[str, Any]) -> str:
        dt = settings.get("dt")
        step = "default dt" if dt is None or not math.isfinite(float(dt)) else f"dt = {dt:g}"
        return f"modes.simulate ({settings.get('method') or 'rk4/heun'}, {step})"


def _drift_tol() -> float:
    from modes.solve import DRIFT_TOL

    return DRIFT_TOL


def _kernel(method: str) -> bool:
    from modes.integrators import get_scheme

    return get_scheme(method).code is not None


SOLVER = LinearSolver()
