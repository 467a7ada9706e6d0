"""The semi-implicit ROS2 scheme of ibcheck against the explicit midpoint rule on the thesis's
quasi-circular scene (axis ratio 0.8, chi = 287, reversed at t0; deterministic, M = 32;
docs/ibcheck.md 3b). Usage:

    python benchmarks/ib_semi_implicit.py order     [--n 64] [--scheme ros2|trap]  # time order
    python benchmarks/ib_semi_implicit.py stability [--n 64 128 256]  # largest stable dt factor
    python benchmarks/ib_semi_implicit.py cost      [--n 256 512]     # wall time per step

Each writes benchmarks/results/ib_semi_implicit_<what>.json (machine, date, numbers).
- order: ros2 at dt = F dt_stable (F ~ 32, 16, 8, 4, 2), against a ros2 reference at
  F ~ 0.5; the explicit midpoint at the reference's dt and at half of it (its own time
  error); errors of |p_2|(t) (max over the saved times) and of the area at the end;
  fitted orders; the run's largest local error estimate next to its measured error.
- stability: ros2 at F x the explicit stable step (F = 30, 100, 300, 1000) through the
  reversal; status, steps done, message.
- cost: seconds per step of both schemes on the same state, in one process.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import ibcheck
import modes
from modes.bench import machine_info
from modes.status import Status

RES = Path(__file__).parent / "results"
BOX = 6.0


def _scene(t_end: float | None = None) -> modes.Scene:
    sc = modes.thesis_scene(noise=False, M=32)
    return sc if t_end is None else sc.replace(t_end=t_end)


def _settings(n: int, **kw) -> ibcheck.IBSettings:  # noqa: ANN003
    # these studies probe dt beyond the semi-implicit accuracy bound on purpose
    # (ibcheck.solve.check_semi_implicit_dt); the explicit midpoint takes no options
    if kw.get("scheme", "midpoint") != "midpoint":
        kw.setdefault("scheme_options", {"accuracy_bound": float("inf")})
    return ibcheck.IBSettings(n=n, N=2 * n, box=BOX, **kw)


def explicit_stable_dt(n: int) -> float:
    r = ibcheck.simulate(_scene(1e-9), _settings(n, save_every=1), dt=1e-9)
    return float(r.info["dt_stable"])


def order(n: int, t_end: float | None, scheme: str = "ros2") -> dict:
    sc = _scene(t_end)
    dts = explicit_stable_dt(n)
    # dt_k = t_end / (n0 2^k): every run saves at the same 8 times (no interpolation)
    n0 = 8 * int(np.ceil(sc.t_end / (32.0 * dts) / 8))

    si = scheme

    def run(scheme: str, k: int) -> ibcheck.IBResult:
        nst = n0 * 2**k
        t0 = time.perf_counter()
        r = ibcheck.simulate(
            sc, _settings(n, save_every=nst // 8, scheme=scheme, dt=sc.t_end / nst)
        )
        r.info["wall"] = time.perf_counter() - t0
        r.info["factor"] = sc.t_end / nst / dts
        print(scheme, k, r.status, r.info["steps_done"], f"{r.info['wall']:.1f}s", flush=True)
        return r

    ref = run(si, 6)

    def errs(r: ibcheck.IBResult) -> dict:
        return {
            "p2_err": float(np.max(np.abs(np.abs(r.modes[:, 0]) - np.abs(ref.modes[:, 0])))),
            "area_err": float(abs(r.area[-1] - ref.area[-1])),
            "p2_end": float(abs(r.modes[-1, 0])),
        }

    rows = []
    for k in range(5):
        r = run(si, k)
        rows.append({"scheme": si, "factor": r.info["factor"], "dt": r.info["dt"],
                     "status": r.status, "local_error_max": r.info["local_error_max"],
                     "stage_iterations": r.info["mean_stage_iterations"],
                     "wall_s": r.info["wall"], **errs(r)})  # fmt: skip
    mid = run("midpoint", 6)
    mid2 = run("midpoint", 7)
    self_err = float(np.max(np.abs(np.abs(mid.modes[:, 0]) - np.abs(mid2.modes[:, 0]))))
    rows.append({"scheme": "midpoint", "factor": mid.info["factor"], "dt": mid.info["dt"],
                 "status": mid.status, "wall_s": mid.info["wall"], **errs(mid),
                 "midpoint_self_error_p2": self_err})  # fmt: skip
    ro = [r for r in rows if r["scheme"] == si]
    # the two schemes at the same dt (the reference's): their difference against the
    # midpoint's own time error (its difference to itself at dt / 2, times 4/3)
    same_dt = {"factor": mid.info["factor"], f"{si}_minus_midpoint_p2": errs(mid)["p2_err"],
               "midpoint_own_time_error_p2": 4.0 / 3.0 * self_err}  # fmt: skip
    fit = {}
    for key in ("p2_err", "area_err"):
        x = np.log([r["dt"] for r in ro])
        y = np.log([max(r[key], 1e-300) for r in ro])
        fit[key] = float(np.polyfit(x, y, 1)[0])
        fit[key + "_last_pair"] = float((y[-2] - y[-1]) / (x[-2] - x[-1]))
    return {"what": "order", "n": n, "N": 2 * n, "box": BOX, "t_end": sc.t_end,
            "dt_stable_explicit": dts, "reference_dt": ref.info["dt"], "rows": rows,
            "same_dt": same_dt, "fitted_order": fit}  # fmt: skip


def stability(ns: list[int], factors: list[float]) -> dict:
    sc = _scene()
    out = []
    for n in ns:
        dts = explicit_stable_dt(n)
        for f in factors:
            t0 = time.perf_counter()
            r = ibcheck.simulate(sc, _settings(n, save_every=10**9, scheme="ros2", dt=f * dts))
            row = {"n": n, "N": 2 * n, "factor": f, "dt": r.info["dt"], "dt_stable_explicit": dts,
                   "status": r.status, "steps_done": r.info["steps_done"],
                   "nsteps": r.info["nsteps"], "stable": r.status in (Status.OK, Status.INACCURATE),
                   "local_error_max": r.info["local_error_max"],
                   "stage_iterations": r.info["mean_stage_iterations"],
                   "wall_s": time.perf_counter() - t0, "message": r.message}  # fmt: skip
            print(json.dumps(row), flush=True)
            out.append(row)
            if not row["stable"]:
                break
    return {"what": "stability", "box": BOX, "t_end": sc.t_end, "rows": out}


def cost(ns: list[int], steps: int) -> dict:
    out = []
    for n in ns:
        sc = _scene()
        dts = explicit_stable_dt(n)
        row = {"n": n, "N": 2 * n, "dt_stable_explicit": dts}
        for scheme, f in (("midpoint", 0.5), ("ros2", 30.0)):
            s = _settings(n, save_every=10**9, scheme=scheme, dt=f * dts)
            t0 = time.perf_counter()
            ibcheck.simulate(sc.replace(t_end=f * dts), s)
            setup = time.perf_counter() - t0
            t0 = time.perf_counter()
            r = ibcheck.simulate(sc.replace(t_end=steps * f * dts), s)
            total = time.perf_counter() - t0
            row[scheme] = {"factor": f, "s_per_step": (total - setup) / (steps - 1),
                           "setup_s": setup, "status": r.status}  # fmt: skip
        row["step_cost_ratio"] = row["ros2"]["s_per_step"] / row["midpoint"]["s_per_step"]
        row["time_per_tau_ratio"] = row["step_cost_ratio"] * 0.5 / 30.0
        print(json.dumps(row), flush=True)
        out.append(row)
    return {"what": "cost", "box": BOX, "steps": steps, "rows": out}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=("order", "stability", "cost"))
    ap.add_argument("--n", type=int, nargs="+", default=None)
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--scheme", default="ros2", help="semi-implicit scheme: ros2 or trap")
    ap.add_argument("--factors", type=float, nargs="+", default=[30.0, 100.0, 300.0, 1000.0])
    a = ap.parse_args(argv)
    if a.what == "order":
        data = order((a.n or [64])[0], a.t_end, a.scheme)
    elif a.what == "stability":
        data = stability(a.n or [64, 128, 256], a.factors)
    else:
        data = cost(a.n or [256, 512], a.steps)
    data.update(machine=machine_info(), date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    RES.mkdir(exist_ok=True)
    tag = a.what
    if a.scheme != "ros2":
        tag += f"_{a.scheme}"
    if a.what == "stability" and a.n is not None:
        tag += "_n" + "_".join(map(str, a.n))
    (RES / f"ib_semi_implicit_{tag}.json").write_text(json.dumps(data, indent=1))
    print(json.dumps({k: v for k, v in data.items() if k != "rows"}, indent=1))


if __name__ == "__main__":
    main()
