"""A virtual Brownian tree: Brownian increments over any interval from a seed, the same path
however the interval is cut (docs/ibcheck.md 3d).

An adaptive noisy run rejects and retakes steps, and ends steps at times it only learns on
the way (a located threshold crossing). Its noise must be one Brownian path W(t) sampled at
whatever times the steps need: W(t0, t2) = W(t0, t1) + W(t1, t2) for every cut t1, and an
increment drawn for a rejected step must be the sum of those of the shorter steps that
replace it. A stream of normals from a `numpy.random.Generator` cannot do that; the virtual
Brownian tree of diffrax (`diffrax.VirtualBrownianTree`; Gaines & Lyons 1997 for the
bisection) can:

- the root: W(0) = 0, W(T) = sqrt(T) Z_root on [0, T], T = 2^k >= t_end (a power of two, so
  every dyadic time T j / 2^l is an exact float and the bisection below is exact);
- bisection (the Brownian bridge, Karatzas & Shreve 2.3): given W(a), W(b), the midpoint
  m = (a + b) / 2 has W(m) = (W(a) + W(b)) / 2 + sqrt((b - a) / 4) Z_node, Z_node ~ N(0, 1)
  independent, which is the exact conditional law of W(m) given W(a), W(b) (and given all
  values outside [a, b], by the Markov property), so every W(m) so defined has the joint law of
  Brownian motion at those points;
- Z_node is drawn from a counter-based generator (numpy's Philox) keyed by (seed, stream) with
  the counter set by the node (level, index): the value of W at a node does not depend on
  which other nodes were evaluated before, or in which order: the path is deterministic given
  the seed, and a resumed run sees the same path as an uninterrupted one;
- W(t) at a time that is not a dyadic node of level <= max_depth: linear interpolation in the
  leaf of level max_depth (length T 2^-max_depth, 2^-60 T by default) that holds it, as diffrax
  does below its tolerance; the increments of intervals longer than the leaf are Brownian to
  within a variance of the leaf's length.

`VirtualBrownianTree.standard_normal(shape)` makes the tree a drop-in for the `rng` argument of
ibcheck's noise draws (ibcheck/dynamics.py, ibcheck/fluid.py): before each step the solver
calls `set_interval(t0, t1)`; the k-th call of `standard_normal` in that step is the k-th
independent stream (an independent Brownian motion of that shape) and returns
(W_k(t1) - W_k(t0)) / sqrt(t1 - t0), i.e. independent N(0, 1) entries whose rescaling by
sqrt(t1 - t0) is the increment the draw code forms. The draws need no change.

Cost: evaluating W at a new time bisects from the deepest node of the previous evaluation's
path that still contains it (a cache per stream): with step ends on the dyadic grid of
`snap` at resolution dt / 8 (ibcheck.solve.SNAP) that is ~4-5 normal draws of the stream's
shape per step instead of one (measured: `python benchmarks/ib_adaptive.py tree-cost`,
docs/ibcheck.md 3d).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any

import numpy as np

__all__ = ["VirtualBrownianTree"]

MAX_DEPTH = 60


class _Stream:
    """One Brownian motion of a fixed shape: its key, the cached bisection path and the last
    values of W."""

    def __init__(self, key: np.ndarray, shape: tuple[int, ...], T: float) -> None:
        self.key = key
        # one Philox per stream whose state is set per node (5x cheaper than a new one)
        self._bg = np.random.Philox(key=key)
        self._gen = np.random.Generator(self._bg)
        self._state = self._bg.state
        self.shape = shape
        self.T = T
        self.size = int(np.prod(shape)) if shape else 1
        self.root = math.sqrt(T) * self._normal(0, 0)
        self.zero = np.zeros(self.size)
        # path[l] = (j, W(j T / 2^l), W((j + 1) T / 2^l)): the level-l interval of the last
        # evaluation (path[0] is the root interval)
        self.path: list[tuple[int, np.ndarray, np.ndarray]] = [(0, self.zero, self.root)]
        self.values: OrderedDict[float, np.ndarray] = OrderedDict()

    def _normal(self, level: int, index: int) -> np.ndarray:
        """Z of node (level, index): Philox keyed by (seed, stream), counter (0, 0, index,
        level); the low counter words advance as the draw consumes them."""
        st = self._state
        st["state"]["counter"] = np.array([0, 0, index, level], dtype=np.uint64)
        st["buffer_pos"] = 4  # the buffer is empty: the next draw starts at the counter
        st["has_uint32"] = 0
        st["uinteger"] = 0
        self._bg.state = st
        return self._gen.standard_normal(self.size)

    def W(self, t: float, max_depth: int) -> np.ndarray:
        """W(t), 0 <= t <= T (flat array)."""
        hit = self.values.get(t)
        if hit is not None:
            self.values.move_to_end(t)
            return hit
        w = self._evaluate(t / self.T, max_depth)
        self.values[t] = w
        if len(self.values) > 8:
            self.values.popitem(last=False)
        return w

    def _evaluate(self, u: float, max_depth: int) -> np.ndarray:
        if u <= 0.0:
            return self.zero
        if u >= 1.0:
            return self.root
        # the deepest cached level whose interval holds u (all shallower ones hold it too)
        path = self.path
        lev = 0
        for lv in range(len(path) - 1, 0, -1):
            j = path[lv][0]
            scale = 2.0**lv
            if j <= u * scale <= j + 1:
                lev = lv
                break
        del path[lev + 1 :]
        j, wa, wb = path[lev]
        while True:
            scale = 2.0**lev
            a, b = j / scale, (j + 1) / scale
            if u == a:
                return wa
            if u == b:
                return wb
            if lev >= max_depth:  # leaf: linear interpolation (module docstring)
                theta = (u - a) * scale
                return wa + theta * (wb - wa)
            mid = (2 * j + 1) / (2.0 * scale)
            # the Brownian bridge at the midpoint (module docstring)
            wm = 0.5 * (wa + wb) + math.sqrt(self.T / (4.0 * scale)) * self._normal(
                lev + 1, 2 * j + 1
            )
            lev += 1
            if u == mid:
                path.append((2 * j, wa, wm))
                return wm
            if u < mid:
                j, wb = 2 * j, wm
            else:
                j, wa = 2 * j + 1, wm
            path.append((j, wa, wb))


class VirtualBrownianTree:
    """Brownian motions W_k(t) on [0, t_end] (k = 0, 1, ...: independent streams, each of the
    shape of its first request), deterministic given `seed` (module docstring).

    increment(t0, t1, stream, shape): W_k(t1) - W_k(t0). set_interval(t0, t1) then
    standard_normal(shape): the duck-typed numpy draw, (W_k(t1) - W_k(t0)) / sqrt(t1 - t0) for
    the k-th call since set_interval. snap(t, resolution): the dyadic time nearest t on a grid
    no coarser than resolution (exact floats; the tree evaluates them without interpolation).
    """

    #: read by ibcheck.fluid._check_rng: an object whose standard_normal draws a Brownian
    #: path's increments may stand for a numpy Generator
    brownian_path = True

    def __init__(self, seed: int, t_end: float, max_depth: int = MAX_DEPTH) -> None:
        if not (isinstance(t_end, int | float) and math.isfinite(t_end) and t_end > 0):
            raise ValueError(f"t_end must be finite and > 0, got {t_end!r}")
        if int(max_depth) != max_depth or not 1 <= max_depth <= 1000:
            raise ValueError(f"max_depth must be an integer in [1, 1000], got {max_depth!r}")
        self.seed = int(seed)
        self.t_end = float(t_end)
        self.T = 2.0 ** math.ceil(math.log2(self.t_end))
        self.max_depth = int(max_depth)
        self._streams: dict[int, _Stream] = {}
        self._interval: tuple[float, float] | None = None
        self._calls = 0

    # ---- the duck-typed draw -----------------------------------------------------------------
    def set_interval(self, t0: float, t1: float) -> None:
        """The interval of the next step's draws; resets the stream counter."""
        self._check_times(t0, t1)
        self._interval = (float(t0), float(t1))
        self._calls = 0

    def standard_normal(self, size: Any = None, dtype: Any = np.float64, out: Any = None) -> Any:
        """(W_k(t1) - W_k(t0)) / sqrt(t1 - t0) of shape `size` for the k-th call since
        set_interval (numpy's signature; float64 only, no out)."""
        if self._interval is None:
            raise RuntimeError("VirtualBrownianTree: call set_interval(t0, t1) before drawing")
        if np.dtype(dtype) != np.float64 or out is not None:
            raise ValueError("VirtualBrownianTree.standard_normal draws float64 only, no out=")
        k = self._calls
        self._calls += 1
        t0, t1 = self._interval
        z = self.increment(t0, t1, k, size) / math.sqrt(t1 - t0)
        return float(z) if size is None else z

    # ---- the path ----------------------------------------------------------------------------
    def increment(self, t0: float, t1: float, stream: int = 0, shape: Any = None) -> np.ndarray:
        """W_k(t1) - W_k(t0) (k = stream), an array of `shape` (None: a scalar as shape ())."""
        self._check_times(t0, t1, ordered=False)
        st = self._stream(stream, shape)
        d = st.W(float(t1), self.max_depth) - st.W(float(t0), self.max_depth)
        return d.reshape(st.shape)

    def W(self, t: float, stream: int = 0, shape: Any = None) -> np.ndarray:
        """W_k(t) (W_k(0) = 0)."""
        self._check_times(t, t, ordered=False)
        st = self._stream(stream, shape)
        return st.W(float(t), self.max_depth).reshape(st.shape)

    def snap(self, t: float, resolution: float) -> float:
        """The time nearest t on the dyadic grid T 2^-l with the coarsest spacing <= resolution
        (an exact float in [0, T])."""
        if not (math.isfinite(resolution) and resolution > 0):
            raise ValueError(f"resolution must be finite and > 0, got {resolution!r}")
        lev = min(self.max_depth, max(0, math.ceil(math.log2(self.T / resolution))))
        q = 2.0**-lev * self.T
        return min(self.T, max(0.0, round(t / q) * q))

    def _stream(self, k: int, shape: Any) -> _Stream:
        if int(k) != k or k < 0:
            raise ValueError(f"stream must be an integer >= 0, got {k!r}")
        if shape is None:
            shp: tuple[int, ...] = ()
        elif np.iterable(shape):
            shp = tuple(int(x) for x in shape)
        else:
            shp = (int(shape),)
        st = self._streams.get(k)
        if st is None:
            seq = np.random.SeedSequence(self.seed, spawn_key=(int(k),))
            st = self._streams[k] = _Stream(seq.generate_state(2, np.uint64), shp, self.T)
        if st.shape != shp:
            raise ValueError(
                f"Brownian stream {k} has shape {st.shape}, asked for {shp}: a path keeps its "
                "shape (the draws of a step must come in the same order every step)"
            )
        return st

    def _check_times(self, t0: float, t1: float, ordered: bool = True) -> None:
        for name, v in (("t0", t0), ("t1", t1)):
            if not (math.isfinite(v) and 0.0 <= v <= self.T):
                raise ValueError(f"{name} = {v!r} is outside the tree's [0, {self.T:g}]")
        if ordered and not t1 > t0:
            raise ValueError(f"need t1 > t0, got t0 = {t0!r}, t1 = {t1!r}")

    def __repr__(self) -> str:
        return (f"VirtualBrownianTree(seed={self.seed}, t_end={self.t_end:g}, T={self.T:g}, "
                f"streams={len(self._streams)})")  # fmt: skip
