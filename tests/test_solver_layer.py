"""The solver-neutral layer (issue 17; docs/architecture.md "Solvers"): one status enum, one
result vocabulary, solvers found by entry points. The proof that the layer names no solver:
a toy third solver written here (the exact solution of the linear equations at a fixed
tension, docs/model.md "Forces and mobility": p_m(t) = p_m(0) exp(-m (m^2 - 3/2 + sigma) t /
(2 (1 + lambda)))), registered through an entry point of a temporary distribution, runs through
`modes compare`, `modes sweep` and `modes animate` unchanged."""

from __future__ import annotations

import ast
import json
import math
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import modes
from modes.cli import main
from modes.solvers import Solver, SolverResult, registry
from modes.status import Status

ROOT = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------------------------
# the status enum
# --------------------------------------------------------------------------------------------
def test_status_values_names_and_exit_codes():
    assert [s.value for s in Status] == list(range(7)) and len({s.name for s in Status}) == 7
    # modes.Result's codes kept their meaning: 0 ok, 1 blow-up, 2 scipy failure, 3 drift, 4 ^C
    assert (Status.OK, Status.UNSTABLE, Status.FAILED, Status.INACCURATE,
            Status.INTERRUPTED) == (0, 1, 2, 3, 4)  # fmt: skip
    assert (
        Status.coerce("inaccurate") is Status.INACCURATE and Status.coerce(5) is Status.SHAPE_LOST
    )
    with pytest.raises(ValueError, match="unknown status 'nope'"):
        Status.coerce("nope")
    with pytest.raises(ValueError, match="unknown status 9"):
        Status.coerce(9)
    # ibcheck's codes before the enum: 2 interrupted, 3 shape lost, 4 inaccurate
    assert [Status.from_legacy_ib(k) for k in range(5)] == [
        Status.OK,
        Status.UNSTABLE,
        Status.INTERRUPTED,
        Status.SHAPE_LOST,
        Status.INACCURATE,
    ]
    assert Status.OK.exit_code == 0 and Status.REFUSED.exit_code == 2  # argparse's bad input
    assert Status.INTERRUPTED.exit_code == 130  # the shell's SIGINT code
    assert {s.exit_code for s in (Status.UNSTABLE, Status.FAILED, Status.INACCURATE,
                                  Status.SHAPE_LOST)} == {1}  # fmt: skip


def _status_literals(tree: ast.AST) -> list[int]:
    """Lines comparing something called `status` with an integer literal."""
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            names = [node.left, *node.comparators]
            has_status = any(
                (isinstance(n, ast.Attribute) and n.attr == "status")
                or (isinstance(n, ast.Name) and n.id == "status") for n in names)  # fmt: skip
            ints = [n for n in names if isinstance(n, ast.Constant) and type(n.value) is int]
            if has_status and ints:
                bad.append(node.lineno)
    return bad


def test_no_status_compared_with_an_integer_literal():
    """Outside modes/status.py no module of the packages compares a status with an integer
    literal: the check parses every module (ast) and fails on `status == 4` and the like (it
    finds one in a source string here first)."""
    assert _status_literals(ast.parse("if r.status == 4:\n    pass\n")) == [1]
    assert _status_literals(ast.parse("if r.status is Status.OK:\n    pass\n")) == []
    found = {}
    for pkg in ("modes", "ibcheck", "bicheck"):
        for f in sorted((ROOT / pkg).rglob("*.py")) if (ROOT / pkg).exists() else []:
            if f.name == "status.py":
                continue
            lines = _status_literals(ast.parse(f.read_text()))
            if lines:
                found[str(f.relative_to(ROOT))] = lines
    assert not found, found


# --------------------------------------------------------------------------------------------
# the registry and the shared result
# --------------------------------------------------------------------------------------------
def test_registry_lists_and_refuses():
    assert {"linear", "ib"} <= set(registry.names())
    for name in registry.names():
        s = registry.get(name)
        assert isinstance(s, Solver) and s.name == name and s.kind in ("linear", "nonlinear")
    assert registry.get("ibcheck") is registry.get("ib")  # the older name
    with pytest.raises(ValueError, match="unknown solver 'nosuch'; registered"):
        registry.get("nosuch")
    noisy = modes.Scene(params=modes.ModelParams(theta=1e-3), noise=True, M=6, t_end=1e-3)
    assert registry.default_for(noisy).name == "ib"
    # a noisy scene at viscosity ratio 2: the IB runs lambda = 1 only; one line per refusal
    odd = noisy.replace(**{"params.lam": 2.0})
    why = registry.get("ib").refusal(odd)
    assert why == "solver 'ib' runs viscosity ratio 1 only: params.lam = 2"
    with pytest.raises(ValueError, match="no registered nonlinear solver accepts"):
        registry.default_for(odd)


