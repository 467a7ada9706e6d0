"""Measured orders of every scheme on the permeable shrinking vesicle (docs/numerics.md 2).

    python benchmarks/perm_orders.py     # writes benchmarks/results/perm_orders.json

The same scene, reference (scipy DOP853 on the equations written out independently in
tests/test_integrators_order.py) and step sizes as the test; prints and stores the errors and
the fitted order per scheme, and the adaptive scipy methods' error against rtol.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import modes  # noqa: E402
from modes.studies import fitted_order  # noqa: E402

spec = importlib.util.spec_from_file_location("tio", ROOT / "tests" / "test_integrators_order.py")
assert spec is not None and spec.loader is not None
tio = importlib.util.module_from_spec(spec)
spec.loader.exec_module(tio)


def main() -> None:
    rows = []
    sc = tio._perm_scene()
    for scheme, project in tio.PERM_FIXED:
        n = [40, 80, 160, 320] if scheme.code is not None else [40, 80, 160]
        errs = []
        for k in n:
            r = modes.simulate(sc, scheme.name, tio.P_T / k, save_every=k // 20, project=project)
            pref, rref = tio._perm_reference(r.t)
            errs.append(float(np.max(np.abs(r.p - pref)) + np.max(np.abs(r.R - rref))))
        order = fitted_order(tio.P_T / np.array(n), np.array(errs))
        row = {"scheme": scheme.name, "project": project, "declared": scheme.order,
               "n_steps": n, "errors": errs, "fitted_order": float(order)}  # fmt: skip
        rows.append(row)
        print(f"{scheme.name:13s} {'project' if project else '':8s} declared {scheme.order} "
              f"fitted {order:.3f}  errors " + " ".join(f"{e:.3e}" for e in errs))  # fmt: skip
    pref, rref = tio._perm_reference([tio.P_T])
    for name in ("bdf", "radau"):
        errs = []
        for rtol in [1e-5, 1e-7, 1e-9]:
            r = modes.simulate(sc, name, rtol=rtol, atol=rtol * 1e-3)
            errs.append(float(np.max(np.abs(r.p[-1] - pref[-1])) + abs(r.R[-1] - rref[-1])))
        rows.append({"scheme": name, "rtol": [1e-5, 1e-7, 1e-9], "errors": errs})
        print(f"{name:13s} rtol 1e-5, 1e-7, 1e-9: errors " + " ".join(f"{e:.3e}" for e in errs))
    out = ROOT / "benchmarks" / "results" / "perm_orders.json"
    out.write_text(json.dumps({"command": "python benchmarks/perm_orders.py",
                               "scene": "tests/test_integrators_order.py::_perm_scene",
                               "rows": rows}, indent=1) + "\n")  # fmt: skip
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
