# SPDX-License-Identifier: GPL-3.0-or-later
"""A morph whose curves and solver settings were solved earlier in the session reuses
that solve (the Redo panel re-runs the operator for a change to the bake alone).

On the real bpy module and the real solver; the solves are counted where the operator
starts one (``SolveJob.start``), so a reused result is seen as no start at all.
"""

from __future__ import annotations

from types import SimpleNamespace

import addon_env
import bpy
import numpy as np
from curve_helpers import FAST, key_points, make_poly, square, star


def _morph(**options) -> set[str]:
    values = {**FAST, "use_scene_frame_range": False, "frame_start": 1, "frame_end": 24}
    return bpy.ops.curve_morph.geodesic_morph(**{**values, **options})


def _count_solves(extension, monkeypatch) -> list:
    jobs = extension.addon.jobs
    started = []
    start = jobs.SolveJob.start

    def counted(job):
        started.append(job.request)
        start(job)

    monkeypatch.setattr(jobs.SolveJob, "start", counted)
    return started


def _keys(ob: bpy.types.Object) -> np.ndarray:
    return np.stack([key_points(ob, i) for i in range(len(ob.data.shape_keys.key_blocks))])


def test_a_change_to_the_bake_alone_reuses_the_solve(extension, monkeypatch) -> None:
    make_poly("A", square(2.0))
    make_poly("B", star(), location=(3.0, 0.0, 0.0))
    solves = _count_solves(extension, monkeypatch)
    assert _morph(source="A", target="B", output_name="First") == {"FINISHED"}
    assert len(solves) == 1
    first = bpy.data.objects["First"]
    # A morph of the same pair replaces this one: keep what to compare against.
    first_keys = _keys(first)
    figures = ("distance", "energy", "iterations", "seconds")
    first_figures = [getattr(first.curve_morph, name) for name in figures]

    # Other frames, timing and name: the same solve, baked anew.
    options = {"frame_end": 48, "timing": "EASED", "output_name": "Again"}
    assert _morph(source="A", target="B", **options) == {"FINISHED"}
    assert len(solves) == 1
    again = bpy.data.objects["Again"]
    # The same path to the bit: the keys of both bakes are equal, as are the solve's figures.
    np.testing.assert_array_equal(_keys(again), first_keys)
    assert [getattr(again.curve_morph, name) for name in figures] == first_figures
    assert again.curve_morph.frame_end == 48

    # A solver setting, the pair's order or a curve's shape changes the solve: it runs.
    assert _morph(source="A", target="B", steps=6, output_name="Six") == {"FINISHED"}
    assert len(bpy.data.objects["Six"].data.shape_keys.key_blocks) == 7  # Basis + 6 steps
    assert _morph(source="A", target="B", swap=True, output_name="Swapped") == {"FINISHED"}
    bpy.data.objects["A"].data.splines[0].points[0].co.x += 0.25
    assert _morph(source="A", target="B", output_name="Moved") == {"FINISHED"}
    assert len(solves) == 4


def _result(path, cancelled=False):
    return SimpleNamespace(paths=(np.asarray(path, dtype=float),), cancelled=cancelled)


def test_only_usable_results_are_kept_and_only_a_few(extension) -> None:
    # A pure helper with stand-in results: what is kept, not what the solver returns.
    jobs = extension.addon.jobs
    curve = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])

    def request(steps, **more):
        return jobs.SolveRequest(source=(curve,), target=(curve,), options={"steps": steps, **more})

    jobs.remember_result(request(3), _result(np.zeros((3, 4, 2)), cancelled=True))
    bad = np.zeros((3, 4, 2))
    bad[1, 2, 0] = np.nan
    jobs.remember_result(request(4), _result(bad))
    assert jobs.recent_result(request(3)) is None and jobs.recent_result(request(4)) is None

    good = _result(np.zeros((5, 4, 2)))
    jobs.remember_result(request(5, metric="h2", points=8), good)
    # The options' order does not matter; the cache folder is not a solver option.
    same = jobs.SolveRequest(
        source=(curve.copy(),),
        target=(curve.copy(),),
        options={"points": 8, "metric": "h2", "steps": 5},
        cache_directory="/elsewhere",
    )
    assert jobs.recent_result(same) is good
    assert jobs.recent_result(request(5, metric="bv2", points=8)) is None

    # The oldest goes once more than RECENT_SOLVES are kept.
    for steps in range(6, 6 + jobs.RECENT_SOLVES):
        jobs.remember_result(request(steps), _result(np.zeros((steps, 4, 2))))
    assert jobs.recent_result(same) is None
    assert jobs.recent_result(request(6 + jobs.RECENT_SOLVES - 1)) is not None

    # Disabling the add-on lets go of them.
    addon_env.disable()
    package = addon_env.enable()
    assert package.addon.jobs.recent_result(request(6 + jobs.RECENT_SOLVES - 1)) is None
