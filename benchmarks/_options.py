"""What a benchmark ran with, recorded in its result file (issue 22).

Every speed benchmark of `modes` writes, for each kind of timed run, the scene
(`Scene.to_dict`), the method, the options that ran (`project`, `fixman`, from the Result's
info) and whether they are what `modes.simulate(scene, method, dt)` does by default
(`modes.solve.default_project` / `default_fixman`); a run that is not the default says why.
tests/test_bench_options.py checks these records against `modes.solve` without running any
benchmark, so a benchmark whose scene or options drift away from simulate's defaults without
saying so fails the suite.
"""

from __future__ import annotations

from typing import Any

import modes
from modes.solve import default_fixman, default_project


def defaults(scene: modes.Scene, method: str) -> dict[str, bool]:
    """The options `simulate` picks for (scene, method) when they are not given."""
    return {"project": bool(default_project(scene, method) or method == "expou"),
            "fixman": bool(default_fixman(scene, method))}  # fmt: skip


def record(
    label: str,
    scene: modes.Scene,
    method: str,
    result: modes.Result | None = None,
    *,
    project: bool | None = None,
    fixman: bool | None = None,
    why: str = "",
) -> dict[str, Any]:
    """The record of one kind of run. The options are taken from `result.info` (what ran)
    when a Result is given, else from `project` / `fixman` (for the sdeint peers, whose
    projection is none: sdeint has no length projection). `why` is required when the options
    are not simulate's defaults."""
    if result is not None:
        project = bool(result.info.get("project", False)) or method == "expou"
        fixman = bool(result.info.get("fixman", False))
    if project is None or fixman is None:
        raise ValueError(f"{label}: give a Result or both project and fixman")
    d = defaults(scene, method)
    ran = {"project": bool(project), "fixman": bool(fixman)}
    is_default = ran == d
    if not is_default and not why:
        raise ValueError(f"{label}: {method} ran with {ran}, not simulate's defaults {d}; say why")
    return {"label": label, "method": method, "scene": scene.to_dict(), **ran,
            "simulate_defaults": d, "is_default": is_default, "why": why}  # fmt: skip
