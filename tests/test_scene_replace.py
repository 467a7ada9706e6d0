"""Scene.replace with dotted keys gives the same scene as `modes run --set` and as a sweep
axis; bad keys fail with a ValueError that names the admissible ones."""

from __future__ import annotations

import pytest

import modes
from modes import cli
from modes.scene import Ellipse, Scene
from modes.sweep import SweepSpec


def _physics(sc: Scene) -> dict:
    d = sc.to_dict()
    d.pop("name")
    return d


def test_dotted_keys_change_one_field_and_keep_the_rest():
    sc = modes.default_scene()
    new = sc.replace(**{"flow.chi": 300.0, "params.lam": 2.0, "shape.seed_amplitude": 1e-6})
    assert new.flow == modes.Reversal(chi=300.0, t0=sc.flow.t0)
    assert new.params == modes.ModelParams(lam=2.0, theta=sc.params.theta)
    assert new.shape == Ellipse(axis_ratio=0.8, seed_amplitude=1e-6)
    assert (new.M, new.t_end, new.noise, new.name) == (sc.M, sc.t_end, sc.noise, sc.name)
    assert sc.flow.chi != 300.0  # the original is untouched (frozen)


def test_top_level_and_whole_objects_still_work():
    sc = modes.default_scene()
    assert sc.replace(M=48).M == 48
    assert sc.replace(flow=modes.Steady(chi=5.0)).flow == modes.Steady(chi=5.0)


def test_kind_switch_keeps_shared_fields():
    sc = modes.default_scene()
    steady = sc.replace(**{"flow.kind": "steady"})
    assert steady.flow == modes.Steady(chi=sc.flow.chi)
    thr = sc.replace(**{"flow.kind": "threshold", "flow.threshold": 0.3})
    assert thr.flow == modes.ThresholdReversal(chi=sc.flow.chi, threshold=0.3)
    p2 = sc.replace(**{"shape.kind": "p2", "shape.delta": 0.05})
    assert p2.shape == modes.ExcessInP2(delta=0.05)


@pytest.mark.parametrize(
    "changes, match",
    [
        ({"chi": 300}, "did you mean 'flow.chi'"),
        ({"flow.nosuch": 1}, r"no field 'nosuch'; fields: \['chi', 't0'\]"),
        ({"params.nosuch": 1}, "params has no field 'nosuch'"),
        ({"foo.bar": 1}, "dotted keys are params.X"),
        ({"flow.kind": "spiral"}, "unknown flow.kind 'spiral'"),
        ({"osmosis.Pi0": 1.0}, "the scene has no osmosis"),
        ({"flow.chi": float("nan")}, "chi must be finite"),
        ({"shape.axis_ratio": 1.5}, r"axis_ratio must be in \(0, 1\]"),
        ({"flow": modes.Steady(), "flow.chi": 1.0}, "either whole or as dotted keys"),
    ],
)
def test_bad_keys_and_values_raise(changes, match):
    with pytest.raises(ValueError, match=match):
        modes.default_scene().replace(**changes)


def test_replace_has_a_docstring_that_names_the_convention():
    doc = Scene.replace.__doc__
    assert doc and '**{"flow.chi": 300' in doc and "--set" in doc


def test_python_cli_and_sweep_axis_agree(tmp_path, monkeypatch):
    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    toml = tmp_path / "scene.toml"
    toml.write_text('M = 16\nt_end = 0.01\n[shape]\nkind = "ellipse"\naxis_ratio = 0.9\n'
                    '[flow]\nkind = "reversal"\nchi = 100.0\nt0 = 0.004\n')  # fmt: skip
    base = Scene.from_toml(str(toml))
    changes = {"flow.chi": 300.0, "params.lam": 2.0, "shape.seed_amplitude": 1e-6}
    py = base.replace(**changes)
    argv = ["run", str(toml)]
    for k, v in changes.items():
        argv += ["--set", f"{k}={v}"]
    via_cli = cli._scene_from_flags(cli.build_parser().parse_args(argv))
    import tomllib

    spec = SweepSpec.from_dict({**tomllib.loads(toml.read_text()),
                                "sweep": {k: [v] for k, v in changes.items()}})  # fmt: skip
    (point,) = spec.points()
    via_sweep = Scene.from_dict(point.scene)
    assert _physics(py) == _physics(via_cli) == _physics(via_sweep)
    assert py.flow.chi == 300.0 and py.params.lam == 2.0


def test_set_parses_toml_values():
    assert cli.parse_set(["flow.chi=300", "noise=false", "flow.kind=steady", "M=64"]) == {
        "flow.chi": 300, "noise": False, "flow.kind": "steady", "M": 64}  # fmt: skip
    with pytest.raises(ValueError, match="KEY=VALUE"):
        cli.parse_set(["flow.chi"])
