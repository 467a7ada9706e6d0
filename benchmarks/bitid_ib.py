"""Bit-identity matrix of ibcheck runs (docs/ibcheck.md 7): a fixed set of small scenes
(impermeable and permeable, deterministic and noisy, steady, reversal and threshold flows,
normal and full permeation, with and without the fluid), every saved array written to one npz.
Run once with the code before a refactor and once after, then compare bit patterns:

    python benchmarks/bitid_ib.py --out before.npz      # (old checkout on PYTHONPATH)
    python benchmarks/bitid_ib.py --out after.npz
    python benchmarks/bitid_ib.py --compare before.npz after.npz

--scheme ros2|trap runs the same matrix with a semi-implicit scheme (at its default step,
fixed: adaptive=False where IBSettings has that field, since those schemes control their step
by default, docs/ibcheck.md 3d; the scenes without the fluid are skipped, those schemes need
it). --draw current runs the matrix with today's IBSettings defaults of noise_draw and
area_correction (the Fourier draw and the area projection, issue 20) instead of the LEGACY
values of the committed results. The comparison views every float array as int64 and
requires equality; it writes benchmarks/results/bitid_ib.json (bitid_ib_<scheme>.json with
--scheme)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import ibcheck
from ibcheck.setup import LEGACY  # the draw of its committed results
from modes.osmosis import ExponentialDecay, VantHoff
from modes.scene import Ellipse, ModelParams, Reversal, Scene, Steady, ThresholdReversal

RES = Path(__file__).parent / "results"
SMALL = dict(n=32, N=64, box=4.0, save_every=20)


def matrix() -> dict[str, tuple[Scene, dict]]:
    e = Ellipse(axis_ratio=0.8)
    out: dict[str, tuple[Scene, dict]] = {}
    for noise in (False, True):
        tag = "noise" if noise else "det"
        p = ModelParams(theta=0.01 if noise else 0.0)
        out[f"steady_{tag}"] = (
            Scene(params=p, shape=e, flow=Steady(chi=5.0), t_end=0.004, noise=noise),
            {},
        )
        out[f"reversal_{tag}"] = (
            Scene(params=p, shape=e, flow=Reversal(chi=20.0, t0=0.002), t_end=0.004, noise=noise),
            {},
        )
        out[f"threshold_{tag}"] = (
            Scene(
                params=p, shape=e, t_end=0.006, noise=noise,
                flow=ThresholdReversal(chi=20.0, threshold=0.9, t_first=0.001, rule="rearm"),
            ),
            {},
        )  # fmt: skip
        pp = ModelParams(theta=0.01 if noise else 0.0, psi=0.002)
        law = ExponentialDecay(Pi0=100.0, k=10.0)
        for perm in ("normal", "full"):
            out[f"perm_{perm}_{tag}"] = (
                Scene(params=pp, shape=e, flow=Steady(chi=5.0), osmosis=law, t_end=0.004,
                      noise=noise),
                {"permeation": perm},
            )  # fmt: skip
        out[f"perm_nofluid_{tag}"] = (
            Scene(params=ModelParams(theta=0.01 if noise else 0.0, psi=1.0), noise=noise,
                  shape=e, osmosis=VantHoff(c_out=1000.0, c_in0=1000.0), t_end=0.002),
            {"fluid": False},
        )  # fmt: skip
    return out


def run_all(scheme: str = "midpoint", draw: str = "legacy") -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {}
    fixed = {"adaptive": False} if "adaptive" in ibcheck.IBSettings.__dataclass_fields__ else {}
    legacy = LEGACY if draw == "legacy" else {}
    st = ibcheck.IBSettings(**SMALL, scheme=scheme, **legacy, **fixed)
    for name, (scene, kw) in matrix().items():
        if scheme != "midpoint" and kw.get("fluid", True) is False:
            continue
        if kw or scene.params.psi > 0:
            from ibcheck.solve import simulate_permeable

            res = simulate_permeable(scene, st, **kw)
        else:
            res = ibcheck.simulate(scene, st)
        for k in ("t", "X", "Y", "modes", "area", "length", "tension", "stretch", "angle", "chi"):
            arrays[f"{name}/{k}"] = np.asarray(getattr(res, k))
        arrays[f"{name}/status"] = np.array(res.status)
        print(name, res.status, res.message[:60], len(res.t))
    return arrays


def compare(a: str, b: str) -> dict:
    za, zb = np.load(a), np.load(b)
    rows = {}
    for k in sorted(set(za.files) | set(zb.files)):
        if k not in za.files or k not in zb.files:
            rows[k] = "missing"
            continue
        x, y = za[k], zb[k]
        if x.shape != y.shape:
            rows[k] = f"shape {x.shape} vs {y.shape}"
            continue
        if x.dtype.kind in "fc":
            xv = np.ascontiguousarray(x).view(np.int64)
            yv = np.ascontiguousarray(y).view(np.int64)
            rows[k] = "identical" if np.array_equal(xv, yv) else "differs"
        else:
            rows[k] = "identical" if np.array_equal(x, y) else "differs"
    bad = {k: v for k, v in rows.items() if v != "identical"}
    return {"arrays": len(rows), "identical": len(rows) - len(bad), "not_identical": bad}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=None)
    ap.add_argument("--compare", nargs=2, default=None)
    ap.add_argument("--scheme", default="midpoint", help="midpoint (default), ros2 or trap")
    ap.add_argument("--draw", default="legacy", choices=("legacy", "current"),
                    help="legacy (default): the LEGACY noise draw and area correction; current: "
                    "today's IBSettings defaults")  # fmt: skip
    a = ap.parse_args(argv)
    if a.compare:
        rep = compare(*a.compare)
        RES.mkdir(exist_ok=True)
        name = "bitid_ib.json" if a.scheme == "midpoint" else f"bitid_ib_{a.scheme}.json"
        rep["scheme"] = a.scheme
        (RES / name).write_text(json.dumps(rep, indent=1))
        print(json.dumps(rep, indent=1))
        raise SystemExit(0 if not rep["not_identical"] else 1)
    arrays = run_all(a.scheme, a.draw)
    np.savez(a.out or "bitid_ib.npz", **arrays)


if __name__ == "__main__":
    main()
