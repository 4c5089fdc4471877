# SPDX-License-Identifier: GPL-3.0-or-later
"""Warm solves of this tree against another revision, interleaved on the same machine.

    python tools/bench_against.py REV [--rounds 3] [--repeats 5]

Checks ``REV`` out into a temporary git worktree and runs the warm-solve table of
``python -m solver_core bench`` (10 x 256, circle-ellipse and articulated, BV² and H²) in
fresh processes, alternating the two trees ``--rounds`` times, so that both see the same
machine load. Prints, per case, the median seconds of each tree, their ratio, and the
iterations and energies (which do not depend on the load). These 2-core machines are noisy:
a timing compared across days is not a comparison; this is.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = textwrap.dedent(
    """
    import json, statistics, sys, time
    from solver_core import _shapes, geodesic
    repeats = int(sys.argv[1])
    rows = []
    for pair in ("circle-ellipse", "articulated"):
        source, target = (make() for make in _shapes.PAIRS[pair])
        for metric in ("bv2", "h2"):
            result = geodesic(source, target, metric=metric)  # compile
            times = []
            for _ in range(repeats):
                started = time.perf_counter()
                result = geodesic(source, target, metric=metric)
                times.append(time.perf_counter() - started)
            rows.append({"case": f"{pair} {metric}", "seconds": statistics.median(times),
                         "iterations": result.iterations, "energy": result.energy})
    print(json.dumps(rows))
    """
)


def _run(tree: Path, repeats: int) -> list[dict]:
    output = subprocess.run(
        [sys.executable, "-c", _CHILD, str(repeats)],
        cwd=tree,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return json.loads(output.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("revision", help="the git revision to compare against")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        other = Path(scratch) / "other"
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(other), args.revision],
            cwd=ROOT,
            check=True,
            capture_output=True,
        )
        try:
            runs: dict[str, list[list[dict]]] = {"this": [], "other": []}
            for _ in range(args.rounds):
                runs["other"].append(_run(other, args.repeats))
                runs["this"].append(_run(ROOT, args.repeats))
        finally:
            subprocess.run(
                ["git", "worktree", "remove", "--force", str(other)], cwd=ROOT, check=True
            )
    print(f"| case | {args.revision} (s) | this tree (s) | ratio | iterations | energy |")
    print("|---|---|---|---|---|---|")
    for index, row in enumerate(runs["this"][0]):
        mine = statistics.median(run[index]["seconds"] for run in runs["this"])
        theirs = statistics.median(run[index]["seconds"] for run in runs["other"])
        before = runs["other"][0][index]
        print(
            f"| {row['case']} | {theirs:.3f} | {mine:.3f} | {mine / theirs:.2f} | "
            f"{before['iterations']} → {row['iterations']} | "
            f"{before['energy']:.4f} → {row['energy']:.4f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
