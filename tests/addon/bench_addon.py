# SPDX-License-Identifier: GPL-3.0-or-later
"""Add-on timings on the real bpy module, for docs/benchmarks.md ("Add-on" and "Rendering"):
a benchmark, not a test.

    .venv/bin/python tests/addon/bench_addon.py [--steps 10] [--points 256] [--repeat 5]
    .venv/bin/python tests/addon/bench_addon.py --render [--repeat 3]

It lives beside the add-on tests' bpy support (``addon_env``, ``curve_helpers``), as the one
benchmark that drives ``bpy``; pytest does not collect it.

Prints, as JSON: enabling the add-on (median over repeats, in this process after a first
enable, and in a fresh process), the first solve (JAX import and compilation included), the
first solve of a later session (a fresh process whose compilation cache the first filled), the
warm operator call from call to baked object, its solve time as the solver reports it, the
same call with only the frame range changed (what the Redo panel runs: it reuses the solve),
and the bake alone (``bake_plan`` on the solved result: median).

With ``--render``: a 48-frame morph (circle → star, 9 steps × 96 points) rendered with
Workbench at 512² into PNG frames plus its 8-tile contact sheet, each repeat into a fresh
folder (median, min and max over the repeats), then the same with the path figure and with
the MP4 added; printed as markdown table rows for ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

# The add-on tests' helpers, beside this file: the scratch user folder and the test curves.
sys.path.insert(0, str(Path(__file__).resolve().parent))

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
    # The first run also writes the .pyc files; report the later ones, as a user's restart.
    return statistics.median(_seconds_in_fresh_processes(script)[1:])


def _seconds_in_fresh_processes(script: str, runs: int = 3) -> list[float]:
    """What ``script`` prints last, run ``runs`` times in fresh processes of the scratch
    user folder (the same extension and ``jax_cache`` as this process's)."""
    env = {**os.environ, "BLENDER_USER_RESOURCES": str(addon_env.USER_RESOURCES)}
    seconds = []
    for _ in range(runs):
        output = subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
        ).stdout
        seconds.append(float(output.strip().splitlines()[-1]))
    return seconds


def _later_session_first_call_seconds(options: dict) -> float:
    """The first click of a new session whose compilation cache an earlier one filled.

    A fresh process with the same user folder (so the same ``jax_cache``), as a user's next
    Blender session or the next render-farm job: median of three.
    """
    script = textwrap.dedent(
        f"""
        import sys, time, bpy
        sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})
        from curve_helpers import make_bezier_circle, make_poly, star
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.preferences.addon_enable(module={addon_env.MODULE!r})
        make_bezier_circle("Circle")
        make_poly("Star", star(), location=(3.0, 0.0, 0.0))
        start = time.perf_counter()
        bpy.ops.curve_morph.geodesic_morph(**{options!r})
        print(time.perf_counter() - start)
        """
    )
    return statistics.median(_seconds_in_fresh_processes(script))


def _render_benchmark(repeat: int) -> None:
    """The render rows of ``docs/benchmarks.md`` (see the module docstring)."""
    package = addon_env.enable()
    render = package.addon.render
    make_bezier_circle("Circle")
    source = bpy.data.objects["Circle"]
    target = make_poly("Star", star(), location=(3.0, 0.0, 0.0))
    source.data.dimensions = target.data.dimensions = "2D"
    source.data.fill_mode = target.data.fill_mode = "BOTH"
    bpy.ops.curve_morph.geodesic_morph(
        source="Circle", target="Star", steps=9, points=96, use_scene_frame_range=False,
        frame_start=1, frame_end=48,
    )  # fmt: skip
    morph = bpy.data.objects["Circle → Star"]
    cases = (
        ("48 frames 512² PNG + contact sheet", {"path_figure": False}),
        ("the same + path figure", {"path_figure": True}),
        ("the same + path figure + MP4", {"path_figure": True, "movie": True}),
    )
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for label, extra in cases:
            seconds = []
            for index in range(repeat):
                options = render.RenderOptions(
                    directory=Path(scratch) / f"{len(rows)}_{index}", width=512, height=512,
                    sheet_tiles=8, **extra,
                )  # fmt: skip
                start = time.perf_counter()
                render.render_morph(bpy.context, morph, options)
                seconds.append(time.perf_counter() - start)
            rows.append(
                f"| {label} | {statistics.median(seconds):.2f} s | {min(seconds):.2f} s | "
                f"{max(seconds):.2f} s |"
            )
    addon_env.disable()
    print(f"| Workbench render (median of {repeat}) | median | min | max |")
    print("|---|---|---|---|")
    print("\n".join(rows))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--points", type=int, default=256)
    parser.add_argument("--repeat", type=int, default=None, help="default: 5 (--render: 3)")
    parser.add_argument("--render", action="store_true", help="time the render instead")
    args = parser.parse_args()
    if args.render:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        _render_benchmark(args.repeat or 3)
        return
    args.repeat = args.repeat or 5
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

    # The same curves and settings again: forget the first call's result, which the add-on
    # would otherwise reuse, so that this times a solve.
    package.addon.jobs.forget_recent_solves()
    start = time.perf_counter()
    bpy.ops.curve_morph.geodesic_morph(**options)
    report["warm_call_seconds"] = time.perf_counter() - start
    record = bpy.data.objects["Circle → Star"].curve_morph
    report["warm_solve_seconds"] = record.seconds
    report["warm_iterations"] = record.iterations
    # A change to the bake alone, as in the Redo panel: the add-on reuses the solve.
    start = time.perf_counter()
    bpy.ops.curve_morph.geodesic_morph(**options, use_scene_frame_range=False, frame_end=120)
    report["rebake_call_seconds"] = time.perf_counter() - start
    report["later_session_first_call_seconds"] = _later_session_first_call_seconds(options)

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
