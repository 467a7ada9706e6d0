"""Are the compiled numba kernels of two trees the same machine code?

    python benchmarks/kernel_asm_identity.py --old OLD_TREE [--new NEW_TREE] \\
        --json benchmarks/results/kernel_asm_issue17_split.json

A refactor of the Python layer around the kernels (issue 17: modes/solve.py split by concept)
must leave their per-step cost unchanged. Timings on a shared machine scatter by several per
cent between runs of the same code, so this script checks the stronger fact directly: each tree
compiles its kernels in a fresh process with an empty numba cache (NUMBA_CACHE_DIR a new
temporary folder, so numba compiles instead of loading cached code, which it cannot inspect),
runs one short scene of every kind (impermeable deterministic euler, rk2, rk4, etd2; noisy em,
heun with and without the Fixman drift and the projection, expou; permeable rk2), so that every
specialization of `integrate_chunk` is compiled (pm None or the permeable tuple, fx None or the
Fixman array), and dumps the assembly of every compiled signature of every dispatcher in
modes/_kernels.py. Two trees' dumps are compared line by line after one normalization: numba
names some environment symbols after a memory address of the compiling process
(`...numba_array_expr_0x7f58a3a10b90...`), which is replaced by `ADDR`. Identical assembly
means identical instructions, so the same cost per step on the same machine.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_ADDR = re.compile(r"(?<=_)0x[0-9a-f]{6,}")


def _scenes():  # noqa: ANN202
    import modes

    M = 12
    ell = modes.Ellipse(axis_ratio=0.8, seed_amplitude=1e-3, seed_rng=2)
    det = modes.Scene(params=modes.ModelParams(lam=1.0), shape=ell, M=M, t_end=0.01)
    noisy = modes.Scene(params=modes.ModelParams(lam=1.0, theta=0.01),
                        shape=modes.Equilibrium(delta=0.06), M=M, t_end=0.01,
                        noise=True)  # fmt: skip
    perm = modes.Scene(params=modes.ModelParams(lam=0.5, psi=0.05), shape=ell, M=M,
                       t_end=0.01, osmosis=modes.VantHoff(c_out=200.0, c_in0=190.0))  # fmt: skip
    return [(det, m, {}) for m in ("euler", "rk2", "rk4", "etd2")] + [
        (noisy, "em", {}), (noisy, "heun", {}), (noisy, "expou", {}),
        (noisy, "heun", {"fixman": False, "project": False}), (perm, "rk2", {}),
    ]  # fmt: skip


def worker(out: str) -> None:
    """In this process (modes from PYTHONPATH, an empty NUMBA_CACHE_DIR): compile, dump."""
    import modes
    from modes import _kernels as K

    for sc, meth, kw in _scenes():
        modes.simulate(sc, meth, 1e-4, progress=False, **kw)
    dumps: dict[str, dict[str, object]] = {}
    for name in sorted(vars(K)):
        d = getattr(K, name)
        if not (hasattr(d, "inspect_asm") and getattr(d, "signatures", None)):
            continue
        for sig in d.signatures:
            asm = d.inspect_asm(sig)
            norm = _ADDR.sub("ADDR", asm)
            dumps[f"{name}{sig}"] = {
                "lines": asm.count("\n"),
                "sha256_raw": hashlib.sha256(asm.encode()).hexdigest(),
                "sha256_normalized": hashlib.sha256(norm.encode()).hexdigest(),
                "normalized": norm,
            }
    Path(out).write_text(json.dumps({"modes_file": modes.__file__, "dumps": dumps}))


def dump_tree(tree: str) -> dict[str, object]:
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "dump.json"
        env = dict(os.environ, PYTHONPATH=tree, NUMBA_CACHE_DIR=cache)
        subprocess.run([sys.executable, __file__, "--worker", str(out)], env=env, cwd=tmp,
                       check=True)  # fmt: skip
        return json.loads(out.read_text())


def compare(old: dict, new: dict) -> dict[str, object]:
    a, b = old["dumps"], new["dumps"]
    rows = {}
    for k in sorted(set(a) | set(b)):
        if k not in a or k not in b:
            rows[k] = {"identical": False, "missing_in": "old" if k not in a else "new"}
            continue
        la, lb = a[k]["normalized"].splitlines(), b[k]["normalized"].splitlines()
        diff = sum(x != y for x, y in zip(la, lb, strict=False)) + abs(len(la) - len(lb))
        rows[k] = {"identical": a[k]["sha256_normalized"] == b[k]["sha256_normalized"],
                   "identical_raw": a[k]["sha256_raw"] == b[k]["sha256_raw"],
                   "lines": a[k]["lines"], "lines_differing_after_normalization": diff}  # fmt: skip
    return {
        "n_signatures": len(rows),
        "all_identical": all(r["identical"] for r in rows.values()),
        "identical_raw": sum(bool(r.get("identical_raw")) for r in rows.values()),
        "not_identical": sorted(k for k, r in rows.items() if not r["identical"]),
        "modes_files": {"old": old["modes_file"], "new": new["modes_file"]},
        "signatures": rows,
    }


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--worker":
        worker(argv[1])
        return
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--old", required=True, help="the tree before the change")
    ap.add_argument("--new", default=str(ROOT), help="the tree after it (default: this one)")
    ap.add_argument("--json", help="write the comparison here")
    a = ap.parse_args(argv)
    res = compare(dump_tree(str(Path(a.old).resolve())), dump_tree(str(Path(a.new).resolve())))
    res["command"] = "python benchmarks/kernel_asm_identity.py " + " ".join(argv)
    res["normalization"] = "numba's address-named symbols: (?<=_)0x[0-9a-f]{6,} -> ADDR"
    summary = {k: v for k, v in res.items() if k != "signatures"}
    print(json.dumps(summary, indent=1))
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