def test_solver_results_of_both_solvers_share_the_vocabulary(tmp_path):
    sc = modes.Scene(shape=modes.Ellipse(axis_ratio=0.9), flow=modes.Reversal(chi=20.0, t0=2e-3),
                     M=6, t_end=4e-3, name="vocab")  # fmt: skip
    lin = registry.get("linear").run(sc, {"method": "rk2", "dt": 1e-5, "save_every": 20})
    ib = registry.get("ib").run(sc, {"n": 32, "N": 64, "box": 8.0, "save_every": 20})
    for r in (lin, ib):
        assert isinstance(r, SolverResult) and r.status in (Status.OK, Status.INACCURATE)
        assert r.p.shape == (len(r.t), 5) and r.sigma.shape == r.chi.shape == r.t.shape
        assert r.wall_time_s > 0 and r.n_steps > 0 and list(r.reversal_times) == [2e-3]
        assert len(repr(r)) < 300 and "array" not in repr(r)
        back = SolverResult.load(r.save(tmp_path / r.solver))
        for k in ("t", "p", "sigma", "chi", "delta", "reversal_times"):
            assert np.array_equal(getattr(back, k), getattr(r, k)), k
        assert back.status is r.status and back.settings == json.loads(json.dumps(
            dict(r.settings)))  # fmt: skip
        assert back.summary().to_dict() == r.summary().to_dict()
    assert lin.solver == "linear" and lin.method == "rk2" and lin.x is None
    assert ib.solver == "ib" and ib.method == "midpoint" and ib.x.shape == (len(ib.t), 64)
    assert "stretch" in ib.extras and "sigma_avg" in lin.extras  # the solver-specific extras


def test_plans_predict_cost_and_accuracy():
    sc = modes.Scene(shape=modes.Ellipse(axis_ratio=0.9, seed_amplitude=1e-3),
                     flow=modes.Reversal(chi=100.0, t0=2e-3), M=6, t_end=4e-3)  # fmt: skip
    pl = registry.get("linear").plan(sc)
    assert pl.settings["method"] == "rk4" and pl.steps == round(4e-3 / pl.settings["dt"])
    assert pl.wall_s > 0 and pl.memory_bytes > 0 and pl.tolerance == 0.01
    pi = registry.get("ib").plan(sc, 0.4)
    g = pi.extras["grid"]
    assert (pi.settings["n"], pi.settings["N"]) == (g["n"], g["N"]) and pi.tolerance == 0.4
    assert pi.predicted_error == g["predicted_error"] and pi.within_tolerance is (
        g["predicted_error"] <= 0.4)  # fmt: skip
    # ros2 without dt runs its step control (docs/ibcheck.md 3d): ADAPTIVE_STEPS x the fixed
    # default's steps, saves on a time grid that divides t_end
    from ibcheck.solver import ADAPTIVE_STEPS

    fixed = math.ceil(4e-3 / pi.extras["dt"] - 1e-9)
    assert pi.settings["scheme"] == "ros2" and pi.wall_s > 0
    assert pi.steps == math.ceil(ADAPTIVE_STEPS * fixed)
    k = 4e-3 / pi.settings["save_dt"]
    assert abs(k - round(k)) < 1e-9
    assert "relaxation rate" in pi.accuracy and pi.line().startswith("ib: ~")


# --------------------------------------------------------------------------------------------
# a third solver from a temporary distribution
# --------------------------------------------------------------------------------------------
TOY = '''
"""A toy solver: the exact solution of the linear mode equations at a fixed tension, no flow."""
import time
import numpy as np
from modes.solvers.protocol import Capabilities, Plan, settings_of
from modes.solvers.result import SolverResult

class Toy:
    name = "toy"
    kind = "nonlinear"   # so that it competes for the default pick
    rank = 1000
    description = "the exact linear solution at fixed tension"
    capabilities = Capabilities(noise=False, permeation=False, flows=("steady",))

    def refusal(self, scene):
        why = self.capabilities.refusal(self.name, scene)
        if why is None and scene.params.tension is None:
            why = "solver 'toy' needs a fixed tension: set params.tension"
        if why is None and scene.flow.chi != 0:
            why = "solver 'toy' runs no flow: set flow.chi = 0"
        return why

    def settings_keys(self):
        return ("saves",)

    def resolve(self, table=None):
        t = dict(table or {})
        unknown = set(t) - {"saves"}
        if unknown:
            raise ValueError(f"unknown toy settings {sorted(unknown)}")
        return {"saves": int(t.get("saves", 41))}

    def plan(self, scene, tolerance=None, *, seeds=(0,), **settings):
        return Plan(solver="toy", settings=self.resolve(settings), steps=0, wall_s=0.0,
                    memory_bytes=0.0, tolerance=tolerance, predicted_error=0.0,
                    accuracy="exact")

    def run(self, scene, settings=None, *, seed=None, progress=False, checkpoint=None):
        t0 = time.perf_counter()
        s = self.resolve(settings_of(settings))
        t = np.linspace(0.0, scene.t_end, s["saves"])
        m = np.arange(2, scene.M + 1)
        lam, sig = scene.params.lam, scene.params.tension
        rate = m * (m**2 - 1.5 + sig) / (2.0 * (1.0 + lam))
        p = scene.initial_modes()[None, :] * np.exp(-rate[None, :] * t[:, None])
        delta = np.sum((m**2 - 1) * np.abs(p) ** 2, axis=1)
        z = np.zeros_like(t)
        return SolverResult(solver="toy", scene=scene, t=t, m=m, p=p, sigma=z + sig, chi=z,
                            delta=delta, reversal_times=np.array([]), status=0, message="exact",
                            method="exact", settings=s, seed=seed,
                            wall_time_s=time.perf_counter() - t0, n_steps=0)

    def describe(self, settings):
        return f"toy exact ({settings['saves']} saves)"

SOLVER = Toy()
'''


