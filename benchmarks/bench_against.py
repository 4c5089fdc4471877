# SPDX-License-Identifier: GPL-3.0-or-later
"""Warm solves of this tree against another revision, interleaved on the same machine.

    python benchmarks/bench_against.py REV [--rounds 3] [--repeats 5] [--pairs P,Q] [--metrics M]
    python benchmarks/bench_against.py REV [--evaluation | --relaxed | --exact]

Checks ``REV`` out into a temporary git worktree and runs the warm-solve table of
``python -m solver_core bench`` (10 x 256, circle-ellipse and articulated, BV² and H², or
the ``--pairs`` and ``--metrics`` given) in fresh processes, alternating the two trees
``--rounds`` times, so that both see the same machine load. Prints, per case, the median
seconds of each tree, their ratio, and the iterations and energies (which do not depend on
the load). These 2-core machines are noisy: a timing compared across days is not a
comparison; this is.

With ``--evaluation`` it runs the bench's "Cost of one value-and-gradient" table instead (the
whole objective, the kernel fidelity and the path energy, each a jitted value and gradient at
10 x 256, ``max(repeats, 20)`` timings each): milliseconds instead of seconds, so a change to
one part of the objective shows above the noise that whole solves add.

With ``--relaxed`` both versions run in this one process: ``REV``'s ``solver_core`` is copied
in as a package of another name, and the two take turns (``--repeats`` times each, per pair
and metric; ``--rounds`` is not used) at the step machine's first step from a fresh start:
one chunk of 50 iterations of the first stage (the relaxed one, where the kernel fidelity is).
``--exact`` does the same for the first chunk (100 iterations, or fewer where the stage
converges sooner) of the sliding end's stage (exact ends, no kernel; each version's own solve
run up to it, untimed), where cornered pairs spend most of their iterations. These two are
the least noisy: the machine's drift between processes does not enter.
"""

from __future__ import annotations

