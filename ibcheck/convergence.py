"""Time refinement of one IB run with the same noise at every step size (docs/ibcheck.md 3).

Shared by `benchmarks/ib_convergence.py` (the table of docs/ibcheck.md 3) and the tests
`test_area_converges_in_time_order_two` and `test_stochastic_same_noise_refinement_converges`
(tests/test_ib_physics.py), so the benchmark's table and the tests measure the same thing.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ibcheck.setup import LEGACY
from ibcheck.solve import simulate
from modes.scene import Scene


def refinement_areas(
    scene: Scene,
    seeds: Sequence[int] = (0,),
    levels: int = 6,
    n0: int = 31,
    finest: int | None = None,
    **settings: object,
) -> tuple[np.ndarray, np.ndarray]:
    """Final areas A[i, k] and run flags ok[i, k] for seed i and step dt = t_end / (n0 2^k),
    k = 0 .. levels - 1 (dt exactly halved). With noise, every level sees the same Brownian
    path: each half-step increment at level k is the sum of 2^(finest - k) increments
    (`noise_substeps`, drawn in the same order from the same Generator; finest defaults to
    levels - 1). Further keyword arguments go to `ibcheck.simulate` (n, N, box, ...); saves
    are off (save_every = 10^6), only the final state is kept."""
    if levels < 1 or n0 < 1:
        raise ValueError(f"levels = {levels} and n0 = {n0} must be >= 1")
    finest = levels - 1 if finest is None else finest
    if finest < levels - 1:
        raise ValueError(f"finest = {finest} must be >= levels - 1 = {levels - 1}")
    A = np.zeros((len(seeds), levels))
    ok = np.zeros((len(seeds), levels), dtype=bool)
    for i, seed in enumerate(seeds):
        for k in range(levels):
            r = simulate(
                scene,
                dt=scene.t_end / (n0 * 2**k),
                noise_substeps=2 ** (finest - k),
                save_every=10**6,
                seed=seed,
                # the grid draw's normals are time-ordered, so nested across the levels; the
                # area refined must be the scheme's own (no projection): LEGACY, unless given
                **{**LEGACY, **settings},
            )
            A[i, k] = r.area[-1]
            ok[i, k] = r.ok
    return A, ok
