# SPDX-License-Identifier: GPL-3.0-or-later
"""The Object menu entry (which also makes the operator findable with F3)."""

import bpy


def draw_object_menu(menu: bpy.types.Menu, context: bpy.types.Context) -> None:
    layout = menu.layout
    layout.separator()
    layout.operator("curve_morph.geodesic_morph", icon="SHAPEKEY_DATA")


def register() -> None:
    bpy.types.VIEW3D_MT_object.append(draw_object_menu)


def unregister() -> None:
    bpy.types.VIEW3D_MT_object.remove(draw_object_menu)
