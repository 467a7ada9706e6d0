"""Checkpoints and Ctrl-C of a kernel run: `Interrupt` turns SIGINT into a request that the
chunk loop (modes/driver.py `run_chunks`) acts on between two chunks; `write_checkpoint` /
`read_checkpoint` store and restore the whole state of a run (one .npz without pickles, the
settings it was written with, the noise generator's state), so a resumed run continues bit for
bit (docs/numerics.md 5; tests/test_interrupts.py)."""

from __future__ import annotations

import json
import os
import signal
import threading
from pathlib import Path
from typing import Any

import numpy as np

from modes.resume_check import checkpoint_differences

CHECKPOINT_FORMAT = "vesicle-modes checkpoint v1"


class Interrupt:
    """Ctrl-C (SIGINT) as a request: the handler only sets `requested`, and the chunk loop
    (`run_chunks`) stops at the end of the current chunk, so the state and the saved arrays are
    consistent. A second Ctrl-C raises KeyboardInterrupt at once. Only in the main thread
    (signals cannot be handled elsewhere); nested uses share the outermost handler."""

    active: Interrupt | None = None

    def __init__(self) -> None:
        self.requested = False
        self._old: Any = None
        self._installed = False

    def __enter__(self) -> Interrupt:
        if Interrupt.active is not None:
            return Interrupt.active
        if threading.current_thread() is threading.main_thread():
            self._old = signal.getsignal(signal.SIGINT)
            signal.signal(signal.SIGINT, self._handler)
            self._installed = True
            Interrupt.active = self
        return self

    def _handler(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc: Any) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._old)
            Interrupt.active = None
            self._installed = False


def write_checkpoint(
    path: str | Path,
    settings: dict[str, Any],
    n_done: int,
    isave: int,
    nrev: int,
    p: np.ndarray,
    st: np.ndarray,
    rev: np.ndarray,
    saves: dict[str, np.ndarray],
    rng: np.random.Generator | None,
) -> None:
    """The whole state of a kernel run after n_done steps, as one .npz without pickles,
    written to a temporary file and renamed (a kill never leaves a half-written checkpoint)."""
    meta = {"format": CHECKPOINT_FORMAT, "settings": settings, "n_done": n_done,
            "isave": isave, "nrev": nrev,
            "rng_state": rng.bit_generator.state if rng is not None else None}  # fmt: skip
    arrays = {f"save_{k}": v[:isave] for k, v in saves.items()}
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, p=p, st=st, rev=rev[: min(nrev, rev.shape[0])],
                 meta_json=np.array(json.dumps(meta, default=_json_num)), **arrays)  # fmt: skip
    os.replace(tmp, path)


def _json_num(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"cannot store {type(x).__name__} in a checkpoint")


def read_checkpoint_meta(path: str | Path) -> dict[str, Any]:
    """The metadata of a modes checkpoint; ValueError (one line) if `path` is not one."""
    import zipfile

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"resume_from: {str(path)!r} does not exist or is not a file")
    if not zipfile.is_zipfile(p):
        raise ValueError(f"resume_from: {str(path)!r} is not a modes checkpoint (.npz)")
    try:
        with np.load(p, allow_pickle=False) as z:
            meta = json.loads(str(z["meta_json"]))
    except (KeyError, ValueError, OSError) as e:
        raise ValueError(f"resume_from: {str(path)!r} is not a modes checkpoint ({e})") from None
    if not isinstance(meta, dict) or meta.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"resume_from: {str(path)!r} is not a modes checkpoint")
    return meta


def read_checkpoint(
    path: str | Path,
    settings: dict[str, Any],
    p: np.ndarray,
    st: np.ndarray,
    rev: np.ndarray,
    saves: dict[str, np.ndarray],
    rng: np.random.Generator | None,
) -> tuple[int, int, int]:
    """Fill the run's state from checkpoint `path` (refused unless it was written by a run of
    the same scene and settings). Returns (first step, isave, nrev)."""
    meta = read_checkpoint_meta(path)
    mine = json.loads(json.dumps(settings, default=_json_num))
    theirs = meta["settings"]
    diff = checkpoint_differences(theirs, mine)  # modes/resume_check.py
    if diff:
        raise ValueError(
            "resume_from: the checkpoint was written with other settings: "
            + "; ".join(diff)
            + " (resume with the checkpoint's values)"
        )
    with np.load(path, allow_pickle=False) as z:
        p[:] = z["p"]
        st[:] = z["st"]
        r = z["rev"]
        rev[: r.shape[0]] = r
        for k, v in saves.items():
            a = z[f"save_{k}"]
            v[: a.shape[0]] = a
    if rng is not None:
        rng.bit_generator.state = meta["rng_state"]
    return int(meta["n_done"]), int(meta["isave"]), int(meta["nrev"])


def seed_record(ss: np.random.SeedSequence) -> dict[str, Any]:
    """What a checkpoint stores of the noise seed (an int seed is its entropy)."""
    return {"entropy": ss.entropy, "spawn_key": [int(k) for k in ss.spawn_key]}
