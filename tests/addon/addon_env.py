# SPDX-License-Identifier: GPL-3.0-or-later
"""An isolated ``bpy`` module with the add-on installed from this checkout.

Imported first (before ``bpy``) by the add-on tests' ``conftest.py``, the add-on benchmark and
``demo_blend/build_demo.py`` (which builds its scene in the same isolated environment as the
tests). Test support, so it lives with the tests: outside ``addon/``, only tests and the demo
builder import ``bpy``.

Before ``bpy`` is imported, ``BLENDER_USER_RESOURCES`` points at a scratch folder, so no
real user configuration is read or written. In it, ``extensions/user_default/curve_morph``
links to the repository's ``__init__.py``, ``addon/`` and ``solver_core/`` with a copy of
the manifest minus its ``wheels`` (the test venv already has JAX; Blender would otherwise try
to install wheels on enable). ``preferences.addon_enable`` then imports it as
``bl_ext.user_default.curve_morph`` and runs its real ``register()``.

With ``CURVE_MORPH_ZIP`` set to a built extension zip (`make test-bpy`), that zip is installed
instead, the way a user installs it: ``bpy.ops.extensions.package_install_files`` unpacks it
into the scratch folder, with the wheels it bundles for this Python, and enables it. The
add-on then runs from the installed copy and JAX comes from its wheels (the environments of
those tiers have no JAX of their own). Blender's bundled Python modules (OpenImageIO) are
made importable, as they are in the Blender executable.
"""

from __future__ import annotations

import os
import sys
import tempfile
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
MODULE = "bl_ext.user_default.curve_morph"

# A built zip to install and test instead of this checkout's files, or None.
ZIP = Path(os.environ["CURVE_MORPH_ZIP"]).resolve() if os.environ.get("CURVE_MORPH_ZIP") else None

USER_RESOURCES = Path(tempfile.mkdtemp(prefix="curve_morph_user_"))
EXTENSION_DIR = USER_RESOURCES / "extensions" / "user_default" / "curve_morph"


def _toml_value(value: object) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(value)


def _install_extension_links() -> None:
    EXTENSION_DIR.mkdir(parents=True)
    for name in ("__init__.py", "addon", "solver_core"):
        (EXTENSION_DIR / name).symlink_to(REPO / name)
    manifest = tomllib.loads((REPO / "blender_manifest.toml").read_text(encoding="utf-8"))
    lines = [
        f"{key} = {_toml_value(value)}"
        for key, value in manifest.items()
        if key not in ("wheels", "platforms") and isinstance(value, str | list)
    ]
    for table in ("permissions",):
        if isinstance(manifest.get(table), dict):
            lines.append(f"[{table}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in manifest[table].items()]
    (EXTENSION_DIR / "blender_manifest.toml").write_text("\n".join(lines) + "\n")


if "bpy" in sys.modules:
    raise RuntimeError("bpy was imported before addon_env could isolate it")
os.environ["BLENDER_USER_RESOURCES"] = str(USER_RESOURCES)
if ZIP is None:
    _install_extension_links()
import bpy  # noqa: E402

if ZIP is not None:
    if not ZIP.is_file():
        raise RuntimeError(f"CURVE_MORPH_ZIP: no such file {ZIP} (run `make extension`)")
    _result = bpy.ops.extensions.package_install_files(
        filepath=str(ZIP), repo="user_default", enable_on_install=True
    )
    assert _result == {"FINISHED"} and MODULE in bpy.context.preferences.addons, _result
    if hasattr(bpy.utils, "expose_bundled_modules"):  # from Blender 5.0 on
        bpy.utils.expose_bundled_modules()


def enable() -> object:
    """Enable the add-on the way Blender does; return its package module."""
    result = bpy.ops.preferences.addon_enable(module=MODULE)
    assert result == {"FINISHED"}, result
    return sys.modules[MODULE]


def disable() -> None:
    bpy.ops.preferences.addon_disable(module=MODULE)
