# SPDX-License-Identifier: GPL-3.0-or-later
"""The bake: a solved path becomes a curve object with absolute shape keys.

One spline per part of the morph (``n_k`` points each; one for a morph of two single
curves), cyclic for a closed part and open (``use_cyclic_u`` off) for an open stroke, a
basis and one shape key per step holding every spline's points in spline order, absolute
(``use_relative = False``) so ``eval_time`` walks through them, with ``eval_time``
keyframes that put the first step (the source) on the first frame and the last step (on the
target) on the last frame. Every write is a ``foreach_set`` of whole arrays.

The bake either completes or leaves nothing: what it made is removed again, newest first,
if any step fails. Only after the new object is complete is the morph it replaces (the one
made before from the same source and target) removed.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import bpy
import numpy as np
from mathutils import Matrix

from .errors import MorphError
from .geometry import smooth_handles, transform_points

# Curve-data settings that make the source's look (2D/3D first: it decides which fill modes
# exist). Names missing from an older Blender are skipped.
_LOOK_ATTRIBUTES = (
    "dimensions",
    "fill_mode",
    "extrude",
    "offset",
    "bevel_mode",
    "bevel_depth",
    "bevel_resolution",
    "bevel_object",
    "bevel_factor_start",
    "bevel_factor_end",
    "bevel_factor_mapping_start",
    "bevel_factor_mapping_end",
    "use_fill_caps",
    "use_map_taper",
    "taper_object",
    "taper_radius_mode",
    "twist_mode",
    "twist_smooth",
    "use_fill_deform",
    "use_radius",
    "use_stretch",
    "use_deform_bounds",
    "resolution_u",
    "render_resolution_u",
)


def morphs_of_pair(source: bpy.types.Object, target: bpy.types.Object) -> list[bpy.types.Object]:
    """The morph objects made earlier from this source to this target (any name)."""
    return [
        ob
        for ob in bpy.data.objects
        if ob.curve_morph.is_morph
        and ob.curve_morph.source == source
        and ob.curve_morph.target == target
    ]


def bake_morph(
    *,
    name: str,
    source: bpy.types.Object,
    target: bpy.types.Object,
    matrix_world: np.ndarray,
    paths_world: Sequence[np.ndarray],
    looks: Sequence[tuple[int, bool]],
    pairing: str,
    flat: bool,
    frame_start: int,
    frame_end: int,
    timing: str,
    output_type: str,
    settings: dict[str, Any],
    result: Any,
    cyclic: Sequence[bool] | None = None,
) -> bpy.types.Object:
    """Make the morph object and replace this pair's previous one.

    Args:
        name: the new object's name.
        source, target: the curves or texts (only read: their look, collections, identity).
        matrix_world: ``shape=[4, 4]``, where the morph sits (the source's placement).
        paths_world: one ``shape=[N, n_k, 3]`` float64 path per output spline, world space,
            every one with the same ``N`` steps.
        looks: ``(material_index, use_smooth)`` of each output spline.
        pairing: how the parts were paired, for the record (see ``morph.pairing_summary``).
        flat: write local z = 0 exactly (a 2D output, whose points lie in its local XY).
        frame_start, frame_end: frames of the first and the last step.
        timing: ``"linear"`` or ``"eased"``.
        output_type: ``"poly"`` or ``"bezier"``.
        settings: stored on the object as JSON.
        result: the solver's result (:class:`solver_core.MorphResult`), stored in summary.
        cyclic: each output spline closed (``use_cyclic_u``) or open; all closed by default.

    Returns:
        The new object.

    Raises:
        MorphError: the bake failed; nothing was left behind.
    """
    previous = morphs_of_pair(source, target)
    inverse = np.linalg.inv(matrix_world)
    paths_local = [transform_points(inverse, path) for path in paths_world]
    if flat:
        for path in paths_local:
            path[..., 2] = 0.0

    undo: list[Callable[[], None]] = []
    try:
        ob = _build(
            name,
            source,
            previous,
            matrix_world,
            paths_local,
            looks,
            [True] * len(paths_local) if cyclic is None else list(cyclic),
            frame_start,
            frame_end,
            timing,
            output_type,
            undo,
        )
        _record(ob, source, target, paths_local, pairing, frame_start, frame_end, settings, result)
    except Exception as error:
        for remove in reversed(undo):
            remove()
        if isinstance(error, MorphError):
            raise
        raise MorphError(f"baking the morph failed ({type(error).__name__}: {error})") from error

    for old in previous:
        _remove_morph(old)
    # Only now are the names free when this replaces an earlier morph of the pair.
    ob.name = ob.data.name = ob.data.shape_keys.name = name
    ob.data.shape_keys.animation_data.action.name = f"{name} eval_time"
    return ob


def _build(
    name: str,
    source: bpy.types.Object,
    previous: list[bpy.types.Object],
    matrix_world: np.ndarray,
    paths_local: list[np.ndarray],
    looks: Sequence[tuple[int, bool]],
    cyclic: Sequence[bool],
    frame_start: int,
    frame_end: int,
    timing: str,
    output_type: str,
    undo: list[Callable[[], None]],
) -> bpy.types.Object:
    steps = paths_local[0].shape[0]
    curve = bpy.data.curves.new(name, "CURVE")
    undo.append(lambda: bpy.data.curves.remove(curve))
    _copy_look(source.data, curve)

    for path, (material_index, use_smooth), closed in zip(paths_local, looks, cyclic, strict=True):
        points = path.shape[1]
        spline = curve.splines.new("BEZIER" if output_type == "bezier" else "POLY")
        spline.use_cyclic_u = closed
        spline.material_index = material_index
        spline.use_smooth = use_smooth
        if output_type == "bezier":
            spline.bezier_points.add(points - 1)
            # Free handles: Blender must not recompute them, the keys hold the exact ones.
            for handle in ("handle_left_type", "handle_right_type"):
                spline.bezier_points.foreach_set(handle, np.zeros(points, dtype=np.int32))
            _write_bezier(spline.bezier_points, [path[0]], [closed])
        else:
            spline.points.add(points - 1)
            xyzw = np.ones((points, 4), dtype=np.float32)
            xyzw[:, :3] = path[0]
            spline.points.foreach_set("co", xyzw.ravel())

    ob = bpy.data.objects.new(name, curve)
    undo.append(lambda: bpy.data.objects.remove(ob))
    ob.matrix_world = Matrix(matrix_world.tolist())
    _copy_materials(source, ob)

    collections = (previous[0].users_collection if previous else ()) or source.users_collection
    for collection in collections or (bpy.context.scene.collection,):
        collection.objects.link(ob)

    basis = ob.shape_key_add(name="Basis", from_mix=False)
    basis.interpolation = "KEY_LINEAR"
    key = curve.shape_keys
    for step in range(steps):
        block = ob.shape_key_add(name=f"Step {step:02d}", from_mix=False)
        # Linear between keys: Blender's default B-spline blending would not pass
        # through them, and the ends must be exact.
        block.interpolation = "KEY_LINEAR"
        # A key holds every spline's points, in spline order.
        if output_type == "bezier":
            _write_bezier(block.data, [path[step] for path in paths_local], cyclic)
        else:
            co = np.concatenate([path[step] for path in paths_local])
            block.data.foreach_set("co", co.astype(np.float32).ravel())
    key.use_relative = False

    # Keyframe the frames Blender gave the keys (0, 10, 20, ... up to float rounding),
    # read back rather than computed so each end lands exactly on its key.
    first, last = key.key_blocks[1].frame, key.key_blocks[-1].frame
    key.eval_time = first
    key.keyframe_insert("eval_time", frame=frame_start)
    key.eval_time = last
    key.keyframe_insert("eval_time", frame=frame_end)
    action = key.animation_data.action
    undo.append(lambda: bpy.data.actions.remove(action))
    fcurve = _find_fcurve(key, "eval_time")
    for keyframe in fcurve.keyframe_points:
        if timing == "eased":
            keyframe.interpolation = "BEZIER"
            keyframe.handle_left_type = keyframe.handle_right_type = "AUTO_CLAMPED"
        else:
            keyframe.interpolation = "LINEAR"
    fcurve.update()
    return ob


def _write_bezier(points: Any, splines: list[np.ndarray], cyclic: Sequence[bool]) -> None:
    """Write splines' points (``shape=[n_k, 3]`` each, in order; closed or open as
    ``cyclic`` says) with their smooth handles into one collection (a spline's points, or a
    shape key's for all splines)."""
    # Each spline's handles come from its own neighbours only (a closed one's wrap around).
    handles = [smooth_handles(co, closed) for co, closed in zip(splines, cyclic, strict=True)]
    for attribute, values in (
        ("co", splines),
        ("handle_left", [left for left, _ in handles]),
        ("handle_right", [right for _, right in handles]),
    ):
        points.foreach_set(attribute, np.concatenate(values).astype(np.float32).ravel())


def _copy_look(source: bpy.types.Curve, curve: bpy.types.Curve) -> None:
    for attribute in _LOOK_ATTRIBUTES:
        if hasattr(source, attribute):
            setattr(curve, attribute, getattr(source, attribute))
    for material in source.materials:
        curve.materials.append(material)


def _copy_materials(source: bpy.types.Object, ob: bpy.types.Object) -> None:
    # Materials linked to the object rather than the data live on the slots.
    for slot, new_slot in zip(source.material_slots, ob.material_slots, strict=False):
        if slot.link == "OBJECT":
            new_slot.link = "OBJECT"
            new_slot.material = slot.material


def _find_fcurve(key: bpy.types.Key, data_path: str) -> bpy.types.FCurve:
    animation = key.animation_data
    try:
        from bpy_extras.anim_utils import action_get_channelbag_for_slot
    except ImportError:
        # Blender before 4.4: actions hold their F-curves directly.
        return animation.action.fcurves.find(data_path)
    channelbag = action_get_channelbag_for_slot(animation.action, animation.action_slot)
    return channelbag.fcurves.find(data_path)


def _record(
    ob: bpy.types.Object,
    source: bpy.types.Object,
    target: bpy.types.Object,
    paths_local: list[np.ndarray],
    pairing: str,
    frame_start: int,
    frame_end: int,
    settings: dict[str, Any],
    result: Any,
) -> None:
    record = ob.curve_morph
    record.is_morph = True
    record.source = source
    record.target = target
    record.source_name = source.name
    record.target_name = target.name
    record.metric = str(settings["metric"])
    record.steps = int(paths_local[0].shape[0])
    # Every spline's points together: what one shape key holds.
    record.points = sum(int(path.shape[1]) for path in paths_local)
    record.parts = len(paths_local)
    record.pairing = pairing
    record.frame_start = frame_start
    record.frame_end = frame_end
    record.distance = float(result.length)
    record.energy = float(result.energy)
    # The worst end match of the solved parts (parts that grow or shrink end exactly).
    record.fidelity = max(
        (float(part.fidelity) for part in result.parts if part is not None), default=0.0
    )
    record.iterations = int(result.iterations)
    record.seconds = float(result.seconds)
    record.converged = bool(result.converged)
    record.status = str(result.status)
    record.message = str(result.message)
    record.self_intersections = ", ".join(str(i) for i in result.self_intersections)
    record.min_edge_ratio = float(result.min_edge_ratio)
    if record.steps > 2:  # the ratios compare in-betweens with the ends
        area, diameter = result.size_ratios
        record.area_ratio = 0.0 if area is None else float(area)
        record.diameter_ratio = float(diameter)
    record.settings_json = json.dumps(settings)
    record.result_json = json.dumps(result.to_dict())


def _remove_morph(ob: bpy.types.Object) -> None:
    """Remove a morph this add-on made, with its curve, shape keys and eval_time action."""
    curve = ob.data
    key = getattr(curve, "shape_keys", None)
    action = key.animation_data.action if key and key.animation_data else None
    bpy.data.objects.remove(ob)
    if curve is not None and curve.users == 0:
        bpy.data.curves.remove(curve)
    if action is not None and action.users == 0:
        bpy.data.actions.remove(action)


def iter_morphs() -> Iterator[bpy.types.Object]:
    """Every morph object in the file."""
    return (ob for ob in bpy.data.objects if ob.curve_morph.is_morph)
