"""Permeable membrane in ibcheck (docs/ibcheck_permeable.md; issue 4, ibcheck half).

Expected numbers come from docs/model.md 6 / docs/permeable.md (the m = 0 law, van 't Hoff's
equilibrium, the permeation mobility psi) or from `modes.simulate` of the same scene, never
from ibcheck itself. Full curves: python benchmarks/ib_permeable.py --scene a|b|d.
"""

from __future__ import annotations

import numpy as np
import pytest

import ibcheck
from ibcheck.permeable import (
    simulate_permeable,
)
from modes.osmosis import ExponentialDecay, VantHoff
from modes.scene import Ellipse, ModelParams, Scene, Steady

SMALL = dict(n=32, N=64, box=4.0)  # h = R/8, the grid of ibcheck's own fast tests


def _scene(psi: float, law=None, **kw) -> Scene:  # noqa: ANN001
    params = ModelParams(psi=psi, theta=kw.pop("theta", 0.0))
    return Scene(params=params, shape=kw.pop("shape", Ellipse(axis_ratio=0.8)), osmosis=law, **kw)


@pytest.mark.parametrize("noise", [False, True])
def test_psi_zero_is_the_impermeable_run(noise: bool) -> None:
    # psi = 0 (an osmotic law present, which then acts on nothing): every saved array equal
    # to ibcheck.simulate's, bit for bit, deterministic and with thermal noise.
    sc = _scene(0.0, ExponentialDecay(Pi0=100.0, k=10.0), t_end=0.004, noise=noise,
                theta=0.01 if noise else 0.0, flow=Steady(chi=1.0))  # fmt: skip
    a = ibcheck.simulate(sc, save_every=5, seed=3, **SMALL)
    b = simulate_permeable(sc, save_every=5, seed=3, **SMALL)
    assert a.info["nsteps"] == b.info["nsteps"] > 5
    for k in ("t", "X", "Y", "modes", "area", "tension"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="psi"):
        ModelParams(psi=-1e-3)
    sc = _scene(0.01, VantHoff(c_out=10.0, c_in0=9.0), t_end=1e-3)
    bad = sc.replace(params=ModelParams())
    object.__setattr__(bad.params, "psi", -0.5)  # bypass ModelParams' own check
    with pytest.raises(ValueError, match="psi"):
        simulate_permeable(bad, **SMALL)
    object.__setattr__(bad.params, "psi", float("nan"))
    with pytest.raises(ValueError, match="psi"):
        simulate_permeable(bad, **SMALL)
    with pytest.raises(ValueError, match="permeation"):
        simulate_permeable(sc, permeation="tangential", **SMALL)
    with pytest.raises(ValueError, match="lam"):
        simulate_permeable(sc.replace(params=ModelParams(psi=0.01, lam=2.0)), **SMALL)
    with pytest.raises(ValueError, match="checkpoint"):
        simulate_permeable(sc, checkpoint_every=10, checkpoint_path="x.npz", **SMALL)
    with pytest.raises(ValueError, match="resume_from"):
        simulate_permeable(sc, resume_from="x.npz", **SMALL)
    with pytest.raises(ValueError, match="c_out"):
        VantHoff(c_out=-1.0, c_in0=1.0)
    with pytest.raises(ValueError, match="Pi0"):
        ExponentialDecay(Pi0=-1.0, k=1.0)
    with pytest.raises(ValueError, match="osmosis"):
        Scene(osmosis=3.0)  # type: ignore[arg-type]