@pytest.fixture()
def toy(tmp_path, monkeypatch):
    """A distribution 'toy-solver' in a folder on sys.path, declaring the entry point
    vesicle_modes.solvers: toy = toy_solver:SOLVER (found by importlib.metadata)."""
    site = tmp_path / "site"
    (site / "toy_solver").mkdir(parents=True)
    (site / "toy_solver" / "__init__.py").write_text(textwrap.dedent(TOY))
    info = site / "toy_solver-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-solver\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[vesicle_modes.solvers]\ntoy = toy_solver:SOLVER\n")  # fmt: skip
    monkeypatch.syspath_prepend(str(site))
    registry.clear_cache()
    yield site
    registry.clear_cache()


def _toy_scene_file(tmp: Path) -> Path:
    f = tmp / "toy.toml"
    f.write_text(
        textwrap.dedent("""
        name = "one mode relaxing"
        M = 6
        t_end = 0.02
        [params]
        tension = 2.0
        [shape]
        kind = "array"
        values = [0.0, 0.05, 0.0, 0.0, 0.0]
        [flow]
        kind = "steady"
        chi = 0.0
    """)
    )
    return f


def test_a_third_solver_runs_through_compare_sweep_and_animate(toy, tmp_path, capsys):
    assert "toy" in registry.names() and "toy" not in registry.BUILTIN
    f = _toy_scene_file(tmp_path)
    sc = modes.Scene.from_toml(f)
    assert registry.default_for(sc).name == "toy"  # rank 1000: the default nonlinear pick
    # compare: the toy against the linear model (rk4): the difference is the rk4 error only
    out = tmp_path / "cmp"
    assert main(["compare", str(f), "--solver", "toy", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "solvers: toy (the exact linear solution at fixed tension) against linear" in text
    summ = json.loads((out / "summary.json").read_text())
    assert summ["solvers"] == ["linear", "toy"] and summ["status"] == "OK"
    assert max(summ["modes"]["max_rel_diff"]) < 1e-6
    assert json.loads((out / "info.json").read_text())["alignment"] == "exact"
    for name in ("compare_modes.png", "compare_shapes.png", "compare_tension.png"):
        assert (out / name).stat().st_size > 1000
    # sweep: solver = "toy" with a [toy] table, an axis of its setting and of the scene
    spec = tmp_path / "sweep.toml"
    spec.write_text('solver = "toy"\n' + f.read_text()
                    + '\n[toy]\nsaves = 11\n[sweep]\n"params.tension" = [1.0, 4.0]\n')  # fmt: skip
    sout = tmp_path / "sweep"
    assert main(["sweep", str(spec), "--out", str(sout), "--no-progress", "--plot",
                 "none"]) == 0  # fmt: skip
    df = pd.read_csv(sout / "sweep.csv")
    assert list(df["solver"]) == ["toy", "toy"] and (df["status"] == "OK").all()
    assert list(df["method"]) == ["exact", "exact"]
    stored = SolverResult.load(sout / df["result_file"].iloc[1])
    assert stored.solver == "toy" and stored.scene.params.tension == 4.0 and len(stored.t) == 11
    # the stored p_3 is the exact decay, written here
    rate3 = 3 * (9 - 1.5 + 4.0) / 4.0
    assert np.allclose(stored.p[:, 1], 0.05 * np.exp(-rate3 * stored.t), rtol=1e-12)
    # animate: a stored toy run beside the IB-free linear run of the comparison
    movie = tmp_path / "toy.gif"
    assert main(["animate", str(out / "runs" / "toy_seed0.npz"), "--with",
                 str(out / "runs" / "linear_seed0.npz"), "--out", str(movie), "--frames",
                 "4"]) == 0  # fmt: skip
    assert movie.stat().st_size > 1000
