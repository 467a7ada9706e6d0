"""Compile (or load from numba's cache) the kernels a run needs, before the timed run.

numba compiles `modes._kernels.integrate_chunk` (and the permeable kernel) on their first call
in a fresh checkout: about 40 s on a loaded 2-core box. Inside `simulate` that time would be
shown as a slow step rate by the progress bar and counted in `wall_time_s`. `warm_up` runs
the scene for two steps first, so the timed run measures only integration; the command line
calls it and says "compiling kernels (first run only)" when no cached machine code is found.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


def _dispatchers(permeable: bool) -> list[Any]:
    """The numba dispatchers a run compiles: one kernel for both kinds of scene (a permeable
    run compiles its own specialization of the same dispatcher)."""
    from modes import _kernels as K

    return [K.integrate_chunk, K._tension_state]


def kernels_cached(permeable: bool = False) -> bool:
    """True when numba's on-disk cache holds machine code for the kernels of this kind of run
    (impermeable or permeable) that matches the current source (checked by numba's index)."""
    for d in _dispatchers(permeable):
        if d.signatures:  # already compiled in this process
            continue
        try:
            index = d._cache._cache_file._load_index()  # numba's own stamp check
        except Exception:  # private API changed: say "compiling", the safe message
            return False
        if not index:
            return False
    return True


def _compilations(module: Any = None) -> int:
    """Signatures numba has compiled in this process for the dispatchers of `module` (default
    modes._kernels): its cache misses (a load from the on-disk cache is a hit). -1: unknown
    (numba's counters moved), so the message says "compiled or loaded"."""
    if module is None:
        from modes import _kernels as module
    K = module
    try:
        from numba.core.dispatcher import Dispatcher

        return sum(sum(v.stats.cache_misses.values())
                   for v in vars(K).values() if isinstance(v, Dispatcher))  # fmt: skip
    except Exception:
        return -1


def warm_up(
    scene: Any,
    method: str,
    dt: float,
    *,
    echo: Callable[[str], None] | None = print,
    fixman: bool | None = None,
) -> dict[str, Any]:
    """Run `scene` for two steps of `dt` with `method` (no noise drawn beyond those two steps),
    so the kernels are compiled or loaded before the timed run. Returns {"compiled": bool,
    "seconds": float}: compiled is False when the machine code came from numba's cache.
    fixman: as in `simulate` (with and without the Fixman drift the kernel is a different
    specialization, so the warm-up must use the timed run's setting)."""
    from modes.solve import simulate

    cached = kernels_cached(scene.permeable)
    if echo is not None and not cached:
        echo("compiling kernels (first run only) ...")
    before = _compilations()
    t0 = time.perf_counter()
    short = scene.replace(t_end=2 * dt, name=scene.name + " (warm-up)")
    simulate(short, method, dt, save_every=1, seed=0, progress=False, fixman=fixman)
    seconds = time.perf_counter() - t0
    after = _compilations()
    # what happened, not what was predicted: numba counts a compilation as a cache miss (a
    # specialization this scene needs may be missing from a cache that holds others)
    compiled = (after > before) if before >= 0 and after >= 0 else not cached
    if echo is not None:
        if compiled:
            echo(f"  compiled in {seconds:.1f} s (cached for later runs)")
        elif before >= 0 and after >= 0:
            echo(f"kernels loaded from numba's cache in {seconds:.1f} s")
        else:
            echo(f"kernels compiled or loaded in {seconds:.1f} s")
    return {"compiled": compiled, "seconds": seconds}
