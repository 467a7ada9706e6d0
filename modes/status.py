"""One status vocabulary for every solver, table and command line (docs/architecture.md).

A run of any solver (`modes`, `ibcheck`, `bicheck`, a plugin) ends with one `Status`; sweep
tables, comparison summaries and result files store its name; the command lines turn it into
their exit code through `Status.exit_code`. No other module spells a status as an integer.

The integer values are those `modes.Result` always had (0-4), so its stored results and the
bit-identity matrices keep their meaning; `ibcheck` used 2 for an interrupt, 3 for a lost shape
and 4 for an inaccurate step before this enum (`Status.from_legacy_ib` reads those files).

This module imports nothing heavy: the command lines use it before numpy is loaded.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any


class Status(IntEnum):
    """How a run ended. Only OK means the answer meets its stated tolerance."""

    #: finished, and every check the solver states (constraint drift, time-step error
    #: estimate, extraction accuracy) is within its tolerance
    OK = 0
    #: a numerical blow-up was detected (an explicit step past its stability limit, a guard on
    #: the node moves or stretches); the arrays stop at the last good save and the message
    #: names the predicted stable step
    UNSTABLE = 1
    #: the solver itself failed (a scipy integrator's failure, a linear solve that did not
    #: converge)
    FAILED = 2
    #: finished, but off its stated tolerance (the length drifted off the constraint, the
    #: local time-step error estimate exceeded its tolerance); the message says by how much
    #: and which step would meet it
    INACCURATE = 3
    #: stopped by Ctrl-C (SIGINT); the arrays stop at the last save before it and a
    #: checkpoint, where the solver writes one, resumes the run
    INTERRUPTED = 4
    #: the shape left the description the results are measured in (not star-shaped about
    #: its centroid: the polar modes p_m no longer describe it)
    SHAPE_LOST = 5
    #: not run: the solver does not accept this scene or these settings (the message names
    #: the argument), or a size limit refused it before any work
    REFUSED = 6

    @property
    def ok(self) -> bool:
        return self is Status.OK

    @property
    def label(self) -> str:
        """Lower-case name for tables and messages ("ok", "inaccurate", ...)."""
        return self.name.lower()

    @property
    def exit_code(self) -> int:
        """Exit code of a command that ended with this status: 0 OK, 2 REFUSED (bad input,
        as argparse), 130 INTERRUPTED (the shell's code for SIGINT), 1 any other."""
        return _EXIT[self]

    @classmethod
    def coerce(cls, value: Any) -> Status:
        """A Status from a Status, its integer value, or its name (any case); ValueError
        naming the value otherwise. Reads the `status` of stored results and table rows."""
        if isinstance(value, cls):
            return value
        if isinstance(value, str):
            key = value.strip().upper()
            if key in cls.__members__:
                return cls[key]
            raise ValueError(f"unknown status {value!r}; known: {[s.name for s in cls]}")
        if isinstance(value, bool):
            raise ValueError(f"status must be a Status, its value or name, got {value!r}")
        try:
            return cls(int(value))
        except (TypeError, ValueError):
            raise ValueError(f"unknown status {value!r}; known: "
                             f"{[(s.value, s.name) for s in cls]}") from None  # fmt: skip

    @classmethod
    def from_legacy_ib(cls, value: int) -> Status:
        """An `ibcheck` status stored before this enum: 0 ok, 1 unstable, 2 interrupted,
        3 shape lost, 4 inaccurate (time-step error above time_tol)."""
        return _LEGACY_IB[int(value)]


_EXIT = {
    Status.OK: 0,
    Status.UNSTABLE: 1,
    Status.FAILED: 1,
    Status.INACCURATE: 1,
    Status.INTERRUPTED: 130,
    Status.SHAPE_LOST: 1,
    Status.REFUSED: 2,
}

_LEGACY_IB = {
    0: Status.OK,
    1: Status.UNSTABLE,
    2: Status.INTERRUPTED,
    3: Status.SHAPE_LOST,
    4: Status.INACCURATE,
}

__all__ = ["Status"]
