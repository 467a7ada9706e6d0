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
