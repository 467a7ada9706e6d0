"""Checkpoints of ibcheck runs lose nothing (docs/ibcheck.md 7): a run interrupted by Ctrl-C at
any point of a step and resumed gives the uninterrupted run's arrays bit for bit, with thermal
noise on, for impermeable and permeable scenes and for both schemes. The reference is the
uninterrupted run of the same code (a refactor-independent property, not a stored number)."""

from __future__ import annotations

import numpy as np
import pytest

from ibcheck import IBSettings, resume, simulate
from modes.osmosis import ExponentialDecay
from modes.scene import Custom, Ellipse, ModelParams, Scene
from modes.status import Status

FIELDS = ("t", "X", "Y", "modes", "area", "tension", "chi")


def _scene(chi, psi: float = 0.0) -> Scene:  # noqa: ANN001
    law = ExponentialDecay(Pi0=50.0, k=10.0) if psi > 0 else None
    return Scene(
        params=ModelParams(theta=0.01, psi=psi),
        shape=Ellipse(axis_ratio=0.9),
        flow=Custom(func=chi),
        osmosis=law,
        noise=True,
        t_end=0.003,
        M=8,
    )


def _interrupting(at: int):  # noqa: ANN202
    calls = {"n": 0, "at": at}

    def chi(t: float) -> float:
        calls["n"] += 1
        if calls["n"] == calls["at"]:
            raise KeyboardInterrupt
        return 2.0

    return chi, calls


@pytest.mark.parametrize(
    "psi,scheme,at",
    [(0.0, "midpoint", 41), (0.0, "midpoint", 42), (0.0, "midpoint", 44),
     (0.002, "midpoint", 43), (0.0, "ros2", 21), (0.002, "ros2", 22), (0.0, "trap", 21),
     (0.002, "trap", 22)],
)  # fmt: skip
def test_ctrl_c_with_noise_resumes_bit_identically(tmp_path, psi, scheme, at) -> None:  # noqa: ANN001
    # the flow function is called at every stage (and at saves), so `at` lands in different
    # places of a step: before the first stage, between stages, at the save
    chi, calls = _interrupting(at)
    sc = _scene(chi, psi)
    ck = tmp_path / "int.npz"
    s = IBSettings(n=32, N=64, box=4.0, save_every=4, dt=1e-4, seed=3, scheme=scheme,
                   checkpoint_path=str(ck))  # fmt: skip
    r = simulate(sc, s)
    assert r.status is Status.INTERRUPTED and ck.exists(), r.message
    calls["at"] = -1  # never again
    rest = simulate(sc, s, resume_from=str(ck))
    full = simulate(sc, s)
    # ros2 with noise beyond 0.1 x the explicit step ends with status 4 (its stochastic form
    # under-samples stiff modes, SchemeInfo.thermal_dt_limit): same verdict both ways
    assert full.status is (Status.INACCURATE if scheme == "ros2" else Status.OK), full.message
    assert rest.status == full.status and rest.message == full.message
    for k in FIELDS:
        assert np.array_equal(getattr(rest, k), getattr(full, k)), k


def test_permeable_periodic_checkpoint_and_resume(tmp_path) -> None:  # noqa: ANN001
    sc = Scene(
        params=ModelParams(theta=0.01, psi=0.002), shape=Ellipse(axis_ratio=0.9), noise=True,
        osmosis=ExponentialDecay(Pi0=50.0, k=10.0), t_end=0.003, M=8,
    )  # fmt: skip
    ck = tmp_path / "ck.npz"
    s = IBSettings(n=32, N=64, box=4.0, save_every=3, seed=7, dt=1e-4)
    full = simulate(sc, s)
    s2 = IBSettings(**{**s.__dict__, "checkpoint_every": 17, "checkpoint_path": str(ck)})
    simulate(sc, s2)
    again = resume(str(ck))
    for k in FIELDS:
        assert np.array_equal(getattr(again, k), getattr(full, k)), k
    assert again.info["Pi"] == full.info["Pi"]


def test_interrupt_path_and_bad_checkpoint(tmp_path) -> None:  # noqa: ANN001
    chi, calls = _interrupting(5)
    sc = _scene(chi)
    dest = tmp_path / "sub.npz"
    r = simulate(sc, n=32, N=64, box=4.0, dt=1e-4, interrupt_path=str(dest))
    assert r.status is Status.INTERRUPTED and dest.exists() and str(dest) in r.message
    toml = tmp_path / "scene.toml"
    toml.write_text("t_end = 0.1\n")
    with pytest.raises(ValueError, match="not an ibcheck checkpoint"):
        simulate(sc, n=32, N=64, box=4.0, resume_from=str(toml))
