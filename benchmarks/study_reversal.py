"""Study 1: one reversal (thesis Figs 3.3-3.5; docs/studies.md 1)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from _studies_common import (
    DT_FRACTION,
    SEED,
    SIZES,
    Case,
    Series,
    _plt,
    _save_every,
    _thin,
    elong,
    quasi,
    run_deterministic,
    run_stochastic,
    star,
    stitch,
)

import modes
from ibcheck.setup import LEGACY  # the settings of its committed results
from modes import diagnostics as D


# --------------------------------------------------------------------------------------------
# study 1: one reversal (Figs 3.3-3.5)
# --------------------------------------------------------------------------------------------
def study_reversal(out: Path, size: str, ib: bool) -> dict[str, Any]:
    z = SIZES["reversal"][size]
    n_sto, M, tp_end = z["n_sto"], {"quasi": z["M_quasi"], "elong": z["M_elong"]}, z["tp_end"]
    rows, series, spectra, timing = [], [], [], {}
    cases = (quasi(), elong())
    for case in cases:
        Mc = M[case.name]
        t_end = case.that(tp_end)
        se = _save_every(case, Mc, "rk2", t_end, 1500)
        t1 = time.perf_counter()
        pre, post, t0 = run_deterministic(
            case, lambda chi: modes.Reversal(chi=chi, t0=0.0), Mc, t_end, se
        )
        s = stitch(pre, post, t0)
        st = star(case, s, t0)
        rows.append(
            {
                "case": case.name,
                "kind": "det",
                "realization": 0,
                "M": Mc,
                "method": "rk2",
                "dt": post.dt,
                **st,
                "wall_s": s.wall,
            }
        )
        det_series = s
        timing[f"{case.name}_det_s"] = time.perf_counter() - t1
        t1 = time.perf_counter()
        flow = modes.Reversal(chi=case.si.chi, t0=t0)
        sto = []
        for k in range(n_sto):
            s = run_stochastic(
                case, flow, Mc, t_end, _save_every(case, Mc, "heun", t_end, 1500), seed=1000 + k
            )
            st = star(case, s, t0)
            rows.append(
                {
                    "case": case.name,
                    "kind": "sto",
                    "realization": k,
                    "M": Mc,
                    "method": "heun",
                    "dt": case.dt(Mc, "heun"),
                    **st,
                    "wall_s": s.wall,
                }
            )
            sto.append(s)
        timing[f"{case.name}_sto_s"] = time.perf_counter() - t1
        for kind, s in (("det", det_series), ("sto", sto[0])):
            ms = rows[-n_sto - 1]["m_star"] if kind == "det" else rows[-n_sto]["m_star"]
            mk = int(round(ms))
            idx = _thin(s.t.size, 1500)
            series.append(
                pd.DataFrame(
                    {
                        "case": case.name,
                        "kind": kind,
                        "t_prime": case.tprime(s.t[idx]),
                        "p2": np.abs(s.p[idx, 0]),
                        "m_round": mk,
                        "p_mstar": np.abs(s.p[idx, mk - 2]),
                        "sigma": s.sigma[idx],
                        "m_star": D.dominant_mode(s.p[idx]),
                    }
                )
            )
        _, i = D.t_star(det_series.t, det_series.p, t0)
        spec = {"case": case.name, "m": np.arange(2, Mc + 1), "det": np.abs(det_series.p[i])}
        a2 = [np.abs(s.p[D.t_star(s.t, s.p, t0)[1]]) ** 2 for s in sto]
        spec["sto_rms"] = np.sqrt(np.mean(a2, axis=0))
        spectra.append(pd.DataFrame(spec))
    ib_rows, ib_series = [], []
    if ib:
        ib_rows, ib_series = _reversal_ib(cases, tp_end, timing)
    df = pd.DataFrame(rows + ib_rows)
    df.to_csv(out / "reversal.csv", index=False)
    ser = pd.concat(series + ib_series, ignore_index=True)
    ser.to_csv(out / "reversal_series.csv", index=False)
    spc = pd.concat(spectra, ignore_index=True)
    spc.to_csv(out / "reversal_spectra.csv", index=False)
    summary = df.groupby(["case", "kind"])[["t_star_prime", "m_star", "min_sigma"]].agg(
        ["mean", "std", "min", "max"]
    )
    _plot_reversal(out / "reversal.png", ser, spc, df)
    return {
        "sizes": {
            "n_stochastic": n_sto,
            "M": M,
            "t_prime_end": tp_end,
            "seed": SEED,
            "dt_fraction_of_explicit_limit": DT_FRACTION,
            "ib": ib,
        },
        "timing_s": timing,
        "summary": {
            f"{c}/{k}": {f"{q}_{a}": summary.loc[(c, k), (q, a)] for q, a in summary}
            for c, k in summary.index
        },
    }


def _reversal_ib(
    cases: tuple[Case, ...],
    tp_end: float,
    timing: dict[str, float],
) -> tuple[list[dict], list[pd.DataFrame]]:
    """Small IB runs (n = 64, N = 128, box 6): deterministic and stochastic, both vesicles."""
    import ibcheck

    rows, series = [], []
    for case in cases:
        for noise in (False, True):
            t1 = time.perf_counter()
            sc = case.scene(
                modes.Reversal(chi=case.si.chi, t0=case.t0), 64, case.that(tp_end), noise
            )
            st = ibcheck.IBSettings(n=64, N=128, box=6.0, save_every=10, seed=7, **LEGACY)
            r = ibcheck.simulate(sc, st)
            kind = "ib_sto" if noise else "ib_det"
            wall = time.perf_counter() - t1
            timing[f"{case.name}_{kind}_s"] = wall
            s = Series(r.t, r.modes, r.tension, r.tension, r.chi, np.array([case.t0]), wall)
            st_ = star(case, s, case.t0) if r.t[-1] >= case.t0 else {}
            rows.append(
                {
                    "case": case.name,
                    "kind": kind,
                    "realization": 0,
                    "M": r.modes.shape[1] + 1,
                    "method": "ibcheck",
                    "dt": r.info["dt"],
                    **st_,
                    "wall_s": wall,
                    "status": r.status,
                    "steps": r.info["steps_done"],
                }
            )
            mk = int(round(st_.get("m_star", 2)))
            mk = min(max(mk, 2), r.modes.shape[1] + 1)
            series.append(
                pd.DataFrame(
                    {
                        "case": case.name,
                        "kind": kind,
                        "t_prime": case.tprime(r.t),
                        "p2": np.abs(r.modes[:, 0]),
                        "m_round": mk,
                        "p_mstar": np.abs(r.modes[:, mk - 2]),
                        "sigma": r.tension,
                        "m_star": D.dominant_mode(r.modes),
                    }
                )
            )
    return rows, series


def _plot_reversal(path: Path, ser: pd.DataFrame, spc: pd.DataFrame, df: pd.DataFrame) -> None:
    plt = _plt()
    fig, ax = plt.subplots(2, 4, figsize=(17, 7.5))
    colors = {"det": "C0", "sto": "C3", "ib_det": "C2", "ib_sto": "C1"}
    for row, case in enumerate(("quasi", "elong")):
        title = "quasi-circular (0.8)" if case == "quasi" else "elongated (0.4)"
        for kind, g in ser[ser.case == case].groupby("kind"):
            c = colors[kind]
            mk = int(g.m_round.iloc[0])
            ax[row, 0].semilogy(g.t_prime, g.p2, color=c, label=f"{kind} |p2|")
            ax[row, 0].semilogy(g.t_prime, g.p_mstar, color=c, ls="--", label=f"{kind} |p{mk}|")
            ax[row, 1].plot(g.t_prime, g.sigma, color=c, label=kind)
            ax[row, 2].plot(g.t_prime, g.m_star, color=c, label=kind)
        sp = spc[spc.case == case]
        ax[row, 3].semilogy(sp.m, sp.det, "o-", ms=3, color="C0", label="det at t*")
        ax[row, 3].semilogy(sp.m, sp.sto_rms, "s-", ms=3, color="C3", label="sto rms at t*")
        d = df[df.case == case]
        for kind, g in d.groupby("kind"):
            ax[row, 2].plot(g.t_star_prime, g.m_star, "x", color=colors[kind], ms=8)
        ax[row, 0].set_ylim(1e-12, 2)
        ax[row, 3].set_ylim(1e-12, 2)
        ax[row, 0].set_title(f"{title}: |p2| and |p_m*|")
        ax[row, 1].set_title("tension sigma (kappa/R^2)")
        ax[row, 1].set_yscale("symlog", linthresh=10)
        ax[row, 2].set_title("m*(t') (x: t'*, m* at t'*)")
        ax[row, 3].set_title("spectrum |p_m| at t'*")
        for a in ax[row]:
            a.legend(fontsize=7)
        for a in ax[row, :3]:
            a.set_xlabel("t' = S t")
            a.axvline(1.0, color="k", lw=0.5)
        ax[row, 3].set_xlabel("m")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
