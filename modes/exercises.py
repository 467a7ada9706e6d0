"""Answer checks for the exercises of the teaching notebooks (notebooks/*.ipynb).

Each exercise cell sets a variable to `...` (not attempted); the hidden cell after it calls
`check`, which prints "not attempted" for `...`, "correct" when the answer matches the expected
value within the stated tolerance, and raises AssertionError (shown in the notebook) when it
does not. The expected values are computed in the hidden cells from theory or from the run
itself, not by the function the exercise asks the reader to reproduce.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def check(name: str, answer: Any, expected: Any, rtol: float = 1e-2, atol: float = 0.0) -> bool:
    """Compare `answer` with `expected` (numbers or arrays, |a - e| <= atol + rtol |e|
    elementwise, same shape). Returns False (and prints a hint) for an unanswered `...`, True
    (and prints "correct") for a match; raises AssertionError for a wrong answer."""
    if not isinstance(name, str):
        raise TypeError(f"name must be a str, got {type(name).__name__}")
    if rtol < 0 or atol < 0:
        raise ValueError(f"rtol and atol must be >= 0, got rtol={rtol}, atol={atol}")
    if answer is Ellipsis:
        print(f"exercise {name}: not attempted yet (replace ... with your answer, run both cells)")
        return False
    a = np.asarray(answer, dtype=float)
    e = np.asarray(expected, dtype=float)
    if a.shape != e.shape:
        raise AssertionError(f"exercise {name}: expected shape {e.shape}, got {a.shape}")
    if not np.all(np.abs(a - e) <= atol + rtol * np.abs(e)):
        raise AssertionError(
            f"exercise {name}: {np.round(a, 6)} is not the expected value within rtol {rtol:g}"
            + (f", atol {atol:g}" if atol else "")
            + "; try again"
        )
    print(f"exercise {name}: correct")
    return True
