# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender curves to numpy outlines, checked for what the solver can morph.

Only reads: nothing in here changes the scene (NURBS evaluation uses a throw-away copy of
the spline, not linked to any scene, removed before returning).
"""

from __future__ import annotations

import bpy
import numpy as np
from mathutils import Vector
from mathutils.geometry import interpolate_bezier

from .errors import MorphError
from .geometry import Outline

_TYPE_NAMES = {
    "MESH": "a mesh",
    "SURFACE": "a surface",
    "META": "a metaball",
    "FONT": "a text object",
    "EMPTY": "an empty",
    "CAMERA": "a camera",
    "LIGHT": "a light",
    "ARMATURE": "an armature",
    "LATTICE": "a lattice",
    "GPENCIL": "a grease pencil object",
    "GREASEPENCIL": "a grease pencil object",
    "CURVES": "a hair curves object",
}


def curve_object(name: str, role: str) -> bpy.types.Object:
    """The object called ``name``, checked to be a curve.

    Raises:
        MorphError: no such object, or it is not a curve object.
    """
    if not name:
        raise MorphError(f"no {role} given: name the {role} curve")
    ob = bpy.data.objects.get(name)
    if ob is None:
        raise MorphError(f"there is no object called '{name}' to use as the {role}")
    check_is_curve(ob, role)
    return ob


def check_is_curve(ob: bpy.types.Object, role: str) -> None:
    """Raise :class:`MorphError` unless ``ob`` is a curve object."""
    if ob.type == "CURVE":
        return
    kind = _TYPE_NAMES.get(ob.type, f"a {ob.type.lower()} object")
    hint = " (Object ▸ Convert ▸ Curve)" if ob.type == "FONT" else ""
    raise MorphError(f"the {role} '{ob.name}' is {kind}, not a curve; convert it first{hint}")


def read_outline(ob: bpy.types.Object, role: str) -> Outline:
    """The closed curve of a curve object, in world space, as Blender evaluates it.

    Bezier splines are evaluated segment by segment with the spline's resolution exactly as
    Blender draws them; the anchors are among the points, so sharp anchors stay corners for
    the solver. Poly splines are their points; NURBS are tessellated by Blender.

    Raises:
        MorphError: the curve is empty, has several splines, is open or has too few points.
    """
    check_is_curve(ob, role)
    splines = ob.data.splines
    if len(splines) == 0:
        raise MorphError(f"the {role} '{ob.name}' is an empty curve: it has no splines")
    if len(splines) > 1:
        raise MorphError(
            f"the {role} '{ob.name}' has {len(splines)} splines; only curves with one closed "
            "spline can be morphed for now: separate them (Edit Mode ▸ P ▸ Separate)"
        )
    spline = splines[0]
    count = len(spline.bezier_points) if spline.type == "BEZIER" else len(spline.points)
    if count < 3:
        raise MorphError(
            f"the {role} '{ob.name}' has {count} point(s); a closed curve needs at least 3"
        )
    if not spline.use_cyclic_u:
        raise MorphError(
            f"the {role} '{ob.name}' is an open spline; open curves are not supported yet: "
            "close it (Edit Mode ▸ Curve ▸ Toggle Cyclic, Alt+C)"
        )
    if spline.type == "BEZIER":
        local = _bezier_points(spline)
    elif spline.type == "POLY":
        co = np.empty(count * 4, dtype=np.float64)
        spline.points.foreach_get("co", co)
        local = co.reshape(count, 4)[:, :3]
    else:
        local = _nurbs_points(spline)
    matrix_world = np.array(ob.matrix_world, dtype=np.float64)
    world = local @ matrix_world[:3, :3].T + matrix_world[:3, 3]
    if not np.all(np.isfinite(world)):
        raise MorphError(f"the {role} '{ob.name}' has points with NaN or infinite coordinates")
    return Outline(
        name=ob.name,
        points=world,
        is_2d=ob.data.dimensions == "2D",
        matrix_world=matrix_world,
    )


def _bezier_points(spline: bpy.types.Spline) -> np.ndarray:
    """Evaluated points of a cyclic Bezier spline (local space), closing point not repeated."""
    count = len(spline.bezier_points)
    arrays = {}
    for name in ("co", "handle_left", "handle_right"):
        flat = np.empty(count * 3, dtype=np.float64)
        spline.bezier_points.foreach_get(name, flat)
        arrays[name] = [Vector(p) for p in flat.reshape(count, 3)]
    resolution = max(int(spline.resolution_u), 1)
    points: list[Vector] = []
    for i in range(count):
        j = (i + 1) % count
        segment = interpolate_bezier(
            arrays["co"][i],
            arrays["handle_right"][i],
            arrays["handle_left"][j],
            arrays["co"][j],
            resolution + 1,
        )
        # The segment's last point is the next segment's first.
        points.extend(segment[:-1])
    return np.array(points, dtype=np.float64)


def mesh_vertices(ob: bpy.types.Object) -> np.ndarray:
    """Local coordinates ``(k, 3)`` of the vertices of the mesh Blender makes of ``ob``.

    Pass an evaluated object (``ob.evaluated_get(depsgraph)``) to follow shape keys and
    modifiers at the current frame. The temporary mesh is always freed.
    """
    mesh = ob.to_mesh()
    try:
        flat = np.empty(len(mesh.vertices) * 3, dtype=np.float64)
        mesh.vertices.foreach_get("co", flat)
    finally:
        ob.to_mesh_clear()
    return flat.reshape(-1, 3)


def _nurbs_points(spline: bpy.types.Spline) -> np.ndarray:
    """Blender's tessellation of a NURBS spline (local space), closing point not repeated.

    The spline is copied into a bare curve (no bevel, extrude or fill, so the mesh holds
    only the outline) on an object linked to no scene; both are removed before returning.
    """
    count = len(spline.points)
    co = np.empty(count * 4, dtype=np.float32)
    spline.points.foreach_get("co", co)
    curve = bpy.data.curves.new("curve_morph_tessellate", "CURVE")
    ob = None
    try:
        curve.dimensions = "3D"
        copy = curve.splines.new("NURBS")
        copy.points.add(count - 1)
        copy.points.foreach_set("co", co)
        for name in ("use_cyclic_u", "use_endpoint_u", "use_bezier_u", "order_u", "resolution_u"):
            setattr(copy, name, getattr(spline, name))
        ob = bpy.data.objects.new("curve_morph_tessellate", curve)
        points = mesh_vertices(ob)
    finally:
        if ob is not None:
            bpy.data.objects.remove(ob)
        bpy.data.curves.remove(curve)
    if len(points) > 1 and np.allclose(points[0], points[-1]):
        points = points[:-1]
    return points
