"""Command line: `bicheck run SCENE.toml --out RESULT.npz [options]` (docs/bicheck.md 7).

Bad input (a scene or setting bicheck refuses, a missing file, an unwritable --out) is one
line on stderr and exit status 2 (Status.REFUSED.exit_code) before any step; a finished run
exits with its status's exit code (0 OK, 130 interrupted, 1 otherwise). `--help` imports
nothing heavy (numpy, scipy, numba are loaded only to run)."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import NoReturn

from modes.status import Status


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} -h)\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="bicheck", description="Boundary-integral vesicle solver (free space, any "
                "viscosity ratio; docs/bicheck.md)")  # fmt: skip
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run a scene (modes.scene.Scene.from_toml format)")
    r.add_argument("scene", help="scene TOML file")
    r.add_argument("--out", default="bicheck_result.npz", help="result file (.npz)")
    r.add_argument("--N", type=int, default=None, help="membrane nodes (default from the scene)")
    r.add_argument("--M", type=int, default=None, help="highest recorded mode (default scene.M)")
    r.add_argument("--scheme", default="bdf2", help="time stepper: bdf2 (order 2) or euler (1)")
    r.add_argument("--dt", type=float, default=None,
                   help="fixed time step (default: adaptive, see --time-tol)")  # fmt: skip
    r.add_argument("--t-end", type=float, default=None, help="end time in tau (default scene)")
    r.add_argument("--time-tol", type=float, default=None,
                   help="local error per step, R0 (default 1e-6)")  # fmt: skip
    r.add_argument("--save-every", type=int, default=10, help="save every k steps")
    r.add_argument("--save-dt", type=float, default=None, help="save every save_dt in time")
    r.add_argument("--checkpoint", default=None, help="checkpoint file (.npz)")
    r.add_argument("--checkpoint-every", type=int, default=0)
    r.add_argument("--resume", action="store_true", help="continue from --checkpoint")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _check_writable(path: str, what: str) -> None:
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{what} {path!r} is a directory; give a file name (.npz)")
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"{what} {path!r} cannot be created: {e.strerror or e}") from None
    if not os.access(p.parent, os.W_OK):
        raise ValueError(f"{what} {path!r} is not writable")


def _run(args: argparse.Namespace) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # a shared box: one BLAS thread
    from bicheck.settings import DEFAULT_TIME_TOL, BISettings
    from bicheck.solve import simulate
    from modes.scene import Scene

    scene = Scene.from_toml(args.scene)
    for name in ("dt", "t_end", "time_tol", "save_dt"):
        v = getattr(args, name)
        if v is not None and not (v == v and abs(v) != float("inf") and v > 0):
            raise ValueError(f"--{name.replace('_', '-')} must be a finite number > 0, got {v!r}")
    if args.resume and not args.checkpoint:
        raise ValueError("--resume needs --checkpoint PATH")
    s = BISettings(
        N=args.N, M=args.M, scheme=args.scheme, dt=args.dt, t_end=args.t_end,
        time_tol=args.time_tol if args.time_tol is not None else DEFAULT_TIME_TOL,
        save_every=args.save_every, save_dt=args.save_dt, checkpoint_path=args.checkpoint,
        checkpoint_every=args.checkpoint_every,
        interrupt_path=args.checkpoint or str(Path(args.out).with_suffix("")) + "_interrupted.npz",
    )  # fmt: skip
    _check_writable(args.out, "--out")
    if args.resume and not Path(args.checkpoint).is_file():
        raise ValueError(f"--checkpoint {args.checkpoint!r} does not exist (nothing to resume)")
    res = simulate(scene, s, resume_from=args.checkpoint if args.resume else None,
                   progress=not args.quiet)  # fmt: skip
    res.save(args.out)
    keys = ("scheme", "N", "n_steps", "n_rejected", "local_error_max", "area_drift",
            "length_drift", "wall_time_s")  # fmt: skip
    summary = {k: res.info.get(k) for k in keys}
    summary.update(status=res.status.name, message=res.message, out=args.out)
    print(json.dumps(summary, indent=1))
    return Status(res.status).exit_code


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `bicheck` console script: the run's exit code, 2 for bad input."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser().parse_args(argv)
    try:
        return _run(args)
    except (ValueError, TypeError, OSError) as e:
        msg = str(e) or type(e).__name__
        print(f"bicheck: error: {' '.join(msg.split())}", file=sys.stderr)
        return Status.REFUSED.exit_code


if __name__ == "__main__":
    sys.exit(main())
