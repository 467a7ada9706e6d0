"""Speed figures describe what a user gets (issue 22): every committed speed result of `modes`
records, for each kind of timed run, the scene, the method, the options that ran (`project`,
`fixman`, taken from the Result) and whether they are `simulate`'s defaults; a run that is not
says why (benchmarks/_options.py). These tests read the committed result files and compare the
records with `modes.solve.default_project` / `default_fixman` for the recorded scene, without
running any benchmark: a result whose scene or options differ from the defaults without saying
so, or whose claim is stale because the defaults changed, fails here.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

import modes
from modes.solve import default_fixman, default_project

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
#: the result files behind the speed figures of docs/performance.md and docs/speed_accuracy.md 4
SPEED_RESULTS = ("bench_default_path.json", "bench_stochastic.json", "bench_peers.json")


def _defaults(scene: modes.Scene, method: str) -> dict[str, bool]:
    # what simulate(scene, method, dt) runs when project and fixman are not given: the
    # projection where default_project says so (expou always projects), the Fixman drift where
    # default_fixman says so (docs/stochastic.md 1 and 7; modes/solve.py `simulate`)
    return {"project": bool(default_project(scene, method)) or method == "expou",
            "fixman": bool(default_fixman(scene, method))}  # fmt: skip


@pytest.mark.parametrize("name", SPEED_RESULTS)
def test_speed_results_record_their_options_against_simulates_defaults(name: str) -> None:
    data = json.loads((RESULTS / name).read_text())
    runs = data.get("runs")
    assert runs, f"{name} records no runs (benchmarks/_options.py `record`)"
    seen_default = False
    for run in runs:
        scene = modes.Scene.from_dict(run["scene"])
        d = _defaults(scene, run["method"])
        ran = {"project": run["project"], "fixman": run["fixman"]}
        assert run["simulate_defaults"] == d, (name, run["label"], run["simulate_defaults"], d)
        assert run["is_default"] is (ran == d), (name, run["label"], ran, d)
        if ran != d:
            assert run["why"].strip(), f"{name}: {run['label']} is not simulate's default: why?"
        seen_default |= ran == d
    assert seen_default, f"{name} times nothing with simulate's defaults"


def test_default_path_benchmark_times_the_default_and_says_what_the_others_are() -> None:
    """bench_default_path.json: its "default" piece ran with the defaults (projection and
    Fixman drift on the thermal scene), the others are the plain scheme and the two parts."""
    runs = {r["label"]: r for r in json.loads((RESULTS / "bench_default_path.json").read_text())
            ["runs"]}  # fmt: skip
    assert runs["default"]["is_default"] and runs["default"]["project"]
    assert runs["default"]["fixman"]
    for k, ran in (("plain", (False, False)), ("projection", (True, False)),
                   ("fixman", (False, True))):  # fmt: skip
        assert (runs[k]["project"], runs[k]["fixman"]) == ran and not runs[k]["is_default"]


def test_record_refuses_a_non_default_run_without_a_reason() -> None:
    spec = importlib.util.spec_from_file_location("_options", ROOT / "benchmarks" / "_options.py")
    assert spec is not None and spec.loader is not None
    opt = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(opt)
    sc = modes.Scene(params=modes.ModelParams(theta=1e-3), shape=modes.Equilibrium(delta=0.06),
                     M=8, t_end=1e-3, noise=True)  # fmt: skip
    assert opt.record("d", sc, "heun", project=True, fixman=True)["is_default"]
    with pytest.raises(ValueError, match="say why"):
        opt.record("p", sc, "heun", project=False, fixman=False)
    r = opt.record("p", sc, "heun", project=False, fixman=False, why="the plain scheme")
    assert not r["is_default"] and r["why"]
    # without noise the defaults are neither (the deterministic scheme is not projected)
    det = sc.replace(noise=False)
    assert opt.record("rk2", det, "rk2", project=False, fixman=False)["is_default"]
