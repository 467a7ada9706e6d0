"""The `Solver` protocol: one problem (a `modes.scene.Scene`), many solvers behind one
interface (docs/architecture.md "Solvers").

A solver declares its name, what it is (`kind`: "linear" or "nonlinear"; `rank`: which
nonlinear solver a command picks by default), what scenes it accepts (`capabilities` and
`refusal(scene)`: a one-line reason naming the scene field, or None), how it turns a table of
settings into its own (`settings_keys`, `resolve`), what a run will cost and how accurate it
will be before it starts (`plan(scene, tolerance, seeds=...)` -> `Plan`; seeds: the
realizations that will run, which a plan may look at), and how it runs
(`run(scene, settings, seed=...)` -> `modes.solvers.SolverResult`, with Ctrl-C giving status
INTERRUPTED and, where it can, a checkpoint that its optional `resume` continues).

Solvers are found by entry points (group `vesicle_modes.solvers`, modes/solvers/registry.py):
a third-party package adds one without touching this repository.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from modes.scene import Scene
from modes.solvers.result import SolverResult, jsonable

#: the flow protocols of modes.flows by their scene-file kind
FLOW_KINDS = ("steady", "reversal", "threshold", "periodic", "custom")


@dataclass(frozen=True)
class Capabilities:
    """What scenes a solver accepts. noise: thermal fluctuations; permeation: psi > 0 or an
    osmotic law; lam: "any" or "1" (viscosity ratio 1 only); fixed_tension: scenes with a
    prescribed tension (params.tension); flows: the flow kinds (FLOW_KINDS)."""

    noise: bool = True
    permeation: bool = True
    lam: str = "any"
    fixed_tension: bool = True
    flows: tuple[str, ...] = FLOW_KINDS

    def refusal(self, solver: str, scene: Scene) -> str | None:
        """A one-line reason this solver cannot run `scene` (naming the field), or None."""
        if scene.noise and not self.noise:
            return f"solver {solver!r} has no thermal noise: set noise = false"
        if (scene.permeable or scene.osmosis is not None) and not self.permeation:
            return (f"solver {solver!r} has no permeation: set params.psi = 0 and no "
                    "[osmosis]")  # fmt: skip
        lam = float(scene.params.lam)
        if self.lam == "1" and lam != 1.0:
            return f"solver {solver!r} runs viscosity ratio 1 only: params.lam = {lam:g}"
        if scene.params.tension is not None and not self.fixed_tension:
            return (f"solver {solver!r} has no fixed-tension mode: params.tension = "
                    f"{scene.params.tension:g}")  # fmt: skip
        kind = flow_kind(scene)
        if kind not in self.flows:
            return f"solver {solver!r} does not run flow.kind = {kind!r} (it runs {self.flows})"
        return None


def flow_kind(scene: Scene) -> str:
    """The scene-file kind of the scene's flow ("steady", "reversal", ...)."""
    from modes.flows import Custom, Periodic, Reversal, Steady, ThresholdReversal

    for cls, name in ((ThresholdReversal, "threshold"), (Reversal, "reversal"),
                      (Periodic, "periodic"), (Custom, "custom"), (Steady, "steady")):  # fmt: skip
        if isinstance(scene.flow, cls):
            return name
    return type(scene.flow).__name__.lower()


@dataclass(frozen=True)
class Plan:
    """What a run of `solver` on `scene` will be, before it starts.

    settings: the solver's settings (JSON-able; `run` takes them); steps: predicted number of
    time steps (None: adaptive, unknown); wall_s: predicted wall time of one run in seconds on
    this machine (None: no cost model); memory_bytes: predicted peak memory of the saved
    arrays and the solver's state; tolerance: the accuracy asked for (the solver's own
    measure, named in `accuracy`); predicted_error: the error the solver predicts for these
    settings in that measure (None: no error model); accuracy: one sentence saying what the
    tolerance measures and whether the settings meet it; notes: anything else the user should
    read before the run."""

    solver: str
    settings: Mapping[str, Any]
    steps: int | None = None
    wall_s: float | None = None
    memory_bytes: float | None = None
    tolerance: float | None = None
    predicted_error: float | None = None
    accuracy: str = ""
    notes: tuple[str, ...] = ()
    extras: Mapping[str, Any] = field(default_factory=dict)

    @property
    def within_tolerance(self) -> bool | None:
        if self.tolerance is None or self.predicted_error is None:
            return None
        return bool(self.predicted_error <= self.tolerance)

    def cost_line(self) -> str:
        """'~1.2e4 steps, ~35 s, ~12 MB' (the parts that are known)."""
        parts = []
        if self.steps is not None:
            parts.append(f"~{self.steps:.3g} steps")
        if self.wall_s is not None and math.isfinite(self.wall_s):
            parts.append(f"~{_duration(self.wall_s)}")
        if self.memory_bytes is not None:
            parts.append(f"~{self.memory_bytes / 1e6:.3g} MB")
        return ", ".join(parts) if parts else "cost unknown"

    def line(self) -> str:
        """One line for a command to print before it runs."""
        acc = f"; {self.accuracy}" if self.accuracy else ""
        return f"{self.solver}: {self.cost_line()}{acc}"

    def to_dict(self) -> dict[str, Any]:
        d = jsonable(asdict(self))
        d["within_tolerance"] = self.within_tolerance
        return d


