"""Command line: `ibcheck run SCENE.toml [options]` (docs/ibcheck.md 7)."""

from __future__ import annotations

import argparse
import json
import sys

from ibcheck.solve import IBSettings, simulate
from modes.scene import Scene


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ibcheck", description="Immersed-boundary vesicle solver")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run a scene (modes.scene.Scene.from_toml format)")
    r.add_argument("scene", help="scene TOML file")
    d = IBSettings()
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
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `ibcheck` console script; returns the run status (0 = ok)."""
    args = _parser().parse_args(argv)
    scene = Scene.from_toml(args.scene)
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
    )
    if args.resume and not args.checkpoint:
        print("ibcheck: --resume needs --checkpoint PATH", file=sys.stderr)
        return 2
    res = simulate(
        scene,
        settings,
        resume_from=args.checkpoint if args.resume else None,
        progress=not args.quiet,
    )
    res.save(args.out)
    summary = {k: res.info[k] for k in ("dt", "dt_stable", "k_spring", "steps_done", "wall_time")}
    summary.update(status=res.status, message=res.message, out=args.out)
    print(json.dumps(summary, indent=1))
    return res.status


if __name__ == "__main__":
    sys.exit(main())
