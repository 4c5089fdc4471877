# SPDX-License-Identifier: GPL-3.0-or-later
"""Open curves at the default grid (10 × 256): the cosine-mode preconditioner against none.

    python benchmarks/open_bench.py

For three stroke pairs and both metrics, solves with ``precondition=True`` (the default: the
orthonormal DCT-II along the curves) and ``False`` (the curves' coordinates directly), and
prints each solve's status, iterations, energy and seconds (docs/method.md, "Open curves").
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver_core import geodesic  # noqa: E402

_T = np.linspace(0.0, 1.0, 200)
PAIRS = {
    "arc-line": (
        np.stack([np.cos(np.pi * (1 - _T)), np.sin(np.pi * (1 - _T))], -1),
        np.stack([2 * _T - 1, 0 * _T], -1),
    ),
    "S-wave": (
        np.stack([_T, 0.25 * np.sin(2 * np.pi * _T)], -1),
        np.stack([_T, 0.15 * np.sin(4 * np.pi * _T) + 0.1], -1),
    ),
    "line-hook": (np.stack([2 * _T - 1, 0 * _T], -1), np.stack([_T, 0.3 * _T**2], -1)),
}


def main() -> None:
    for name, (source, target) in PAIRS.items():
        for metric in ("bv2", "h2"):
            for precondition in (True, False):
                started = time.perf_counter()
                result = geodesic(
                    source, target, metric=metric, closed=False, precondition=precondition
                )
                seconds = time.perf_counter() - started
                print(
                    f"{name:10s} {metric} precondition={precondition!s:5s} "
                    f"{result.status!s:16s} iterations={result.iterations:5d} "
                    f"energy={result.energy:.6g} {seconds:.1f} s",
                    flush=True,
                )


if __name__ == "__main__":
    main()
