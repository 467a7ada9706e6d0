"""The excess-length drift rule of deterministic IB runs (docs/ibcheck.md 3, "Status": the
springs keep the length only to Delta = Delta_0 + g (sigma - sigma_0), g = (L / R) stretch_tol /
tension_scale, docs/ibcheck.md 2 caveat (a), docs/bicheck.md 10)."""

from __future__ import annotations

import math
import re

import pytest

from ibcheck import IBSettings, simulate
from modes.scene import Ellipse, Scene
from modes.status import Status


def test_soft_springs_drift_off_the_excess_length_and_the_named_stretch_tol_cures_it() -> None:
    # the 0.95 ellipse relaxing without flow (Delta ~ 3.1e-3; polygon Delta0 5.6e-3 at N = 64):
    # its tension goes from 0 toward the p_2-only value -Gamma_2 / A_2 = -5/2 (docs/model.md
    # "Tension"), so the membrane shortens by N dsigma / k_s. With no flow and no pretension
    # the default tension_scale is 10 + 5/2 (docs/ibcheck.md 2), so g = L0 stretch_tol / 12.5
    # and the drift can reach g * 5/2 = 1.26e-3 = 22 % of Delta0 at stretch_tol 1e-3.
    sc = Scene(shape=Ellipse(axis_ratio=0.95), t_end=0.4, M=8)
    r = simulate(sc, n=32, N=64, box=4.0, save_every=200)
    assert r.status == Status.INACCURATE
    d = r.length / r.R - 2.0 * math.pi
    drift = abs(d - d[0]).max()
    k = int(abs(d - d[0]).argmax())
    g = r.length[0] * 1e-3 / 12.5  # R0 = 1
    assert drift == pytest.approx(g * abs(r.tension[k] - r.tension[0]), rel=2e-2)
    assert drift <= 1.02 * g * 2.5  # the equilibrium tension bounds the swing
    rel = drift / d[0]
    assert rel > 0.1
    assert f"{drift:.3g}" in r.message and "delta_tol = 0.1" in r.message
    assert r.info["delta_drift"] == pytest.approx(drift, rel=1e-12)
    st = float(re.search(r"stretch_tol <= ([0-9.e+-]+)", r.message).group(1))
    assert st == pytest.approx(1e-3 * 0.5 * 0.1 / rel, rel=1e-2)  # 0.5 x the linear scaling
    # the named stretch_tol keeps it within tolerance; a larger delta_tol accepts the soft run
    assert simulate(sc, n=32, N=64, box=4.0, save_every=200, stretch_tol=st).ok
    assert simulate(sc, n=32, N=64, box=4.0, save_every=200, delta_tol=1.5 * rel).ok


@pytest.mark.parametrize("bad", [0.0, -0.1, math.nan, "0.1", True])
def test_delta_tol_is_checked(bad: object) -> None:
    with pytest.raises(ValueError, match="delta_tol"):
        IBSettings(delta_tol=bad)  # type: ignore[arg-type]
    assert IBSettings(delta_tol=None).delta_tol is None
    assert IBSettings(delta_tol=math.inf).delta_tol == math.inf
