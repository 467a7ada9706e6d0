"""Bad input is refused before any simulation starts (issue 10, section 2): from both CLIs one
line on stderr, exit status 2 and no traceback; from the API a ValueError or TypeError naming
the argument. Each row of the table was a traceback, a hang, a huge allocation or a silent
"success" before."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import modes
from modes.scene import Ellipse, ExcessInP2, Scene

ROOT = Path(__file__).resolve().parents[1]

SCENE = """
name = "bad input test"
M = 8
t_end = 0.002
noise = false
[params]
lam = 1.0
[shape]
kind = "ellipse"
axis_ratio = 0.8
[flow]
kind = "steady"
chi = 1.0
"""


def _scene_file(tmp: Path, text: str = SCENE, name: str = "s.toml") -> str:
    f = tmp / name
    f.write_text(textwrap.dedent(text))
    return str(f)


def _replace(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new)


@pytest.fixture(autouse=True)
def _no_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any call into a solver during these tests is a failure: the input must be refused
    before the run starts."""
    import ibcheck.solve
    import modes.driver
    import modes.solve

    def started(*a: object, **k: object) -> None:
        raise AssertionError("a simulation started before the bad input was refused")

    monkeypatch.setattr(modes.solve, "_simulate", started, raising=False)
    monkeypatch.setattr(modes.driver, "run_chunks", started)
    monkeypatch.setattr(ibcheck.solve, "run_loop", started)
    monkeypatch.setattr(ibcheck.solve, "run_adaptive", started)


# (id, argv builder(tmp) -> argv for `modes`, expected text in the one-line message)
def _modes_cases() -> list[tuple[str, object, str]]:
    S = SCENE
    return [
        ("circle", lambda t: ["run", "--axis-ratio", "1", "--t-end", "0.001", "--flow",
                              "steady"], "Delta"),
        ("noise-string", lambda t: ["run", _scene_file(t, _replace(S, "noise = false",
                                                                    'noise = "false"'))],
         "noise must be true or false"),  # fmt: skip
        ("unknown-params", lambda t: ["run", _scene_file(t, _replace(S, "lam = 1.0",
                                                                      "lam = 1.0\nlamda = 2"))],
         "unknown key(s) ['lamda'] in [params]"),  # fmt: skip
        ("unknown-shape", lambda t: ["run", _scene_file(
            t, _replace(S, "axis_ratio = 0.8", "axis_ratio = 0.8\nratio = 1"))],
         "unknown key(s) ['ratio'] in [shape]"),  # fmt: skip
        ("unknown-flow", lambda t: ["run", _scene_file(t, _replace(S, "chi = 1.0",
                                                                    "chi = 1.0\nt00 = 1"))],
         "unknown key(s) ['t00'] in [flow]"),  # fmt: skip
        ("unknown-si", lambda t: ["run", _scene_file(t, S + "[si]\nkappa = 1e-19\nkapa = 1\n")],
         "unknown key(s) ['kapa'] in [si]"),
        ("t_end-string", lambda t: ["run", _scene_file(t, _replace(S, "t_end = 0.002",
                                                                    't_end = "0.002"'))],
         "t_end must be a number"),  # fmt: skip
        ("missing-file", lambda t: ["run", str(t / "nope.toml")], "does not exist"),
        ("directory", lambda t: ["run", str(t)], "is a directory"),
        ("bad-toml", lambda t: ["run", _scene_file(t, "M = = 3")], "not valid TOML"),
        ("out-is-file", lambda t: ["run", _scene_file(t), "--out", _scene_file(t, "x", "f")],
         "exists and is not a directory"),
        ("out-under-file", lambda t: ["run", _scene_file(t), "--out",
                                      _scene_file(t, "x", "f") + "/sub"], "which is a file"),
        ("out-not-writable", lambda t: ["run", _scene_file(t), "--out", "/proc/modes-out"],
         "not writable"),
        ("huge-M", lambda t: ["run", "--M", "1000000", "--dt", "1e-4", "--t-end", "1"],
         "max_memory"),
        ("tiny-dt", lambda t: ["run", "--dt", "1e-12"], "max_memory"),
        ("tiny-period", lambda t: ["run", "--flow", "periodic", "--period", "1e-12", "--dt",
                                   "1e-4", "--save-every", "1000"], "the flow would reverse"),
        ("seed-nan", lambda t: ["run", _scene_file(t, _replace(S, "axis_ratio = 0.8",
                                "axis_ratio = 0.8\nseed_amplitude = nan"))], "seed_amplitude"),
        ("seed-inf", lambda t: ["run", "--axis-ratio", "0.8", "--seed-amplitude", "inf"],
         "seed_amplitude must be a finite number"),
        ("negative-dt", lambda t: ["run", "--dt", "-1e-5"], "dt must be a finite number > 0"),
        ("bad-option-value", lambda t: ["run", "--M", "many"], "invalid int value"),
        ("sweep-missing", lambda t: ["sweep", str(t / "nope.toml")], "does not exist"),
        ("sweep-workers", lambda t: ["sweep", _scene_file(t, SCENE + "[sweep]\nchi = [1.0]\n"),
                                     "--workers", "0"], "--workers must be"),
    ]  # fmt: skip


