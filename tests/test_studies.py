"""Tests of benchmarks/studies.py at toy sizes: each subcommand writes its CSV, PNG and JSON with
the expected columns and finite values, the numbers of its tables are recomputed here from the
stored runs (modes.solvers.SolverResult files) and the events they keep, and simple physical
facts hold (a negative tension after a reversal; |p_2| dips after it; thresholds below the
largest reachable |p_2|). The periodic studies run with the linear model and with the IB (a
coarse toy grid); the run engine's store, resume, plan and cost guard are tested on the linear
model. No expected numbers from the thesis or from earlier runs are asserted. Each toy study
runs once per solver (module-scoped outputs)."""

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
    if name != "reversal":  # the periodic studies store their runs: in the output folder
        args += ["--store", str(out / "store"), "--workers", "1", "--yes"]
    assert studies.main([*args, *extra]) == 0
    solver = extra[extra.index("--solver") + 1] if "--solver" in extra else "linear"
    stem = name.replace("-", "_") + ("" if solver == "linear" else f"_{solver}")
    js = json.loads((out / f"{stem}.json").read_text())
    assert js["size"] == "toy" and js["wall_time_s"] > 0
    assert js["timing_s"] and all(v > 0 for v in js["timing_s"].values())
    return js


@pytest.fixture(scope="module")
def linear_out(studies, tmp_path_factory):  # noqa: ANN001, ANN201
    """The linear model's toy studies, each run once; {name: (folder, json)}."""
    out = tmp_path_factory.mktemp("linear")
    cache: dict[str, dict] = {}

    def get(name: str) -> tuple[Path, dict]:
        if name not in cache:
            cache[name] = _run(studies, name, out)
        return out, cache[name]

    return get


@pytest.fixture(scope="module", params=["ib", "bi"])
def nl_out(request, studies, tmp_path_factory):  # noqa: ANN001, ANN201
    """A nonlinear solver's toy studies (the IB at n = 32, N = 64; bicheck at N = 64), one
    store per solver: the runs the studies share are run once. Returns (solver, get)."""
    solver = request.param
    out = tmp_path_factory.mktemp(solver)
    cache: dict[str, dict] = {}

    def get(name: str) -> tuple[Path, dict]:
        if name not in cache:
            cache[name] = _run(studies, name, out, "--solver", solver)
        return out, cache[name]

    return solver, get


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


def _check_runs(df: pd.DataFrame, out: Path, solver: str) -> list:
    """Every row names its run; the run columns match the stored result (status, steps, grid,
    the t' reached); returns the stored results of the OK rows, in row order."""
    assert set(RUN_COLUMNS) <= set(df.columns), set(RUN_COLUMNS) - set(df.columns)
    assert (df.solver == solver).all()
    got = []
    for _, row in df.iterrows():
        res = _stored(out / "store", solver, row.key)
        assert res.status.name == row.status and res.n_steps == row.n_steps
        if solver == "ib":
            assert (row.n, row.N) == (res.settings["n"], res.settings["N"])
        if row.status == "OK":
            got.append(res)
    return got


def test_threshold(linear_out) -> None:  # noqa: ANN001
    out, js = linear_out("threshold")
    df = pd.read_csv(out / "threshold.csv")
    assert set(df.kind) == {"det", "det_asym", "sto"}
    _finite(df, ["n_reversals", "m_star_t1_5", "incl_final_deg", "delta_drift"])
    assert (df.n_reversals >= 2).all()  # the threshold rule reverses the flow repeatedly
    assert (df.incl_final_deg.abs() <= 90).all()
    assert (df[df.kind == "sto"].delta_drift < 1e-8).all()  # projected: Delta held
    for row, res in zip(df.itertuples(), _check_runs(df, out, "linear"), strict=True):
        assert row.n_reversals == len(res.reversal_times)  # the table's numbers: the run's
    ser = pd.read_csv(out / "threshold_series.csv")
    _finite(ser, ["t_prime", "p2", "p3", "p4", "sigma", "incl_deg"])
    assert (ser.sigma < 0).any() and (ser.sigma > 0).any()
    inc = pd.read_csv(out / "threshold_inclination.csv")
    assert len(inc) == len(df)
    for f in ("threshold.png", "threshold_inclination.png"):
        assert (out / f).stat().st_size > 0
    _check_readings(df, out, js, "linear", "threshold", ("case", "kind", "realization"))


