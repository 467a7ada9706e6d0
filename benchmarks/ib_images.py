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
Also the predicted image errors from the degree-2 lattice coefficients (docs/ibcheck.md 10.2):
-3 pi (A + B + C) (R/L)^2 aligned and -3 pi (A + B) (R/L)^2 at 45 deg for (i), and
+pi (A + B + C) (R/L)^2 for the turning (ii).
Writes benchmarks/results/ib_images.json (and ib_images.png).

Command: python benchmarks/ib_images.py            (~15 min on the shared 2-core machine)
         python benchmarks/ib_images.py --no-free  (without the free-space reference runs)
         python benchmarks/ib_images.py --boxes 6 --append   (redo some boxes, keep the rest)
         python benchmarks/ib_images.py --images corrected --append   (redo one mode)
         python benchmarks/ib_images.py --timing   (cost of the correction and of the free-space
                                                    solve; results/ib_images_timing.json)
         python benchmarks/ib_images.py --accuracy (correction against the free-space solve,
                                                    one evaluation; ib_images_accuracy.json)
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
    + C d_ijab; aligned -3 pi (A + B + C) / box^2, 45 deg -3 pi (A + B) / box^2; the 45-degree
    turning (the image strain of the flow's tension stresslet) +pi (A + B + C) / box^2."""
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
        "turn_45": math.pi * (A + B + C) / box**2,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-free", action="store_true", help="skip the free-space reference runs")
    ap.add_argument("--boxes", type=float, nargs="+", default=[4.0, 6.0, 8.0])
    ap.add_argument(
        "--append", action="store_true", help="keep the rows of other (box, images) in the file"
    )
    ap.add_argument("--images", nargs="+", default=None, help="only these images modes")
    ap.add_argument("--timing", action="store_true", help="only the cost measurements")
    ap.add_argument("--accuracy", action="store_true", help="only the velocity comparison")
    args = ap.parse_args()
    if args.timing:
        timing()
        return
    if args.accuracy:
        accuracy()
        return
    rows = []
    old = []
    if args.append and (OUT / "ib_images.json").exists():
        old = json.loads((OUT / "ib_images.json").read_text())["rows"]
    for box in args.boxes:
        n, N = int(round(32 * box)), 256
        modes = ["periodic", "corrected"]
        if box == 6.0 and not args.no_free:
            modes.append("free")
        if args.images:
            modes = [m for m in modes if m in args.images]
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


def _best(fn, reps: int) -> float:  # noqa: ANN001
    fn()
    best = math.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _timing_row(n: int) -> dict:
    from ibcheck import images
    from ibcheck.fluid import PeriodicStokes
    from ibcheck.kernel import interpolate, spread
    from ibcheck.membrane import membrane_forces

    box, N = 6.0, 256
    h = box / n
    th = 2 * np.pi * np.arange(N) / N
    r = 1 + 0.05 * np.cos(2 * th)
    X, Y = box / 2 + r * np.cos(th), box / 2 + r * np.sin(th)
    FX, FY = membrane_forces(X, Y, 0.99 * 2 * np.pi / N, 100.0, 1.0, True)
    f = spread(X, Y, FX, FY, n, h)
    per = PeriodicStokes(n, box)
    t0 = time.perf_counter()
    setup = images.image_setup(box)
    t_setup = time.perf_counter() - t0
    setup2, setup4 = images.image_setup(box, degree=2), images.image_setup(box, degree=4)
    t0 = time.perf_counter()
    free = images.FreeSpaceStokes(n, box)
    t_free_setup = time.perf_counter() - t0
    z = np.random.default_rng(0).standard_normal((n, n)) + 0j
    row = {
        "n": n,
        "N": N,
        "fft_pair_s": _best(lambda: np.fft.ifft2(np.fft.fft2(z)), 20),
        "periodic_solve_s": _best(lambda: per.solve(f), 20),
        "free_solve_s": _best(lambda: free.solve(f), 10),
        "correction_s": _best(lambda: images.correction(X, Y, FX, FY, setup), 200),
        "correction_degree2_s": _best(lambda: images.correction(X, Y, FX, FY, setup2), 200),
        "correction_degree4_s": _best(lambda: images.correction(X, Y, FX, FY, setup4), 200),
        "spread_interp_s": _best(lambda: interpolate(spread(X, Y, FX, FY, n, h), X, Y, h), 50),
        "image_setup_s": t_setup,
        "free_setup_s": t_free_setup,
    }
    row["correction_over_fft_pair"] = row["correction_s"] / row["fft_pair_s"]
    row["free_over_periodic_solve"] = row["free_solve_s"] / row["periodic_solve_s"]
    return row


def timing() -> None:
    """Cost of images.correction, of the periodic and the free-space solve, and of one
    numpy.fft.fft2 + ifft2 pair of a complex n x n array (the yardstick of issue 9), at
    box 6 with n = 128, 192, 256 and N = 256 (best of repeats, same process). image_setup_s
    of the first row includes the lattice sums (cached afterwards)."""
    out = []
    for n in (128, 192, 256):
        out.append(_timing_row(n))
        print(json.dumps(out[-1]), flush=True)
    meta = {
        "command": "python benchmarks/ib_images.py --timing",
        "machine": f"{platform.system()} {platform.machine()}, 2 shared cores (loaded)",
    }
    (OUT / "ib_images_timing.json").write_text(json.dumps({"meta": meta, "rows": out}, indent=1))


def accuracy() -> None:
    """One velocity evaluation on a lumpy vesicle (modes 2, 3, 4 of 0.1, 0.05, 0.03; spring +
    bending forces): the correction of degree 2, 4, 6, 8 against u_free - u_per, with u_free
    from FreeSpaceStokes (K = 4) and, as a check of that reference, K = 8. Boxes 4, 6, 8,
    h = R/16, N = 128."""
    from ibcheck import images
    from ibcheck.fluid import PeriodicStokes
    from ibcheck.kernel import interpolate, spread
    from ibcheck.membrane import membrane_forces

    out = []
    for box in (4.0, 6.0, 8.0):
        n, N = int(16 * box), 128
        h = box / n
        th = 2 * np.pi * np.arange(N) / N
        r = 1 + 0.1 * np.cos(2 * th) + 0.05 * np.sin(3 * th + 0.3) + 0.03 * np.cos(4 * th)
        X, Y = box / 2 + r * np.cos(th) + 0.013, box / 2 + r * np.sin(th) - 0.021
        dL = 0.99 * float(np.mean(np.hypot(np.diff(X), np.diff(Y))))
        FX, FY = membrane_forces(X, Y, dL, 50.0, 1.0, True)
        f = spread(X, Y, FX, FY, n, h)
        up = np.concatenate(interpolate(PeriodicStokes(n, box).solve(f), X, Y, h))
        uf = {
            K: np.concatenate(interpolate(images.FreeSpaceStokes(n, box, K=K).solve(f), X, Y, h))
            for K in (4, 8)
        }
        img = uf[4] - up
        row = {
            "box": box,
            "n": n,
            "N": N,
            "max_u_periodic": float(np.abs(up).max()),
            "max_image_velocity": float(np.abs(img).max()),
            "reference_K4_vs_K8": float(np.abs(uf[4] - uf[8]).max() / np.abs(img).max()),
        }
        for deg in (2, 4, 6, 8):
            c = np.concatenate(images.correction(X, Y, FX, FY, images.image_setup(box, degree=deg)))
            row[f"rel_err_degree{deg}"] = float(np.abs(c - img).max() / np.abs(img).max())
        out.append(row)
        print(json.dumps(row), flush=True)
    meta = {"command": "python benchmarks/ib_images.py --accuracy"}
    (OUT / "ib_images_accuracy.json").write_text(json.dumps({"meta": meta, "rows": out}, indent=1))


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
    ax[1].plot(xs, 100 * pred["turn_45"] * xs, "k:", label="lattice theory")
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
