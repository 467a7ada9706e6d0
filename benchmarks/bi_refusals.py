"""Bad input to bicheck (issue 18 item 7; docs/bicheck.md 8.5): each case through the API
(bicheck.simulate: the ValueError's one line) and the CLI (bicheck run: exit status and the
one stderr line). Usage: python benchmarks/bi_refusals.py; writes
benchmarks/results/bi_refusals.json."""

from __future__ import annotations

import contextlib
import io
import math
import tempfile
from pathlib import Path

from _bi_common import machine, write

import bicheck
import modes
from bicheck import cli

ELL = 'M = 9\nt_end = 0.01\n[shape]\nkind = "ellipse"\naxis_ratio = 0.9\n'
CASES = [
    # (name, scene for the API, settings, TOML of the same scene, extra CLI args)
    ("lambda = 0", {"params.lam": 0.0}, {}, ELL + "[params]\nlam = 0.0\n", []),
    ("lambda = nan", None, {}, ELL + "[params]\nlam = nan\n", []),
    ("N too small for M", {"M": 40}, {"N": 64}, ELL.replace("M = 9", "M = 40"), ["--N", "64"]),
    ("self-intersecting shape", "array", {}, 'M = 3\nt_end = 0.01\n[shape]\nkind = "array"\n'
     "values = { re = [0.2, 2.0], im = [0.0, 0.0] }\n", []),
    ("not star-shaped about its centroid", "array2", {}, 'M = 3\nt_end = 0.01\n[shape]\n'
     'kind = "array"\nvalues = { re = [0.2, 0.9], im = [0.0, 0.0] }\n', []),
    ("dt above the accuracy bound", {"flow": modes.Steady(chi=100.0)}, {"dt": 0.01},
     ELL + '[flow]\nkind = "steady"\nchi = 100.0\n', ["--dt", "0.01"]),
    ("noise = true", {"params.theta": 1e-3, "noise": True}, {},
     "noise = true\n" + ELL + "[params]\ntheta = 1e-3\n", []),
]  # fmt: skip


def _scene(spec) -> modes.Scene | None:  # noqa: ANN001
    base = modes.Scene(shape=modes.Ellipse(axis_ratio=0.9), M=9, t_end=0.01)
    if spec is None:
        return None
    if spec in ("array", "array2"):
        vals = (0.2, 2.0) if spec == "array" else (0.2, 0.9)
        return modes.Scene(shape=modes.scene.FromArray(values=vals), M=3, t_end=0.01)
    top = {k: v for k, v in spec.items() if "." not in k}
    return base.replace(**{k: v for k, v in spec.items() if "." in k}).replace(**top)


def main() -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, spec, settings, toml, args in CASES:
            row = {"case": name}
            try:
                sc = _scene(spec)
                if sc is None:
                    raise ValueError("scene: " + _construct_error())
                bicheck.simulate(sc, **settings)
                row["api"] = "NOT REFUSED"
            except ValueError as e:
                row["api"] = str(e)
            path = Path(tmp) / "s.toml"
            path.write_text(toml)
            err = io.StringIO()
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = cli.main(["run", str(path), "--out", str(Path(tmp) / "o.npz"), "--quiet",
                                 *args])  # fmt: skip
            row["cli_exit"] = code
            row["cli_stderr"] = err.getvalue().strip()
            row["one_line"] = "\n" not in row["api"] and row["cli_stderr"].count("\n") == 0
            print(row, flush=True)
            rows.append(row)
    write("bi_refusals", {"machine": machine(), "cases": rows})


def _construct_error() -> str:
    try:
        modes.ModelParams(lam=math.nan)
    except ValueError as e:
        return str(e)
    return "constructed"


if __name__ == "__main__":
    main()