import argparse
import importlib
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = textwrap.dedent(
    """
    import json, statistics, sys, time
    from solver_core import _shapes, geodesic
    repeats = int(sys.argv[1])
    pairs, metrics = sys.argv[2].split(","), sys.argv[3].split(",")
    rows = []
    for pair in pairs:
        source, target = (make() for make in _shapes.PAIRS[pair])
        for metric in metrics:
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

_EVALUATION_CHILD = textwrap.dedent(
    """
    import contextlib, importlib.util, io, json, pathlib, sys
    # The solver's bench, in benchmarks/ (or, in older revisions, inside the package).
    path = pathlib.Path("benchmarks/solver_bench.py")
    if path.is_file():
        spec = importlib.util.spec_from_file_location("solver_bench", path)
        bench = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(bench)
    else:
        from solver_core import _bench as bench
    with contextlib.redirect_stdout(io.StringIO()):  # the bench prints its own table
        rows = bench._evaluation_cost(int(sys.argv[1]))
    print(json.dumps([{"case": f"{metric} {part}", "milliseconds": value}
                      for metric, parts in rows.items() for part, value in parts.items()]))
    """
)


def _run(tree: Path, repeats: int, child: str = _CHILD, cases: tuple[str, str] = ()) -> list[dict]:
    done = subprocess.run(
        [sys.executable, "-c", child, str(repeats), *cases],
        cwd=tree,
        capture_output=True,
        text=True,
    )
    if done.returncode:
        sys.stderr.write(done.stderr)
        raise SystemExit(f"the benchmark failed in {tree} (its error above)")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("revision", help="the git revision to compare against")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--pairs",
        default="circle-ellipse,articulated",
        help="whole solves: the pairs of solver_core._shapes.PAIRS, comma-separated",
    )
    parser.add_argument("--metrics", default="bv2,h2", help="whole solves: the metrics")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--evaluation", action="store_true", help="time one value and gradient, by part"
    )
    mode.add_argument(
        "--relaxed", action="store_true", help="time relaxed-stage iterations in one process"
    )
    mode.add_argument(
        "--exact", action="store_true", help="time sliding-end iterations in one process"
    )
    args = parser.parse_args()
    child = _EVALUATION_CHILD if args.evaluation else _CHILD
    with tempfile.TemporaryDirectory() as scratch:
        other = Path(scratch) / "other"
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(other), args.revision],
            cwd=ROOT,
            check=True,
            capture_output=True,
        )
        try:
            if args.relaxed or args.exact:
                stage = "relaxed" if args.relaxed else "slide"
                _stage_side_by_side(args.revision, other, Path(scratch), args.repeats, stage)
                return 0
            runs: dict[str, list[list[dict]]] = {"this": [], "other": []}
            cases = () if args.evaluation else (args.pairs, args.metrics)
            for _ in range(args.rounds):
                runs["other"].append(_run(other, args.repeats, child, cases))
                runs["this"].append(_run(ROOT, args.repeats, child, cases))
        finally:
            subprocess.run(
                ["git", "worktree", "remove", "--force", str(other)], cwd=ROOT, check=True
            )
    if args.evaluation:
        _print_evaluation(args.revision, runs)
        return 0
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


def _print_evaluation(revision: str, runs: dict[str, list[list[dict]]]) -> None:
    print(f"| value and gradient | {revision} (ms) | this tree (ms) | ratio |")
    print("|---|---|---|---|")

    # Rows are paired by name: the two trees' benches need not list the same parts.
    def by_case(tree: str) -> dict[str, list[float]]:
        times: dict[str, list[float]] = {}
        for run in runs[tree]:
            for row in run:
                times.setdefault(row["case"], []).append(row["milliseconds"])
        return times

    mine, theirs = by_case("this"), by_case("other")
    for case in [case for case in mine if case in theirs]:
        after, before = statistics.median(mine[case]), statistics.median(theirs[case])
        print(f"| {case} | {before:.3f} | {after:.3f} | {after / before:.2f} |")


def _timed_chunk(solver, source, target, stage: str) -> tuple[float, int]:
    """Seconds and iterations of the first chunk of the first stage whose end is ``stage``
    (``"relaxed"``: the step machine's first step), from a fresh start; the stages before
    it run untimed."""
    state = solver.init(source, target)
    while state.stages[state.stage_index].end != stage:
        state = solver.step(state)
        if solver.terminate(state):
            raise RuntimeError(f"the solve ended before a stage with end {stage!r}")
    before = state.iterations
    started = time.perf_counter()
    state = solver.step(state)
    return time.perf_counter() - started, state.iterations - before


def _stage_side_by_side(
    revision: str, other: Path, scratch: Path, repeats: int, stage: str
) -> None:
    # The relaxed stage runs 100 iterations; the slide's chunk is longer, as its iterations
    # are cheaper and a short interval is the noisier to time.
    budget = 50 if stage == "relaxed" else 100
    copy = scratch / "packages"
    shutil.copytree(other / "solver_core", copy / "solver_core_other")
    sys.path[:0] = [str(ROOT), str(copy)]

    def module(package: str, name: str):
        return importlib.import_module(f"{package}.{name}")

    shapes = module("solver_core", "_shapes")
    name = "relaxed stage" if stage == "relaxed" else "sliding end"
    print(f"| {name}, ms per iteration | {revision} | this tree | ratio | iterations timed |")
    print("|---|---|---|---|---|")
    for pair in ("circle-ellipse", "articulated"):
        source, target = (make() for make in shapes.PAIRS[pair])
        for metric in ("bv2", "h2"):
            solvers = []
            for package in ("solver_core_other", "solver_core"):
                options = module(package, "_options").SolverOptions.create(
                    metric=metric, chunk=budget
                )
                solvers.append(module(package, "_solver").GeodesicSolver(options))
                _timed_chunk(solvers[-1], source, target, stage)  # compile
            # Milliseconds per iteration of each chunk: a chunk that converges early (the
            # smooth H² pair's slide) runs fewer than the budget, and the versions may differ.
            times: list[list[float]] = [[], []]
            counts: list[int] = [0, 0]
            for _ in range(repeats):
                for index, solver in enumerate(solvers):
                    seconds, iterations = _timed_chunk(solver, source, target, stage)
                    times[index].append(1e3 * seconds / max(iterations, 1))
                    counts[index] = iterations
            before, after = (statistics.median(own) for own in times)
            print(
                f"| {pair} {metric} | {before:.2f} | {after:.2f} | {after / before:.2f} | "
                f"{counts[0]} and {counts[1]} |"
            )


if __name__ == "__main__":
    raise SystemExit(main())
