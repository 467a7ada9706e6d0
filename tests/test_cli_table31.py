"""CLI (demo and run write their outputs) and the thesis's Table 3.1 orders."""

import json

import numpy as np
import pandas as pd

from modes.cli import main
from modes.studies import fitted_order, table31


def test_demo_writes_outputs(tmp_path):
    out = tmp_path / "demo"
    rc = main(["demo", "--out", str(out), "--M", "24", "--save-every", "20"])
    assert rc == 0
    for f in ("summary.json", "modes.csv", "series.csv", "modes.png", "spectrum.png",
              "tension.png", "shapes.png", "result.npz", "result.json"):  # fmt: skip
        assert (out / f).exists(), f
    s = json.loads((out / "summary.json").read_text())
    for k in ("chi", "lam", "theta", "M", "method", "dt", "t_star", "m_star_at_t_star",
              "min_sigma", "delta_drift"):  # fmt: skip
        assert k in s
    assert s["min_sigma"] < -1000  # the reversal wrinkles: strongly negative tension
    df = pd.read_csv(out / "modes.csv")
    assert list(df.columns) == ["t", "m", "re", "im"]
    cols = ["t", "sigma", "chi", "chi_step", "delta"]  # chi at t, chi over the step ending at t
    assert list(pd.read_csv(out / "series.csv").columns) == cols


def test_run_toml_and_flags(tmp_path):
    toml = tmp_path / "scene.toml"
    toml.write_text('M = 12\nt_end = 0.02\n[shape]\nkind = "p2"\ndelta = 0.06\n'
                    '[flow]\nkind = "steady"\nchi = 2.0\n')  # fmt: skip
    assert main(["run", str(toml), "--out", str(tmp_path / "a"), "--method", "etd2",
                 "--dt", "1e-4"]) == 0  # fmt: skip
    s = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert s["method"] == "etd2" and s["M"] == 12 and s["t_star"] is None
    assert main(["run", "--chi", "-1", "--M", "2", "--out", str(tmp_path / "b")]) == 2


def test_table31_orders():
    """Table 3.1 on the thesis's quasi-circular scene (M = 32, h = 64 x the thesis's 1e-5 s so
    that RK2's drift stays above round-off). Fitted order of Err: 1 for Euler; 3 for Heun's RK2
    (its drift in a quadratic invariant is (h^2/4)(k1 - k2)W(k1 - k2) = O(h^4) per step,
    docs/model.md 7), against the thesis's printed 2. Tolerance 0.1."""
    h = 64 * 1.746953e-7
    df = table31(M=32, h=h)
    for meth, expected in (("euler", 1.0), ("rk2", 3.0)):
        d = df[df.method == meth]
        order = fitted_order(d.dt_tau.to_numpy(), d.Err.to_numpy())
        assert abs(order - expected) < 0.1, (meth, order)
        assert np.all(d.Err.to_numpy() > 1e-11)  # above round-off


def test_table31_marks_orders_at_the_round_off_floor(capsys):
    """At the thesis's h rk2's Err (1.5e-12) is below its round-off floor n_steps x eps
    (1.1e-11): no order is printed for it, and the note says why. Failed on main: rk2's
    "orders" 2.42, -1.00, -1 were printed without a word (issue 21). Euler's Err is 1e6 x its
    floor: its order is printed (1 within 0.01)."""
    df = table31(M=32, levels=3)
    rk2, eu = df[df.method == "rk2"], df[df.method == "euler"]
    n_steps = np.round(8.367e-3 / df.dt_tau.to_numpy())  # the thesis scene's t_end / dt
    assert np.allclose(df.floor, n_steps * np.finfo(float).eps, rtol=1e-3)
    assert rk2.at_floor.all() and rk2.r_C.isna().all()
    assert not eu.at_floor.any() and np.allclose(eu.r_C.to_numpy()[1:], 1.0, atol=0.01)
    assert main(["table31", "--M", "8"]) == 0
    out = capsys.readouterr().out
    assert "r_C '-' for rk2" in out and "round-off floor" in out
