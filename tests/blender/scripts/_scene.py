"""Scene helpers shared by the scripts that run inside the chroot's Blender (not by pytest)."""

from __future__ import annotations

import hashlib
import math

import bpy

SOURCE = "A"
TARGET = "B"
# The bake's name, as the add-on's contract has it.
MORPH = f"{SOURCE} → {TARGET}"


def make_pair() -> tuple[bpy.types.Object, bpy.types.Object]:
    """Add the source "A", a Bezier circle, and the target "B", a 6-pointed star made of one
    cyclic poly spline, both 2D and side by side."""
    bpy.ops.curve.primitive_bezier_circle_add(radius=1.0, location=(0.0, 0.0, 0.0))
    source = bpy.context.active_object
    source.name = source.data.name = SOURCE
    source.data.dimensions = "2D"

    curve = bpy.data.curves.new(TARGET, "CURVE")
    curve.dimensions = "2D"
    spline = curve.splines.new("POLY")
    n = 12
    spline.points.add(n - 1)
    xyzw = []
    for i in range(n):
        radius = 1.2 if i % 2 == 0 else 0.6
        angle = 2 * math.pi * i / n
        xyzw += [radius * math.cos(angle), radius * math.sin(angle), 0.0, 1.0]
    spline.points.foreach_set("co", xyzw)
    spline.use_cyclic_u = True
    target = bpy.data.objects.new(TARGET, curve)
    target.location = (3.0, 0.0, 0.0)
    bpy.context.scene.collection.objects.link(target)
    return source, target


def select_pair(source: bpy.types.Object, target: bpy.types.Object) -> None:
    """Select both, the target active: Blender's "selected to active"."""
    for ob in bpy.context.view_layer.objects:
        ob.select_set(False)
    source.select_set(True)
    target.select_set(True)
    bpy.context.view_layer.objects.active = target


def _floats(values) -> str:
    return ",".join(f"{v:.9g}" for v in values)


def object_digest(ob: bpy.types.Object) -> str:
    """A hash of everything about a curve object that the add-on must never change."""
    parts = [ob.name, ob.type, _floats(v for row in ob.matrix_world for v in row)]
    if ob.type == "CURVE":
        cu = ob.data
        parts += [cu.name, cu.dimensions, cu.fill_mode, _floats((cu.extrude, cu.bevel_depth))]
        for spline in cu.splines:
            parts += [spline.type, str(spline.use_cyclic_u)]
            for p in spline.bezier_points:
                parts.append(_floats((*p.co, *p.handle_left, *p.handle_right)))
            for p in spline.points:
                parts.append(_floats(p.co))
        parts.append(str(cu.shape_keys is not None))
    return hashlib.sha256("|".join(parts).encode()).hexdigest()


def snapshot() -> dict:
    """What "the scene is unchanged" means here: the same datablocks, and the same data in
    every object."""
    blocks = {
        kind: sorted(b.name for b in getattr(bpy.data, kind))
        for kind in ("objects", "curves", "meshes", "materials", "actions", "shape_keys",
                     "collections", "images", "texts")
    }  # fmt: skip
    return {
        "datablocks": blocks,
        "objects": {ob.name: object_digest(ob) for ob in bpy.data.objects},
    }


def fcurve_frames(id_data, data_path: str) -> list[float]:
    """Keyframe frames of one animated property, for the actions of Blender 4.3 and 5.0."""
    anim = id_data.animation_data
    if anim is None or anim.action is None:
        return []
    action = anim.action
    fcurves = getattr(action, "fcurves", None)
    if fcurves is None:
        from bpy_extras import anim_utils

        fcurves = anim_utils.action_get_channelbag_for_slot(action, anim.action_slot).fcurves
    for fc in fcurves:
        if fc.data_path == data_path:
            return [k.co[0] for k in fc.keyframe_points]
    return []


def describe_bake(name: str = MORPH) -> dict | None:
    """What the tests check about the baked morph object, or None when there is none."""
    ob = bpy.data.objects.get(name)
    if ob is None:
        return None
    info: dict = {"name": ob.name, "type": ob.type}
    if ob.type != "CURVE":
        return info
    cu = ob.data
    info["splines"] = [(s.type, len(s.points) or len(s.bezier_points), s.use_cyclic_u)
                       for s in cu.splines]  # fmt: skip
    key = cu.shape_keys
    if key is not None:
        info["use_relative"] = key.use_relative
        info["keys"] = [kb.name for kb in key.key_blocks]
        info["key_lengths"] = sorted({len(kb.data) for kb in key.key_blocks})
        info["eval_time_frames"] = fcurve_frames(key, "eval_time")
    return info
