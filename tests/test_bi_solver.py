"""bicheck as the registered solver "bi" (bicheck/solver.py; docs/architecture.md "Solvers"):
found by the registry, the default nonlinear solver of deterministic scenes, one-line
refusals, a plan and a run in the shared SolverResult vocabulary, resume. Skipped where the
solver-neutral layer (modes.solvers) is not present."""

from __future__ import annotations

import numpy as np
import pytest

import modes

registry = pytest.importorskip("modes.solvers.registry")


def _scene() -> modes.Scene:
    return modes.Scene(shape=modes.Ellipse(axis_ratio=0.9), M=9, t_end=0.01,
                       flow=modes.Reversal(chi=2.0, t0=0.005))  # fmt: skip


def test_bi_is_registered_and_the_default_for_deterministic_scenes():
    s = registry.get("bi")
    assert s.name == "bi" and s.kind == "nonlinear" and registry.get("bicheck") is s
    assert registry.default_for(_scene()).name == "bi"
    noisy = modes.Scene(params=modes.ModelParams(theta=1e-3), noise=True, M=6, t_end=1e-3)
    assert s.refusal(noisy) == "solver 'bi' has no thermal noise: set noise = false"
    assert registry.default_for(noisy).name == "ib"
    assert "params.lam > 0" in s.refusal(_scene().replace(**{"params.lam": 0.0}))
    with pytest.raises(ValueError, match="unknown bi settings"):
        s.resolve({"nosuch": 1})


def test_plan_and_run_give_the_shared_vocabulary():
    from bicheck.solver import from_bi_result

    s = registry.get("bi")
    sc = _scene()
    plan = s.plan(sc, 1e-6, N=32)
    assert plan.settings["N"] == 32 and plan.tolerance == 1e-6
    r = s.run(sc, plan)
    assert r.solver == "bi" and r.status is modes.status.Status.OK and r.method == "bdf2"
    assert r.p.shape == (len(r.t), 8) and r.x.shape == (len(r.t), 32)
    assert list(r.reversal_times) == [0.005]
    bi = r.native
    assert np.array_equal(r.sigma, bi.sigma) and np.allclose(r.delta, bi.length / bi.R - 2 * np.pi)
    assert from_bi_result(bi).n_steps == bi.info["n_steps"]
    assert abs(np.mean(r.x[0])) < 1e-12  # nodes about the area centroid (equal arclength)


def test_plan_cost_model_scales_as_documented_and_its_constants_are_the_measured_ones():
    """docs/bicheck.md 8.6. The plan's steps and wall time are finite and positive and follow
    the model written out here: steps = ceil(max(STEPS_REST, (k_before chi t_before + k_after
    chi t_after) max(1, N / 80)^STEPS_N_EXP)), wall = steps STEP_COST_80 (N / 80)^STEP_COST_EXP;
    the constants are those of the committed measurement
    (benchmarks/results/bi_plan_model.json, `python benchmarks/bi_plan_model.py`): each step
    constant is the envelope of the ratios its rows hold, the per-step cost its fit."""
    import json
    import math
    from pathlib import Path

    from bicheck import solver as bs

    s = registry.get("bi")
    chi = 50.0

    def thr(T: float) -> modes.Scene:
        return modes.Scene(shape=modes.Ellipse(axis_ratio=0.6), M=16, t_end=T,
                           flow=modes.ThresholdReversal(chi=chi, threshold=0.5))  # fmt: skip

    def expect(k_before: float, t_before: float, k_after: float, t_after: float, N: int) -> int:
        raw = (k_before * chi * t_before + k_after * chi * t_after) * max(1.0, N / 80) ** (
            bs.STEPS_N_EXP
        )
        return math.ceil(max(bs.STEPS_REST, raw))

    K = bs.STEPS_PER_STRAIN
    for T in (0.2, 0.4):
        for N in (64, 80, 160):
            p = s.plan(thr(T), N=N)
            assert math.isfinite(p.wall_s) and p.wall_s > 0 and p.steps > 0
            assert p.steps == expect(0.0, 0.0, K, T, N)
            assert p.wall_s == pytest.approx(
                p.steps * bs.STEP_COST_80 * (N / 80) ** bs.STEP_COST_EXP
            )
    # a single reversal: the steady strain before t0, the one-reversal rate after it
    rev = modes.Scene(shape=modes.Ellipse(axis_ratio=0.6), M=16, t_end=0.3,
                      flow=modes.Reversal(chi=chi, t0=0.1))  # fmt: skip
    assert s.plan(rev, N=96).steps == expect(bs.STEPS_PER_STRAIN_STEADY, 0.1,
                                             bs.STEPS_PER_STRAIN_ONE_REVERSAL, 0.2, 96)  # fmt: skip
    # no flow: the relaxation floor; a fixed step: t_end / dt; euler adaptive: not modelled
    rest = modes.Scene(shape=modes.Ellipse(axis_ratio=0.6), M=16, t_end=1.0)
    assert s.plan(rest, N=80).steps == math.ceil(bs.STEPS_REST)
    assert s.plan(thr(0.2), N=80, dt=1e-4).steps == 2000
    assert s.plan(thr(0.2), N=80, scheme="euler").steps is None
    # the constants against the committed measurement
    res = json.loads((Path(__file__).resolve().parents[1]
                      / "benchmarks/results/bi_plan_model.json").read_text())  # fmt: skip
    fit = res["fit"]
    for k, v in res["constants_in_code"].items():
        assert getattr(bs, k) == v, f"{k}: the file was made with another constant"
    post = [r["post"]["steps_per_strain"] for r in res["stored"]]
    pre = [r["pre"]["steps_per_strain"] for r in res["stored"]]
    rest_steps = [r["steps"] for r in res["timed"]["rest"]]
    assert len(post) >= 20 and max(post) <= K <= 1.1 * max(post)
    assert max(pre) <= bs.STEPS_PER_STRAIN_STEADY <= 1.1 * max(pre)
    assert max(rest_steps) <= bs.STEPS_REST <= 1.1 * max(rest_steps)
    one = fit["measured"]["one_reversal_steps_per_strain_after_at_N80"]
    assert max(one) <= bs.STEPS_PER_STRAIN_ONE_REVERSAL <= 1.1 * max(one)
    assert bs.STEPS_N_EXP == pytest.approx(fit["STEPS_N_EXP"], abs=0.1)
    # timing: within the scatter of a rerun on this shared box (the fit's misfit is in the file)
    assert bs.STEP_COST_80 == pytest.approx(fit["STEP_COST_80"], rel=0.3)
    assert bs.STEP_COST_EXP == pytest.approx(fit["STEP_COST_EXP"], abs=0.2)
