"""The `ibcheck run` command line."""

import numpy as np

from ibcheck import IBResult
from ibcheck.cli import main

TOML = """
[scene]
name = "cli test"
M = 8
t_end = 0.002
[scene.shape]
kind = "ellipse"
axis_ratio = 0.9
[scene.flow]
kind = "steady"
chi = 1.0
"""


def test_cli_run_writes_result(tmp_path, capsys) -> None:
    f = tmp_path / "s.toml"
    f.write_text(TOML)
    out = tmp_path / "r.npz"
    rc = main(["run", str(f), "--n", "32", "--N", "64", "--box", "4", "--out", str(out), "--quiet"])
    assert rc == 0
    r = IBResult.load(str(out))
    assert r.scene.name == "cli test" and r.t[-1] > 0.0019
    assert np.all(np.isfinite(r.X))
    assert '"status": 0' in capsys.readouterr().out


def test_cli_scheme_and_images(tmp_path, capsys) -> None:  # noqa: ANN001
    # --scheme ros2 and --images corrected reach the run (its settings and info say so);
    # an unknown scheme is one line, exit status 2, before any step
    import json

    f = tmp_path / "s.toml"
    f.write_text(TOML)
    out = tmp_path / "r.npz"
    rc = main(["run", str(f), "--n", "32", "--N", "64", "--box", "4", "--out", str(out),
               "--quiet", "--scheme", "ros2", "--images", "corrected"])  # fmt: skip
    assert rc == 0
    r = IBResult.load(str(out))
    assert r.settings.scheme == "ros2" and r.settings.images == "corrected"
    summary = json.loads(capsys.readouterr().out)
    assert summary["scheme"] == "ros2" and "local_error_max" in summary
    rc = main(["run", str(f), "--out", str(out), "--scheme", "rk4"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "scheme must be one of" in err[0]


def test_cli_summary_is_strict_json(tmp_path, capsys) -> None:  # noqa: ANN001
    """The midpoint scheme has no local error estimate (NaN): the printed summary says null.
    Failed on main: it printed `"local_error_max": NaN`, which is not JSON (issue 21)."""
    import json

    def no_constants(name: str) -> None:
        raise AssertionError(f"not JSON: {name}")

    f = tmp_path / "s.toml"
    f.write_text(TOML)
    rc = main(["run", str(f), "--n", "32", "--N", "64", "--box", "4", "--quiet",
               "--out", str(tmp_path / "r.npz")])  # fmt: skip
    assert rc == 0
    summary = json.loads(capsys.readouterr().out, parse_constant=no_constants)
    assert summary["scheme"] == "midpoint" and summary["local_error_max"] is None
