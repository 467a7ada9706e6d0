"""Resume never writes a wrong record (issue 21): a setting that differs from the checkpoint's
(seed, M, dt, method, scene) is refused in one line naming the field; a seed left out continues
with the checkpoint's seed and records it.

On main before issue 21 the checkpoint did not store the seed: `modes run --resume ck.npz
--seed 8` from a seed-7 checkpoint continued the seed-7 noise, exited 0 and wrote seed 8 into
result.json; a changed M or dt was refused with "different ['scene']" / "different ['dt',
'n_steps']" without the values.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import modes
from modes import cli

SC = modes.Scene(params=modes.ModelParams(lam=1.0, theta=0.05), shape=modes.Equilibrium(0.05),
                 M=6, t_end=0.002, noise=True)  # fmt: skip
KW = {"save_every": 10, "drift_tol": None, "progress": False}


def _checkpoint(tmp_path: Path, seed: int = 7) -> tuple[Path, modes.Result]:
    ck = tmp_path / "ck.npz"
    full = modes.simulate(SC, "heun", 2e-5, seed=seed, checkpoint=ck, checkpoint_every=40, **KW)
    return ck, full


def test_resume_with_another_seed_is_refused_naming_the_seed(tmp_path: Path):
    """Failed on main: resumed (the seed-7 stream from the checkpoint) and recorded seed 8."""
    ck, _ = _checkpoint(tmp_path)
    with pytest.raises(ValueError, match=r"seed = 7 \(this run: 8\)") as e:
        modes.simulate(SC, "heun", 2e-5, seed=8, resume_from=ck, **KW)
    assert "\n" not in str(e.value)


def test_resume_without_a_seed_continues_and_records_the_checkpoints(tmp_path: Path):
    """seed=None on resume: the checkpoint's seed, recorded in Result.seed; the arrays are the
    seed-7 run's bit for bit. Failed on main: Result.seed was None."""
    ck, full = _checkpoint(tmp_path)
    again = modes.simulate(SC, "heun", 2e-5, seed=None, resume_from=ck, **KW)
    assert again.seed == 7
    assert np.array_equal(again.p.view(np.float64).view(np.int64),
                          full.p.view(np.float64).view(np.int64))  # fmt: skip


@pytest.mark.parametrize(
    ("change", "field"),
    [({"dt": 4e-5}, "dt = 2e-05 (this run: 4e-05)"),
     ({"scene": SC.replace(M=8)}, "scene.M = 6 (this run: 8)"),
     ({"method": "em"}, "method = 'heun' (this run: 'em')")],
)  # fmt: skip
def test_resume_with_other_settings_names_each_field_and_both_values(tmp_path, change, field):
    """Failed on main with "different ['dt', 'n_steps']" / "different ['scene']" (no values,
    no key inside the scene)."""
    ck, _ = _checkpoint(tmp_path)
    kw = {"scene": SC, "method": "heun", "dt": 2e-5, **change}
    with pytest.raises(ValueError) as e:
        modes.simulate(kw.pop("scene"), kw.pop("method"), kw.pop("dt"), seed=7, resume_from=ck,
                       **KW)  # fmt: skip
    assert field in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_cli_resume_with_another_seed_exits_2_naming_seed(tmp_path, capsys, monkeypatch):
    """`modes run --resume ck.npz --seed 8` from a seed-7 checkpoint: exit 2, one line naming
    seed; with --seed 7 it finishes and result.json and summary.json record seed 7. Failed on
    main: exit 0 and seed 8 in result.json."""
    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    base = ["run", "--M", "6", "--noise", "--theta", "0.05", "--t-end", "0.002", "--dt", "2e-5",
            "--flow", "steady", "--chi", "1", "--save-every", "10"]  # fmt: skip
    a = tmp_path / "a"
    assert cli.main([*base, "--seed", "7", "--checkpoint-every", "40", "--out", str(a)]) == 0
    ck = tmp_path / "ck.npz"
    ck.write_bytes((a / "checkpoint.npz").read_bytes())
    capsys.readouterr()
    assert cli.main([*base, "--seed", "8", "--resume", str(ck), "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "seed = 7 (this run: 8)" in err, err
    assert cli.main([*base, "--seed", "7", "--resume", str(ck), "--out", str(tmp_path / "c")]) == 0
    meta = json.loads((tmp_path / "c" / "result.json").read_text())
    assert meta["seed"] == 7


def test_ibcheck_resume_names_each_differing_field_with_both_values(tmp_path: Path):
    """ibcheck already refused a differing seed, but as "checkpoint settings differ in
    ['seed']" (no values) and a differing scene as "written for a different scene" (no key);
    now both in one line with the key and both values, as modes. Failed on main: no values."""
    from ibcheck import IBSettings, simulate
    from modes.scene import Ellipse, ModelParams, Scene, Steady

    sc = Scene(params=ModelParams(theta=0.01), shape=Ellipse(axis_ratio=0.9), noise=True,
               flow=Steady(chi=2.0), t_end=4e-4, M=8)  # fmt: skip
    ck = tmp_path / "ck.npz"
    s = IBSettings(n=32, N=64, box=4.0, save_every=2, dt=1e-4, seed=7, checkpoint_every=2,
                   checkpoint_path=str(ck))  # fmt: skip
    simulate(sc, s)
    with pytest.raises(ValueError, match=r"seed = 7 \(this run: 8\)") as e:
        simulate(sc, s, seed=8, resume_from=str(ck))
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match=r"scene\.M = 8 \(this run: 6\)"):
        simulate(sc.replace(M=6), s, resume_from=str(ck))