def test_mstar_vs_chi(studies, linear_out) -> None:  # noqa: ANN001
    out, _ = linear_out("mstar-vs-chi")
    df = pd.read_csv(out / "mstar_vs_chi.csv")
    assert sorted(set(df.S)) == list(studies.STRAINS)
    _finite(df, ["chi", "m_star", "t_prime"])
    assert (df.m_star >= 2).all()
    chi = df.groupby("S").chi.first()
    assert np.allclose(chi / chi.index, chi.iloc[0] / chi.index[0])  # chi proportional to S
    # the m* of each row is eq. 3.2 of the thesis on the stored spectrum at the row's time
    for row, res in zip(df.itertuples(), _check_runs(df, out, "linear"), strict=True):
        assert row.m_star == pytest.approx(_m_star(res, row.S, row.t_prime), rel=1e-12)
    assert (out / "mstar_vs_chi.png").stat().st_size > 0


def _m_star(res, S: float, t_prime: float) -> float:  # noqa: ANN001
    """Thesis eq. 3.2 written here: sum m |p_m|^2 / sum |p_m|^2 up to the last m above 1e-5."""
    i = int(np.argmin(np.abs(_tprime(res.t, S) - t_prime)))
    a = np.abs(res.p[i])
    m = np.arange(2, a.size + 2)
    w = np.where(m <= m[a > 1e-5].max(), a * a, 0.0)
    return float((m * w).sum() / w.sum())


def test_period_vs_ch(studies, linear_out) -> None:  # noqa: ANN001
    out, js = linear_out("period-vs-ch")
    df = pd.read_csv(out / "period_vs_ch.csv")
    assert sorted(set(df.C_h_thesis)) == list(studies.CH_THESIS)
    assert (df.threshold_fraction < 1).all()  # every threshold is reachable
    _finite(df[df.kind == "det"], ["period_peaks_mean", "reversal_interval_mean"])
    assert (df[df.kind == "det"].period_peaks_mean > 0).all()
    assert (out / "period_vs_ch.png").stat().st_size > 0
    _check_readings(df, out, js, "linear")


def _check_readings(df: pd.DataFrame, out: Path, js: dict, solver: str,
                    study: str = "period_vs_ch",
                    by: tuple[str, ...] = ("C_h_thesis", "kind", "realization"),
                    ) -> None:  # fmt: skip
    """The period readings of every OK row recomputed from its stored run (reversals) and from
    the events table (tension peaks), and the JSON's thesis comparison from the rows."""
    ev = pd.read_csv(
        out / (f"{study}_events" + ("" if solver == "linear" else f"_{solver}") + ".csv")
    )
    ok = df[df.status == "OK"]
    for row, res in zip(ok.itertuples(), _check_runs(df, out, solver), strict=True):
        S = getattr(row, "S", 4.0)
        if getattr(row, "case", "elong") == "quasi":  # its tau: R from the area A
            R = np.sqrt(1.0053e-9 / np.pi)
            rev = np.asarray(res.reversal_times) * 1e-3 * R**3 / 1e-19 * S
        else:
            rev = _tprime(res.reversal_times, S)  # the stored run's reversals, in t'
        # the row's reading window: t'_end / 3 (det_asym: after p_2's take-over if later)
        rev = rev[rev > getattr(row, "period_skip_prime", row.t_prime_end / 3)]
        ri = np.diff(rev).mean() if rev.size > 1 else np.nan
        fc = (rev[2:] - rev[:-2]).mean() if rev.size > 2 else np.nan
        assert row.reading_reversal_interval == pytest.approx(ri, rel=1e-9, nan_ok=True)
        assert row.reading_full_cycle == pytest.approx(fc, rel=1e-9, nan_ok=True)
        sel = np.all([ev[c].to_numpy() == getattr(row, c) for c in by], axis=0)
        e = ev[sel & (ev.event == "peak").to_numpy()]
        pk, h = e.t_prime.to_numpy(), e.sigma.to_numpy()
        assert row.reading_n_tension_peaks == pk.size
        sg = e.chi_sign.to_numpy()
        if (sg > 0).any() and (sg < 0).any():  # peaks in both flow directions: the higher class
            hi = 1 if h[sg > 0].mean() >= h[sg < 0].mean() else -1
            ph = np.diff(pk[sg == hi])
            assert row.reading_peak_high == pytest.approx(ph.mean() if ph.size else np.nan,
                                                          rel=1e-12, nan_ok=True)  # fmt: skip
        if pk.size >= 3:
            assert row.reading_peak_every == pytest.approx(np.diff(pk).mean(), rel=1e-12)
            assert row.reading_peak_like == pytest.approx((pk[2:] - pk[:-2]).mean(), rel=1e-12)
            d2 = np.median(np.abs(h[2:] - h[:-2]))
            if d2 > 0:
                alt = np.median(np.abs(np.diff(h))) / d2
                assert row.reading_alt_ratio == pytest.approx(alt, rel=1e-9)
    if study == "threshold":  # the JSON's per-group summary: the rows' mean, min, max
        for key, d in js["period_readings_C_h100"].items():
            case, kind = key.split("/")
            g = ok[(ok.case == case) & (ok.kind == kind)].reading_full_cycle.dropna()
            if g.size:
                assert d["full_cycle"]["mean"] == pytest.approx(g.mean(), rel=1e-12)
                assert d["full_cycle"]["n"] == g.size
        return
    rd = js["readings"].get("det/full_cycle")
    if rd is not None:
        det = ok[ok.kind == "det"].groupby("C_h_thesis").reading_full_cycle.mean()
        mean = np.array(rd["mean"], dtype=float)  # JSON null: no value at that C_h
        assert np.allclose(mean, det.reindex(js["readings_C_h"]).to_numpy(), rtol=1e-12,
                           equal_nan=True)  # fmt: skip
        mine = mean / np.array(rd["thesis"]) - 1
        if np.isfinite(mine).all():
            assert rd["max_rel_err"] == pytest.approx(np.max(np.abs(mine)))


