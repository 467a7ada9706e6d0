"""Cross-check of the numba stochastic kernels against the sdeint peers on the same increments.

Our "heun" and sdeint.stratHeun, and our "em" and sdeint.itoEuler, are the same schemes written
twice (docs/stochastic.md section 4): on the same standard normals `xi` they must agree to
round-off. M = 8, 300 steps, four cases (constraint tension / fixed tension x flow on / off).
Tolerance: 1e-10 relative to max |p| (the two codes sum in different orders, nothing else).
"""

from __future__ import annotations

import numpy as np
import pytest

import modes

M = 8
N_STEPS = 300


def _scene(fixed: bool, chi: float) -> modes.Scene:
    params = modes.ModelParams(lam=1.0, theta=0.02, tension=3.0 if fixed else None)
    return modes.Scene(
        params=params,
        shape=modes.Ellipse(axis_ratio=0.9, seed_amplitude=1e-3, seed_rng=4),
        flow=modes.Steady(chi=chi),
        M=M,
        t_end=0.03,
        noise=True,
    )


@pytest.mark.parametrize("fixed", [False, True], ids=["constraint", "fixed_tension"])
@pytest.mark.parametrize("chi", [0.0, 5.0], ids=["no_flow", "flow"])
@pytest.mark.parametrize(("ours", "peer"), [("heun", "sdeint_strat"), ("em", "sdeint_ito")])
def test_kernel_matches_sdeint_on_same_increments(
    fixed: bool, chi: float, ours: str, peer: str
) -> None:
    """Same xi (300 x 7 x 2 standard normals) into both codes; every saved p agrees to 1e-10
    of max |p|, and so do the excess lengths."""
    scene = _scene(fixed, chi)
    dt = scene.t_end / N_STEPS
    xi = np.random.default_rng(11).standard_normal((N_STEPS, M - 1, 2))
    # the peers have no projection: compare the unprojected schemes, drift not judged;
    # fixman=False: the plain schemes, so that sdeint's drift f is the model's alone (the
    # default adds our metric drift to both heun and sdeint_strat since issue 10; that pair is
    # compared in tests/test_fixman.py)
    a = modes.simulate(scene, ours, dt, xi=xi, project=False, drift_tol=None, fixman=False)
    b = modes.simulate(scene, peer, dt, xi=xi, drift_tol=None, fixman=False)
    assert a.status == 0 and b.status == 0
    assert a.p.shape == b.p.shape == (N_STEPS + 1, M - 1)
    np.testing.assert_allclose(a.t, b.t, rtol=0, atol=1e-14)
    scale = float(np.max(np.abs(a.p)))
    err = float(np.max(np.abs(a.p - b.p)))
    assert err <= 1e-10 * scale, f"{ours} vs {peer}: max |dp| = {err:.3g} (scale {scale:.3g})"
    # the noise really acted (the runs are not the deterministic ones)
    det = modes.simulate(scene.replace(noise=False), "rk2" if ours == "heun" else "euler", dt)
    assert float(np.max(np.abs(a.p - det.p))) > 1e3 * err
    np.testing.assert_allclose(a.delta, b.delta, rtol=1e-9, atol=0)
