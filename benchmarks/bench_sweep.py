"""Sweep throughput: the same sweep serially, on a process pool of 2 and on a dask LocalCluster
of 2 workers (docs/sweeps.md). Writes benchmarks/results/bench_sweep.json.

    python benchmarks/bench_sweep.py                 # 5 chi x 8 seeds = 40 points
    python benchmarks/bench_sweep.py --seeds 2 --dt 1e-6   # a quick look

The sweep: the thesis's quasi-circular scene (modes.thesis_scene, M = 96, noise on, one
reversal), stochastic Heun at dt, chi in 5 values, n seeds. The serial run goes first after a
warm-up point (numba's cache is loaded in this process); the pool and the cluster pay their
own start (spawned processes import modes and load the cache), since a user pays it too; the
pool's start-up alone is measured on a sweep of 5 tiny points.
Every executor must give the serial numbers exactly (asserted).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import pandas as pd

from modes.scene import thesis_scene
from modes.sweep import SweepSpec, run_sweep

OUT = Path(__file__).resolve().parent / "results" / "bench_sweep.json"


def make_spec(n_seeds: int, dt: float) -> SweepSpec:
    base = thesis_scene(noise=True, M=96).to_dict()
    return SweepSpec.from_dict(
        {
            **base,
            # fixman False: the runs timed for results/bench_sweep.json (before the Fixman
            # default of issue 10; the drift runs on the generic kernel path)
            "run": {"method": "heun", "dt": dt, "save_every": 8, "fixman": False},
            "sweep": {"flow.chi": [150.0, 200.0, 250.0, 287.0, 320.0], "seeds": n_seeds},
        }
    )


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _timed(label: str, fn) -> tuple[pd.DataFrame, float]:  # noqa: ANN001
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    df = fn()
    wall = time.perf_counter() - t0
    print(f"{label:28s} {wall:7.2f} s  ({len(df) / wall:.2f} points/s, load before {load:.2f})")
    return df, wall


def _pool2(spec: SweepSpec) -> pd.DataFrame:
    return run_sweep(spec, workers=2, progress=False)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--dt", type=float, default=1e-7)
    ap.add_argument("--repeat", type=int, default=1, help="alternate serial/pool; keep the best")
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args(argv)

    spec = make_spec(a.seeds, a.dt)
    n = len(spec.points())
    warm = SweepSpec(**{**spec.__dict__, "axes": {"flow.chi": [287.0]}, "seeds": [0]})
    run_sweep(warm, progress=False)  # numba cache load in this process, not timed

    loads = [os.getloadavg()[0]]
    tiny = make_spec(1, 1e-5)  # 5 points of 837 steps: the time is the pool's start-up
    t1s, t2s, starts = [], [], []
    for _ in range(a.repeat):
        serial, t = _timed("serial (workers=1)", lambda: run_sweep(spec, progress=False))
        t1s.append(t)
        starts.append(_timed("pool start-up (5 tiny points)", lambda: _pool2(tiny))[1])
        pool, t = _timed("process pool (workers=2)", lambda: _pool2(spec))
        t2s.append(t)
        loads.append(os.getloadavg()[0])
    t1, t2, t_start = min(t1s), min(t2s), min(starts)
    cols = [c for c in serial.columns if c not in ("wall_time_s", "point_wall_s")]
    pd.testing.assert_frame_equal(pool[cols], serial[cols], check_exact=True)
    res: dict = {
        "what": "modes.sweep.run_sweep throughput, same sweep, 2 workers vs 1",
        "command": "python benchmarks/bench_sweep.py " + " ".join(argv or sys.argv[1:]),
        "machine": {
            "cpu": _cpu(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
        },
        "sweep": {
            "scene": "modes.thesis_scene(noise=True, M=96)",
            "method": "heun",
            "dt": a.dt,
            "points": n,
            "axes": "flow.chi x 5, seeds x " + str(a.seeds),
        },
        "repeat": a.repeat,
        "serial_s_all": t1s,
        "pool2_s_all": t2s,
        "serial_s": t1,
        "pool2_s": t2,
        "speedup_pool2": t1 / t2,
        "pool2_startup_s": t_start,
        "speedup_pool2_without_startup": t1 / max(t2 - t_start, 1e-9),
        "mean_point_s_serial": float(serial["point_wall_s"].mean()),
        "same_numbers": True,
    }
    if not a.no_dask:
        from distributed import Client, LocalCluster

        t0 = time.perf_counter()
        with (
            LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None,
                         silence_logs=40) as cluster,
            Client(cluster) as client,
        ):  # fmt: skip
            start = time.perf_counter() - t0
            dk, t3 = _timed("dask LocalCluster (2 workers)",
                            lambda: run_sweep(spec, scheduler=client, progress=False))  # fmt: skip
        pd.testing.assert_frame_equal(dk[cols], serial[cols], check_exact=True)
        res.update(dask2_s=t3, dask_cluster_start_s=start, speedup_dask2=t1 / t3)
    loads.append(os.getloadavg()[0])
    res["load_average_1min"] = loads
    print(f"speedup, pool of 2 vs serial: {res['speedup_pool2']:.2f}")
    if "speedup_dask2" in res:
        print(f"speedup, dask 2 workers vs serial: {res['speedup_dask2']:.2f}")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=2) + "\n")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