def test_period_reading_table_asym_against_the_stochastic_row(studies) -> None:  # noqa: ANN001
    """reading_table on a made-up table: the asymmetric-seed runs (det_asym, the 45-degree
    state) are compared with the thesis's stochastic row (hypothesis of docs/studies.md 4b) and,
    in "vs_det", with its deterministic row; the errors recomputed here by hand."""
    from _studies_common import PERIOD_READINGS
    from study_period_vs_ch import reading_table

    sto = [0.256, 0.272, 0.496, 0.912]  # the thesis's table (Fig 4.10), typed in
    det = [0.272, 0.448, 0.64, 0.928]
    ours = [0.26, 0.30, 0.50, 0.90]
    cols = [f"reading_{q}" for q in PERIOD_READINGS] + [
        "reading_alt_ratio", "reading_alt_rel", "reading_peaks_per_reversal"]  # fmt: skip
    ok = pd.DataFrame([{"C_h_thesis": c, "kind": "det_asym", **dict.fromkeys(cols, v)}
                       for c, v in zip((20, 50, 100, 200), ours, strict=True)])  # fmt: skip
    rd = reading_table(ok)["det_asym/full_cycle"]
    assert rd["mean"] == ours and rd["n"] == [1, 1, 1, 1] and rd["thesis"] == sto
    err = [abs(o / t - 1) for o, t in zip(ours, sto, strict=True)]
    err_det = [abs(o / t - 1) for o, t in zip(ours, det, strict=True)]
    assert rd["max_rel_err"] == pytest.approx(max(err))
    assert rd["vs_det"]["max_rel_err"] == pytest.approx(max(err_det))
    assert "det/full_cycle" not in reading_table(ok)


def test_rule_unit(studies, linear_out) -> None:  # noqa: ANN001
    out, js = linear_out("rule-unit")
    tab = pd.read_csv(out / "rule_unit.csv")
    assert set(tab.rule) == {"rearm", "rising", "re"} and len(tab) == 6
    _finite(tab, ["det_20", "det_200", "max_rel_err", "final_abs_angle_mean_deg"])
    assert (tab.det_200 > tab.det_20).all()  # a higher threshold takes longer to reach
    per = pd.read_csv(out / "rule_unit_periods.csv")
    assert (per.threshold_fraction <= 1).all()
    # the summary's deterministic periods are the rows' (one deterministic run per C_h)
    for t in tab.itertuples():
        g = per[(per.rule == t.rule) & (per.unit == t.unit) & (per.kind == "det")]
        assert t.det_20 == g[g.C_h == 20].period_peaks_mean.item()
    _check_runs(per, out, "linear")
    assert js["threshold_reading"]["rule"] == studies.DEFAULT_RULE