def _duration(s: float) -> str:
    if s < 90:
        return f"{s:.2g} s"
    if s < 5400:
        return f"{s / 60:.2g} min"
    return f"{s / 3600:.2g} h"


@runtime_checkable
class Solver(Protocol):
    """What the registry holds (see the module docstring). `run` never raises for a numerical
    failure (it is a status); it raises ValueError for bad input, naming the argument.

    Optional methods, used where a solver has them: `resume(checkpoint, progress=False)` ->
    SolverResult (continue an INTERRUPTED run from the checkpoint its `run` wrote);
    `refined(result)` -> settings for a rerun that would meet the tolerance a run missed, or
    None; `warm_up(scene)` (compile kernels before a timed run)."""

    name: str
    kind: str
    rank: int
    description: str
    capabilities: Capabilities

    def refusal(self, scene: Scene) -> str | None: ...

    def settings_keys(self) -> tuple[str, ...]: ...

    def resolve(self, table: Mapping[str, Any] | None = None) -> dict[str, Any]: ...

    def plan(
        self,
        scene: Scene,
        tolerance: float | None = None,
        *,
        seeds: tuple[int, ...] = (0,),
        **settings: Any,
    ) -> Plan: ...

    def run(
        self,
        scene: Scene,
        settings: Mapping[str, Any] | Plan | None = None,
        *,
        seed: int | None = None,
        progress: bool = False,
        checkpoint: str | Path | None = None,
    ) -> SolverResult: ...

    def describe(self, settings: Mapping[str, Any]) -> str: ...


def settings_of(settings: Mapping[str, Any] | Plan | None) -> dict[str, Any]:
    """The settings dict of a Plan, a mapping or None (empty)."""
    if settings is None:
        return {}
    if isinstance(settings, Plan):
        return dict(settings.settings)
    if isinstance(settings, Mapping):
        return dict(settings)
    raise TypeError(f"settings must be a mapping or a Plan, got {type(settings).__name__}")


def check_keys(solver: str, given: Mapping[str, Any], keys: tuple[str, ...]) -> None:
    """ValueError naming unknown settings keys, with the list of known ones."""
    unknown = sorted(set(given) - set(keys))
    if unknown:
        raise ValueError(f"unknown {solver} settings {unknown}; known: {list(keys)}")


#: settings fields of a nonlinear solver's dataclass that a plan or a sweep does not take (one
#: run's files: `run` places them)
RUN_FILE_FIELDS = ("checkpoint_every", "checkpoint_path", "interrupt_path")


def dataclass_keys(cls: type, excluded: tuple[str, ...] = RUN_FILE_FIELDS) -> tuple[str, ...]:
    """The init fields of a settings dataclass `cls` that a table may set (all but `excluded`)."""
    import dataclasses

    return tuple(f.name for f in dataclasses.fields(cls) if f.init and f.name not in excluded)


def resolve_dataclass(
    solver: str, cls: type, table: Mapping[str, Any] | None, keys: tuple[str, ...]
) -> dict[str, Any]:
    """Every field of `keys` of the settings dataclass `cls` (defaults filled in) from `table`;
    ValueError for an unknown key (listing the known ones) or a value `cls` refuses (naming it)."""
    t = dict(table or {})
    check_keys(solver, t, keys)
    return {k: v for k, v in asdict(cls(**t)).items() if k in keys}


def run_with_interrupt_path(
    simulate: Any,
    scene: Scene,
    settings: Any,
    checkpoint: str | Path | None,
    *,
    progress: bool,
    prefix: str,
) -> Any:
    """`simulate(scene, settings, progress=progress)` with its Ctrl-C checkpoint
    (`settings.interrupt_path`) at `checkpoint`, or in a temporary folder (removed) when None."""
    import dataclasses
    import tempfile

    if checkpoint is not None:
        return simulate(scene, dataclasses.replace(settings, interrupt_path=str(checkpoint)),
                        progress=progress)  # fmt: skip
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        where = dataclasses.replace(settings, interrupt_path=str(Path(tmp) / "ck.npz"))
        return simulate(scene, where, progress=progress)
