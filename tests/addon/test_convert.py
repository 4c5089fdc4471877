# SPDX-License-Identifier: GPL-3.0-or-later
"""Reading Blender curves into the solver's plane (real bpy, no solve)."""

from __future__ import annotations

import math

import bpy
import numpy as np
import pytest
from curve_helpers import (
    datablock_counts,
    distance_to_segments,
    evaluated_edges,
    evaluated_points,
    fingerprint,
    make_bezier_circle,
    make_curve,
    make_poly,
    make_text,
    square,
    star,
    text_fingerprint,
)
from mathutils import Vector

# Blender stores coordinates and matrices in float32: about 1.2e-7 relative, so 1e-6 for
# shapes of size ~1-3 is rounding, not a different point.
FLOAT32_ATOL = 1e-6


def _depsgraph():
    return bpy.context.evaluated_depsgraph_get()


def test_bezier_matches_blenders_evaluation(extension) -> None:
    """Bezier splines are read exactly as Blender evaluates them (world space)."""
    ob = make_bezier_circle("Circle", radius=1.5, location=(1.0, 2.0, 0.5))
    ob.rotation_euler = (0.3, 0.0, 0.2)
    bpy.context.view_layer.update()
    outline = extension.addon.convert.read_shape(ob, "source", _depsgraph())
    blender = evaluated_points(ob, bpy.context.scene.frame_current)
    assert outline.points.shape == (4 * ob.data.splines[0].resolution_u, 3)
    np.testing.assert_allclose(outline.points, blender, atol=FLOAT32_ATOL)


def test_bezier_keeps_sharp_anchors_as_corners(extension) -> None:
    """A Bezier square with vector handles has its four anchors among the points, exactly."""
    ob = make_bezier_circle("Square", radius=1.0)
    for point in ob.data.splines[0].bezier_points:
        point.handle_left_type = point.handle_right_type = "VECTOR"
    outline = extension.addon.convert.read_shape(ob, "source", _depsgraph())
    anchors = np.array([tuple(p.co) for p in ob.data.splines[0].bezier_points])
    for anchor in anchors:
        assert np.min(np.linalg.norm(outline.points - anchor, axis=1)) < FLOAT32_ATOL
    # Between anchors the segments are straight (vector handles), so every point lies on
    # the square through the anchors.
    edges = np.roll(anchors, -1, axis=0) - anchors
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    offsets = np.einsum("ij,ij->i", normals, anchors[:, :2])
    on_edge = np.abs(outline.points[:, :2] @ normals.T - offsets).min(axis=1)
    assert on_edge.max() < FLOAT32_ATOL


def test_nurbs_matches_blenders_evaluation_and_leaves_nothing(extension) -> None:
    ob = make_poly("Nurbs", star(), spline_type="NURBS", location=(0.0, 1.0, 0.0))
    ob.data.splines[0].order_u = 3
    ob.data.splines[0].resolution_u = 6
    ob.data.fill_mode = "BOTH"
    ob.data.extrude = 0.2
    curves_before = sorted(c.name for c in bpy.data.curves)
    outline = extension.addon.convert.read_shape(ob, "source", _depsgraph())
    assert sorted(c.name for c in bpy.data.curves) == curves_before
    # The evaluated mesh of an extruded curve is a surface; its front outline is Blender's
    # tessellation of the spline, shifted by the extrusion along local Z.
    ob.data.extrude = 0.0
    ob.data.fill_mode = "NONE"
    blender = evaluated_points(ob, bpy.context.scene.frame_current)
    assert outline.points.shape == blender.shape
    np.testing.assert_allclose(outline.points, blender, atol=FLOAT32_ATOL)


