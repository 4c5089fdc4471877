# SPDX-License-Identifier: GPL-3.0-or-later
"""The settings' Blender side: their properties, reading and writing them, drawing them;
and the record on a morph.

Every settings property is derived from :data:`~.settings.SETTINGS`. The settings exist
twice with one definition: on the scene (what the sidebar edits) and on the operator (what
scripts pass and the Redo panel edits). :func:`read_settings` turns either into a
:class:`~.settings.MorphSettings`, :func:`write_settings` shows one in either, and
:func:`draw_settings` lays either out.

No ``from __future__ import annotations`` here: Blender reads the property definitions
from the class annotations, which must stay objects, not strings.
"""

import json
import math
from typing import Any

import bpy
from bpy.props import (
    BoolProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from .settings import SETTING_BY_NAME, SETTINGS, Kind, MorphSettings, Section, Setting

_PROPERTY_TYPES = {
    Kind.CHOICE: EnumProperty,
    Kind.INTEGER: IntProperty,
    Kind.FLOAT: FloatProperty,
    Kind.BOOLEAN: BoolProperty,
    Kind.WEIGHTS: FloatVectorProperty,
    Kind.TEXT: StringProperty,
    Kind.FRAME: IntProperty,
    Kind.PAIRING: StringProperty,
}


def _exponent(value: float) -> int:
    return round(math.log10(value))


def property_value(setting: Setting, value: Any) -> Any:
    """A setting's value as its Blender property holds it."""
    if setting.kind is Kind.CHOICE:
        return value.upper()
    if setting.exponent:
        return _exponent(value)
    if value is None and setting.none_when:
        return setting.property_default
    return value


def setting_property(setting: Setting, options: set[str]) -> Any:
    """The Blender property of one setting, with ``options`` on it."""
    keywords: dict[str, Any] = {
        "name": setting.label,
        "description": setting.help,
        "default": property_value(setting, setting.default),
        "options": options,
    }
    if setting.exponent:
        # A float field cannot show a value as small as 1e-9, so the field is its exponent.
        keywords["description"] = f"{setting.help} (the field is its power of ten)"
        keywords["min"] = _exponent(setting.minimum)
        keywords["max"] = _exponent(setting.maximum)
        return IntProperty(**keywords)
    if setting.kind is Kind.CHOICE:
        keywords["items"] = tuple(
            (choice.value.upper(), choice.label, choice.help) for choice in setting.choices
        )
    if setting.kind is Kind.WEIGHTS:
        keywords["size"] = 3
    for keyword, value in (
        ("min", setting.minimum),
        ("max", setting.maximum),
        ("soft_max", setting.soft_maximum),
        ("precision", setting.precision),
        ("step", setting.step),
    ):
        if value is not None:
            keywords[keyword] = value
    return _PROPERTY_TYPES[setting.kind](**keywords)


def settings_properties(options: set[str]) -> dict[str, Any]:
    """The settings' property definitions by property name, with ``options`` on each.

    Called twice: plain for the scene, ``{'SKIP_SAVE'}`` for the operator so a call from a
    menu takes the sidebar's values instead of the last call's.
    """
    return {setting.blender_name: setting_property(setting, options) for setting in SETTINGS}


SETTINGS_PROPERTY_NAMES = tuple(setting.blender_name for setting in SETTINGS)


def read_settings(properties: Any) -> MorphSettings:
    """The :class:`MorphSettings` held by the scene's or an operator's properties."""
    values = {}
    for setting in SETTINGS:
        if setting.blender_only:
            continue
        value = getattr(properties, setting.blender_name)
        if setting.none_when and getattr(properties, setting.none_when):
            value = None
        elif setting.kind is Kind.CHOICE:
            value = value.lower()
        elif setting.kind is Kind.WEIGHTS:
            value = tuple(value)
        elif setting.exponent:
            value = 10.0**value
        values[setting.name] = value
    return MorphSettings(**values)


def write_settings(properties: Any, settings: MorphSettings) -> None:
    """Show ``settings`` in the scene's or an operator's properties (presets use this)."""
    switches: dict[str, bool] = {}
    for setting in SETTINGS:
        if setting.none_when:
            switches[setting.none_when] = switches.get(setting.none_when, False) or (
                getattr(settings, setting.name) is None
            )
    for setting in SETTINGS:
        if setting.blender_only:
            continue
        value = getattr(settings, setting.name)
        # A value left to the scene keeps the field's last one, shown greyed out.
        if setting.none_when and switches[setting.none_when]:
            continue
        setattr(properties, setting.blender_name, property_value(setting, value))
    for name, is_on in switches.items():
        setattr(properties, name, is_on)


def draw_settings(layout: bpy.types.UILayout, properties: Any, redo: bool = False) -> None:
    """The morph settings of the scene or of an operator, in a property-split layout.

    In the sidebar the solver's options sit in a collapsed sub-panel; the Redo panel lists
    them under a heading (layout panels need a panel of their own to remember their state).
    """
    _draw_section(layout.column(), properties, Section.MAIN)
    if redo:
        layout.label(text="Solver")
        body = layout.column()
    else:
        header, body = layout.panel("curve_morph_solver", default_closed=True)
        header.label(text="Solver")
    if body is not None:
        _draw_section(body, properties, Section.SOLVER)


def _draw_section(layout: bpy.types.UILayout, properties: Any, section: Section) -> None:
    group, group_condition = layout, None
    for setting in SETTINGS:
        if setting.section is not section:
            continue
        condition = setting.none_when or setting.active_when
        if not condition:
            group, group_condition = layout, None
        elif condition != group_condition:
            # Fields that mean nothing in the current state are greyed out, aligned together.
            group, group_condition = layout.column(align=True), condition
            group.active = _is_active(properties, setting)
        group.prop(properties, setting.blender_name)


def _is_active(properties: Any, setting: Setting) -> bool:
    if setting.none_when:
        return not getattr(properties, setting.none_when)
    name, value = setting.active_when
    other = SETTING_BY_NAME[name]
    return getattr(properties, other.blender_name) == property_value(other, value)


class CURVE_MORPH_PG_settings(bpy.types.PropertyGroup):
    """Settings of the next morph, edited in the sidebar"""

    __annotations__ = {
        **settings_properties(set()),
        "swap": BoolProperty(
            name="Swap",
            description="Morph from the active curve to the other selected one instead",
        ),
        # The last Preview Pairing, and the pair it was made for (the panel shows it only
        # while that pair is selected).
        "pairing_preview": StringProperty(
            name="Pairing Preview", description="Which source part becomes which target part"
        ),
        "pairing_preview_numbers": StringProperty(
            name="Pairing Preview Numbers",
            description="The previewed pairing as source:target spline numbers",
        ),
        "pairing_preview_of": StringProperty(name="Pairing Preview Of"),
    }


class CURVE_MORPH_PG_record(bpy.types.PropertyGroup):
    """What made a morph object and how its solve went"""

    is_morph: BoolProperty(name="Is Morph", description="Made by Curve Morph")
    source: PointerProperty(name="Source", type=bpy.types.Object)
    target: PointerProperty(name="Target", type=bpy.types.Object)
    source_name: StringProperty(name="Source Name", description="Source's name at bake time")
    target_name: StringProperty(name="Target Name", description="Target's name at bake time")
    metric: StringProperty(name="Metric")
    steps: IntProperty(name="Steps")
    points: IntProperty(name="Points", description="Points of one step, every spline's together")
    parts: IntProperty(
        name="Parts", description="Splines of the morph: one per paired, grown or shrunk part"
    )
    pairing: StringProperty(
        name="Pairing", description="Which source part became which target part"
    )
    frame_start: IntProperty(name="Frame Start")
    frame_end: IntProperty(name="Frame End")
    distance: FloatProperty(name="Distance", description="Geodesic distance (normalised)")
    energy: FloatProperty(name="Energy", description="Path energy (normalised)")
    fidelity: FloatProperty(name="Fidelity", description="Kernel distance of end to target")
    iterations: IntProperty(name="Iterations")
    seconds: FloatProperty(name="Seconds", description="Solve time, compilation included")
    converged: BoolProperty(name="Converged")
    status: StringProperty(
        name="Status",
        description="How the solve ended: converged, iteration_limit (usable), cancelled, failed",
    )
    message: StringProperty(name="Message", description="How the solve ended")
    self_intersections: StringProperty(
        name="Self-Intersections", description="Steps whose curve crosses itself"
    )
    min_edge_ratio: FloatProperty(name="Min Edge Ratio")
    area_ratio: FloatProperty(
        name="Area Ratio",
        description="Largest filled area of an in-between over the larger end's (0: no area)",
    )
    diameter_ratio: FloatProperty(
        name="Diameter Ratio",
        description="Largest diameter of an in-between over the larger end's",
    )
    settings_json: StringProperty(name="Settings", description="The settings, as JSON")
    result_json: StringProperty(name="Result", description="The solver's summary, as JSON")

    def settings(self) -> dict[str, Any]:
        """The stored settings as a dict (empty if none)."""
        return json.loads(self.settings_json) if self.settings_json else {}


classes = (CURVE_MORPH_PG_settings, CURVE_MORPH_PG_record)


def register() -> None:
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.curve_morph = PointerProperty(type=CURVE_MORPH_PG_settings)
    bpy.types.Object.curve_morph = PointerProperty(type=CURVE_MORPH_PG_record)


def unregister() -> None:
    del bpy.types.Object.curve_morph
    del bpy.types.Scene.curve_morph
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
