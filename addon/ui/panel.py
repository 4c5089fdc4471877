# SPDX-License-Identifier: GPL-3.0-or-later
"""The sidebar panel (View3D ▸ Sidebar ▸ Morph).

It reads the running solves from :mod:`..running` and calls the operator by its name, so
nothing here imports the operators.
"""

from typing import Any

import bpy

from ..bake import morphs_of_pair
from ..errors import MorphError
from ..morph import pick_pair, preview_key
from ..properties import draw_settings
from ..running import RUNNING
from ..settings import PRESETS


def _value_row(layout: bpy.types.UILayout, label: str, value: str, icon: str = "NONE") -> None:
    split = layout.split(factor=0.4)
    left = split.row()
    left.alignment = "RIGHT"
    left.label(text=label)
    split.label(text=value, icon=icon)


class VIEW3D_PT_curve_morph(bpy.types.Panel):
    """Morph one curve into another along a shape-space geodesic"""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Morph"
    bl_label = "Curve Morph"

    def draw(self, context: bpy.types.Context) -> None:
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        settings = context.scene.curve_morph

        pair = self._draw_pair(layout, context, settings)

        # One button a line: three labels side by side do not fit a sidebar.
        presets = layout.column(align=True)
        for key, preset in PRESETS.items():
            presets.operator("curve_morph.apply_preset", text=preset.label).preset = key

        draw_settings(layout, settings)

        for label, job in RUNNING:
            progress = job.latest_progress
            layout.progress(
                factor=progress.fraction if progress else 0.0,
                text=f"{label}: {progress.stage}" if progress else f"{label}: starting…",
            )

        row = layout.row()
        row.scale_y = 1.4
        # The operator takes every setting from this panel when invoked.
        row.operator("curve_morph.geodesic_morph", text="Morph", icon="SHAPEKEY_DATA")

        self._draw_result(layout, context, pair)

    @staticmethod
    def _draw_pair(
        layout: bpy.types.UILayout, context: bpy.types.Context, settings: Any
    ) -> tuple[bpy.types.Object, bpy.types.Object] | None:
        try:
            source, target = pick_pair(context, swap=settings.swap)
        except MorphError:
            layout.label(text="Select the source, then Shift-click the target", icon="INFO")
            return None
        col = layout.column(align=True)
        _value_row(col, "Source", source.name, _ICONS.get(source.type, "CURVE_DATA"))
        _value_row(col, "Target", target.name, _ICONS.get(target.type, "CURVE_DATA"))
        layout.prop(settings, "swap")
        _draw_preview(layout, settings, source, target)
        return source, target

    @staticmethod
    def _draw_result(
        layout: bpy.types.UILayout,
        context: bpy.types.Context,
        pair: tuple[bpy.types.Object, bpy.types.Object] | None,
    ) -> None:
        ob = context.active_object
        if ob is None or not ob.curve_morph.is_morph:
            morphs = morphs_of_pair(*pair) if pair else []
            if not morphs:
                return
            ob = morphs[0]
        record = ob.curve_morph
        # Renders this morph with the operator's defaults (Workbench, 512² PNG frames, a
        # contact sheet and the path figure, into //render).
        layout.operator(
            "curve_morph.render_morph", text="Render", icon="RENDER_ANIMATION"
        ).object = ob.name
        header, body = layout.panel("curve_morph_result", default_closed=False)
        header.label(text=f"Result: {ob.name}")
        if body is None:
            return
        col = body.column(align=True)
        _value_row(col, "Metric", "BV²" if record.metric == "bv2" else "H²")
        _value_row(col, "Path", f"{record.steps} steps × {record.points} points")
        if record.parts > 1:
            _value_row(col, "Parts", str(record.parts))
            # A few pairs a line: the whole text does not fit a sidebar.
            pairs = record.pairing.split(", ")
            for start in range(0, len(pairs), _PAIRS_PER_LINE):
                label = "Pairing" if start == 0 else ""
                _value_row(col, label, ", ".join(pairs[start : start + _PAIRS_PER_LINE]))
        _value_row(col, "Frames", f"{record.frame_start} – {record.frame_end}")
        _value_row(col, "Distance", f"{record.distance:.5g}")
        _value_row(col, "Energy", f"{record.energy:.5g}")
        _value_row(col, "Fidelity", f"{record.fidelity:.3g}")
        _value_row(col, "Iterations", str(record.iterations))
        _value_row(col, "Time", f"{record.seconds:.2f} s")
        # An iteration limit is not an error: the morph is exact at both ends and usable.
        label, icon = _STATUS_LABELS.get(record.status, ("Yes", "CHECKMARK"))
        if not record.status and not record.converged:  # baked before `status` existed
            label, icon = "No", "ERROR"
        _value_row(col, "Converged", label, icon)
        _value_row(col, "Crossings", record.self_intersections or "none")
        if record.diameter_ratio > 0.0:
            _draw_size(col, record)
        if record.message:
            body.label(text=record.message)


def _draw_preview(
    layout: bpy.types.UILayout, settings: Any, source: bpy.types.Object, target: bpy.types.Object
) -> None:
    """The Preview Pairing button and, while the pair it was made for is selected (and the
    Pairing field unchanged), what it found: the parts by name, then as the Pairing field
    writes them (to edit into an override)."""
    layout.operator("curve_morph.preview_pairing", icon="LINKED")
    key = preview_key(source.name, target.name, settings.pairing)
    if not settings.pairing_preview or settings.pairing_preview_of != key:
        return
    col = layout.column(align=True)
    pairs = settings.pairing_preview.split(", ")
    for start in range(0, len(pairs), _PAIRS_PER_LINE):
        label = "Will pair" if start == 0 else ""
        _value_row(col, label, ", ".join(pairs[start : start + _PAIRS_PER_LINE]))
    _value_row(col, "As numbers", settings.pairing_preview_numbers)


def _draw_size(col: bpy.types.UILayout, record) -> None:
    """The largest in-between's size over the larger end's ("area 1.12×, width 1.02×"),
    flagged past what a morph that keeps its size reaches (docs/method.md, "Quality figures
    of a result")."""
    parts = [f"width {record.diameter_ratio:.2f}×"]
    if record.area_ratio > 0.0:
        parts.insert(0, f"area {record.area_ratio:.2f}×")
    swollen = record.area_ratio > _AREA_SWELL or record.diameter_ratio > _DIAMETER_SWELL
    _value_row(col, "Size", ", ".join(parts), "ERROR" if swollen else "CHECKMARK")


# Past these the in-betweens visibly outgrow both ends.
_AREA_SWELL = 1.5
_DIAMETER_SWELL = 1.15

_ICONS = {"CURVE": "CURVE_DATA", "FONT": "FONT_DATA"}

_PAIRS_PER_LINE = 3

_STATUS_LABELS = {
    "converged": ("Yes", "CHECKMARK"),
    "iteration_limit": ("Iteration limit", "INFO"),
    "cancelled": ("Cancelled", "ERROR"),
    "failed": ("Failed", "ERROR"),
}

classes = (VIEW3D_PT_curve_morph,)