def test_2d_curves_share_their_local_xy_plane(extension) -> None:
    """Two 2D curves in one tilted plane map to 2D and back to the same world points."""
    rotation = (math.radians(35), math.radians(-20), math.radians(10))
    source = make_poly("S", square(2.0), location=(1, 2, 3), rotation=rotation)
    target = make_poly("T", star(), location=(1, 2, 3), rotation=rotation, scale=(2, 1, 1))
    # In the source's plane: a point of its local XY.
    target.location = source.matrix_world @ Vector((3.0, 0.5, 0.0))
    bpy.context.view_layer.update()
    convert, geometry = extension.addon.convert, extension.addon.geometry
    a, b = (
        convert.read_shape(source, "source", _depsgraph()),
        convert.read_shape(target, "target", _depsgraph()),
    )
    plane = geometry.shared_plane(a, b)
    np.testing.assert_allclose(plane.from_plane(plane.to_plane(a.points)), a.points, atol=1e-9)
    np.testing.assert_allclose(plane.from_plane(plane.to_plane(b.points)), b.points, atol=1e-6)
    normal_z = np.array(source.matrix_world.to_3x3().col[2].normalized())
    # mathutils computes the normal in float32.
    assert abs(abs(plane.normal @ normal_z) - 1) < 1e-6
    # The plane's x axis is the source's local x, so 2D coordinates are the source's own.
    np.testing.assert_allclose(plane.to_plane(a.points), square(2.0), atol=FLOAT32_ATOL)


def test_3d_curves_use_their_best_fit_plane(extension) -> None:
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, 0.6, 0.8], [0.0, -0.8, 0.6]])
    source = make_poly("S", square() @ tilt[:2], dimensions="3D")
    target = make_poly("T", (star() + np.array([3.0, 0.0])) @ tilt[:2], dimensions="3D")
    convert, geometry = extension.addon.convert, extension.addon.geometry
    plane = geometry.shared_plane(
        convert.read_shape(source, "source", _depsgraph()),
        convert.read_shape(target, "target", _depsgraph()),
    )
    assert abs(abs(plane.normal @ tilt[2]) - 1) < 1e-6


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("non_planar", "'S' is not planar"),
        ("different_planes", "lie in different planes"),
        ("zero_scale", "has zero size: its object scale is 0"),
        ("coincident", "has zero size: all its points coincide"),
        ("collinear", "has zero area"),
    ],
)
def test_plane_errors(extension, case: str, message: str) -> None:
    convert, geometry = extension.addon.convert, extension.addon.geometry
    target_points = star()
    source_points: np.ndarray = np.c_[square(), np.zeros(4)]
    source_kwargs: dict = {"dimensions": "3D"}
    target_kwargs: dict = {"location": (3, 0, 0)}
    if case == "non_planar":
        source_points[0, 2] = 0.3
    elif case == "different_planes":
        target_kwargs["location"] = (3, 0, 0.5)
    elif case == "zero_scale":
        source_kwargs["scale"] = (1, 0, 1)
    elif case == "coincident":
        source_points[:] = 0.25
    elif case == "collinear":
        source_points = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    source = make_poly("S", source_points, **source_kwargs)
    target = make_poly("T", target_points, **target_kwargs)
    a, b = (
        convert.read_shape(source, "source", _depsgraph()),
        convert.read_shape(target, "target", _depsgraph()),
    )
    with pytest.raises(extension.addon.errors.MorphError, match=message):
        geometry.shared_plane(a, b)


def test_several_splines_are_read_in_order_each_as_alone(extension) -> None:
    """Each spline of a curve reads exactly as a curve of that spline alone."""
    convert = extension.addon.convert
    outer, inner = square(2.0), star(5, 0.6, 0.3)
    ring = make_curve("Ring", [outer, inner], location=(1.0, 0.5, 0.0))
    alone = [
        make_poly(f"Alone {i}", p, location=(1.0, 0.5, 0.0)) for i, p in enumerate([outer, inner])
    ]
    shape = convert.read_shape(ring, "source", _depsgraph())
    assert len(shape.splines) == 2 and shape.labels == ("0", "1")
    for spline, single in zip(shape.splines, alone, strict=True):
        (expected,) = convert.read_shape(single, "source", _depsgraph()).splines
        np.testing.assert_array_equal(spline, expected)
    np.testing.assert_array_equal(shape.points, np.concatenate(shape.splines))


