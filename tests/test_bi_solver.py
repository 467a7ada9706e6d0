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
