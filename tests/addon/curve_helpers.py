# SPDX-License-Identifier: GPL-3.0-or-later
"""Scene builders and checks shared by the add-on tests (real ``bpy``, no mocks)."""

from __future__ import annotations

import hashlib
import math

import bpy
import numpy as np

# Small solves: these tests are about the add-on, not the solver's accuracy. One size for
# (nearly) every test, so JAX compiles the solver once per session.
FAST = {"steps": 5, "points": 64, "max_iterations": 15}


def square(size: float = 1.0) -> np.ndarray:
    h = size / 2
    return np.array([[-h, -h], [h, -h], [h, h], [-h, h]], dtype=np.float64)


def star(points: int = 5, outer: float = 1.0, inner: float = 0.5) -> np.ndarray:
    angles = np.pi / 2 + np.arange(2 * points) * np.pi / points
    radii = np.where(np.arange(2 * points) % 2 == 0, outer, inner)
    return np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)


def regular_polygon(count: int, radius: float = 1.0) -> np.ndarray:
    angles = 2 * np.pi * np.arange(count) / count
    return radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)


def make_poly(
    name: str,
    points: np.ndarray,
    location=(0.0, 0.0, 0.0),
    rotation=(0.0, 0.0, 0.0),
    scale=(1.0, 1.0, 1.0),
    dimensions: str = "2D",
    cyclic: bool = True,
    spline_type: str = "POLY",
) -> bpy.types.Object:
    """A curve object with one poly (or NURBS) spline through ``points`` (``(m, 2)`` or
    ``(m, 3)``, local space), linked to the scene."""
    points = np.asarray(points, dtype=np.float64)
    xyzw = np.zeros((len(points), 4))
    xyzw[:, : points.shape[1]] = points
    xyzw[:, 3] = 1.0
    curve = bpy.data.curves.new(name, "CURVE")
    curve.dimensions = dimensions
    spline = curve.splines.new(spline_type)
    spline.points.add(len(points) - 1)
    spline.points.foreach_set("co", xyzw.astype(np.float32).ravel())
    spline.use_cyclic_u = cyclic
    ob = bpy.data.objects.new(name, curve)
    ob.location, ob.rotation_euler, ob.scale = location, rotation, scale
    bpy.context.scene.collection.objects.link(ob)
    bpy.context.view_layer.update()
    return ob


def make_curve(
    name: str,
    splines: list[np.ndarray],
    location=(0.0, 0.0, 0.0),
    cyclic: list[bool] | None = None,
) -> bpy.types.Object:
    """A 2D curve object with one poly spline per ``(m, 2)`` array of ``splines`` (local
    space), in order, linked to the scene."""
    curve = bpy.data.curves.new(name, "CURVE")
    curve.dimensions = "2D"
    for index, points in enumerate(splines):
        xyzw = np.zeros((len(points), 4))
        xyzw[:, :2] = points
        xyzw[:, 3] = 1.0
        spline = curve.splines.new("POLY")
        spline.points.add(len(points) - 1)
        spline.points.foreach_set("co", xyzw.astype(np.float32).ravel())
        spline.use_cyclic_u = True if cyclic is None else cyclic[index]
    ob = bpy.data.objects.new(name, curve)
    ob.location = location
    bpy.context.scene.collection.objects.link(ob)
    bpy.context.view_layer.update()
    return ob


def make_text(name: str, body: str, location=(0.0, 0.0, 0.0)) -> bpy.types.Object:
    """A text object in Blender's built-in font, linked to the scene."""
    text = bpy.data.curves.new(name, "FONT")
    text.body = body
    ob = bpy.data.objects.new(name, text)
    ob.location = location
    bpy.context.scene.collection.objects.link(ob)
    bpy.context.view_layer.update()
    return ob


def text_fingerprint(ob: bpy.types.Object) -> tuple:
    """What the add-on must never change on a text object."""
    text = ob.data
    return (
        ob.name,
        repr([list(row) for row in ob.matrix_world]),
        text.name,
        text.body,
        text.font.name if text.font else None,
        text.size,
        text.fill_mode,
        text.extrude,
        text.resolution_u,
        text.shape_keys,
        [(f.use_bold, f.use_italic, f.material_index) for f in text.body_format],
        len(text.splines),
    )


def datablock_counts() -> dict[str, int]:
    """How many of each kind of datablock the file holds."""
    kinds = ("objects", "curves", "meshes", "fonts", "materials", "actions", "shape_keys")
    return {kind: len(getattr(bpy.data, kind)) for kind in kinds}


