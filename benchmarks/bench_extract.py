"""Accuracy and cost of the IB mode extraction `modes.geometry.modes_from_curve`
(docs/ibcheck.md 5), against the linear-in-phi interpolation it replaced (kept here, verbatim
in substance, as `legacy_modes_from_curve`, for the comparison only).

1. Accuracy on exact shapes with nodes equally spaced in arclength (as the IB places them):
   r = 1 + eps cos(m (phi - 0.3)), exact p_m = eps sqrt(pi/2) / R e^{-0.3 i m} with
   R = sqrt(1 + eps^2 / 2) (centroid at 0 for m >= 2), for N = 64, 128, 256, m from 2 to
   N/2 - 2 and slopes eps m = 0.02, 0.1, 0.3; and the ellipses 0.8 and 0.4 (R = 1) against
   scipy.integrate.quad of (1/sqrt(2 pi)) int (r - 1) cos(m phi) dphi (modes with
   |p_m| > 1e-9; worst relative error, its m and |p_m|, for m <= N/4 and m > N/4), also with
   the fine alpha grid K = N, 2N (default), 4N.
2. Cost: best of 5 x 20 calls, new and legacy in the same process, N = 64 .. 1024 and
   M = 3 (the threshold trigger, every step), 32, N/4, N/2 - 2.
Writes benchmarks/results/bench_extract.json.
3. With --thermal: the same saved frames of a thermal IB run (the equipartition scene of
   docs/ibcheck.md 6 at n = 32, N = 64, box 4, Theta = 0.01, 5 tau, frames after t = 0.5)
   measured by both extractions: the ratio of <|p_m|^2>, against 1 / sinc^4(m pi / N).
   Writes benchmarks/results/bench_extract_thermal.json.

Command: python benchmarks/bench_extract.py [--thermal]   (~1 min; --thermal ~2 min more)
"""

from __future__ import annotations

import json
import math
import timeit
from pathlib import Path

import numpy as np
from scipy.integrate import quad

from modes.bench import machine_info
from modes.geometry import modes_from_curve, modes_from_polar, polygon_area_centroid

OUT = Path(__file__).parent / "results"


def legacy_modes_from_curve(x: np.ndarray, y: np.ndarray, M: int) -> np.ndarray:
    """The replaced extraction: polygon area and centroid, r(phi) interpolated linearly in phi
    between the nodes onto 4N uniform angles, FFT."""
    area, cx, cy = polygon_area_centroid(x, y)
    if area < 0:
        x, y, area = x[::-1], y[::-1], -area
    R = math.sqrt(area / math.pi)
    ang = np.mod(np.unwrap(np.arctan2(y - cy, x - cx)), 2 * np.pi)
    r = np.hypot(x - cx, y - cy)
    n_phi = max(4 * len(x), 4 * M + 8)
    phi = np.linspace(0.0, 2.0 * np.pi, n_phi, endpoint=False)
    return modes_from_polar(np.interp(phi, ang, r, period=2 * np.pi) / R - 1.0, M)


def arclength_nodes(rfun, N: int, nf: int = 2**16) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """N points on r = rfun(phi), equally spaced in arclength (to ~1e-9) from phi = 0."""
    phi = np.linspace(0.0, 2.0 * np.pi, nf + 1)
    r = rfun(phi)
    ds = np.hypot(np.diff(r * np.cos(phi)), np.diff(r * np.sin(phi)))
    s = np.concatenate([[0.0], np.cumsum(ds)])
    pj = np.interp(np.arange(N) / N * s[-1], s, phi)
    rj = rfun(pj)
    return rj * np.cos(pj), rj * np.sin(pj)


