"""docs/scene_file.md lists every key of every scene-file table: each table, marked
`<!-- fields: module.Class -->`, is compared with the dataclass fields that read it. A field
missing from the doc, a documented key the code does not have, or a documented default that
differs from the code's fails."""

from __future__ import annotations

import dataclasses
import importlib
import math
import re
import tomllib
from pathlib import Path

import pytest

from modes.flows import FLOWS
from modes.osmosis import LAWS
from modes.scene import SHAPES, InitialShape, ModelParams, Scene, SIParameters

DOC = Path(__file__).resolve().parents[1] / "docs" / "scene_file.md"
#: keys documented under an `extra.*` marker: read by Scene.from_toml / law_from_dict, not
#: dataclass fields (each is exercised below in test_extra_keys_are_read)
EXTRAS = {"extra.top": {"t_end_seconds"}, "extra.reversal": {"t0_seconds"},
          "extra.osmosis": {"kind"}}  # fmt: skip
#: table keys that are not dataclass fields: the kind selector
SELECTORS = {"kind"}


def _tables() -> dict[str, dict[str, str]]:
    """marker -> {key: default cell} for every marked table of the doc."""
    out: dict[str, dict[str, str]] = {}
    marker = None
    for line in DOC.read_text().splitlines():
        m = re.match(r"<!-- fields: (\S+) -->", line.strip())
        if m:
            marker = m.group(1)
            out[marker] = {}
            continue
        if marker is None:
            continue
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            k = re.fullmatch(r"`([^`]+)`", cells[0])
            if k:
                out[marker][k.group(1)] = cells[2] if len(cells) > 2 else ""
        elif line.strip():
            marker = None  # the table ended
    return out


def _cls(marker: str) -> type:
    mod, _, name = marker.rpartition(".")
    return getattr(importlib.import_module(mod), name)


def _init_fields(cls: type) -> dict[str, dataclasses.Field]:
    return {f.name: f for f in dataclasses.fields(cls) if f.init}


TABLES = _tables()
CLASSES = [Scene, ModelParams, InitialShape, *SHAPES.values(), *FLOWS.values(), *LAWS.values(),
           SIParameters]  # fmt: skip


def _documented(cls: type) -> set[str]:
    keys: set[str] = set()
    for marker, rows in TABLES.items():
        if not marker.startswith("extra.") and issubclass(cls, _cls(marker)):
            keys |= set(rows)
    return keys


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_every_field_is_documented(cls):
    missing = set(_init_fields(cls)) - _documented(cls)
    assert not missing, f"docs/scene_file.md lacks {sorted(missing)} of {cls.__name__}"


def test_every_documented_key_exists():
    for marker, rows in TABLES.items():
        if marker.startswith("extra."):
            assert set(rows) == EXTRAS[marker], marker
            continue
        known = set(_init_fields(_cls(marker))) | SELECTORS
        assert set(rows) <= known, (marker, sorted(set(rows) - known))
    # every class of a scene file has its own table
    for cls in CLASSES:
        assert any(_cls(m) is cls for m in TABLES if not m.startswith("extra.")), cls


def _parse_default(cell: str):
    m = re.fullmatch(r"`([^`]+)`", cell)
    if not m:
        return dataclasses.MISSING  # "—", "see ...": not a literal
    text = m.group(1)
    if text == "None":
        return None
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return dataclasses.MISSING


def test_documented_defaults_match_the_code():
    n = 0
    for marker, rows in TABLES.items():
        if marker.startswith("extra."):
            continue
        fields = _init_fields(_cls(marker))
        for key, cell in rows.items():
            doc = _parse_default(cell)
            if key not in fields or doc is dataclasses.MISSING:
                continue
            code = fields[key].default
            if code is dataclasses.MISSING:
                continue
            n += 1
            if isinstance(code, float) and isinstance(doc, float | int):
                assert math.isclose(doc, code, rel_tol=1e-5), (marker, key, doc, code)
            else:
                assert doc == code, (marker, key, doc, code)
    assert n >= 30  # the check did run over the tables


def test_extra_keys_are_read(tmp_path):
    """t_end_seconds and flow.t0_seconds (with [si]) and osmosis.kind do what the doc says."""
    p = tmp_path / "s.toml"
    p.write_text('t_end_seconds = 0.5\n[si]\nstrain_rate = 4.0\n'
                 '[flow]\nkind = "reversal"\nt0_seconds = 0.25\n[params]\npsi = 0.1\n'
                 '[osmosis]\nkind = "vanthoff"\nc_out = 2.0\nc_in0 = 1.0\n')  # fmt: skip
    sc = Scene.from_toml(str(p))
    tau = 1e-3 * math.sqrt(1.0053e-9 / math.pi) ** 3 / 1e-19  # eta_out R^3 / kappa ([si])
    assert math.isclose(sc.t_end, 0.5 / tau, rel_tol=1e-12)
    assert math.isclose(sc.flow.t0, 0.25 / tau, rel_tol=1e-12)
    assert type(sc.osmosis).__name__ == "VantHoff" and sc.osmosis.c_out == 2.0


def test_the_complete_example_loads(tmp_path):
    text = DOC.read_text().split("## A complete file", 1)[1]
    block = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    p = tmp_path / "scene.toml"
    p.write_text(block)
    sc = Scene.from_toml(str(p))
    assert sc.M == 64 and sc.shape.seed_amplitude == 1e-6 and sc.flow.t0 == 4.37e-3
