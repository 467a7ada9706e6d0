"""Command line: `ibcheck run SCENE.toml [options]` (docs/ibcheck.md 7).

Bad input (a scene or setting the solver refuses, a missing file, an --out that cannot be
written, a --resume file that is not a checkpoint) is one line on stderr and exit status 2,
before any step is taken (tests/test_bad_inputs.py)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import re
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import NoReturn

#: IBSettings' defaults and ibcheck.schemes.SCHEMES, spelled out so that building the parser
#: imports neither numpy nor numba (tests/test_cli_fast.py checks they match)
DEFAULTS = {"n": 64, "N": 128, "box": 8.0, "save_every": 10, "seed": 0, "scheme": "midpoint",
            "images": "periodic", "max_memory_gib": 16.0, "max_hours": 48.0}  # fmt: skip
SCHEME_NAMES = ("midpoint", "ros2", "trap")


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors as one line and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} -h)\n")


def _parser() -> argparse.ArgumentParser:
    from ibcheck import __version__

    p = _Parser(prog="ibcheck", description="Immersed-boundary vesicle solver")
    p.add_argument("--version", action="version", version=f"ibcheck (vesicle-modes) {__version__}")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run a scene (modes.scene.Scene.from_toml format)")
    r.add_argument("scene", help="scene TOML file")
    d = argparse.Namespace(**DEFAULTS)
    r.add_argument("--n", type=int, default=d.n, help="grid points per side")
    r.add_argument("--N", type=int, default=d.N, help="membrane nodes")
    r.add_argument("--box", type=float, default=d.box, help="box side L_C / R")
    r.add_argument("--dt", type=float, default=None, help="time step (default: estimated)")
    r.add_argument("--t-end", type=float, default=None, help="end time (default: scene)")
    r.add_argument("--save-every", type=int, default=d.save_every)
    r.add_argument("--seed", type=int, default=d.seed)
    r.add_argument("--stretch-tol", type=float, default=None)
    r.add_argument("--out", default="ibcheck_result.npz", help="result file (.npz)")
    r.add_argument("--checkpoint", default=None, help="checkpoint file (.npz)")
    r.add_argument("--checkpoint-every", type=int, default=0)
    r.add_argument("--resume", action="store_true", help="continue from --checkpoint")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--scheme", default=d.scheme,
                   help="time stepper: midpoint (explicit), ros2 (semi-implicit, "
                        "deterministic runs, docs/ibcheck.md 3b) or trap (semi-implicit, "
                        "thermal runs, 3c)")  # fmt: skip
    r.add_argument("--images", default=d.images,
                   help="periodic (default), corrected or free (docs/ibcheck.md 10)")  # fmt: skip
    r.add_argument("--max-memory", type=float, default=d.max_memory_gib,
                   help="refuse runs estimated to need more GiB (default 16)")  # fmt: skip
    r.add_argument(
        "--max-hours",
        type=float,
        default=d.max_hours,
        help="refuse runs estimated to take longer (a lower bound; default 48)",
    )
    r.add_argument("--time-tol", type=float, default=None,
                   help="local time-error bound per step, R0 (default 1e-4)")  # fmt: skip
    r.add_argument("--delta-tol", type=float, default=None,
                   help="bound on the relative drift of the excess length of a deterministic "
                        "run (default 0.1; inf: not checked; docs/ibcheck.md 3)")  # fmt: skip
    return p


_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$", re.IGNORECASE)


def _join_negative_values(argv: list[str]) -> list[str]:
    """`--dt -1e-5` -> `--dt=-1e-5`, so that the value check is what the user sees."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        if (argv[i].startswith("--") and "=" not in argv[i] and i + 1 < len(argv)
                and _NUMBER.match(argv[i + 1])):  # fmt: skip
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def _check_writable_file(path: str, what: str) -> Path:
    """The file `path` can be created (its folder exists or can be made, and is writable) and
    is not a directory: ValueError naming it otherwise."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{what} {path!r} is a directory; give a file name (.npz)")
    for parent in p.parents:
        if parent.exists() and not parent.is_dir():
            raise ValueError(f"{what} {path!r} lies under {str(parent)!r}, which is a file")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=p.parent, prefix=".write-test-"):
            pass
    except OSError as e:
        raise ValueError(f"{what} {path!r} is not writable: {e.strerror or e}") from None
    return p


def _check_checkpoint(path: str) -> None:
    """Refuse, in one line, a --resume file that is not an ibcheck checkpoint (a TOML file, a
    result without the stepping state, a missing file)."""
    import numpy as np

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"--checkpoint {path!r} does not exist (nothing to resume)")
    if not zipfile.is_zipfile(p):
        raise ValueError(f"--checkpoint {path!r} is not an ibcheck checkpoint (.npz)")
    try:
        with np.load(p, allow_pickle=False) as z:
            names = set(z.files)
    except (ValueError, OSError) as e:
        raise ValueError(f"--checkpoint {path!r} cannot be read as a checkpoint: {e}") from None
    missing = {"state_json", "X_now", "Y_now", "meta_json"} - names
    if missing:
        raise ValueError(
            f"--checkpoint {path!r} is not an ibcheck checkpoint (no {sorted(missing)}); it is "
            "a result file or another .npz"
        )


def _interrupt_path(out: str) -> str:
    """Where Ctrl-C writes its checkpoint without --checkpoint: beside --out, never in the
    working directory: OUT_STEM_interrupted.npz."""
    p = Path(out)
    return str(p.with_name(p.stem + "_interrupted.npz"))


def _json_safe(v: object) -> object:
    """NaN and inf as null (JSON has no NaN: `python -m json.tool`, jq and JavaScript reject
    it), numpy scalars as Python numbers."""
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_json_safe(x) for x in v]
    if hasattr(v, "item") and not isinstance(v, str | bytes):
        v = v.item()  # type: ignore[union-attr]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _run(args: argparse.Namespace) -> int:
    from ibcheck.solve import IBSettings, simulate
    from modes.scene import Scene

    scene = Scene.from_toml(args.scene)
    if args.dt is not None and not (args.dt == args.dt and abs(args.dt) != float("inf")):
        raise ValueError(f"--dt must be a finite number > 0, got {args.dt!r}")
    if args.resume and not args.checkpoint:
        raise ValueError("--resume needs --checkpoint PATH")
    settings = IBSettings(
        n=args.n,
        N=args.N,
        box=args.box,
        dt=args.dt,
        t_end=args.t_end,
        save_every=args.save_every,
        seed=args.seed,
        stretch_tol=args.stretch_tol,
        checkpoint_every=args.checkpoint_every,
        checkpoint_path=args.checkpoint,
        scheme=args.scheme,
        images=args.images,
        time_tol=args.time_tol,
        **({} if args.delta_tol is None else {"delta_tol": args.delta_tol}),
        max_memory_gib=args.max_memory,
        max_hours=args.max_hours,
    )
    _check_writable_file(args.out, "--out")
    if args.checkpoint:
        _check_writable_file(args.checkpoint, "--checkpoint")
    if args.resume:
        _check_checkpoint(args.checkpoint)
    overrides = {}
    if "interrupt_path" in {f.name for f in dataclasses.fields(IBSettings)}:
        overrides["interrupt_path"] = args.checkpoint or _interrupt_path(args.out)
    res = simulate(
        scene,
        settings,
        resume_from=args.checkpoint if args.resume else None,
        progress=not args.quiet,
        **overrides,
    )
    res.save(args.out)
    keys = ("scheme", "dt", "dt_stable", "k_spring", "steps_done", "wall_time", "local_error_max")
    summary = {k: res.info.get(k) for k in keys}
    summary.update(status=int(res.status), status_name=res.status.name, message=res.message,
                   out=args.out)  # fmt: skip
    print(json.dumps(_json_safe(summary), indent=1, allow_nan=False))
    return res.status.exit_code  # modes.status.Status: 0 ok, 130 interrupted, 1 otherwise


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `ibcheck` console script; returns the run status (0 = ok), 2 for bad
    input (one line on stderr, no traceback)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser().parse_args(_join_negative_values(argv))
    try:
        return _run(args)
    except (ValueError, TypeError, OSError) as e:
        msg = str(e) or type(e).__name__
        if isinstance(e, OSError) and e.filename is not None:
            msg = f"{e.strerror or msg}: {e.filename!r}"
        print(f"ibcheck: error: {' '.join(msg.split())}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
