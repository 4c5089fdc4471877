# SPDX-License-Identifier: GPL-3.0-or-later
"""``curve_morph.apply_preset``: put a preset's settings into the sidebar.

No ``from __future__ import annotations``: Blender reads properties from annotations.
"""

from typing import ClassVar

import bpy
from bpy.props import EnumProperty

from ..properties import read_settings, write_settings
from ..settings import PRESETS

PRESET_ITEMS = tuple((key, preset.label, preset.description) for key, preset in PRESETS.items())


class CURVE_MORPH_OT_apply_preset(bpy.types.Operator):
    """Reset the morph settings to a preset: the solver's defaults for its metric"""

    bl_idname = "curve_morph.apply_preset"
    bl_label = "Apply Morph Preset"
    bl_options: ClassVar[set[str]] = {"REGISTER", "UNDO"}

    preset: EnumProperty(name="Preset", items=PRESET_ITEMS)

    @classmethod
    def description(
        cls, context: bpy.types.Context, properties: bpy.types.OperatorProperties
    ) -> str:
        return PRESETS[properties.preset].description

    def execute(self, context: bpy.types.Context) -> set[str]:
        settings = context.scene.curve_morph
        write_settings(settings, PRESETS[self.preset].apply_to(read_settings(settings)))
        return {"FINISHED"}


classes = (CURVE_MORPH_OT_apply_preset,)
