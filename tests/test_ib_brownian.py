"""The virtual Brownian tree of ibcheck's adaptive noisy runs (ibcheck/brownian.py,
docs/ibcheck.md 3d): Brownian statistics of its increments at times that are not dyadic,
the Brownian-bridge covariance, additivity under refinement, determinism given the seed (in
any order of evaluation) and the duck-typed `standard_normal` of the noise draws.

Expected values are Brownian motion's (theory): E dW = 0, Var dW = dt, independent disjoint
increments, Cov(W(s), W(t)) = min(s, t), the bridge covariance s (T - t) / T. Each statistic
uses n = 20000 independent components (a stream of shape (n,) is n independent Brownian
motions) and is checked at 4.5 standard errors (two-sided; with the 9 checks below the chance
of a false failure is < 1e-4).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ibcheck.brownian import VirtualBrownianTree

N = 20_000
Z = 4.5  # standard errors


def _tree(seed: int = 11, t_end: float = 0.37) -> VirtualBrownianTree:
    return VirtualBrownianTree(seed, t_end)


def test_increments_have_brownian_mean_variance_and_independence() -> None:
    tr = _tree()
    a, b, c = 0.0123, 0.1031, 0.2877  # not dyadic: the leaf interpolation is exercised too
    d1 = tr.increment(a, b, 0, (N,))
    d2 = tr.increment(b, c, 0, (N,))
    for d, h in ((d1, b - a), (d2, c - b)):
        assert abs(d.mean()) < Z * math.sqrt(h / N)
        # Var of the sample variance of N(0, h): 2 h^2 / (N - 1)
        assert abs(d.var() / h - 1.0) < Z * math.sqrt(2.0 / N)
    # disjoint increments are independent: correlation within Z / sqrt(N)
    assert abs(np.corrcoef(d1, d2)[0, 1]) < Z / math.sqrt(N)
    # a second stream is an independent Brownian motion
    e1 = tr.increment(a, b, 1, (N,))
    assert abs(np.corrcoef(d1, e1)[0, 1]) < Z / math.sqrt(N)


def test_covariance_and_bridge_covariance() -> None:
    tr = _tree(5, 1.0)
    s, t, T = 0.2345, 0.6789, 0.9001
    ws, wt, wT = (tr.W(x, 0, (N,)) for x in (s, t, T))
    # Cov(W(s), W(t)) = min(s, t); the standard error of the sample mean of ws wt is
    # sqrt((s t + s^2) / N) (Isserlis)
    cov = float(np.mean(ws * wt))
    assert abs(cov - s) < Z * math.sqrt((s * t + s * s) / N)
    # the bridge B(x) = W(x) - (x / T) W(T) on [0, T]: Cov(B(s), B(t)) = s (T - t) / T,
    # Var B(s) = s (T - s) / T
    bs, bt = ws - (s / T) * wT, wt - (t / T) * wT
    vs, vt, c = s * (T - s) / T, t * (T - t) / T, s * (T - t) / T
    assert abs(float(np.mean(bs * bt)) - c) < Z * math.sqrt((vs * vt + c * c) / N)
    assert abs(float(np.mean(bs * bs)) - vs) < Z * math.sqrt(2.0 * vs * vs / N)


def test_refinement_is_additive_and_the_path_is_the_seed_s() -> None:
    rng = np.random.default_rng(0)
    cuts = np.sort(rng.uniform(0.0, 0.37, 30))
    cuts = np.concatenate([[0.0], cuts, [0.37]])
    # forward evaluation of the steps of a fine grid
    tr = _tree()
    fine = [tr.increment(a, b, 0, (64,)) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    # a coarse step is the sum of the fine steps it covers (to rounding: W(b) - W(a) is one
    # function W evaluated at the cut points, so the sum telescopes)
    coarse = tr.increment(cuts[3], cuts[17], 0, (64,))
    assert np.max(np.abs(coarse - np.sum(fine[3:17], axis=0))) < 1e-13
    assert np.max(np.abs(tr.W(0.37, 0, (64,)) - np.sum(fine, axis=0))) < 1e-13
    # a fresh tree of the same seed queried in a random order gives the same W bit for bit
    # (the node values do not depend on which nodes were evaluated before)
    tr2 = _tree()
    order = rng.permutation(cuts.size)
    w2 = {k: tr2.W(float(cuts[k]), 0, (64,)) for k in order}
    w1 = [tr.W(float(x), 0, (64,)) for x in cuts]
    for k in range(cuts.size):
        assert np.array_equal(w1[k].view(np.int64), w2[k].view(np.int64)), k
    # another seed: another path
    assert not np.allclose(_tree(12).W(0.2, 0, (64,)), tr.W(0.2, 0, (64,)))


def test_standard_normal_is_the_scaled_increment_of_the_kth_stream() -> None:
    tr = _tree()
    t0, t1 = 0.01, 0.0137
    tr.set_interval(t0, t1)
    a = tr.standard_normal((3, 4))
    b = tr.standard_normal(5)
    ref = _tree()
    h = math.sqrt(t1 - t0)
    assert np.array_equal(a, ref.increment(t0, t1, 0, (3, 4)) / h)
    assert np.array_equal(b, ref.increment(t0, t1, 1, (5,)) / h)
    tr.set_interval(t1, 0.02)  # the counter restarts: stream 0 again
    assert tr.standard_normal((3, 4)).shape == (3, 4)
    with pytest.raises(ValueError, match="keeps its shape"):
        tr.standard_normal((2, 2))  # stream 1 has shape (5,)
    with pytest.raises(ValueError, match="outside"):
        tr.set_interval(0.0, 1.0)  # beyond the tree's [0, 0.5]
    with pytest.raises(RuntimeError, match="set_interval"):
        _tree().standard_normal(3)


def test_snap_gives_exact_dyadic_times() -> None:
    tr = _tree()
    t = tr.snap(0.1234567, 1e-6)
    assert abs(t - 0.1234567) <= 1e-6
    q = tr.T * 2.0 ** -math.ceil(math.log2(tr.T / 1e-6))
    assert (t / q) == round(t / q)
