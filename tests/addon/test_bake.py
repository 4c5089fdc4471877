# SPDX-License-Identifier: GPL-3.0-or-later
"""The operator end to end on the real bpy module and the real solver: what it bakes."""

from __future__ import annotations

import json
import math

import bpy
import numpy as np
import pytest
from curve_helpers import (
    FAST,
    distance_to_polygon,
    eval_time_keyframes,
    evaluated_points,
    fingerprint,
    key_points,
    make_poly,
    select_pair,
    snapshot,
    square,
    star,
    world,
)

# Keys and matrices are float32 in Blender: 1e-6 is rounding for shapes of size ~1-4.
ON_CURVE_ATOL = 1e-6


def _pair():
    """A filled, extruded, bevelled 2D square "A" with a material (rotated and moved), and a
    2D star "B" beside it in the same plane."""
    source = make_poly("A", square(2.0), location=(0.5, -0.25, 0.0), rotation=(0, 0, 0.3))
    source.data.fill_mode = "BOTH"
    source.data.extrude = 0.1
    source.data.bevel_depth = 0.02
    source.data.materials.append(bpy.data.materials.new("Paint"))
    target = make_poly("B", star(), location=(3.0, 0.5, 0.0), scale=(1.2, 1.2, 1.0))
    return source, target


def _morph(**options) -> set[str]:
    values = {**FAST, "use_scene_frame_range": False, "frame_start": 1, "frame_end": 24}
    return bpy.ops.curve_morph.geodesic_morph(**{**values, **options})


def test_bake_keys_ends_and_look(extension) -> None:
    source, target = _pair()
    assert _morph(source="A", target="B") == {"FINISHED"}
    ob = bpy.data.objects["A → B"]
    curve = ob.data

    (spline,) = curve.splines
    assert (spline.type, spline.use_cyclic_u, len(spline.points)) == ("POLY", True, 64)
    key = curve.shape_keys
    blocks = key.key_blocks
    assert key.use_relative is False
    assert [b.name for b in blocks] == ["Basis"] + [f"Step {i:02d}" for i in range(5)]
    assert {b.interpolation for b in blocks} == {"KEY_LINEAR"}

    # First step: the source resampled, in world space, corners kept.
    source_world = world(source, np.c_[square(2.0), np.zeros(4)])
    first = key_points(ob, 1)
    assert distance_to_polygon(first, source_world).max() < ON_CURVE_ATOL
    for corner in source_world:
        assert np.linalg.norm(first - corner, axis=1).min() < ON_CURVE_ATOL
    np.testing.assert_array_equal(key_points(ob, 0), first)
    # Last step: on the target polygon.
    target_world = world(target, np.c_[star(), np.zeros(10)])
    assert distance_to_polygon(key_points(ob, len(blocks) - 1), target_world).max() < ON_CURVE_ATOL

    # The source's look and placement.
    assert (curve.dimensions, curve.fill_mode) == ("2D", "BOTH")
    assert curve.extrude == pytest.approx(0.1) and curve.bevel_depth == pytest.approx(0.02)
    assert [m.name for m in curve.materials] == ["Paint"]
    # Setting matrix_world goes through float32 location/rotation/scale: rounding only.
    np.testing.assert_allclose(np.array(ob.matrix_world), np.array(source.matrix_world), atol=1e-6)
    assert [c.name for c in ob.users_collection] == [c.name for c in source.users_collection]

    keyframes = eval_time_keyframes(ob)
    assert keyframes == [
        (1.0, blocks[1].frame, "LINEAR"),
        (24.0, blocks[-1].frame, "LINEAR"),
    ]
    # The evaluated curve: exactly the first step at frame start, the last at frame end.
    # (Without fill, extrusion and bevel, so the evaluated mesh is the outline itself.)
    curve.fill_mode, curve.extrude, curve.bevel_depth = "NONE", 0.0, 0.0
    np.testing.assert_allclose(evaluated_points(ob, 1), first, atol=ON_CURVE_ATOL)
    last = key_points(ob, len(blocks) - 1)
    np.testing.assert_allclose(evaluated_points(ob, 24), last, atol=ON_CURVE_ATOL)
    middle = evaluated_points(ob, 12)
    assert np.abs(middle - first).max() > 0.05 and np.abs(middle - last).max() > 0.05

    record = ob.curve_morph
    assert record.is_morph and record.source == source and record.target == target
    assert (record.steps, record.points, record.metric) == (5, 64, "bv2")
    assert (record.frame_start, record.frame_end) == (1, 24)
    assert math.isfinite(record.distance) and record.distance > 0
    assert record.iterations > 0 and record.seconds > 0
    assert json.loads(record.settings_json)["max_iterations"] == FAST["max_iterations"]
    summary = json.loads(record.result_json)
    assert summary["length"] == pytest.approx(record.distance, rel=1e-6)  # float32 storage
    # FAST stops at 15 iterations: a usable morph at its iteration limit, and said so.
    assert record.status == summary["status"] == "iteration_limit" and not record.converged
    # The largest in-between's size, as the solver measured the baked path.
    area_ratio, diameter_ratio = summary["size_ratios"]
    assert record.area_ratio == pytest.approx(area_ratio, rel=1e-6)  # float32 storage
    assert record.diameter_ratio == pytest.approx(diameter_ratio, rel=1e-6)
    assert 0.5 < record.area_ratio < 2.0 and 0.5 < record.diameter_ratio < 2.0


