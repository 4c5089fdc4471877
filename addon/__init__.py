# SPDX-License-Identifier: GPL-3.0-or-later
"""The Blender layer of Curve Morph: everything that imports ``bpy``.

Registration only: properties, operators, the sidebar and menu, the batch command, in that
order, and the reverse on the way out. Nothing here imports JAX (the solver is loaded by
the first solve), so enabling the add-on stays instant.
"""

import bpy

from . import batch, jobs, operators, properties, ui

_classes = (*operators.classes, *ui.classes)


def register() -> None:
    properties.register()
    for cls in _classes:
        bpy.utils.register_class(cls)
    ui.menu.register()
    batch.register()


def unregister() -> None:
    batch.unregister()
    ui.menu.unregister()
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
    properties.unregister()
    jobs.forget_recent_solves()
