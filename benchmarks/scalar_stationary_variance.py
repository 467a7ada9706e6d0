"""Stationary variance of the semi-implicit schemes' stochastic forms on the scalar model
dx = -lam x dt + s dW (docs/ibcheck.md 3b, 3c): each scheme's one-step map with exact
W = 1 + c lam dt is x_new = R(z) x + G(z) s sqrt(dt) xi (z = lam dt, the step's increment fed to
both stages as in ibcheck/schemes.py), whose stationary variance G^2 s^2 dt / (1 - R^2) is
reported as a fraction of the exact s^2 / (2 lam). The stiffest IB mode has z = 2 dt / dt_stable
(the explicit limit is lam_max dt = 2). Usage:

    python benchmarks/scalar_stationary_variance.py

Writes benchmarks/results/scalar_stationary_variance.json."""

from __future__ import annotations

import json
import math
from pathlib import Path

RES = Path(__file__).parent / "results"
Z = (0.1, 0.2, 0.5, 1.0, 2.0, 4.0, 8.0, 20.0, 60.0)


def ros2(z: float, x: float, w: float, gamma: float = 1.0 + 1.0 / math.sqrt(2.0)) -> float:
    """ROS2 of ibcheck.schemes.ROS2 on f = -lam x + w (dt = 1, lam = z)."""
    k1 = (-z * x + w) / (1.0 + gamma * z)
    k2 = (-z * (x + k1) + w - 2.0 * k1) / (1.0 + gamma * z)
    return x + 1.5 * k1 + 0.5 * k2


def trap(z: float, x: float, w: float) -> float:
    """The linearly implicit trapezoid of ibcheck.schemes.Trapezoid (dt = 1, lam = z)."""
    d = (-z * x + w) / (1.0 + 0.5 * z)
    k = (0.5 * ((-z * x + w) + (-z * (x + d) + w)) - d) / (1.0 + 0.5 * z)
    return x + d + k


def variance_ratio(step, z: float) -> float:  # noqa: ANN001
    R, G = step(z, 1.0, 0.0), step(z, 0.0, 1.0)
    return G * G / (1.0 - R * R) * 2.0 * z


def main() -> None:
    rows = [{"z": z, "ros2": variance_ratio(ros2, z), "trap": variance_ratio(trap, z)} for z in Z]
    for r in rows:
        print(f"lam dt = {r['z']:5g}: ros2 {r['ros2']:.3f}, trap {r['trap']:.3f}")
    RES.mkdir(exist_ok=True)
    (RES / "scalar_stationary_variance.json").write_text(json.dumps({"rows": rows}, indent=1))


if __name__ == "__main__":
    main()
