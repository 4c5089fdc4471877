# SPDX-License-Identifier: GPL-3.0-or-later
"""Whether a geodesic crosses after each stage of its first branch, on the quality suite.

    .venv/bin/python benchmarks/stage_crossings.py [--metrics bv2 h2] [--pairs NAME ...]

For every pair of ``benchmarks/suite.py`` and metric, solves at the defaults (10 × 256)
without the self-avoiding branch and, at the end of each stage, asks whether some frame of
the path (a key, or a blend between neighbouring keys at any ``s``) crosses itself. The solver
skips the first branch's sliding stage when the path crosses with its ends fixed
(docs/method.md, "Self-avoidance"): this prints the table that decision rests on, a row per
pair and metric, and a last line counting the pairs where the answer after the fixed ends
differs from the answer after the slide.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from provenance import report_header  # noqa: E402
from suite import SUITE  # noqa: E402

from solver_core import GeodesicSolver, SolverOptions  # noqa: E402


def stage_crossings(source, target, metric: str) -> dict[str, bool]:
    """Stage name → whether the path crosses at that stage's end (no self-avoidance)."""
    solver = GeodesicSolver(SolverOptions.create(metric=metric, self_avoid=False))
    state = solver.init(source, target)
    ends = {}
    while not solver.terminate(state):
        stage = state.stage_index
        name = state.stages[stage].name
        state = solver.step(state)
        if state.stage_index != stage or solver.terminate(state):
            # The current path, as a result (before the solve ends, a cancelled one's).
            result = solver.postprocess(state)
            ends[name] = bool(np.any(result.crossings) or np.any(result.blend_crossings))
    return ends


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--metrics", nargs="+", choices=("bv2", "h2"), default=["bv2", "h2"])
    parser.add_argument("--pairs", nargs="+", choices=sorted(SUITE), metavar="NAME")
    args = parser.parse_args(argv)
    print(json.dumps(report_header()))
    print("\n| pair | metric | crosses after each stage |\n|---|---|---|")
    differ = total = 0
    for pair in args.pairs or list(SUITE):
        source, target = (make() for make in SUITE[pair])
        for metric in args.metrics:
            ends = stage_crossings(source, target, metric)
            cells = ", ".join(f"{name}: {'yes' if cross else 'no'}" for name, cross in ends.items())
            print(f"| {pair} | {metric} | {cells} |", flush=True)
            total += 1
            differ += ends["exact ends"] != list(ends.values())[-1]
    print(f"\nfixed ends and slide disagree on {differ} of {total}")


if __name__ == "__main__":
    main()