def test_side_by_side(studies, linear_out, tmp_path: Path) -> None:  # noqa: ANN001
    """The side-by-side page from the toy linear studies' files: its numbers are the tables'
    (recomputed here from the CSVs), the solvers without files are "not run", the markdown
    holds a row per source."""
    import shutil

    for name in ("threshold", "mstar-vs-chi", "period-vs-ch", "rule-unit"):
        out, _ = linear_out(name)
    for f in out.glob("*.*"):
        if f.suffix in (".csv", ".json"):
            shutil.copy(f, tmp_path / f.name)
    assert studies.main(["side-by-side", "--out", str(tmp_path)]) == 0
    js = json.loads((tmp_path / "side_by_side.json").read_text())
    th = pd.read_csv(tmp_path / "threshold.csv")
    for (case, kind), g in th.groupby(["case", "kind"]):
        d = js["threshold"]["linear"][f"{case}/{kind}"]
        ok = g[g.status == "OK"]
        assert d["n_ok"] == len(ok) and d["n_all"] == len(g)
        fold = np.minimum(ok.incl_final_deg % 180, 180 - ok.incl_final_deg % 180)
        assert d["final_abs_angle"]["mean"] == pytest.approx(fold.mean(), rel=1e-12)
        vc = ok.stage2_mode.value_counts()
        assert d["stage2_mode_counts"] == {str(int(m)): int(n) for m, n in vc.items()}
    ms = pd.read_csv(tmp_path / "mstar_vs_chi.csv")
    g = ms[(ms.status == "OK") & (ms.S == 8.0) & (ms.kind == "sto")]
    assert js["mstar-vs-chi"]["linear"]["S=8/sto"]["mean"] == pytest.approx(g.m_star.mean())
    pv = json.loads((tmp_path / "period_vs_ch.json").read_text())
    assert js["period-vs-ch"]["linear"]["readings"] == pv["readings"]
    for label in ("bi", "ib", "linear-exact"):
        assert js["threshold"][label] == "not run"
    md = (tmp_path / "side_by_side.md").read_text()
    assert "| elong sto | linear |" in md and "| full_cycle | det | linear |" in md
    for f in ("threshold", "mstar_vs_chi", "period_vs_ch", "rule_unit"):
        assert (tmp_path / f"side_by_side_{f}.png").stat().st_size > 0


# --------------------------------------------------------------------------------------------
# the same studies by the nonlinear solvers: the IB (toy grid) and bicheck
# --------------------------------------------------------------------------------------------
def test_threshold_nonlinear(nl_out) -> None:  # noqa: ANN001
    solver, get = nl_out
    out, js = get("threshold")
    df = pd.read_csv(out / f"threshold_{solver}.csv")
    # bicheck has no thermal noise: its studies run the deterministic runs only
    assert set(df.kind) == ({"det", "sto"} if solver == "ib" else {"det"})
    assert set(df.case) == {"elong"}
    assert js["solver"] == solver and js["runs"]["n"] == len(df)
    for row, res in zip(df[df.status == "OK"].itertuples(), _check_runs(df, out, solver),
                        strict=True):  # fmt: skip
        assert row.n_reversals == len(res.reversal_times)
        assert row.t_prime_reached == pytest.approx(_tprime(res.t[-1]))
        assert res.p.shape[1] == 16 - 1 and res.x is not None  # M = 16, the membrane's curve
        # the nonlinear solvers' default: C_h converted with the exact Delta of the 0.4
        # ellipse (0.9942, written here: its perimeter by the trapezoid rule) for every solver
        t = np.linspace(0, 2 * np.pi, 2048, endpoint=False)
        d = 2 * np.pi * np.hypot(np.sin(t) / np.sqrt(0.4), np.sqrt(0.4) * np.cos(t)).mean()
        assert row.p2_threshold_run == pytest.approx(np.sqrt(0.1 * (d - 2 * np.pi) / 3))
    for f in (f"threshold_{solver}.png", f"threshold_inclination_{solver}.png"):
        assert (out / f).stat().st_size > 0
    _check_readings(df, out, js, solver, "threshold", ("case", "kind", "realization"))


