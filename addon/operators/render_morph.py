# SPDX-License-Identifier: GPL-3.0-or-later
"""``curve_morph.render_morph``: render a baked morph to PNG (or EXR) frames, a contact
sheet, the paper-style figure of its path and optionally an MP4 (see :mod:`..render`; the
user's scene and camera are never changed).

No ``from __future__ import annotations``: Blender reads properties from annotations.
"""

from pathlib import Path
from typing import ClassVar

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatVectorProperty, IntProperty, StringProperty

from ..errors import MorphError
from ..render import RenderOptions, morph_object, render_morph


class CURVE_MORPH_OT_render_morph(bpy.types.Operator):
    """Render the active baked morph headless: PNG or EXR frames, a labelled contact sheet, a figure of the path and optionally an MP4"""  # noqa: E501

    bl_idname = "curve_morph.render_morph"
    bl_label = "Render Morph"
    bl_options: ClassVar[set[str]] = {"REGISTER"}

    # Sizes and counts have no hard min/max here: out-of-range values reach render.py,
    # which refuses them with a message instead of Blender clamping them silently.
    __annotations__ = {
        "object": StringProperty(
            name="Morph", description="Morph object to render (empty: the active object)"
        ),
        "directory": StringProperty(
            name="Folder",
            description="Where the files go",
            subtype="DIR_PATH",
            default="//render",
        ),
        "engine": EnumProperty(
            name="Engine",
            items=(
                ("WORKBENCH", "Workbench", "Fast, flat, no GPU needed"),
                ("EEVEE", "Eevee", "Flat emission; slow without a GPU"),
                ("CYCLES", "Cycles", "Flat emission, CPU"),
            ),
        ),
        "width": IntProperty(name="Width", default=512, soft_min=16, soft_max=4096),
        "height": IntProperty(name="Height", default=512, soft_min=16, soft_max=4096),
        "use_morph_frame_range": BoolProperty(
            name="Morph's Frames",
            description="Render the frames the morph was baked on",
            default=True,
        ),
        "frame_start": IntProperty(name="Start", default=1),
        "frame_end": IntProperty(name="End", default=48),
        "background": EnumProperty(
            name="Background",
            items=(("WHITE", "White", "Opaque white"), ("TRANSPARENT", "Transparent", "Alpha")),
        ),
        "color": FloatVectorProperty(
            name="Colour", subtype="COLOR", size=3, min=0.0, max=1.0, default=(0.0, 0.0, 0.0)
        ),
        "file_format": EnumProperty(
            name="Frames",
            items=(
                ("PNG", "PNG", "8-bit PNG frames, as displayed"),
                ("EXR", "OpenEXR", "32-bit float OpenEXR frames in scene-linear colour"),
            ),
        ),
        "contact_sheet": BoolProperty(name="Contact Sheet", default=True),
        "sheet_tiles": IntProperty(name="Tiles", default=8, soft_min=1, soft_max=64),
        "movie": BoolProperty(name="Movie (MP4)", default=False),
        "path_figure": BoolProperty(
            name="Path Figure",
            description="Also draw every step overlaid, blue to red (needs matplotlib)",
            default=True,
        ),
        "overwrite": BoolProperty(
            name="Overwrite", description="Replace existing files of the same names"
        ),
    }

    @classmethod
    def poll(cls, context: bpy.types.Context) -> bool:
        if context.mode != "OBJECT":
            cls.poll_message_set("Switch to Object Mode to render")
            return False
        return True

    def execute(self, context: bpy.types.Context) -> set[str]:
        try:
            ob = morph_object(context, self.object)
            if not self.directory:
                raise MorphError("choose a folder to render into")
            if self.directory.startswith("//") and not bpy.data.filepath:
                raise MorphError("save the file first, or choose an absolute folder")
            directory = bpy.path.abspath(self.directory)
            options = RenderOptions(
                directory=Path(directory),
                engine=self.engine,
                width=self.width,
                height=self.height,
                frame_start=None if self.use_morph_frame_range else self.frame_start,
                frame_end=None if self.use_morph_frame_range else self.frame_end,
                background=self.background,
                color=tuple(self.color),
                overwrite=self.overwrite,
                contact_sheet=self.contact_sheet,
                sheet_tiles=self.sheet_tiles,
                movie=self.movie,
                file_format=self.file_format,
                path_figure=self.path_figure,
            )
            result = render_morph(context, ob, options)
        except MorphError as error:
            self.report({"ERROR"}, str(error))
            return {"CANCELLED"}
        self.report(
            {"INFO"},
            f"Rendered {len(result.frames)} frames of '{ob.name}' to {options.directory} "
            f"in {result.seconds:.1f} s",
        )
        if options.contact_sheet and not result.labels_drawn:
            self.report({"WARNING"}, "No font found: the contact sheet's labels are blank")
        for warning in result.warnings:
            self.report({"WARNING"}, warning)
        return {"FINISHED"}


classes = (CURVE_MORPH_OT_render_morph,)
