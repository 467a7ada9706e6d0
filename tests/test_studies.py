"""Smoke tests of benchmarks/studies.py: each subcommand at its toy size writes its CSV, PNG and
JSON with the expected columns and finite values, and shows simple physical facts (a negative
tension after a reversal; |p_2| dips after it; thresholds below the largest reachable |p_2|).
No expected numbers from the thesis or from earlier runs are asserted."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def studies():  # noqa: ANN201
    spec = importlib.util.spec_from_file_location("studies", ROOT / "benchmarks" / "studies.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["studies"] = mod
    spec.loader.exec_module(mod)
    return mod


def _run(studies, name: str, out: Path, *extra: str) -> dict:  # noqa: ANN001
    args = [name, "--size", "toy", "--out", str(out)]
    if name != "reversal":  # the periodic studies store their runs: in the test's folder
        args += ["--store", str(out / "store"), "--workers", "1", "--yes"]
    assert studies.main([*args, *extra]) == 0
    solver = extra[extra.index("--solver") + 1] if "--solver" in extra else "linear"
    stem = name.replace("-", "_") + ("" if solver == "linear" else f"_{solver}")
    js = json.loads((out / f"{stem}.json").read_text())
    assert js["size"] == "toy" and js["wall_time_s"] > 0
    assert js["timing_s"] and all(v > 0 for v in js["timing_s"].values())
    return js


def _finite(df: pd.DataFrame, cols: list[str]) -> None:
    assert set(cols) <= set(df.columns), set(cols) - set(df.columns)
    assert np.all(np.isfinite(df[cols].to_numpy(dtype=float))), cols


def test_reversal(studies, tmp_path: Path) -> None:  # noqa: ANN001
    _run(studies, "reversal", tmp_path)
    df = pd.read_csv(tmp_path / "reversal.csv")
    assert set(df.case) == {"quasi", "elong"} and set(df.kind) == {"det", "sto"}
    _finite(df, ["t_star_prime", "m_star", "min_sigma", "p2_min", "wall_s"])
    assert (df.min_sigma < 0).all()  # the reversal compresses the membrane
    assert (df.t_star_prime > 1.0).all()  # |p_2| is smallest after the reversal at t' = 1
    assert (df.m_star >= 2).all()
    ser = pd.read_csv(tmp_path / "reversal_series.csv")
    _finite(ser, ["t_prime", "p2", "sigma"])
    for _, g in ser.groupby(["case", "kind"]):
        assert g.p2.min() < 0.5 * g.p2.iloc[0]  # p_2 passes near zero after the reversal
    assert (tmp_path / "reversal.png").stat().st_size > 0


def test_threshold(studies, tmp_path: Path) -> None:  # noqa: ANN001
    _run(studies, "threshold", tmp_path)
    df = pd.read_csv(tmp_path / "threshold.csv")
    assert set(df.kind) == {"det", "det_asym", "sto"}
    _finite(df, ["n_reversals", "m_star_t1_5", "incl_final_deg", "delta_drift"])
    assert (df.n_reversals >= 2).all()  # the threshold rule reverses the flow repeatedly
    assert (df.incl_final_deg.abs() <= 90).all()
    assert (df[df.kind == "sto"].delta_drift < 1e-8).all()  # projected: Delta held
    ser = pd.read_csv(tmp_path / "threshold_series.csv")
    _finite(ser, ["t_prime", "p2", "p3", "p4", "sigma", "incl_deg"])
    assert (ser.sigma < 0).any() and (ser.sigma > 0).any()
    inc = pd.read_csv(tmp_path / "threshold_inclination.csv")
    assert len(inc) == len(df)
    for f in ("threshold.png", "threshold_inclination.png"):
        assert (tmp_path / f).stat().st_size > 0


def test_mstar_vs_chi(studies, tmp_path: Path) -> None:  # noqa: ANN001
    _run(studies, "mstar-vs-chi", tmp_path)
    df = pd.read_csv(tmp_path / "mstar_vs_chi.csv")
    assert sorted(set(df.S)) == list(studies.STRAINS)
    _finite(df, ["chi", "m_star", "t_prime"])
    assert (df.m_star >= 2).all()
    chi = df.groupby("S").chi.first()
    assert np.allclose(chi / chi.index, chi.iloc[0] / chi.index[0])  # chi proportional to S
    assert (tmp_path / "mstar_vs_chi.png").stat().st_size > 0


def test_period_vs_ch(studies, tmp_path: Path) -> None:  # noqa: ANN001
    _run(studies, "period-vs-ch", tmp_path)
    df = pd.read_csv(tmp_path / "period_vs_ch.csv")
    assert sorted(set(df.C_h_thesis)) == list(studies.CH_THESIS)
    assert (df.threshold_fraction < 1).all()  # every threshold is reachable
    _finite(df[df.kind == "det"], ["period_peaks_mean", "reversal_interval_mean"])
    assert (df[df.kind == "det"].period_peaks_mean > 0).all()
    assert (tmp_path / "period_vs_ch.png").stat().st_size > 0


def test_rule_unit(studies, tmp_path: Path) -> None:  # noqa: ANN001
    js = _run(studies, "rule-unit", tmp_path)
    tab = pd.read_csv(tmp_path / "rule_unit.csv")
    assert set(tab.rule) == {"rearm", "rising", "re"} and len(tab) == 6
    _finite(tab, ["det_20", "det_200", "max_rel_err", "final_abs_angle_mean_deg"])
    assert (tab.det_200 > tab.det_20).all()  # a higher threshold takes longer to reach
    per = pd.read_csv(tmp_path / "rule_unit_periods.csv")
    assert (per.threshold_fraction <= 1).all()
    assert js["threshold_reading"]["rule"] == studies.DEFAULT_RULE


@pytest.mark.parametrize(
    "args,word",
    [
        (["period-vs-ch", "--rule", "bogus"], "--rule: rule must be one of"),
        (["threshold", "--ch-unit", "zz"], "--ch-unit: unit must be one of"),
        (["period-vs-ch", "--ch-unit", "p2"], "admissible threshold range"),
        (["threshold", "--dwell", "-1"], "--dwell: dwell must be >= 0"),
    ],
)
def test_bad_threshold_options(studies, tmp_path, capsys, args, word) -> None:  # noqa: ANN001
    assert studies.main([*args, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0]
