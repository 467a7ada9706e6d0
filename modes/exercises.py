"""Answer checks for the exercises of the teaching notebooks (notebooks/*.ipynb).

Each exercise cell sets a variable to `...` (not attempted); the hidden cell after it calls
`check`, which prints "not attempted" for `...`, "correct" when the answer matches the expected
value within the stated tolerance, and raises AssertionError (shown in the notebook) when it
does not. The expected values are computed in the hidden cells from theory or from the run
itself, not by the function the exercise asks the reader to reproduce. The reference
solutions the test suite runs are stored encoded (`encode_solution`), not as readable text.
"""

from __future__ import annotations

import base64
import zlib
from typing import Any

import numpy as np

#: the key of an exercise cell's metadata that holds its reference solution, encoded
SOLUTION_KEY = "solution_encoded"


def encode_solution(source: str) -> str:
    """A reference solution as stored in the notebook (metadata exercise.solution_encoded):
    zlib-compressed, base64 text, so that reading the .ipynb does not show the answer (a
    spoiler guard, not a secret: `decode_solution` reverses it; issue 21)."""
    return base64.b64encode(zlib.compress(source.encode("utf-8"), 9)).decode("ascii")


def decode_solution(encoded: str) -> str:
    """The source of a solution stored by `encode_solution` (used by tests/test_notebooks.py
    to run every notebook with its solutions)."""
    return zlib.decompress(base64.b64decode(encoded.encode("ascii"))).decode("utf-8")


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
