"""Run the symbolic checks of docs/model.md (docs/derivations/check_linear_theory.py).

sympy is a docs-only dependency: the whole module is skipped when it is missing.
"""

import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("sympy")

_SCRIPT = Path(__file__).resolve().parents[1] / "docs" / "derivations" / "check_linear_theory.py"


def _load():
    spec = importlib.util.spec_from_file_location("check_linear_theory", _SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_MOD = _load()


@pytest.mark.parametrize("check", _MOD.CHECKS, ids=lambda f: f.__name__)
def test_derivation(check):
    detail = check()
    assert isinstance(detail, str) and detail