def _ibcheck_cases() -> list[tuple[str, object, str]]:
    S = SCENE
    return [
        ("box-too-small", lambda t: ["run", _scene_file(t), "--box", "2.5", "--n", "32"],
         "box = 2.5 must exceed"),
        ("n-too-coarse", lambda t: ["run", _scene_file(t), "--n", "16"], "too coarse"),
        ("lam-2", lambda t: ["run", _scene_file(t, _replace(S, "lam = 1.0", "lam = 2.0"))],
         "lambda = 1"),
        ("N-8", lambda t: ["run", _scene_file(t), "--N", "8"], "N (number of membrane nodes)"),
        ("dt-nan", lambda t: ["run", _scene_file(t), "--dt", "nan"], "dt must be"),
        ("dt-negative", lambda t: ["run", _scene_file(t), "--dt", "-1e-5"], "dt must be"),
        ("missing-file", lambda t: ["run", str(t / "nope.toml")], "does not exist"),
        ("unknown-key", lambda t: ["run", _scene_file(t, _replace(S, "chi = 1.0",
                                                                   "chi = 1.0\nchii = 2"))],
         "unknown key(s) ['chii'] in [flow]"),  # fmt: skip
        ("resume-toml", lambda t: ["run", _scene_file(t), "--checkpoint", _scene_file(t),
                                   "--resume"], "is not an ibcheck checkpoint"),
        ("resume-no-checkpoint", lambda t: ["run", _scene_file(t), "--resume"],
         "--resume needs --checkpoint"),
        ("out-is-dir", lambda t: ["run", _scene_file(t), "--out", str(t)], "is a directory"),
    ]  # fmt: skip


def _call(main: object, argv: list[str]) -> int:
    try:
        return main(argv)  # type: ignore[operator]
    except SystemExit as e:  # argparse's usage errors
        return int(e.code)


def _one_line_error(capsys: pytest.CaptureFixture, rc: int, expected: str) -> None:
    cap = capsys.readouterr()
    lines = [ln for ln in cap.err.splitlines() if ln.strip()]
    assert rc == 2, (rc, cap.err)
    assert "Traceback" not in cap.err and "Traceback" not in cap.out
    assert len(lines) == 1, cap.err
    assert expected in lines[0], lines[0]


@pytest.mark.parametrize(("argv", "expected"), [c[1:] for c in _modes_cases()],
                         ids=[c[0] for c in _modes_cases()])  # fmt: skip
def test_modes_cli_refuses_bad_input(tmp_path, capsys, monkeypatch, argv, expected) -> None:
    from modes.cli import main

    monkeypatch.chdir(tmp_path)
    rc = _call(main, argv(tmp_path))
    _one_line_error(capsys, rc, expected)


@pytest.mark.parametrize(("argv", "expected"), [c[1:] for c in _ibcheck_cases()],
                         ids=[c[0] for c in _ibcheck_cases()])  # fmt: skip