def test_mstar_vs_chi_nonlinear(nl_out) -> None:  # noqa: ANN001
    solver, get = nl_out
    out, js = get("mstar-vs-chi")
    df = pd.read_csv(out / f"mstar_vs_chi_{solver}.csv")
    assert sorted(set(df.S)) == [4.0] and set(df.kind) == {"det"}
    for row, res in zip(df[df.status == "OK"].itertuples(), _check_runs(df, out, solver),
                        strict=True):  # fmt: skip
        assert row.m_star == pytest.approx(_m_star(res, row.S, row.t_prime), rel=1e-12)


def test_period_vs_ch_nonlinear(nl_out) -> None:  # noqa: ANN001
    solver, get = nl_out
    out, js = get("period-vs-ch")
    df = pd.read_csv(out / f"period_vs_ch_{solver}.csv")
    assert sorted(set(df.C_h_thesis)) == [100] and set(df.kind) == {"det"}
    _check_readings(df, out, js, solver)


def test_rule_unit_nonlinear(nl_out) -> None:  # noqa: ANN001
    solver, get = nl_out
    out, js = get("rule-unit")
    per = pd.read_csv(out / f"rule_unit_periods_{solver}.csv")
    assert set(per.rule) == {"re"} and set(per.unit) == {"ch-share"}
    _check_runs(per, out, solver)
    # the runs it shares with period-vs-ch (same scene, settings and seed) were not rerun
    if (out / f"period_vs_ch_{solver}.csv").exists():
        pv = pd.read_csv(out / f"period_vs_ch_{solver}.csv")
        assert set(per.key) <= set(pv.key)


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
    # --stored-only computes nothing: two runs taken out of the store are NOT_RUN rows, the
    # other rows are the first table's
    gone = first.key.iloc[[0, 3]].tolist()
    for k in gone:
        (store / "linear" / f"{k}.json").unlink()
    capsys.readouterr()
    assert studies.main([*args, "--out", str(tmp_path / "c"), "--stored-only"]) == 0
    assert "--stored-only: 6 of 8 runs stored, 2 reported as NOT_RUN" in capsys.readouterr().out
    assert not any((store / "linear" / f"{k}.json").exists() for k in gone)
    part = pd.read_csv(tmp_path / "c" / "mstar_vs_chi.csv")
    assert sorted(part[part.status == "NOT_RUN"].key) == sorted(gone)
    kept = part[part.status == "OK"].drop(columns=["cpu_s", "wall_s"], errors="ignore")
    ref = first[~first.key.isin(gone)].drop(columns=["cpu_s", "wall_s"], errors="ignore")
    pd.testing.assert_frame_equal(kept.reset_index(drop=True)[ref.columns],
                                  ref.reset_index(drop=True), check_dtype=False)  # fmt: skip


