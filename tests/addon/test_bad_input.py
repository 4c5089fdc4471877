# SPDX-License-Identifier: GPL-3.0-or-later
"""Every bad input leaves the scene exactly as it was and says why.

Each case builds a scene, snapshots every datablock name and every object's data, calls the
operator (which must raise ``RuntimeError`` with the message it reported), and compares.
"""

from __future__ import annotations

import sys
from types import SimpleNamespace

import addon_env
import bpy
import numpy as np
import pytest
from curve_helpers import FAST, make_poly, select_pair, snapshot, square, star


def _pair():
    source = make_poly("A", square(2.0))
    target = make_poly("B", star(), location=(3.0, 0.0, 0.0))
    return source, target


def _nothing_selected():
    _pair()
    return {}


def _one_selected():
    source, _ = _pair()
    source.select_set(True)
    bpy.context.view_layer.objects.active = source
    return {}


def _three_selected():
    source, target = _pair()
    extra = make_poly("C", square(), location=(-3.0, 0.0, 0.0))
    select_pair(source, target)
    extra.select_set(True)
    return {}


def _non_curve():
    _pair()
    cube = bpy.data.objects.new("Cube", bpy.data.meshes.new("Cube"))
    bpy.context.scene.collection.objects.link(cube)
    select_pair(bpy.data.objects["A"], cube)
    return {}


def _empty_text():
    _pair()
    text = bpy.data.objects.new("Text", bpy.data.curves.new("Text", "FONT"))
    text.data.body = ""
    bpy.context.scene.collection.objects.link(text)
    return {"source": "Text", "target": "B"}


def _same_object():
    _pair()
    return {"source": "A", "target": "A"}


def _empty_curve():
    _pair()
    empty = bpy.data.objects.new("Empty", bpy.data.curves.new("Empty", "CURVE"))
    bpy.context.scene.collection.objects.link(empty)
    return {"source": "Empty", "target": "B"}


def _two_points():
    _pair()
    make_poly("Two", np.array([[0.0, 0.0], [1.0, 0.0]]))
    return {"source": "Two", "target": "B"}


def _open_spline_of_one_point():
    _pair()
    make_poly("Dot", np.array([[0.0, 0.0]]), cyclic=False)
    return {"source": "Dot", "target": "B"}


def _open_spline_on_one_point():
    _pair()
    ob = make_poly("Loop And Dot", square())
    spline = ob.data.splines.new("POLY")
    spline.points.add(2)
    spline.points.foreach_set("co", np.tile([5.0, 5.0, 0.0, 1.0], 3))
    spline.use_cyclic_u = False
    return {"source": "Loop And Dot", "target": "B"}


def _open_paired_with_closed():
    _pair()
    make_poly("Stroke", np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 0.0]]), cyclic=False)
    # Islands pair with islands, but a stroke only with a stroke.
    return {"source": "Stroke", "target": "B", "pairing": "0:0"}


def _crossing_splines():
    _pair()
    ob = make_poly("Crossed", square())
    spline = ob.data.splines.new("POLY")
    spline.points.add(3)
    spline.points.foreach_set("co", np.c_[square() + 0.25, np.zeros(4), np.ones(4)].ravel())
    spline.use_cyclic_u = True
    return {"source": "Crossed", "target": "B"}


def _pairing_not_pairs():
    _pair()
    return {"source": "A", "target": "B", "pairing": "0-0"}


def _pairing_out_of_range():
    _pair()
    return {"source": "A", "target": "B", "pairing": "0:0,1:-"}


def _non_planar():
    _pair()
    points = np.c_[square(), [0.0, 0.0, 0.4, 0.0]]
    make_poly("Bent", points, dimensions="3D")
    return {"source": "Bent", "target": "B"}


def _different_planes():
    _pair()
    make_poly("Tilted", star(), location=(3.0, 0.0, 0.0), rotation=(0.5, 0.0, 0.0))
    return {"source": "A", "target": "Tilted"}


def _zero_size():
    _pair()
    make_poly("Flat", square(), scale=(1.0, 0.0, 1.0))
    return {"source": "Flat", "target": "B"}


def _missing_name():
    _pair()
    return {"source": "Nope", "target": "B"}


def _only_one_name():
    _pair()
    return {"source": "A"}


def _empty_frame_range():
    _pair()
    return {
        "source": "A",
        "target": "B",
        "use_scene_frame_range": False,
        "frame_start": 10,
        "frame_end": 10,
    }


def _zero_weights():
    _pair()
    # Weights of one's own count only with the metric's own switched off, as a frame range
    # of one's own does with the scene's.
    return {"source": "A", "target": "B", "use_metric_weights": False, "weights": (0.0, 0.0, 0.0)}


