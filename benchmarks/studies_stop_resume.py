"""A stopped study resumes: SIGTERM to a study command in the middle of a noisy adaptive IB run,
then the same command again, against the same run never stopped.

    python benchmarks/studies_stop_resume.py [--after 20]

Runs one stochastic IB run of the elongated threshold scene (toy grid n = 32, N = 64, t' <= 4,
C_h = 100, seed 11) through the run engine in a child process, sends it SIGTERM after --after
seconds (by its process id), checks that it exited 130 with the run INTERRUPTED and its
checkpoint on disk, runs it again (it resumes from the checkpoint), runs the same run in a
fresh store without a stop, and compares the two stored results' arrays as bit patterns.
Writes benchmarks/results/studies/stop_resume.json.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
CHILD = """
import sys
sys.path[:0] = [{bench!r}, {root!r}]
from _studies_common import IB_TOY
from _studies_engine import StudyRun, execute, _install_stop_handler
run = StudyRun(solver="ib", case="elong", S=4.0, C_h=100.0, kind="sto", seed=11, tp_end=4.0,
               M=16, rule="re", unit="ch-share", ch_delta="exact",
               settings=tuple(sorted(IB_TOY.items())))
_install_stop_handler()
try:
    rec = execute([run], sys.argv[1], workers=1, log=lambda m: None)
except KeyboardInterrupt:
    print(run.key)
    sys.exit(130)
print(run.key)
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--after", type=float, default=20.0, help="seconds before the SIGTERM")
    a = ap.parse_args(argv)
    sys.path[:0] = [str(HERE), str(HERE.parent)]
    import numpy as np

    from modes.solvers.result import SolverResult

    code = CHILD.format(bench=str(HERE), root=str(HERE.parent))
    with tempfile.TemporaryDirectory(prefix="studies-stop-") as tmp:
        a_store, b_store = Path(tmp) / "a", Path(tmp) / "b"
        p = subprocess.Popen([sys.executable, "-c", code, str(a_store)],
                             stdout=subprocess.PIPE, text=True)  # fmt: skip
        time.sleep(a.after)
        stopped_running = p.poll() is None
        os.kill(p.pid, signal.SIGTERM)
        out1, _ = p.communicate()
        rc1 = p.returncode
        key = out1.strip().splitlines()[-1]
        recs = [json.loads(line) for line in (a_store / "runs.jsonl").read_text().splitlines()]
        ck = (a_store / f"{key}.ck.npz").exists()
        r2 = subprocess.run([sys.executable, "-c", code, str(a_store)], capture_output=True,
                            text=True)  # fmt: skip
        r3 = subprocess.run([sys.executable, "-c", code, str(b_store)], capture_output=True,
                            text=True)  # fmt: skip
        ra, rb = SolverResult.load(a_store / key), SolverResult.load(b_store / key)
        keys = ("t", "p", "sigma", "chi", "delta", "reversal_times", "x", "y")
        same = {k: bool(np.array_equal(np.asarray(getattr(ra, k)).view(np.int64),
                                       np.asarray(getattr(rb, k)).view(np.int64)))
                for k in keys}  # fmt: skip
        report = {
            "command": "python benchmarks/studies_stop_resume.py "
            + " ".join(argv if argv is not None else sys.argv[1:]),
            "sigterm_after_s": a.after, "was_running_at_sigterm": stopped_running,
            "exit_code_stopped": rc1, "first_record_status": recs[0]["status"],
            "first_record_message": recs[0]["message"], "checkpoint_kept": ck,
            "exit_code_resumed": r2.returncode, "exit_code_unstopped": r3.returncode,
            "status_resumed": ra.status.name, "status_unstopped": rb.status.name,
            "n_saves": len(ra.t), "bit_identical": same, "load_average": list(os.getloadavg()),
        }  # fmt: skip
    path = HERE / "results" / "studies" / "stop_resume.json"
    path.write_text(json.dumps(report, indent=1))
    print(json.dumps(report, indent=1))
    ok = rc1 == 130 and ck and all(same.values()) and stopped_running
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
