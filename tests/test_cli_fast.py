"""The command line answers at once (what it imports, not how long it takes: the timing is
benchmarks/bench_cli.py), prints help without arguments, names runs after what they run, and
keeps modes.csv small unless asked."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import modes
from modes import cli

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "numba", "pandas", "scipy", "matplotlib")


def _py(code: str, **env: str) -> subprocess.CompletedProcess:
    e = dict(os.environ, PYTHONPATH=str(ROOT), **env)
    return subprocess.run([sys.executable, "-c", code], env=e, capture_output=True, text=True,
                          check=False, cwd=ROOT)  # fmt: skip


def test_help_and_version_import_nothing_heavy():
    code = (
        "import sys, contextlib, io\n"
        "import modes.cli as c\n"
        "for argv in (['--help'], ['--version'], ['run', '--help'], ['sweep', '--help']):\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        try:\n"
        "            c.main(argv)\n"
        "        except SystemExit:\n"
        "            pass\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    p = _py(code)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]", p.stdout


def test_import_modes_is_lazy_and_the_api_resolves():
    p = _py(f"import sys, modes; print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    assert p.stdout.strip() == "[]", (p.stdout, p.stderr)
    import importlib

    for name in modes.__all__:
        obj = getattr(modes, name)
        assert obj is getattr(importlib.import_module(modes._EXPORTS[name]), name), name
    assert sorted(modes.__all__) == sorted(modes._EXPORTS)
    assert modes.diagnostics.summarize is importlib.import_module("modes.diagnostics").summarize
    assert "simulate" in dir(modes) and "diagnostics" in dir(modes)
    with pytest.raises(AttributeError, match="no attribute 'nosuch'"):
        modes.nosuch  # noqa: B018


def test_version_matches_pyproject():
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.run([sys.executable, "-m", "modes.cli", "--version"], capture_output=True,
                       text=True, env=env, check=False)  # fmt: skip
    assert p.returncode == 0 and p.stdout.strip().endswith(version), p.stdout
    assert modes.__version__ == version


def test_static_choices_match_the_registries():
    from modes.flows import FLOWS
    from modes.integrators import SCHEMES

    assert list(cli.SCHEME_NAMES) == sorted(SCHEMES)
    assert list(cli.FLOW_KINDS) == sorted(FLOWS)


def test_no_arguments_prints_help_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main([]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: modes") and "demo" in out
    assert list(tmp_path.iterdir()) == []


def _scene(argv: list[str]):
    return cli._scene_from_flags(cli.build_parser().parse_args(argv))


def test_overrides_name_the_scene(monkeypatch):
    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    demo = _scene(["demo"])
    assert demo.name.startswith("demo:")  # no override: the scene's own name
    sc = _scene(["run", "--chi", "50", "--flow", "threshold", "--M", "64", "--t-end", "0.05"])
    assert "demo" not in sc.name and "one reversal" not in sc.name and "S = 4" not in sc.name
    assert "chi = 50" in sc.name and "C_h = 0.5" in sc.name and "M = 64" in sc.name
    sc = _scene(["run", "--set", "flow.chi=150", "--set", "params.lam=2"])
    assert sc.flow.chi == 150 and sc.params.lam == 2 and "chi = 150" in sc.name
    assert "lambda = 2" in sc.name
    named = _scene(["run", "--set", "flow.chi=150", "--set", "name=mine"])
    assert named.name == "mine"


def test_seed_amplitude_alone_seeds_the_scene_shape(monkeypatch):
    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    sc = _scene(["run", "--seed-amplitude", "1e-6"])
    assert sc.shape.seed_amplitude == 1e-6 and sc.shape.axis_ratio == 0.8


def test_reversal_override_keeps_the_scene_reversal_time(monkeypatch):
    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    base = _scene(["demo"])
    sc = _scene(["run", "--chi", "100"])
    assert sc.flow.chi == 100 and sc.flow.t0 == base.flow.t0 > 0


@pytest.mark.parametrize("bad", ["0", "1.5", "-1", "nan", "x"])
def test_t_end_factor_is_checked(monkeypatch, capsys, bad):
    monkeypatch.setenv(cli.T_END_ENV, bad)
    assert cli.main(["run", "--M", "8", "--out", "nowhere"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and cli.T_END_ENV in err[0] and "(0, 1]" in err[0]


def test_t_end_factor_shortens(monkeypatch):
    monkeypatch.setenv(cli.T_END_ENV, "0.5")
    base_t = modes.default_scene().t_end
    sc = _scene(["demo"])
    assert sc.t_end == pytest.approx(0.5 * base_t, rel=1e-15)


def test_csv_indices_rule():
    idx = cli.csv_indices(2093, None, keep=[1000, 5000])
    step = -(-2093 // cli.CSV_TIMES)  # ceil
    expected = sorted(set(range(0, 2093, step)) | {2092, 1000})
    assert idx.tolist() == expected
    assert cli.csv_indices(10, None).tolist() == list(range(10))
    assert cli.csv_indices(10, 4).tolist() == [0, 4, 8, 9]


def test_modes_csv_decimated_by_default_full_on_request(tmp_path, monkeypatch):
    """The demo scene at M = 24, saving every step: modes.csv keeps about CSV_TIMES times
    (with t* and the last), result.npz all; --full writes all to modes.csv too."""
    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    a, b = tmp_path / "a", tmp_path / "b"
    args = ["demo", "--M", "24", "--save-every", "2"]
    assert cli.main([*args, "--out", str(a)]) == 0
    assert cli.main([*args, "--out", str(b), "--full"]) == 0
    with np.load(a / "result.npz") as z:
        t_all = z["t"]
    df = pd.read_csv(a / "modes.csv")
    t_csv = np.unique(df["t"].to_numpy())
    assert len(t_all) > 4 * cli.CSV_TIMES
    assert cli.CSV_TIMES - 5 <= len(t_csv) <= cli.CSV_TIMES + 3
    s = json.loads((a / "summary.json").read_text())
    assert np.isclose(t_csv, s["t_star"], rtol=0, atol=1e-15).any()
    assert t_csv[-1] == t_all[-1]
    assert len(df) == len(t_csv) * 23
    full = pd.read_csv(b / "modes.csv")
    assert np.array_equal(np.unique(full["t"].to_numpy()), t_all)
    assert (a / "modes.csv").stat().st_size < (b / "modes.csv").stat().st_size / 4


def test_kernels_cached_says_no_for_an_empty_cache(tmp_path):
    p = _py("from modes.warmup import kernels_cached; print(kernels_cached(), "
            "kernels_cached(True))", NUMBA_CACHE_DIR=str(tmp_path))  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["False", "False"]


def test_warm_run_does_not_claim_to_compile(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    argv = [
        "run",
        "--M",
        "12",
        "--no-noise",
        "--t-end",
        "0.001",
        "--flow",
        "steady",
        "--out",
        str(tmp_path),
    ]
    assert cli.main(argv) == 0  # compiles or loads
    capsys.readouterr()
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert "compiling kernels" not in out and "loaded from numba's cache" in out


def test_set_refines_what_named_flags_built(monkeypatch):
    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    sc = _scene(["run", "--lam", "2", "--set", "params.theta=0.002", "--axis-ratio", "0.7",
                 "--set", "shape.angle=0.3"])  # fmt: skip
    assert (sc.params.lam, sc.params.theta) == (2.0, 0.002)
    assert (sc.shape.axis_ratio, sc.shape.angle) == (0.7, 0.3)


def test_bad_csv_every_fails_before_the_run(capsys):
    assert cli.main(["run", "--csv-every", "0", "--out", "nowhere"]) == 2
    assert "--csv-every must be an integer >= 1" in capsys.readouterr().err


def test_ibcheck_help_and_version_import_nothing_heavy():
    """`ibcheck --help`, `--version` and `run --help` import none of numpy, numba, scipy,
    pandas, matplotlib (issue 21: on main `ibcheck --help` imported the whole solver, 2.5 s,
    and `--version` did not exist)."""
    code = (
        "import sys, contextlib, io\n"
        "import ibcheck.cli as c\n"
        "out = io.StringIO()\n"
        "for argv in (['--help'], ['--version'], ['run', '--help']):\n"
        "    with contextlib.redirect_stdout(out):\n"
        "        try:\n"
        "            c.main(argv)\n"
        "        except SystemExit:\n"
        "            pass\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
        "print(out.getvalue().count('ibcheck (vesicle-modes)'))\n"
    )
    p = _py(code)
    assert p.returncode == 0, p.stderr
    heavy, n_version = p.stdout.strip().splitlines()
    assert heavy == "[]" and n_version == "1", p.stdout


def test_ibcheck_version_lazy_import_and_parser_defaults_match_the_package():
    import dataclasses
    import importlib

    import ibcheck
    import ibcheck.cli as ic
    from ibcheck.schemes import SCHEMES
    from ibcheck.setup import IBSettings

    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert ibcheck.__version__ == version
    d = {f.name: f.default for f in dataclasses.fields(IBSettings)}
    assert {k: d[k] for k in ic.DEFAULTS} == ic.DEFAULTS
    assert sorted(ic.SCHEME_NAMES) == sorted(SCHEMES)
    for name in ibcheck.__all__:
        assert getattr(ibcheck, name) is getattr(importlib.import_module(ibcheck._EXPORTS[name]),
                                                 name)  # fmt: skip
    p = _py(f"import sys, ibcheck; print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    assert p.stdout.strip() == "[]", (p.stdout, p.stderr)
