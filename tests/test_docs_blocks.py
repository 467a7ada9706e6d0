"""The python blocks of docs pages that promise to run as written (docs/choosing.md) do."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("docs/choosing.md",)


@pytest.mark.parametrize("page", PAGES)
def test_python_blocks_run(page, tmp_path):
    blocks = re.findall(r"^```python\n(.*?)^```", (ROOT / page).read_text(), re.S | re.M)
    assert blocks, page
    for i, code in enumerate(blocks):
        f = tmp_path / f"block{i}.py"
        f.write_text(code)
        p = subprocess.run([sys.executable, str(f)], cwd=tmp_path, capture_output=True,
                           text=True, timeout=600, env={"PYTHONPATH": str(ROOT),
                                                        "PATH": "/usr/bin:/bin"})  # fmt: skip
        assert p.returncode == 0, (page, i, p.stderr[-2000:])
        assert "Traceback" not in p.stderr
