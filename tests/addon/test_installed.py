# SPDX-License-Identifier: GPL-3.0-or-later
"""The official zip as Blender installed it (`make test-bpy`: `CURVE_MORPH_ZIP` set, see
``addon_env.py``): the add-on runs from the installed copy, its wheels are the builds for this
Python, and JAX, SciPy and ml_dtypes come from them, on the numpy that this Blender requires.

Skipped, saying so, in the other add-on runs, which use the checkout's files directly.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import sys
import zipfile
from pathlib import Path

import addon_env
import bpy
import pytest
from packaging.requirements import Requirement

pytestmark = pytest.mark.skipif(
    addon_env.ZIP is None, reason="tests an installed zip: run by `make test-bpy`"
)

# Blender unpacks an extension's wheels here, and puts the folder on sys.path.
SITE = (
    addon_env.USER_RESOURCES
    / "extensions"
    / ".local"
    / "lib"
    / f"python{sys.version_info.major}.{sys.version_info.minor}"
    / "site-packages"
)
PYTHON_TAG = f"cp{sys.version_info.major}{sys.version_info.minor}"
COMPILED = ("jaxlib", "ml_dtypes", "scipy")
BUNDLED = ("jax", "optax", "opt_einsum", "absl", "flatbuffers", *COMPILED)


def _wheel_tags(dist_info: Path) -> list[str]:
    return [
        line.split(":", 1)[1].strip()
        for line in (dist_info / "WHEEL").read_text().splitlines()
        if line.startswith("Tag:")
    ]


def test_the_add_on_runs_from_the_installed_zip(extension) -> None:
    installed = addon_env.USER_RESOURCES / "extensions" / "user_default" / "curve_morph"
    assert Path(extension.__file__).parent == installed
    assert not (installed / "__init__.py").is_symlink()
    # The installed manifest is the zip's own (with the build's generated platform list).
    with zipfile.ZipFile(addon_env.ZIP) as z:
        assert (installed / "blender_manifest.toml").read_bytes() == z.read("blender_manifest.toml")
    bpy.ops.curve_morph.geodesic_morph.get_rna_type()


def test_the_wheels_are_the_builds_for_this_python(extension) -> None:
    dist_infos = {p.name.split("-")[0]: p for p in SITE.glob("*.dist-info")}
    assert sorted(dist_infos) == sorted(
        ["absl_py", "flatbuffers", "jax", "jaxlib", "ml_dtypes", "opt_einsum", "optax", "scipy"]
    ), sorted(dist_infos)
    for name in COMPILED:
        tags = _wheel_tags(dist_infos[name])
        assert tags and all(t.startswith(f"{PYTHON_TAG}-{PYTHON_TAG}-") for t in tags), tags
    assert not (SITE / "numpy").exists(), "numpy comes from Blender, not from the zip"


def test_jax_comes_from_the_wheels_on_blenders_numpy(extension) -> None:
    for name in BUNDLED:
        module = importlib.import_module(name)
        assert Path(module.__file__).is_relative_to(SITE), (name, module.__file__)
    import jax
    import numpy as np

    # numpy is the environment's, at a version this Blender's own `bpy` wheel requires.
    assert not Path(np.__file__).is_relative_to(SITE)
    (wanted,) = [
        Requirement(r) for r in importlib.metadata.requires("bpy") if Requirement(r).name == "numpy"
    ]
    assert wanted.specifier.contains(np.__version__), (np.__version__, str(wanted))
    jax.config.update("jax_enable_x64", True)
    assert float(jax.numpy.arange(4.0).sum()) == 6.0