def test_only_kind_and_ch_subset(studies, tmp_path: Path) -> None:  # noqa: ANN001
    """period-vs-ch --ch 20 --only-kind det: only C_h = 20 is in the table, its deterministic
    run is computed and stored, its stochastic ones are NOT_RUN rows and not in the store; a
    later run of every kind computes only those."""
    args = ["period-vs-ch", "--size", "toy", "--store", str(tmp_path / "s"), "--workers", "1",
            "--yes", "--out", str(tmp_path / "a")]  # fmt: skip
    assert studies.main([*args, "--ch", "20", "--only-kind", "det"]) == 0
    df = pd.read_csv(tmp_path / "a" / "period_vs_ch.csv")
    assert set(df.C_h_thesis) == {20}
    assert set(df[df.kind == "det"].status) == {"OK"} and set(df[df.kind == "sto"].status) == {
        "NOT_RUN"}  # fmt: skip
    stored = {f.stem for f in (tmp_path / "s" / "linear").glob("*.json") if len(f.stem) == 16}
    assert stored == set(df[df.kind == "det"].key)
    assert studies.main([*args, "--ch", "20"]) == 0
    again = pd.read_csv(tmp_path / "a" / "period_vs_ch.csv")
    assert set(again.status) == {"OK"} and set(again.key) == set(df.key)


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
    args = ["mstar-vs-chi", "--size", "toy", "--store", str(tmp_path / "s"), "--workers", "1",
            "--yes"]  # fmt: skip
    assert studies.main([*args, "--out", str(tmp_path / "a")]) == 130
    stored = [f for f in (tmp_path / "s" / "linear").glob("*.json") if len(f.stem) == 16]
    assert len(stored) == 2
    monkeypatch.setattr(E, "execute_one", real)
    assert studies.main([*args, "--out", str(tmp_path / "a")]) == 0
    assert studies.main(["mstar-vs-chi", "--size", "toy", "--store", str(tmp_path / "t"),
                         "--workers", "1", "--yes", "--out", str(tmp_path / "b")]) == 0  # fmt: skip
    a = pd.read_csv(tmp_path / "a" / "mstar_vs_chi.csv").drop(columns=["cpu_s", "wall_s"])
    b = pd.read_csv(tmp_path / "b" / "mstar_vs_chi.csv").drop(columns=["cpu_s", "wall_s"])
    pd.testing.assert_frame_equal(a, b)


def test_a_stopped_deterministic_run_resumes_after_its_steady_phase(
    studies, tmp_path: Path
) -> None:  # noqa: ANN001
    """A deterministic run stopped in its threshold phase: its steady phase is stored apart
    (KEY-pre), the run itself is not stored (KEY.json absent, so the plan counts it as to
    run), and the rerun continues from the stored steady phase to the result an unstopped run
    gives."""
    import _studies_engine as E

    run = E.StudyRun(solver="linear", case="elong", S=4.0, C_h=100.0, kind="det", seed=0,
                     tp_end=3.0, M=16, rule="re", unit="ch-share", n_frames=300)  # fmt: skip
    real = E._solve
    calls = {"n": 0}

    def stop_second(solver, scene, settings, seed, ck):  # noqa: ANN001, ANN202
        calls["n"] += 1
        if calls["n"] == 2:  # the threshold phase
            raise KeyboardInterrupt
        return real(solver, scene, settings, seed, ck)

    E._solve = stop_second
    try:
        rec = E.execute_one(run, tmp_path / "a")
    finally:
        E._solve = real
    assert rec["status"] == "INTERRUPTED"
    assert (tmp_path / "a" / f"{run.key}-pre.json").exists()
    assert not (tmp_path / "a" / f"{run.key}.json").exists()
    assert E.plan_runs([run], tmp_path / "a", 1).n_stored == 0
    calls["n"] = 0
    E.execute_one(run, tmp_path / "a")  # resumes: only the threshold phase runs
    E.execute_one(run, tmp_path / "b")  # unstopped
    a, b = E.load(run, tmp_path / "a"), E.load(run, tmp_path / "b")
    assert np.array_equal(a.p.view(np.int64), b.p.view(np.int64))
    assert np.array_equal(a.reversal_times, b.reversal_times)


def test_json_stem_keeps_a_suffix_and_grid_sizes_are_the_ib_and_bi_ones(
    studies, tmp_path: Path
) -> None:  # noqa: ANN001
    """write_json: the study's name with underscores, a --suffix as given (the stem of the
    study's CSV and PNG, `fname`); the grid-check sizes (docs/studies.md 4c) exist for the IB
    and bicheck, not for the linear model, and differ only in their C_h set."""
    import _studies_common as sc

    p = sc.write_json(tmp_path, "period-vs-ch_ib_st3e-4", {})
    assert p.name == "period_vs_ch_ib_st3e-4.json" and p.exists()
    assert sc.write_json(tmp_path, "rule-unit", {}).name == "rule_unit.json"
    g = sc.sizes_for("period-vs-ch", "grid", "ib")
    ga = sc.sizes_for("period-vs-ch", "grid-all", "ib")
    assert g["ch"] == (100,) and "ch" not in ga and g["tp_end"] == ga["tp_end"] == 6.0
    assert sc.sizes_for("period-vs-ch", "grid", "bi")["ch"] == (100,)
    with pytest.raises(ValueError, match="--size grid"):
        sc.sizes_for("period-vs-ch", "grid", "linear")
