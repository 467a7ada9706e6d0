"""Periodic-image bias of the IB solver and its removal (docs/ibcheck.md 10).

At boxes L/R = 4, 6, 8 and grid h = R/32 (n = 32 L/R, N = 256), with images = "periodic" (the
FFT solver as it was), "corrected" (ibcheck.images.correction) and, at box 6, "free" (Hockney
free-space solve, the reference):
(i) m = 2 relaxation of a pre-tensioned circle (s0 = 2, |p_2| = 1e-3, no flow), p_2 aligned with
    the box axes (p_2 real) and at 45 deg (p_2 imaginary); rate fitted to log|p_2| on
    t in [0.1 T, T], T = 0.2 / rate, against the linear theory |m|(m^2 - 3/2 + s0)/4
    (docs/model.md 3, lambda = 1);
(ii) 45-degree turning: Delta = 0.0587 in p_2 at 45 deg, chi = 1, d arg(p_2)/dt at t = 0
    (quadratic fit over t <= 0.004) against chi / |p_2| (docs/model.md 4), as
    benchmarks/ib_flow.py; and the same at Delta = 0.005 (the linear theory's own
    finite-amplitude error is ~|p_2|^2 and shrinks there).
Also the predicted image error of (i) from the lattice coefficients (docs/ibcheck.md 10.2):
-3 pi (A + B + C) (R/L)^2 aligned and -3 pi (A + B) (R/L)^2 at 45 deg.
Writes benchmarks/results/ib_images.json (and ib_images.png).

Command: python benchmarks/ib_images.py            (~15 min on the shared 2-core machine)
         python benchmarks/ib_images.py --no-free  (without the free-space reference runs)
         python benchmarks/ib_images.py --boxes 6 --append   (redo some boxes, keep the rest)
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from ibcheck import simulate
from ibcheck.images import unit_taylor_coefficients
from modes.scene import ExcessInP2, FromArray, Scene, Steady

OUT = Path(__file__).parent / "results"
S0 = 2.0


def theory_rate(m: int, s0: float) -> float:
    """docs/model.md 3: |m| (m^2 - 3/2 + s0) / (2 (1 + lambda)) at lambda = 1."""
    return m * (m * m - 1.5 + s0) / 4.0


def relax(n: int, N: int, box: float, images: str, phase: complex) -> dict:
    pred = theory_rate(2, S0)
    T = 0.2 / pred
    v = np.zeros(4, complex)
    v[0] = 1e-3 * phase
    sc = Scene(shape=FromArray(values=tuple(v)), M=5, t_end=T, name="relax m=2")
    t0 = time.perf_counter()
    r = simulate(sc, n=n, N=N, box=box, pretension=S0, save_every=5, images=images)
    sel = r.t >= 0.1 * T
    k = -np.polyfit(r.t[sel], np.log(np.abs(r.modes[sel, 0])), 1)[0]
    return {
        "rate": float(k),
        "theory": pred,
        "rel_err": float(k / pred - 1),
        "steps": int(r.info["steps_done"]),
        "status": int(r.status),
        "wall_s": time.perf_counter() - t0,
    }


def turn(n: int, N: int, box: float, images: str, delta: float) -> dict:
    t_end = 0.004 * math.sqrt(delta / 0.0587)  # the same turned angle at every Delta
    sc = Scene(
        shape=ExcessInP2(delta=delta, angle=math.pi / 4), flow=Steady(chi=1.0), t_end=t_end, M=8
    )
    t0 = time.perf_counter()
    r = simulate(sc, n=n, N=N, box=box, save_every=2, images=images)
    ph = np.unwrap(np.angle(r.modes[:, 0]))
    rate = float(np.polyfit(r.t, ph, 2)[1])
    pred = 1.0 / abs(r.modes[0, 0])
    return {
        "rate": rate,
        "theory": pred,
        "rel_err": rate / pred - 1,
        "p2": float(abs(r.modes[0, 0])),
        "steps": int(r.info["steps_done"]),
        "status": int(r.status),
        "wall_s": time.perf_counter() - t0,
    }


def lattice_prediction(box: float) -> dict:
    """Image error of the m = 2 relaxation from the degree-2 lattice coefficients
    (docs/ibcheck.md 10.2): T_ijab = d_a d_b H_ij(0) = A d_ij d_ab + B (d_ia d_jb + d_ib d_ja)
    + C d_ijab; aligned -3 pi (A + B + C) / box^2, 45 deg -3 pi (A + B) / box^2."""
    c = unit_taylor_coefficients(2)
    A = 2 * c[(0, 2)][0, 0]  # T_xxyy = d_y d_y H_xx
    B = c[(1, 1)][0, 1]  # T_xyxy = d_x d_y H_xy
    C = 2 * c[(2, 0)][0, 0] - A - 2 * B  # T_xxxx = A + 2 B + C
    return {
        "A": A,
        "B": B,
        "C": C,
        "aligned": -3 * math.pi * (A + B + C) / box**2,
        "diag45": -3 * math.pi * (A + B) / box**2,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-free", action="store_true", help="skip the free-space reference runs")
    ap.add_argument("--boxes", type=float, nargs="+", default=[4.0, 6.0, 8.0])
    ap.add_argument(
        "--append", action="store_true", help="keep the rows of other (box, images) in the file"
    )
    args = ap.parse_args()
    rows = []
    old = []
    if args.append and (OUT / "ib_images.json").exists():
        old = json.loads((OUT / "ib_images.json").read_text())["rows"]
    for box in args.boxes:
        n, N = int(round(32 * box)), 256
        modes = ["periodic", "corrected"]
        if box == 6.0 and not args.no_free:
            modes.append("free")
        for images in modes:
            row = {"box": box, "n": n, "N": N, "h": box / n, "images": images}
            row["relax_aligned"] = relax(n, N, box, images, 1.0)
            row["relax_45"] = relax(n, N, box, images, -1j)
            row["turn_45_delta0.0587"] = turn(n, N, box, images, 0.0587)
            row["turn_45_delta0.005"] = turn(n, N, box, images, 0.005)
            row["lattice_prediction_of_image_error"] = lattice_prediction(box)
            rows.append(row)
            print(json.dumps(row), flush=True)
            keep = [
                r
                for r in old
                if (r["box"], r["images"]) not in {(q["box"], q["images"]) for q in rows}
            ]
            _write(sorted(keep + rows, key=lambda r: (r["box"], r["images"])))
    _plot(json.loads((OUT / "ib_images.json").read_text())["rows"])


def _write(rows: list[dict]) -> None:
    meta = {
        "command": "python benchmarks/ib_images.py",
        "machine": f"{platform.system()} {platform.machine()}, 2 shared cores",
        "s0": S0,
    }
    (OUT / "ib_images.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))


def _plot(rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
    for images, mk in (("periodic", "o"), ("corrected", "s"), ("free", "^")):
        rs = [r for r in rows if r["images"] == images]
        if not rs:
            continue
        x = [1 / r["box"] ** 2 for r in rs]
        ax[0].plot(x, [100 * r["relax_aligned"]["rel_err"] for r in rs], mk + "-", label=images)
        ax[1].plot(
            x, [100 * r["turn_45_delta0.005"]["rel_err"] for r in rs], mk + "-", label=images
        )
    xs = np.linspace(0, 1 / 16, 20)
    pred = lattice_prediction(1.0)
    ax[0].plot(xs, 100 * pred["aligned"] * xs, "k:", label="lattice theory")
    ax[0].set_title("m = 2 relaxation rate error")
    ax[1].set_title("45-deg turning rate error (Delta = 0.005)")
    for a in ax:
        a.set_xlabel("(R / L)^2")
        a.set_ylabel("%")
        a.axhline(0, color="grey", lw=0.5)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "ib_images.png", dpi=110)


if __name__ == "__main__":
    main()