def single_modes() -> list[dict]:
    rows = []
    for N in (64, 128, 256):
        for slope in (0.02, 0.1, 0.3):
            for m in sorted({2, 3, 5, N // 8, N // 4, N // 3, N // 2 - 2}):
                eps = slope / m
                x, y = arclength_nodes(lambda p, m=m, e=eps: 1 + e * np.cos(m * (p - 0.3)), N)
                exact = eps * math.sqrt(math.pi / 2) / math.sqrt(1 + eps**2 / 2) * np.exp(-0.3j * m)
                new = modes_from_curve(x, y, m)[0][m - 2]
                old = legacy_modes_from_curve(x, y, m)[m - 2]
                rows.append({"N": N, "m": m, "slope": slope, "eps": eps,
                             "rel_err_new": abs(new / exact - 1),
                             "rel_err_legacy": abs(old / exact - 1),
                             "abs_ratio_legacy": abs(old) / abs(exact)})  # fmt: skip
    return rows


def ellipses() -> list[dict]:
    rows = []
    for ratio in (0.8, 0.4):
        a = 1 / math.sqrt(ratio)
        b = ratio * a

        def rf(p, a=a, b=b):  # noqa: ANN001, ANN202
            return a * b / np.sqrt((b * np.cos(p)) ** 2 + (a * np.sin(p)) ** 2)

        ref = {m: quad(lambda f, m=m: (rf(f) - 1) * math.cos(m * f), 0, 2 * math.pi,
                       limit=400, epsabs=1e-14)[0] / math.sqrt(2 * math.pi)
               for m in range(2, 65, 2)}  # fmt: skip
        for N in (64, 128, 256):
            x, y = arclength_nodes(rf, N)
            M = N // 2 - 2
            new = modes_from_curve(x, y, M)[0]
            old = legacy_modes_from_curve(x, y, M)
            fine = {}
            for K in (N, 2 * N, 4 * N):  # the fine alpha grid (default 2N)
                pk = modes_from_curve(x, y, N // 4, n_phi=K)[0]
                fine[str(K // N)] = max(abs(pk[m - 2] / ref[m] - 1) for m in ref
                                        if m <= N // 4 and abs(ref[m]) > 1e-9)  # fmt: skip
            ms = [m for m in range(2, M + 1, 2) if m in ref and abs(ref[m]) > 1e-9]
            low = [m for m in ms if m <= N // 4]
            high = [m for m in ms if m > N // 4]

            def worst(p, sel, ref=ref):  # noqa: ANN001, ANN202
                e = [abs(p[m - 2] / ref[m] - 1) for m in sel]
                k = int(np.argmax(e)) if e else 0
                return (max(e), sel[k], abs(ref[sel[k]])) if e else (None, None, None)

            rows.append({"axis_ratio": ratio, "N": N, "m_checked": [ms[0], ms[-1]],
                         "max_rel_err_new_m_le_N4": worst(new, low),
                         "max_rel_err_new_m_gt_N4": worst(new, high),
                         "max_rel_err_legacy_m_le_N4": worst(old, low),
                         "p2_rel_err_new": abs(new[0] / ref[2] - 1),
                         "p2_rel_err_legacy": abs(old[0] / ref[2] - 1),
                         "max_abs_odd_new": float(np.max(np.abs(new[1::2]))),
                         "max_rel_err_m_le_N4_vs_K_over_N": fine})  # fmt: skip
    return rows


def _best(fn, number: int = 20, repeat: int = 5) -> float:  # noqa: ANN001
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def timing() -> list[dict]:
    rows = []
    rng = np.random.default_rng(0)
    for N in (64, 128, 256, 512, 1024):
        t = 2 * np.pi * np.arange(N) / N
        r = 1 + 0.1 * np.cos(2 * t) + 1e-3 * rng.standard_normal(N)
        x, y = r * np.cos(t), r * np.sin(t)
        for M in sorted({3, min(32, N // 2 - 2), N // 4, N // 2 - 2}):
            tn = _best(lambda M=M, x=x, y=y: modes_from_curve(x, y, M))
            to = _best(lambda M=M, x=x, y=y: legacy_modes_from_curve(x, y, M))
            rows.append({"N": N, "M": M, "new_us": tn * 1e6, "legacy_us": to * 1e6,
                         "ratio": tn / to})  # fmt: skip
            print(json.dumps(rows[-1]), flush=True)
    return rows


def thermal() -> dict:
    from ibcheck import simulate
    from ibcheck.setup import LEGACY
    from modes.scene import ExcessInP2, ModelParams, Scene

    th, M, N = 0.01, 12, 64
    sc = Scene(params=ModelParams(theta=th), shape=ExcessInP2(delta=0.006), noise=True,
               t_end=5.0, M=M)  # fmt: skip
    # the draw and step of the committed result (settings before issue 20)
    r = simulate(sc, n=32, N=N, box=4.0, save_every=20, seed=1, M=M, **LEGACY)
    sel = r.t >= 0.5
    frames = list(zip(r.X[sel], r.Y[sel], strict=True))
    new = np.array([modes_from_curve(x, y, M)[0] for x, y in frames])
    old = np.array([legacy_modes_from_curve(x, y, M) for x, y in frames])
    m = np.arange(2, M + 1)
    x = m * np.pi / N
    return {"machine": machine_info(), "n": 32, "N": N, "box": 4.0, "theta": th, "t_end": 5.0,
            "frames": int(sel.sum()), "status": r.status, "m": m.tolist(),
            "power_ratio_new_over_legacy": (np.mean(np.abs(new) ** 2, 0)
                                            / np.mean(np.abs(old) ** 2, 0)).tolist(),
            "inverse_sinc4": ((np.sin(x) / x) ** -4).tolist(),
            "saved_modes_equal_new": bool(np.array_equal(new, r.modes[sel]))}  # fmt: skip


def main() -> None:
    import sys

    if "--thermal" in sys.argv[1:]:
        res = thermal()
        (OUT / "bench_extract_thermal.json").write_text(json.dumps(res, indent=1))
        print(json.dumps(res))
        return
    res = {"machine": machine_info(), "single_modes": single_modes(), "ellipses": ellipses(),
           "timing": timing()}  # fmt: skip
    OUT.mkdir(exist_ok=True)
    (OUT / "bench_extract.json").write_text(json.dumps(res, indent=1))
    for row in res["single_modes"] + res["ellipses"]:
        print(json.dumps(row))


if __name__ == "__main__":
    main()
