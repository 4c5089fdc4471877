# SPDX-License-Identifier: GPL-3.0-or-later
"""Curve Morph: morph one curve into another along a geodesic of shape space.

The repository root is the extension package (``bl_ext.<repo>.curve_morph`` inside
Blender); the Blender layer lives in ``addon/``, the solver in ``solver_core/``.
"""


def register() -> None:
    from .addon import register as register_addon

    register_addon()


def unregister() -> None:
    from .addon import unregister as unregister_addon

    unregister_addon()
