# SPDX-License-Identifier: GPL-3.0-or-later
"""Fixtures of the add-on tests on the real ``bpy`` module (see ``addon_env.py``)."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

# The helper modules (addon_env, curve_helpers) sit next to the tests; importlib mode does
# not put them on sys.path.
sys.path.insert(0, str(Path(__file__).resolve().parent))

import addon_env  # must come before anything imports bpy
import bpy


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    shutil.rmtree(addon_env.USER_RESOURCES, ignore_errors=True)


@pytest.fixture
def extension():
    """An empty file with the add-on enabled; disabled again afterwards.

    Yields the extension's package (``bl_ext.user_default.curve_morph``), whose ``addon``
    subpackage holds the modules under test.
    """
    bpy.ops.wm.read_factory_settings(use_empty=True)
    package = addon_env.enable()
    try:
        yield package
    finally:
        addon_env.disable()
