"""The thesis's Table 3.1 (constraint drift Err vs dt, deterministic Euler and RK2) on its
quasi-circular scene. Writes benchmarks/results/table31.csv. Usage:
    python benchmarks/table31.py
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from modes.studies import table31

H = 1.746953e-7  # 1e-5 s in tau for the thesis scene (docs/model.md 1)


def main() -> None:
    frames = []
    for M, factor in [(32, 1), (128, 1), (32, 64)]:
        df = table31(M=M, h=factor * H)
        df.insert(0, "h_factor", factor)
        df.insert(0, "M", M)
        frames.append(df)
    out = pd.concat(frames, ignore_index=True)
    path = Path(__file__).parent / "results" / "table31.csv"
    path.parent.mkdir(exist_ok=True)
    out.to_csv(path, index=False)
    print(out.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