def test_text_is_read_letter_by_letter_and_left_as_it_was(extension) -> None:
    """A text's letters and holes, as Blender outlines them, with the text unchanged and no
    datablock left behind."""
    ob = make_text("Word", "AB", location=(1.0, 2.0, 0.0))
    ob.rotation_euler = (0.0, 0.0, 0.3)
    bpy.context.view_layer.update()
    before, counts = text_fingerprint(ob), datablock_counts()
    shape = extension.addon.convert.read_shape(ob, "source", _depsgraph())
    assert text_fingerprint(ob) == before and datablock_counts() == counts
    # Blender's font: A is an outline and a hole, B an outline and two holes.
    assert shape.labels == ("A", "A", "B", "B", "B")
    assert shape.is_2d and all(len(spline) >= 12 for spline in shape.splines)
    # Every point read lies on Blender's own outline of the text (its unfilled mesh), and
    # every point of that outline is one of them (Blender draws straight segments with
    # their ends only; they are sampled at the spline's resolution here).
    ob.data.fill_mode = "NONE"
    edges = evaluated_edges(ob)
    assert distance_to_segments(shape.points, edges).max() < FLOAT32_ATOL
    corners = edges.reshape(-1, 3)
    nearest = np.linalg.norm(corners[:, None] - shape.points[None], axis=2).min(axis=1)
    assert nearest.max() < FLOAT32_ATOL


def test_empty_text_and_open_spline_among_several(extension) -> None:
    convert, MorphError = extension.addon.convert, extension.addon.errors.MorphError
    for body in ("", "   "):
        ob = make_text("Nothing", body)
        with pytest.raises(MorphError, match="the source 'Nothing' is an empty text"):
            convert.read_shape(ob, "source", _depsgraph())
        bpy.data.objects.remove(ob)
    # An open spline among closed ones is read as it is, from its first point to its last.
    loops = make_curve("Loops", [square(), square() + 3, star() - 3], cyclic=[True, True, False])
    shape = convert.read_shape(loops, "target", _depsgraph())
    assert shape.cyclic == (True, True, False)
    np.testing.assert_allclose(shape.splines[2][:, :2], star() - 3, atol=FLOAT32_ATOL)


def _open_bezier(name: str) -> bpy.types.Object:
    """A 2D open Bezier stroke of three anchors with automatic handles."""
    curve = bpy.data.curves.new(name, "CURVE")
    curve.dimensions = "2D"
    spline = curve.splines.new("BEZIER")
    spline.bezier_points.add(2)
    for point, co in zip(spline.bezier_points, [(0, 0, 0), (1, 1, 0), (2, 0, 0)], strict=True):
        point.co = co
        point.handle_left_type = point.handle_right_type = "AUTO"
    spline.use_cyclic_u = False
    ob = bpy.data.objects.new(name, curve)
    bpy.context.scene.collection.objects.link(ob)
    bpy.context.view_layer.update()
    return ob


@pytest.mark.parametrize("kind", ["bezier", "poly", "nurbs"])
def test_open_splines_are_read_as_blender_draws_them(extension, kind) -> None:
    """Open Bezier, poly and NURBS splines are read from end to end, matching Blender's own
    evaluation of the stroke (its mesh vertices), both endpoints included."""
    convert = extension.addon.convert
    stroke = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]])
    if kind == "bezier":
        ob = _open_bezier("Stroke")
    else:
        ob = make_poly("Stroke", stroke, cyclic=False, spline_type=kind.upper())
        if kind == "nurbs":
            ob.data.splines[0].use_endpoint_u = True
            bpy.context.view_layer.update()
    before = fingerprint(ob)
    shape = convert.read_shape(ob, "source", _depsgraph())
    assert shape.cyclic == (False,)
    np.testing.assert_allclose(
        shape.points, evaluated_points(ob, bpy.context.scene.frame_current), atol=FLOAT32_ATOL
    )
    first, last = shape.points[0], shape.points[-1]
    if kind == "bezier":
        anchors = [tuple(p.co) for p in ob.data.splines[0].bezier_points]
        np.testing.assert_allclose([first, last], [anchors[0], anchors[-1]], atol=FLOAT32_ATOL)
    elif kind == "poly":
        np.testing.assert_allclose(shape.points[:, :2], stroke, atol=FLOAT32_ATOL)
    assert fingerprint(ob) == before
