"""`modes sweep SCENE.toml --vary KEY=START:STOP:N --seeds N` without a SWEEP.toml, the figure
of a diagnostic against the swept key with error bars over seeds, and its statistics."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from modes import cli
from modes.sweep import SweepSpec, aggregate, plot_sweep

SCENE = """
name = "vary test"
M = 16
t_end = 0.0084
noise = true
[params]
lam = 1.0
theta = 1.8e-3
[shape]
kind = "ellipse"
axis_ratio = 0.8
[flow]
kind = "reversal"
chi = 287.0
t0 = 4.37e-3
"""


def test_parse_vary_forms():
    assert cli.parse_vary("flow.chi=150:400:5") == ("flow.chi", {"linspace": [150.0, 400.0, 5]})
    assert cli.parse_vary("params.lam=0.1:10:3:log") == (
        "params.lam", {"geomspace": [0.1, 10.0, 3]})  # fmt: skip
    assert cli.parse_vary("M=16,32") == ("M", [16, 32])
    assert cli.parse_vary("chi=200") == ("chi", [200])
    for bad in ("flow.chi", "flow.chi=1:2", "flow.chi=1:2:x", "flow.chi=1:2:0", "=1,2",
                "flow.chi=1:2:3:lin"):  # fmt: skip
        with pytest.raises(ValueError, match="--vary"):
            cli.parse_vary(bad)


def test_vary_values_are_the_linspace():
    spec = SweepSpec.from_dict({"M": 8, "sweep": dict([cli.parse_vary("flow.chi=150:400:5")])})
    assert spec.axes["flow.chi"] == [150.0, 212.5, 275.0, 337.5, 400.0]  # (400-150)/4 apart


def test_aggregate_by_hand():
    df = pd.DataFrame({
        "point": range(7), "key": list("abcdefg"),
        "flow.chi": [1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 3.0], "seed": [0, 1, 2, 0, 1, 2, 0],
        "status": ["OK", "OK", "OK", "OK", "UNSTABLE", "OK", None],
        "error": [None] * 6 + ["ValueError: x"],
        "m_star_at_t_star": [10.0, 12.0, 14.0, 5.0, 99.0, np.nan, np.nan],
    })  # fmt: skip
    st = aggregate(df, "flow.chi", "m_star_at_t_star")
    assert st["flow.chi"].tolist() == [1.0, 2.0, 3.0]
    assert st["mean"].iloc[0] == 12.0 and st["std"].iloc[0] == 2.0 and st["n"].iloc[0] == 3
    assert math.isclose(st["sem"].iloc[0], 2.0 / math.sqrt(3), rel_tol=1e-15)
    # chi = 2: the blown-up run (status 1) and the NaN are left out, not averaged
    assert st["mean"].iloc[1] == 5.0 and st["n"].iloc[1] == 1 and st["n_dropped"].iloc[1] == 2
    assert st["n"].iloc[2] == 0 and st["n_dropped"].iloc[2] == 1
    with pytest.raises(ValueError, match="no column 'nosuch'"):
        aggregate(df, "flow.chi", "nosuch")


def test_cli_vary_sweep_and_figure(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv(cli.T_END_ENV, raising=False)
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE)
    out = tmp_path / "out"
    argv = ["sweep", str(scene), "--vary", "flow.chi=150:400:3", "--seeds", "3", "--method",
            "heun", "--dt", "1e-6", "--save-every", "8", "--out", str(out),
            "--no-progress"]  # fmt: skip
    assert cli.main(argv) == 0
    printed = capsys.readouterr().out
    assert "flow.chi (3 values) x 3 seeds = 9 runs" in printed
    df = pd.read_csv(out / "sweep.csv")
    assert len(df) == 9 and sorted(set(df["flow.chi"])) == [150.0, 275.0, 400.0]
    assert sorted(set(df["seed"])) == [0, 1, 2] and (df["status"] == "OK").all()
    assert (out / "sweep_m_star_at_t_star.png").stat().st_size > 5000
    st = pd.read_csv(out / "sweep_m_star_at_t_star.csv")
    for chi, g in df.groupby("flow.chi"):  # independent mean / s.e.m. over the 3 seeds
        v = g["m_star_at_t_star"].to_numpy()
        row = st[st["flow.chi"] == chi].iloc[0]
        assert math.isclose(row["mean"], v.mean(), rel_tol=1e-12)
        assert math.isclose(row["sem"], v.std(ddof=1) / math.sqrt(3), rel_tol=1e-9)
    assert st["sem"].gt(0).all()  # the seeds differ: the error bars are not zero
    # the same sweep written as a SWEEP.toml gives the same points (same keys, same numbers)
    spec = tmp_path / "sweep.toml"
    spec.write_text(SCENE + '[run]\nmethod = "heun"\ndt = 1e-6\nsave_every = 8\n[sweep]\n'
                    '"flow.chi" = {linspace = [150.0, 400.0, 3]}\nseeds = 3\n')  # fmt: skip
    out2 = tmp_path / "out2"
    assert cli.main(["sweep", str(spec), "--out", str(out2), "--no-progress", "--plot",
                     "min_sigma"]) == 0  # fmt: skip
    df2 = pd.read_csv(out2 / "sweep.csv")
    assert df2["key"].tolist() == df["key"].tolist()
    np.testing.assert_array_equal(df2["m_star_at_t_star"], df["m_star_at_t_star"])
    assert (out2 / "sweep_min_sigma.png").exists()


def test_sigma_period_of_a_square_wave(tmp_path):
    """Periodic square flow, period P, all the excess length in p_2 and no other mode excited:
    the constraint pins |p_2| and the real coefficients keep p_2 real, so sigma switches between
    the tension of the aligned half period (> 0) and of the opposed one (< 0): one peak per
    period, sigma_period = P to within the save spacing (1e-4)."""
    from modes.sweep import run_sweep

    P = 0.02
    base = {"M": 8, "t_end": 0.1, "shape": {"kind": "p2", "delta": 0.06},
            "flow": {"kind": "periodic", "chi": 20.0, "period": P}}  # fmt: skip
    df = run_sweep({**base, "run": {"method": "rk2", "dt": 1e-5, "save_every": 10},
                    "sweep": {"flow.chi": [20.0]}}, progress=False)  # fmt: skip
    assert df["status"].iloc[0] == "OK"
    assert df["sigma_period"].iloc[0] == pytest.approx(P, abs=1e-4)


def test_vary_errors(tmp_path, capsys):
    spec = tmp_path / "sweep.toml"
    spec.write_text(SCENE + '[sweep]\n"flow.chi" = [1.0]\n')
    assert cli.main(["sweep", str(spec), "--vary", "flow.chi=1,2"]) == 2
    assert "has a [sweep] table" in capsys.readouterr().err
    assert cli.main(["sweep"]) == 2
    assert cli.main(["sweep", str(spec), "--seeds", "3"]) == 2


def test_plot_sweep_writes_png_and_csv(tmp_path):
    df = pd.DataFrame({"point": range(4), "key": list("abcd"), "x": [1.0, 1.0, 2.0, 2.0],
                       "seed": [0, 1, 0, 1], "status": ["OK"] * 4, "error": [None] * 4,
                       "t_star": [1.0, 3.0, 2.0, 2.0]})  # fmt: skip
    png = plot_sweep(df, "x", "t_star", tmp_path / "f.png")
    assert png.exists() and png.with_suffix(".csv").exists()
    assert pd.read_csv(png.with_suffix(".csv"))["mean"].tolist() == [2.0, 2.0]


def test_unknown_plot_column_fails_before_running(tmp_path, capsys):
    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(scene), "--vary", "flow.chi=150,200", "--plot", "m_str",
                     "--out", str(out), "--no-progress"]) == 2  # fmt: skip
    assert "--plot 'm_str' is not a sweep.csv diagnostic" in capsys.readouterr().err
    assert not (out / "points.jsonl").exists()
