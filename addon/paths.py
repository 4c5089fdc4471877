# SPDX-License-Identifier: GPL-3.0-or-later
"""Where the extension lives and keeps its files."""

from __future__ import annotations

import bpy

# The extension's own package (the repository root inside Blender, e.g.
# ``bl_ext.user_default.curve_morph``): the name Blender knows the add-on by.
EXTENSION_PACKAGE = __package__.rpartition(".")[0]


def compilation_cache_directory() -> str | None:
    """The persistent JAX compilation cache, in the extension's user folder.

    A second Blender session then loads the compiled solver instead of compiling it again.
    ``None`` when Blender gives no user folder (the add-on was not installed as an
    extension): the solve still works, it just compiles every session.
    """
    try:
        return bpy.utils.extension_path_user(EXTENSION_PACKAGE, path="jax_cache", create=True)
    except (ValueError, OSError):
        return None
