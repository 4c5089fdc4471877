# SPDX-License-Identifier: GPL-3.0-or-later
"""Add-on timings of issue 3 §8 on the real bpy module (a benchmark, not a test).

    .venv/bin/python tests/addon/bench_addon.py [--steps 10] [--points 256] [--repeat 5]

Prints, as JSON: enabling the add-on (median over repeats, in this process after a first
enable, and in a fresh process), the first solve (JAX import and compilation included), the
warm operator call from call to baked object, its solve time as the solver reports it, and
the bake alone (``bake_plan`` on the solved result: median).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import textwrap
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))

import addon_env  # sets up the scratch user folder before bpy is imported
import bpy
from curve_helpers import make_bezier_circle, make_poly, star


def _median_seconds(function, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _fresh_process_enable_seconds() -> float:
    script = textwrap.dedent(
        f"""
        import time, bpy
        start = time.perf_counter()
        bpy.ops.preferences.addon_enable(module={addon_env.MODULE!r})
        print(time.perf_counter() - start)
        """
    )
    env = {**os.environ, "BLENDER_USER_RESOURCES": str(addon_env.USER_RESOURCES)}
    seconds = []
    for _ in range(3):
        output = subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
        ).stdout
        seconds.append(float(output.strip().splitlines()[-1]))
    # The first run also writes the .pyc files; report the later ones, as a user's restart.
    return statistics.median(seconds[1:])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--points", type=int, default=256)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    report: dict[str, object] = {"steps": args.steps, "points": args.points}

    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_env.enable()
    addon_env.disable()
    report["enable_seconds_in_process"] = _median_seconds(
        lambda: (addon_env.enable(), addon_env.disable()), args.repeat
    )
    report["enable_seconds_fresh_process"] = _fresh_process_enable_seconds()

    package = addon_env.enable()
    make_bezier_circle("Circle")
    make_poly("Star", star(), location=(3.0, 0.0, 0.0))
    options = {"source": "Circle", "target": "Star", "steps": args.steps, "points": args.points}

    start = time.perf_counter()
    bpy.ops.curve_morph.geodesic_morph(**options)
    report["first_call_seconds"] = time.perf_counter() - start

    start = time.perf_counter()
    bpy.ops.curve_morph.geodesic_morph(**options)
    report["warm_call_seconds"] = time.perf_counter() - start
    record = bpy.data.objects["Circle → Star"].curve_morph
    report["warm_solve_seconds"] = record.seconds
    report["warm_iterations"] = record.iterations

    morph, settings = package.addon.morph, package.addon.settings
    plan = morph.plan_morph(
        bpy.context,
        settings.MorphSettings(steps=args.steps, points=args.points),
        source_name="Circle",
        target_name="Star",
    )
    result = morph.solve_blocking(plan, None)
    report["bake_seconds"] = _median_seconds(lambda: morph.bake_plan(plan, result), args.repeat)
    addon_env.disable()
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
