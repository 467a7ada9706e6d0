"""Checkpoints of ibcheck runs lose nothing (docs/ibcheck.md 7): a run interrupted by Ctrl-C at
any point of a step and resumed gives the uninterrupted run's arrays bit for bit, with thermal
noise on, for impermeable and permeable scenes and for both schemes. The reference is the
uninterrupted run of the same code (a refactor-independent property, not a stored number)."""

from __future__ import annotations

import numpy as np
import pytest

from ibcheck import IBResult, IBSettings, resume, simulate
from modes.osmosis import ExponentialDecay
from modes.scene import Custom, Ellipse, ExcessInP2, ModelParams, Scene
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


def test_settings_stored_before_issue_20_load_with_the_old_draw(tmp_path) -> None:  # noqa: ANN001
    """A result or checkpoint written before IBSettings.noise_draw / area_correction existed
    was made with the grid draw and no area projection: loading it must say so (LEGACY),
    while new settings default to the Fourier draw and the area held at A0."""
    import json

    from ibcheck.setup import LEGACY, settings_from_dict

    assert IBSettings().noise_draw == "fourier" and IBSettings().area_correction == "area"
    assert LEGACY == {"noise_draw": "grid", "area_correction": "none"}
    sc = Scene(params=ModelParams(theta=0.01), shape=ExcessInP2(delta=0.006), noise=True,
               t_end=4e-4)  # fmt: skip
    r = simulate(sc, n=32, N=64, box=4.0, dt=1e-4, save_every=2)
    path = tmp_path / "r.npz"
    r.save(str(path))
    z = dict(np.load(path, allow_pickle=False))
    meta = json.loads(str(z["meta_json"]))
    for k in LEGACY:
        del meta["settings"][k]
    z["meta_json"] = np.array(json.dumps(meta))
    np.savez(path, **z)
    old = IBResult.load(str(path))
    assert old.settings.noise_draw == "grid" and old.settings.area_correction == "none"
    assert settings_from_dict({"n": 32}).noise_draw == "grid"
    assert r.settings.noise_draw == "fourier"
    assert np.max(np.abs(r.area / r.area[0] - 1)) < 1e-13  # the default holds A0
