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


# --------------------------------------------------------------------------------------------
# the run engine: resume, plan, guard; the period readings; the nonlinear solvers
# --------------------------------------------------------------------------------------------
RUN_COLUMNS = ["solver", "seed", "key", "status", "message", "n", "N", "box", "n_steps",
               "t_prime_reached", "cpu_s"]  # fmt: skip


def _stored(tmp: Path, solver: str, key: str):  # noqa: ANN202
    from modes.solvers.result import SolverResult

    return SolverResult.load(tmp / solver / key)


def _tprime(t: np.ndarray, S: float = 4.0) -> np.ndarray:
    """t' = S t (t in s) of the elongated vesicle's times in tau, with tau = eta R^3 / kappa
    written here (docs/model.md "Units"): eta = 1e-3 Pa s, R = sqrt(a b), kappa = 1e-19 J."""
    R = np.sqrt(2e-5 * 0.8e-5)
    return np.asarray(t) * 1e-3 * R**3 / 1e-19 * S


def test_period_readings_come_from_the_runs(studies, tmp_path: Path) -> None:  # noqa: ANN001
    js = _run(studies, "period-vs-ch", tmp_path)
    df = pd.read_csv(tmp_path / "period_vs_ch.csv")
    assert set(RUN_COLUMNS) <= set(df.columns) and (df.status == "OK").all()
    ev = pd.read_csv(tmp_path / "period_vs_ch_events.csv")
    skip = js["sizes"]["t_prime_end"] / 3
    for _, row in df.iterrows():
        res = _stored(tmp_path / "store", "linear", row.key)
        rev = _tprime(res.reversal_times)  # the stored run's reversals, in t'
        rev = rev[rev > skip]
        assert row.reading_reversal_interval == pytest.approx(np.diff(rev).mean(), rel=1e-9)
        assert row.reading_full_cycle == pytest.approx((rev[2:] - rev[:-2]).mean(), rel=1e-9)
        e = ev[(ev.C_h_thesis == row.C_h_thesis) & (ev.kind == row.kind)
               & (ev.realization == row.realization)]  # fmt: skip
        pk = e[e.event == "peak"].t_prime.to_numpy()
        assert row.reading_n_tension_peaks == pk.size
        assert row.reading_peak_every == pytest.approx(np.diff(pk).mean(), rel=1e-12)
        assert row.reading_peak_like == pytest.approx((pk[2:] - pk[:-2]).mean(), rel=1e-12)
        h = e[e.event == "peak"].sigma.to_numpy()
        alt = np.median(np.abs(np.diff(h))) / np.median(np.abs(h[2:] - h[:-2]))
        assert row.reading_alt_ratio == pytest.approx(alt, rel=1e-9)
    rd = js["readings"]["det/full_cycle"]
    det = df[df.kind == "det"].sort_values("C_h_thesis")
    assert rd["mean"] == pytest.approx(det.reading_full_cycle.tolist(), rel=1e-12)
    th = np.array(rd["thesis"])
    assert rd["max_rel_err"] == pytest.approx(np.max(np.abs(np.array(rd["mean"]) / th - 1)))


def test_store_resume_plan_and_guard(studies, tmp_path: Path, capsys) -> None:  # noqa: ANN001
    store = tmp_path / "store"
    args = ["mstar-vs-chi", "--size", "toy", "--store", str(store), "--workers", "1"]
    # the guard: a budget the plan exceeds refuses before anything runs (as modes compare)
    assert studies.main([*args, "--out", str(tmp_path / "a"), "--max-minutes", "1e-9"]) == 2
    assert "--max-minutes" in capsys.readouterr().err and not (store / "linear").exists()
    # --plan prints the cost and runs nothing
    assert studies.main([*args, "--out", str(tmp_path / "a"), "--plan"]) == 0
    out = capsys.readouterr().out
    assert "plan: 8 runs (0 stored, 8 to run)" in out and not (store / "linear").exists()
    assert studies.main([*args, "--out", str(tmp_path / "a"), "--yes"]) == 0
    first = pd.read_csv(tmp_path / "a" / "mstar_vs_chi.csv")
    n_files = len(list((store / "linear").glob("*.npz")))
    capsys.readouterr()
    # a rerun reuses every stored run: nothing is computed again, the table is the same
    assert studies.main([*args, "--out", str(tmp_path / "b"), "--yes"]) == 0
    assert "plan: 8 runs (8 stored, 0 to run)" in capsys.readouterr().out
    assert len(list((store / "linear").glob("*.npz"))) == n_files
    again = pd.read_csv(tmp_path / "b" / "mstar_vs_chi.csv")
    pd.testing.assert_frame_equal(first.drop(columns="cpu_s"), again.drop(columns="cpu_s"))
    # the m* of each row is eq. 3.2 of the thesis on the stored spectrum at the row's time
    for _, row in first.iterrows():
        res = _stored(store, "linear", row.key)
        i = int(np.argmin(np.abs(_tprime(res.t, row.S) - row.t_prime)))
        a = np.abs(res.p[i])
        m = np.arange(2, a.size + 2)
        n0 = m[a > 1e-5].max()
        w = np.where(m <= n0, a * a, 0.0)
        assert row.m_star == pytest.approx((m * w).sum() / w.sum(), rel=1e-12)


def test_interrupted_ensemble_resumes(studies, tmp_path: Path, monkeypatch) -> None:  # noqa: ANN001
    """A Ctrl-C in the middle of an ensemble: the finished runs are stored, the command exits
    130, the rerun computes only the rest and gives the table of an uninterrupted run."""
    import _studies_engine as E

    real = E.execute_one
    calls = {"n": 0}

    def flaky(run, store):  # noqa: ANN001, ANN202
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(run, store)

    monkeypatch.setattr(E, "execute_one", flaky)
    args = ["period-vs-ch", "--size", "toy", "--store", str(tmp_path / "s"), "--workers", "1",
            "--yes"]  # fmt: skip
    assert studies.main([*args, "--out", str(tmp_path / "a")]) == 130
    stored = [f for f in (tmp_path / "s" / "linear").glob("*.json") if len(f.stem) == 16]
    assert len(stored) == 2
    monkeypatch.setattr(E, "execute_one", real)
    assert studies.main([*args, "--out", str(tmp_path / "a")]) == 0
    assert studies.main(["period-vs-ch", "--size", "toy", "--store", str(tmp_path / "t"),
                         "--workers", "1", "--yes", "--out", str(tmp_path / "b")]) == 0  # fmt: skip
    a = pd.read_csv(tmp_path / "a" / "period_vs_ch.csv").drop(columns=["cpu_s", "wall_s"])
    b = pd.read_csv(tmp_path / "b" / "period_vs_ch.csv").drop(columns=["cpu_s", "wall_s"])
    pd.testing.assert_frame_equal(a, b)
