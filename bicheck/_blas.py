"""Limit OpenBLAS's threads while a bicheck run is in progress (docs/bicheck.md 7).

bicheck's dense algebra is small (the step system is 3N x 3N, N <= 512), where a multithreaded
LU gains little on an idle machine and loses a great deal on a busy one: on the project's
shared 2-core box an LU of 3N = 144 took 90 ms with OpenBLAS's two threads against a few ms with
one (the bicheck tests ran 5-15x slower; docs/bicheck.md 8.4). The environment variable
OPENBLAS_NUM_THREADS only acts before numpy is imported, so `blas_threads` sets the thread count
of every OpenBLAS the process has loaded (numpy's and scipy's wheels each bundle one) through
its own `*openblas_set_num_threads*` entry point for the duration of the run, and restores it
afterwards. Linux only (the loaded libraries are read from /proc/self/maps); elsewhere, or for
another BLAS, it does nothing. One thread also makes a run's numbers independent of the
machine's thread count.
"""

from __future__ import annotations

import contextlib
import ctypes
from collections.abc import Iterator

_NAMES = (("openblas_get_num_threads", "openblas_set_num_threads"),
          ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
          ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"))  # fmt: skip


def _openblas() -> list[tuple[object, object]]:
    """(get, set) of every loaded OpenBLAS."""
    try:
        with open("/proc/self/maps") as f:
            paths = sorted({ln.split()[-1] for ln in f if "openblas" in ln.lower()
                            and ln.split()[-1].startswith("/")})  # fmt: skip
    except OSError:
        return []
    out = []
    for p in paths:
        try:
            lib = ctypes.CDLL(p)
        except OSError:
            continue
        for g, s in _NAMES:
            if hasattr(lib, g) and hasattr(lib, s):
                get, set_ = getattr(lib, g), getattr(lib, s)
                get.restype = ctypes.c_int
                set_.argtypes = [ctypes.c_int]
                out.append((get, set_))
                break
    return out


@contextlib.contextmanager
def blas_threads(n: int | None) -> Iterator[None]:
    """Run the block with every loaded OpenBLAS at n threads (None: unchanged)."""
    if n is None:
        yield
        return
    libs = _openblas()
    before = [get() for get, _ in libs]
    for _, set_ in libs:
        set_(int(n))
    try:
        yield
    finally:
        for (_, set_), k in zip(libs, before, strict=True):
            set_(k)
