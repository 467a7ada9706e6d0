"""Which settings of a run differ from those its checkpoint was written with (issue 21).

Both solvers refuse to resume a checkpoint under other settings (`modes.solve`,
`ibcheck.solve`); this names every differing field, a dotted key into the settings (seed, dt,
method, scene.M, scene.flow.chi, ...) with both values, so that the refusal is one line
that says what to change. Imports nothing heavy.
"""

from __future__ import annotations

from typing import Any


def _flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and k != "seed":
            out.update(_flat(v, key + "."))
        else:
            out[key] = v
    return out


def _show(key: str, v: Any) -> str:
    if key == "seed" and isinstance(v, dict):  # modes: {"entropy": ..., "spawn_key": [...]}
        return str(v["entropy"]) if not v.get("spawn_key") else f"{v['entropy']}/{v['spawn_key']}"
    if v is None and key == "seed":
        return "not recorded"
    return repr(v)


def checkpoint_differences(theirs: dict[str, Any], mine: dict[str, Any]) -> list[str]:
    """Each setting whose value differs between a checkpoint's settings (theirs) and a run's
    (mine), as "key = the checkpoint's value (this run: its value)", sorted by key."""
    a, b = _flat(theirs), _flat(mine)
    return [f"{k} = {_show(k, a.get(k))} (this run: {_show(k, b.get(k))})"
            for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]  # fmt: skip