def test_source_and_target_are_unchanged(extension) -> None:
    source, target = _pair()
    before = {name: fingerprint(bpy.data.objects[name]) for name in ("A", "B")}
    assert _morph(source="A", target="B") == {"FINISHED"}
    assert {name: fingerprint(bpy.data.objects[name]) for name in ("A", "B")} == before
    assert source.data.shape_keys is None and target.data.shape_keys is None


def test_rerun_replaces_only_its_own_morph(extension) -> None:
    _pair()
    make_poly("C", square(1.0), location=(-3.0, 0.0, 0.0))
    assert _morph(source="A", target="B") == {"FINISHED"}
    assert _morph(source="A", target="C") == {"FINISHED"}
    # A user's own object that merely looks like a morph by name.
    make_poly("A → B.001", square(0.5), location=(0.0, 4.0, 0.0))
    other = fingerprint(bpy.data.objects["A → C"])
    bystander = fingerprint(bpy.data.objects["A → B.001"])
    first = bpy.data.objects["A → B"].as_pointer()
    before = snapshot()

    assert _morph(source="A", target="B", metric="BV2", steps=5) == {"FINISHED"}
    after = snapshot()
    assert after["datablocks"] == before["datablocks"]
    assert bpy.data.objects["A → B"].as_pointer() != first
    assert fingerprint(bpy.data.objects["A → C"]) == other
    assert fingerprint(bpy.data.objects["A → B.001"]) == bystander
    pairs = [
        (ob.curve_morph.source.name, ob.curve_morph.target.name)
        for ob in bpy.data.objects
        if ob.curve_morph.is_morph
    ]
    assert sorted(pairs) == [("A", "B"), ("A", "C")]


def test_undo_restores_the_scene(extension) -> None:
    """One undo step takes the whole bake back.

    In background mode Blender does not push undo steps for operators by itself (in the UI
    the operator's UNDO flag does), so the test pushes them around the call, as a user's
    click would.
    """
    _pair()
    bpy.ops.ed.undo_push(message="before the morph")
    before = snapshot()
    assert _morph(source="A", target="B") == {"FINISHED"}
    bpy.ops.ed.undo_push(message="Geodesic Morph")
    assert "A → B" in bpy.data.objects
    bpy.ops.ed.undo()
    assert snapshot() == before
    bpy.ops.ed.redo()
    assert "A → B" in bpy.data.objects


def test_selection_and_swap(extension) -> None:
    source, target = _pair()
    select_pair(source, target)
    assert _morph() == {"FINISHED"}
    assert bpy.data.objects["A → B"].curve_morph.source == source
    select_pair(source, target)
    assert _morph(swap=True, output_name="backwards") == {"FINISHED"}
    backwards = bpy.data.objects["backwards"]
    assert (backwards.curve_morph.source, backwards.curve_morph.target) == (target, source)
    # The selection is left as the user made it.
    assert bpy.context.active_object == target
    assert sorted(o.name for o in bpy.context.selected_objects) == ["A", "B"]


def test_bezier_output_and_eased_timing(extension) -> None:
    _pair()
    assert _morph(source="A", target="B", output_type="BEZIER", timing="EASED") == {"FINISHED"}
    ob = bpy.data.objects["A → B"]
    (spline,) = ob.data.splines
    assert (spline.type, len(spline.bezier_points)) == ("BEZIER", 64)
    assert [k[2] for k in eval_time_keyframes(ob)] == ["BEZIER", "BEZIER"]
    resolution = spline.resolution_u
    # The outline only (no fill, extrusion, bevel), so the evaluated mesh is the curve.
    ob.data.fill_mode, ob.data.extrude, ob.data.bevel_depth = "NONE", 0.0, 0.0
    for frame, index in ((1, 1), (24, len(ob.data.shape_keys.key_blocks) - 1)):
        evaluated = evaluated_points(ob, frame)
        assert evaluated.shape == (64 * resolution, 3)
        # Every resolution-th evaluated point is an anchor: the step's point, exactly.
        anchors = evaluated[::resolution]
        np.testing.assert_allclose(anchors, key_points(ob, index), atol=ON_CURVE_ATOL)


def test_3d_curves_in_a_tilted_plane(extension) -> None:
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, 0.6, 0.8], [0.0, -0.8, 0.6]])
    make_poly("A", square(2.0) @ tilt[:2], dimensions="3D", location=(0, 0, 1))
    make_poly("B", (star() + np.array([3.0, 0.0])) @ tilt[:2], dimensions="3D", location=(0, 0, 1))
    assert _morph(source="A", target="B") == {"FINISHED"}
    ob = bpy.data.objects["A → B"]
    assert ob.data.dimensions == "3D"
    for index in range(1, len(ob.data.shape_keys.key_blocks)):
        points = key_points(ob, index) - [0, 0, 1]
        # Every step stays in the curves' plane.
        assert np.abs(points @ tilt[2]).max() < ON_CURVE_ATOL
