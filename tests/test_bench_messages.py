"""`modes bench work-precision` says which schemes its chart leaves out, and why (issue 21,
item 7). On main `--quick` dropped euler (every run ended with status 3, drift above 1 %) and
sdeint_ito (the same) from the chart without a word. The data here are hand-built: the
function is checked on statuses it is given, not on a benchmark run."""

from __future__ import annotations

from modes import bench


def _data() -> tuple[dict, dict]:
    det = {"scene": "x", "schemes": {
        "euler": [{"dt": 1e-5, "error": None, "status": 3}, {"dt": 2e-5, "error": None,
                                                              "status": 1}],
        "rk2": [{"dt": 1e-5, "error": 1e-3, "status": 0, "wall_s": 0.1}]}}  # fmt: skip
    sto = {"scene": "y", "strong": {"sdeint_ito": [{"dt": 1e-4, "error": None, "status": 3}],
                                    "em": [{"dt": 1e-4, "error": 0.1, "status": 0,
                                            "wall_s": 0.1}]},
           "weak": {"heun": [{"dt": 1e-4, "error": 0.01, "wall_s": 0.1}]}}  # fmt: skip
    return det, sto


def test_not_shown_names_each_dropped_scheme_with_its_statuses():
    det, sto = _data()
    lines = bench.not_shown(det, sto)
    assert lines == [
        "deterministic: euler not shown: every run at dt = 1e-05..2e-05 ended unstable "
        "(status 1), inaccurate (status 3)",
        "strong: sdeint_ito not shown: every run at dt = 0.0001..0.0001 ended inaccurate "
        "(status 3)",
    ]


def test_the_chart_carries_the_same_lines(tmp_path, monkeypatch):
    import matplotlib.figure

    texts: list[str] = []
    orig = matplotlib.figure.Figure.text

    def spy(self, x, y, s, *a, **k):  # noqa: ANN001, ANN202
        texts.append(s)
        return orig(self, x, y, s, *a, **k)

    monkeypatch.setattr(matplotlib.figure.Figure, "text", spy)
    monkeypatch.setattr(bench, "_stamp", lambda fig, det: None)
    det, sto = _data()
    bench.plot_work_precision(det, sto, str(tmp_path / "wp.png"))
    assert (tmp_path / "wp.png").exists()
    assert any("euler not shown" in t and "sdeint_ito not shown" in t for t in texts), texts
