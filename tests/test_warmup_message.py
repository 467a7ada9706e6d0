"""The warm-up says what happened: "compiled" when numba compiled, "loaded from numba's cache"
only when it loaded (issue 21, item 7). On main the message was predicted from whether numba's
cache index existed, so a scene needing a specialization not in the cache (e.g. heun with noise
after a deterministic run) printed "kernels loaded from numba's cache in 11.5 s" while new
cache files were being written."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import modes.warmup as W

ROOT = Path(__file__).resolve().parents[1]


def test_message_follows_the_compilations_not_the_prediction(monkeypatch):
    """kernels_cached says yes (an index exists), but numba compiles during the warm-up: the
    message must say compiled. Failed on main with "kernels loaded from numba's cache"."""
    import modes.solve

    counts = iter([3, 5])
    monkeypatch.setattr(W, "kernels_cached", lambda permeable=False: True)
    monkeypatch.setattr(W, "_compilations", lambda module=None: next(counts))
    monkeypatch.setattr(modes.solve, "simulate", lambda *a, **k: None)
    said: list[str] = []
    out = W.warm_up(modes.Scene(M=8, t_end=1e-3), "rk2", 1e-5, echo=said.append)
    assert out["compiled"] is True and "compiled in" in said[-1], said


def test_compilations_counts_numba_cache_misses_not_hits(tmp_path):
    """numba's counters behind the message, on a tiny cached kernel in fresh processes: the
    first call compiles (a miss); in a new process the same signature loads (a hit, no miss)
    and a new signature compiles again."""
    (tmp_path / "tinykern.py").write_text(
        textwrap.dedent("""
        import numba

        @numba.njit(cache=True)
        def f(x):
            return x + 1
    """)
    )
    code = textwrap.dedent("""
        import sys, tinykern
        from modes.warmup import _compilations
        for arg in sys.argv[1:]:
            tinykern.f(float(arg) if "." in arg else int(arg))
            print(_compilations(tinykern))
    """)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}  # fmt: skip

    def run(*args: str) -> list[int]:
        p = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True,
                           text=True, timeout=120, check=True)  # fmt: skip
        return [int(x) for x in p.stdout.split()]

    assert run("1.0") == [1]  # compiled
    assert run("1.0", "2") == [0, 1]  # loaded, then a new signature compiled
