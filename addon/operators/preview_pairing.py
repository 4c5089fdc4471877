# SPDX-License-Identifier: GPL-3.0-or-later
"""``curve_morph.preview_pairing``: show, before a solve, which part will become which.

A word or a logo has many parts, and the automatic pairing decides the morph: the panel
shows the pairing this operator found for the selected pair with the sidebar's settings
(the override included), so a wrong pairing can be fixed before a long solve. It reads the
curves and pairs their parts (NumPy and SciPy only, no solve); nothing in the scene but the
preview text changes.

No ``from __future__ import annotations``: Blender reads properties from annotations.
"""

from typing import ClassVar

import bpy

from ..errors import MorphError
from ..morph import plan_morph, planned_pairing, preview_key
from ..properties import read_settings


class CURVE_MORPH_OT_preview_pairing(bpy.types.Operator):
    """Show which part of the source becomes which part of the target, without solving"""

    bl_idname = "curve_morph.preview_pairing"
    bl_label = "Preview Pairing"
    bl_options: ClassVar[set[str]] = {"REGISTER"}

    def execute(self, context: bpy.types.Context) -> set[str]:
        settings = context.scene.curve_morph
        try:
            plan = plan_morph(context, read_settings(settings), swap=settings.swap)
            summary, numbers = planned_pairing(plan)
        except MorphError as error:
            settings.pairing_preview = settings.pairing_preview_numbers = ""
            settings.pairing_preview_of = ""
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        settings.pairing_preview = summary
        settings.pairing_preview_numbers = numbers
        key = preview_key(plan.source.name, plan.target.name, settings.pairing)
        settings.pairing_preview_of = key
        self.report({"INFO"}, f"Pairing: {summary}")
        return {"FINISHED"}


classes = (CURVE_MORPH_OT_preview_pairing,)