CASES = {
    "nothing selected": (_nothing_selected, "nothing is selected"),
    "one selected": (_one_selected, "only one object is selected"),
    "three selected": (_three_selected, "3 objects are selected"),
    "a non-curve": (_non_curve, "'Cube' is a mesh, not a curve"),
    "an empty text": (_empty_text, "the source 'Text' is an empty text"),
    "the same object twice": (_same_object, "the same object 'A'"),
    "an empty curve": (_empty_curve, "'Empty' is an empty curve"),
    "fewer than 3 points": (_two_points, "'Two' has 2 point"),
    "an open spline of one point": (
        _open_spline_of_one_point,
        "'Dot' is an open spline of 1 point.*an open curve needs at least 2",
    ),
    "an open spline whose points coincide": (
        _open_spline_on_one_point,
        r"'Loop And Dot' \(spline 1 of 2\) is an open spline whose points all coincide",
    ),
    "an open spline paired with a closed one": (
        _open_paired_with_closed,
        "the pairing does not fit these curves: pairing entry 0 .*source curve 0 is open and "
        "target curve 0 is closed",
    ),
    "splines that cross each other": (_crossing_splines, "source curves 0 and 1 cross"),
    "a pairing that is not pairs": (_pairing_not_pairs, "pairing: '0-0' is not a source:target"),
    "a pairing that does not fit": (
        _pairing_out_of_range,
        "the pairing does not fit these curves: pairing entry 1 .* out of range",
    ),
    "a non-planar curve": (_non_planar, "'Bent' is not planar"),
    "curves in different planes": (_different_planes, "lie in different planes"),
    "zero size": (_zero_size, "'Flat' has zero size"),
    "a missing object name": (_missing_name, "no object called 'Nope'"),
    "only one name": (_only_one_name, "no target given"),
    "an empty frame range": (_empty_frame_range, "the frame range is empty"),
    "a bad solver setting": (_zero_weights, "weights are all zero"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_changes_nothing(extension, case: str) -> None:
    build, message = CASES[case]
    options = build()
    bpy.context.view_layer.update()
    before = snapshot()
    with pytest.raises(RuntimeError, match=message):
        bpy.ops.curve_morph.geodesic_morph(**FAST, **options)
    assert snapshot() == before


def _failing_solver(error: BaseException):
    def solve(source, target, progress, **options):
        raise error

    return solve


def _rejecting_solver(source, target, progress, **options):
    # The installed package's InputError, as the worker's solver raises it.
    InputError = sys.modules[addon_env.MODULE].solver_core.InputError
    raise InputError("pairing entry 1 ((1, None)): source index 1 is out of range")


def _nan_solver(source, target, progress, **options):
    path = np.full((options["steps"], options["points"], 2), np.nan)
    return SimpleNamespace(paths=(path,), cancelled=False, message="diverged")


@pytest.mark.parametrize(
    ("solve", "message"),
    [
        (_failing_solver(FloatingPointError("overflow")), r"solver failed \(FloatingPointError"),
        (_failing_solver(MemoryError()), r"solver failed \(MemoryError"),
        (_rejecting_solver, "the pairing does not fit these curves: pairing entry 1"),
        (_nan_solver, "NaN or infinite points"),
    ],
)
def test_a_solver_failure_changes_nothing(extension, monkeypatch, solve, message) -> None:
    """The worker's exception or a broken result is reported; nothing is baked."""
    monkeypatch.setattr(extension.addon.jobs, "load_solver", lambda cache_directory: solve)
    _pair()
    before = snapshot()
    with pytest.raises(RuntimeError, match=message):
        bpy.ops.curve_morph.geodesic_morph(source="A", target="B", **FAST)
    assert snapshot() == before


def test_cancel_mid_solve_changes_nothing(extension) -> None:
    """Cancelling (Esc in the UI: here the same request through the blocking loop) stops the
    real solver at its next progress report and leaves the scene as it was."""
    morph, settings = extension.addon.morph, extension.addon.settings
    _pair()
    before = snapshot()
    reports = []
    with pytest.raises(extension.addon.errors.MorphCancelled, match="cancelled"):
        morph.run_morph(
            bpy.context,
            settings.MorphSettings(**FAST),
            source_name="A",
            target_name="B",
            on_progress=reports.append,
            should_cancel=lambda: True,
        )
    assert len(reports) <= 1, "the solve went on after the cancel request"
    assert snapshot() == before


def test_a_failing_bake_removes_what_it_made_and_keeps_the_old_morph(
    extension, monkeypatch
) -> None:
    _pair()
    assert bpy.ops.curve_morph.geodesic_morph(source="A", target="B", **FAST) == {"FINISHED"}
    before = snapshot()

    def broken_record(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(extension.addon.bake, "_record", broken_record)
    with pytest.raises(RuntimeError, match=r"baking the morph failed \(OSError: disk full\)"):
        bpy.ops.curve_morph.geodesic_morph(source="A", target="B", **FAST)
    assert snapshot() == before