def point_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd test of each point ``(k, 2)`` against a closed polygon ``(m, 2)``."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    y = points[:, 1:2]
    straddles = (a[None, :, 1] > y) != (b[None, :, 1] > y)
    rise = np.where(straddles, b[None, :, 1] - a[None, :, 1], 1.0)
    x_at = a[None, :, 0] + (y - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / rise
    return np.count_nonzero(straddles & (points[:, :1] < x_at), axis=1) % 2 == 1


def evaluated_edges(ob: bpy.types.Object) -> np.ndarray:
    """The segments ``(e, 2, 3)`` (world space) of the mesh Blender makes of ``ob`` now."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = ob.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
        mesh.vertices.foreach_get("co", co)
        edges = np.empty(len(mesh.edges) * 2, dtype=np.int32)
        mesh.edges.foreach_get("vertices", edges)
    finally:
        evaluated.to_mesh_clear()
    vertices = world(ob, co.reshape(-1, 3).astype(np.float64))
    return vertices[edges.reshape(-1, 2)]


def distance_to_segments(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance of each point ``(k, 3)`` to the nearest of the segments ``(e, 2, 3)``."""
    a, b = segments[:, 0], segments[:, 1]
    ab = b - a
    ap = points[:, None, :] - a[None]
    length_sq = np.maximum(np.einsum("ei,ei->e", ab, ab), 1e-300)
    t = np.clip(np.einsum("kei,ei->ke", ap, ab) / length_sq, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2).min(axis=1)


def filled_area(ob: bpy.types.Object) -> float:
    """Area of the faces of the mesh Blender makes of ``ob`` (a filled 2D curve), world
    space."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = ob.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        matrix = evaluated.matrix_world
        total = 0.0
        for polygon in mesh.polygons:
            corners = [matrix @ mesh.vertices[v].co for v in polygon.vertices]
            for i in range(1, len(corners) - 1):
                total += (corners[i] - corners[0]).cross(corners[i + 1] - corners[0]).length / 2
    finally:
        evaluated.to_mesh_clear()
    return total


def make_bezier_circle(name: str, radius: float = 1.0, location=(0.0, 0.0, 0.0)):
    bpy.ops.curve.primitive_bezier_circle_add(radius=radius, location=location)
    ob = bpy.context.active_object
    ob.name = ob.data.name = name
    return ob


def select_pair(source: bpy.types.Object, target: bpy.types.Object) -> None:
    """Select both with the target active (Blender's "selected to active")."""
    for ob in bpy.context.view_layer.objects:
        ob.select_set(False)
    source.select_set(True)
    target.select_set(True)
    bpy.context.view_layer.objects.active = target


def fingerprint(ob: bpy.types.Object) -> str:
    """A hash of the object and curve data the add-on must never change."""
    parts: list[str] = [ob.name, ob.type, repr([list(row) for row in ob.matrix_world])]
    data = ob.data
    if ob.type == "CURVE":
        parts += [data.name, data.dimensions, data.fill_mode, repr(data.extrude)]
        parts += [repr(data.bevel_depth), repr([m.name if m else None for m in data.materials])]
        parts.append(repr(data.shape_keys.name if data.shape_keys else None))
        for spline in data.splines:
            parts += [spline.type, repr(spline.use_cyclic_u), repr(spline.resolution_u)]
            parts += [repr(spline.order_u), repr(spline.material_index)]
            for p in spline.bezier_points:
                parts.append(repr((*p.co, *p.handle_left, *p.handle_right)))
                parts.append(p.handle_left_type + p.handle_right_type)
            for p in spline.points:
                parts.append(repr((*p.co, p.radius, p.tilt)))
    elif data is not None:
        parts.append(data.name)
    return hashlib.sha256("|".join(parts).encode()).hexdigest()


def snapshot() -> dict:
    """The state "unchanged" compares: every datablock name and every object's data."""
    kinds = ("objects", "curves", "meshes", "materials", "actions", "shape_keys", "collections")
    return {
        "datablocks": {kind: sorted(b.name for b in getattr(bpy.data, kind)) for kind in kinds},
        "objects": {ob.name: fingerprint(ob) for ob in bpy.data.objects},
        "links": sorted(
            (collection.name, ob.name)
            for collection in [bpy.context.scene.collection, *bpy.data.collections]
            for ob in collection.objects
        ),
    }


def world(ob: bpy.types.Object, local: np.ndarray) -> np.ndarray:
    matrix = np.array(ob.matrix_world, dtype=np.float64)
    return local @ matrix[:3, :3].T + matrix[:3, 3]


def key_points(ob: bpy.types.Object, index: int) -> np.ndarray:
    """World coordinates of one shape key's points, float64."""
    block = ob.data.shape_keys.key_blocks[index]
    co = np.empty(len(block.data) * 3, dtype=np.float32)
    block.data.foreach_get("co", co)
    return world(ob, co.reshape(-1, 3).astype(np.float64))


def evaluated_points(ob: bpy.types.Object, frame: int) -> np.ndarray:
    """World coordinates of the object's evaluated curve (mesh vertices) at ``frame``."""
    bpy.context.scene.frame_set(frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = ob.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
        mesh.vertices.foreach_get("co", co)
    finally:
        evaluated.to_mesh_clear()
    return world(ob, co.reshape(-1, 3).astype(np.float64))


def distance_to_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance of each point ``(k, 3)`` to the closed polygon ``(m, 3)``."""
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    ab = b - a
    ap = points[:, None, :] - a[None]
    t = np.clip(np.einsum("kmi,mi->km", ap, ab) / np.einsum("mi,mi->m", ab, ab), 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2).min(axis=1)


def eval_time_keyframes(ob: bpy.types.Object) -> list[tuple[float, float, str]]:
    """``(frame, value, interpolation)`` of the morph's ``eval_time`` keyframes."""
    key = ob.data.shape_keys
    animation = key.animation_data
    from bpy_extras import anim_utils

    if hasattr(anim_utils, "action_get_channelbag_for_slot"):
        bag = anim_utils.action_get_channelbag_for_slot(animation.action, animation.action_slot)
        fcurve = bag.fcurves.find("eval_time")
    else:  # Blender before 4.4: actions hold their F-curves directly
        fcurve = animation.action.fcurves.find("eval_time")
    return [(k.co[0], k.co[1], k.interpolation) for k in fcurve.keyframe_points]


def rotation_to_plane(normal_tilt_degrees: float) -> tuple[float, float, float]:
    return (math.radians(normal_tilt_degrees), math.radians(20.0), math.radians(10.0))
