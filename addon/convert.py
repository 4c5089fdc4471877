# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender curves and text to numpy outlines, checked for what the solver can morph.

Only reads: nothing in here changes the scene (NURBS evaluation uses a throw-away copy of
the spline, not linked to any scene, removed before returning; a text's curve is Blender's
temporary one, freed before returning).
"""

from __future__ import annotations

import bpy
import numpy as np
from mathutils import Vector
from mathutils.geometry import interpolate_bezier

from .errors import MorphError
from .geometry import Shape

_TYPE_NAMES = {
    "MESH": "a mesh",
    "SURFACE": "a surface",
    "META": "a metaball",
    "EMPTY": "an empty",
    "CAMERA": "a camera",
    "LIGHT": "a light",
    "ARMATURE": "an armature",
    "LATTICE": "a lattice",
    "GPENCIL": "a grease pencil object",
    "GREASEPENCIL": "a grease pencil object",
    "CURVES": "a hair curves object",
}


# Object types whose outlines can be read: curves, and text (through the curve Blender
# makes of it).
SHAPE_TYPES = ("CURVE", "FONT")


def curve_object(name: str, role: str) -> bpy.types.Object:
    """The object called ``name``, checked to be a curve or a text object.

    Raises:
        MorphError: no such object, or it is neither a curve nor a text object.
    """
    if not name:
        raise MorphError(f"no {role} given: name the {role} curve")
    ob = bpy.data.objects.get(name)
    if ob is None:
        raise MorphError(f"there is no object called '{name}' to use as the {role}")
    check_is_curve(ob, role)
    return ob


def check_is_curve(ob: bpy.types.Object, role: str) -> None:
    """Raise :class:`MorphError` unless ``ob`` is a curve or a text object."""
    if ob.type in SHAPE_TYPES:
        return
    kind = _TYPE_NAMES.get(ob.type, f"a {ob.type.lower()} object")
    raise MorphError(f"the {role} '{ob.name}' is {kind}, not a curve; convert it first")


def read_shape(ob: bpy.types.Object, role: str, depsgraph: bpy.types.Depsgraph) -> Shape:
    """Every spline of a curve or text object, in world space, as Blender evaluates it.

    Bezier splines are evaluated segment by segment with the spline's resolution exactly as
    Blender draws them; the anchors are among the points, so sharp anchors stay corners for
    the solver. Poly splines are their points; NURBS are tessellated by Blender. A text
    object is read through the curve Blender makes of it at ``depsgraph`` (its letters'
    outlines and holes, in the text's order), which is freed again: the text is not changed.
    Open splines (``use_cyclic_u`` off: strokes) are read from their first point to their
    last, and :attr:`~.geometry.Shape.cyclic` says which splines are open.

    Raises:
        MorphError: the curve or text is empty, or a spline has too few points (3 for a
            closed one, 2 for an open one) or non-finite coordinates.
    """
    check_is_curve(ob, role)
    if ob.type == "FONT":
        evaluated = ob.evaluated_get(depsgraph)
        curve = evaluated.to_curve(depsgraph)
        try:
            if curve is None or len(curve.splines) == 0:
                raise MorphError(
                    f"the {role} '{ob.name}' is an empty text: it has no letters to morph; "
                    "type some text in it (Tab to edit)"
                )
            labels = _letter_labels(ob.data, depsgraph, len(curve.splines))
            return _read_splines(ob, role, curve, labels)
        finally:
            evaluated.to_curve_clear()
    if len(ob.data.splines) == 0:
        raise MorphError(f"the {role} '{ob.name}' is an empty curve: it has no splines")
    return _read_splines(ob, role, ob.data)


def _read_splines(
    ob: bpy.types.Object,
    role: str,
    curve: bpy.types.Curve,
    labels: tuple[str, ...] | None = None,
) -> Shape:
    """The splines of ``curve`` (``ob``'s data, or the curve of its text) in world space,
    checked; ``labels`` name them (default: their numbers)."""
    splines = curve.splines
    several = len(splines) > 1

    def which(index: int) -> str:
        where = f" (spline {index} of {len(splines)})" if several else ""
        return f"the {role} '{ob.name}'{where}"

    for index, spline in enumerate(splines):
        count = len(spline.bezier_points) if spline.type == "BEZIER" else len(spline.points)
        if spline.use_cyclic_u and count < 3:
            raise MorphError(
                f"{which(index)} has {count} point(s); a closed curve needs at least 3"
            )
        if not spline.use_cyclic_u and count < 2:
            raise MorphError(
                f"{which(index)} is an open spline of {count} point(s); an open curve needs "
                "at least 2"
            )
    matrix_world = np.array(ob.matrix_world, dtype=np.float64)
    outlines = []
    for spline in splines:
        if spline.type == "BEZIER":
            local = _bezier_points(spline)
        elif spline.type == "POLY":
            count = len(spline.points)
            co = np.empty(count * 4, dtype=np.float64)
            spline.points.foreach_get("co", co)
            local = co.reshape(count, 4)[:, :3]
        else:
            local = _nurbs_points(spline)
        outlines.append(local @ matrix_world[:3, :3].T + matrix_world[:3, 3])
    for index, world in enumerate(outlines):
        if not np.all(np.isfinite(world)):
            raise MorphError(f"{which(index)} has points with NaN or infinite coordinates")
        if not splines[index].use_cyclic_u and np.all(np.ptp(world, axis=0) == 0.0):
            raise MorphError(
                f"{which(index)} is an open spline whose points all coincide; an open curve "
                "needs at least 2 distinct points"
            )
    return Shape(
        name=ob.name,
        splines=tuple(outlines),
        is_2d=ob.data.dimensions == "2D",
        matrix_world=matrix_world,
        material_indices=tuple(int(spline.material_index) for spline in splines),
        smooth=tuple(bool(spline.use_smooth) for spline in splines),
        labels=labels or tuple(str(index) for index in range(len(splines))),
        cyclic=tuple(bool(spline.use_cyclic_u) for spline in splines),
    )


def _letter_labels(
    text: bpy.types.TextCurve, depsgraph: bpy.types.Depsgraph, count: int
) -> tuple[str, ...] | None:
    """The letter each of the ``count`` splines of ``text``'s curve belongs to, for
    reports ("C→M, U→O"); ``None`` when that cannot be told.

    Blender lays the letters' outlines out one letter after another, so counting each
    letter's splines (on a throw-away copy of the text, linked to no scene and removed
    before returning) says which splines are whose. If the counts do not add up (letters
    in another font or style than the copy's), the splines keep their numbers.
    """
    copy = text.copy()
    holder = None
    try:
        holder = bpy.data.objects.new("curve_morph_letters", copy)
        splines_of: dict[str, int] = {}
        for letter in set(text.body):
            copy.body = letter
            curve = holder.to_curve(depsgraph)
            splines_of[letter] = len(curve.splines) if curve is not None else 0
            holder.to_curve_clear()
    finally:
        if holder is not None:
            bpy.data.objects.remove(holder)
        bpy.data.curves.remove(copy)
    labels = [letter for letter in text.body for _ in range(splines_of[letter])]
    return tuple(labels) if len(labels) == count else None


def _bezier_points(spline: bpy.types.Spline) -> np.ndarray:
    """Evaluated points of a Bezier spline (local space): a cyclic one's closing point not
    repeated, an open one's segments from its first anchor to its last, both included."""
    count = len(spline.bezier_points)
    arrays = {}
    for name in ("co", "handle_left", "handle_right"):
        flat = np.empty(count * 3, dtype=np.float64)
        spline.bezier_points.foreach_get(name, flat)
        arrays[name] = [Vector(p) for p in flat.reshape(count, 3)]
    resolution = max(int(spline.resolution_u), 1)
    points: list[Vector] = []
    cyclic = spline.use_cyclic_u
    # An open spline has no segment from its last anchor back to its first.
    for i in range(count if cyclic else count - 1):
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
    if not cyclic:
        points.append(arrays["co"][-1])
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
    """Blender's tessellation of a NURBS spline (local space): a cyclic one's closing point
    not repeated, an open one's every point.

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
    if spline.use_cyclic_u and len(points) > 1 and np.allclose(points[0], points[-1]):
        points = points[:-1]
    return points
