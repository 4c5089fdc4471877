# SPDX-License-Identifier: GPL-3.0-or-later
"""Benchmarks of the solver (``python -m solver_core bench``); never run by the tests.

Every number is a median over repeated warm runs in this process, next to its baseline in
the same run, because these machines are noisy. Cold-start and memory figures come from
fresh child processes, one per configuration.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from . import _shapes

_CHILD = textwrap.dedent(
    """
    import json, resource, sys, time
    started = time.perf_counter()
    import jax
    from solver_core import _shapes, enable_compilation_cache, geodesic
    config = json.loads(sys.argv[1])
    if config.get("cache"):
        enable_compilation_cache(config["cache"])
    source, target = (make() for make in _shapes.PAIRS[config["pair"]])
    t = time.perf_counter()
    result = geodesic(source, target, **config["options"])
    solve = time.perf_counter() - t
    print(json.dumps({"solve": solve, "process": time.perf_counter() - started,
                      "iterations": result.iterations,
                      "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
    """
)


def _child(pair: str, options: dict, cache: str | None = None) -> dict:
    root = Path(__file__).resolve().parents[1]
    config = json.dumps({"pair": pair, "options": options, "cache": cache})
    output = subprocess.run(
        [sys.executable, "-c", _CHILD, config],
        cwd=root,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return json.loads(output.strip().splitlines()[-1])


def _median_solve(pair: str, repeats: int, **options) -> tuple[float, object]:
    from ._solver import geodesic

    source, target = (make() for make in _shapes.PAIRS[pair])
    result = geodesic(source, target, **options)  # warm-up: compile
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        result = geodesic(source, target, **options)
        times.append(time.perf_counter() - started)
    return statistics.median(times), result


def run(repeats: int = 5, quick: bool = False) -> dict:
    """Run every benchmark and return the numbers (also printed as Markdown tables)."""
    report: dict = {"repeats": repeats}

    print(f"## Warm solves at 10 x 256 (median of {repeats})\n")
    print("| pair | metric | seconds | iterations | energy | converged |")
    print("|---|---|---|---|---|---|")
    warm = []
    for pair in ("circle-ellipse", "articulated"):
        for metric in ("bv2", "h2"):
            seconds, result = _median_solve(pair, repeats, metric=metric)
            row = {
                "pair": pair,
                "metric": metric,
                "seconds": seconds,
                "iterations": result.iterations,
                "energy": result.energy,
                "converged": result.converged,
            }
            warm.append(row)
            print(
                f"| {pair} | {metric} | {seconds:.3f} | {result.iterations} | "
                f"{result.energy:.4f} | {result.converged} |"
            )
    report["warm"] = warm

    print("\n## The paper's gradient descent against L-BFGS (H², circle-ellipse, 10 x 64)\n")
    small = {"metric": "h2", "points": 64}
    lbfgs_seconds, lbfgs = _median_solve("circle-ellipse", repeats, **small)
    gd_limit = 500 if quick else 3000
    gd_seconds, gd = _median_solve(
        "circle-ellipse",
        1,
        method="gd",
        max_iterations=gd_limit,
        relax_iterations=gd_limit,
        **small,
    )
    report["gd_vs_lbfgs"] = {
        "lbfgs": {"seconds": lbfgs_seconds, "iterations": lbfgs.iterations, "energy": lbfgs.energy},
        "gd": {"seconds": gd_seconds, "iterations": gd.iterations, "energy": gd.energy},
    }
    print("| method | seconds | iterations | energy |")
    print("|---|---|---|---|")
    print(f"| L-BFGS | {lbfgs_seconds:.3f} | {lbfgs.iterations} | {lbfgs.energy:.5f} |")
    print(f"| gradient descent | {gd_seconds:.3f} | {gd.iterations} | {gd.energy:.5f} |")

    print("\n## First call in a fresh process (circle-ellipse, BV², 10 x 256)\n")
    with tempfile.TemporaryDirectory() as cache:
        cold = _child("circle-ellipse", {"metric": "bv2"})
        _child("circle-ellipse", {"metric": "bv2"}, cache=cache)  # fills the cache
        cached = _child("circle-ellipse", {"metric": "bv2"}, cache=cache)
    report["first_call"] = {"no_cache": cold, "persistent_cache": cached}
    print("| compilation cache | first solve (s) | whole process (s) |")
    print("|---|---|---|")
    print(f"| none | {cold['solve']:.2f} | {cold['process']:.2f} |")
    print(f"| persistent, warm | {cached['solve']:.2f} | {cached['process']:.2f} |")

    print("\n## Scaling: 20 iterations per stage, in a fresh process each\n")
    print("| N | n | solve incl. compile (s) | iterations | peak memory (MiB) |")
    print("|---|---|---|---|---|")
    scaling = []
    sizes = (64, 256) if quick else (64, 256, 1024, 4096)
    for steps in (10, 32):
        for points in sizes:
            row = _child(
                "circle-ellipse",
                {
                    "metric": "h2",
                    "steps": steps,
                    "points": points,
                    "max_iterations": 20,
                    "relax_iterations": 20,
                },
            )
            row.update(steps=steps, points=points)
            scaling.append(row)
            print(
                f"| {steps} | {points} | {row['solve']:.2f} | {row['iterations']} | "
                f"{row['peak_mib']:.0f} |"
            )
    report["scaling"] = scaling
    return report