def test_ibcheck_cli_refuses_bad_input(tmp_path, capsys, monkeypatch, argv, expected) -> None:
    from ibcheck.cli import main

    monkeypatch.chdir(tmp_path)
    rc = _call(main, argv(tmp_path))
    _one_line_error(capsys, rc, expected)


@pytest.mark.parametrize("cli", ["modes.cli", "ibcheck.cli"])
def test_console_entry_points_print_one_line(tmp_path: Path, cli: str) -> None:
    """The real entry points, in a fresh process: one line, status 2, no traceback."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.run([sys.executable, "-m", cli, "run", str(tmp_path / "missing.toml")],
                       capture_output=True, text=True, env=env, timeout=120)  # fmt: skip
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "does not exist" in p.stderr


# ---- the API: ValueError / TypeError naming the argument -----------------------------------
def test_positional_construction_is_the_physical_argument() -> None:
    assert Ellipse(0.8) == Ellipse(axis_ratio=0.8)
    assert Ellipse(0.8).seed_amplitude == 0.0
    assert ExcessInP2(0.06).delta == 0.06
    p = Ellipse(0.8).modes(8, modes.ModelParams())
    np.testing.assert_array_equal(p, Ellipse(axis_ratio=0.8).modes(8, modes.ModelParams()))


@pytest.mark.parametrize(
    ("make", "exc", "text"),
    [
        (lambda: modes.simulate(Scene(shape=Ellipse(1.0), M=8, t_end=1e-3)), ValueError,
         "Delta"),
        (lambda: Scene(noise="false"), TypeError, "noise"),
        (lambda: Scene(t_end="0.002"), TypeError, "t_end"),
        (lambda: Scene(M=8.5), TypeError, "M"),
        (lambda: Scene.from_dict({"params": {"lamda": 1}}), ValueError, "lamda"),
        (lambda: Scene.from_dict({"flow": {"kind": "steady", "chi": "1"}}), TypeError,
         "[flow] (kind 'steady').chi"),
        (lambda: Scene.from_dict({"si": {"kapa": 1}}) if False else
         Scene.from_toml("/nonexistent/scene.toml"), ValueError, "does not exist"),
        (lambda: Ellipse(0.8, seed_amplitude=math.nan), ValueError, "seed_amplitude"),
        (lambda: ExcessInP2(0.06, seed_amplitude=math.inf), ValueError, "seed_amplitude"),
        (lambda: modes.simulate(Scene(M=8, t_end=1e-3), dt=-1e-5), ValueError, "dt"),
        (lambda: modes.simulate(Scene(M=8, t_end=1e-3), dt="1e-5"), TypeError, "dt"),
        (lambda: modes.simulate(Scene(M=10**6, t_end=1.0), dt=1e-4), ValueError, "max_memory"),
        (lambda: modes.simulate(Scene(M=8, t_end=1.0), dt=1e-12), ValueError, "max_memory"),
        (lambda: modes.simulate(Scene(M=8, t_end=1.0, flow=modes.Periodic(1.0, period=1e-12)),
                                dt=1e-4, save_every=1000), ValueError, "reverse"),
        (lambda: modes.simulate(Scene(M=8, t_end=1e-3), drift_tol=0), ValueError, "drift_tol"),
    ],
)  # fmt: skip
def test_api_refuses_bad_input(make, exc, text) -> None:
    with pytest.raises(exc, match=None) as info:
        make()
    assert text in str(info.value), str(info.value)


def test_memory_limit_is_settable() -> None:
    sc = Scene(M=8, t_end=1e-3)
    est = modes.solve.estimate_resources(sc, "rk2", 1e-6, 1)
    with pytest.raises(ValueError, match="max_memory"):
        modes.solve.check_resources(sc, "rk2", 1e-6, 1, max_memory=est["array_bytes"] / 2)
    modes.solve.check_resources(sc, "rk2", 1e-6, 1, max_memory=est["array_bytes"] * 2)
