"""The shipped manifest, and the Linux zip built from it, checked with the `bpy` wheel.

Blender's extension tool (`blender_ext.py`, in the `bpy` wheel) validates the manifest with
Blender's own list of tags; the zip built by `make extension`'s steps installs with
`bpy.ops.extensions.package_install_files` into a scratch `BLENDER_USER_RESOURCES` and
registers the operator. The zip test needs the wheels that `make extension` downloads, and is
skipped, saying so, without them.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import bpy
import pytest

REPO = Path(__file__).resolve().parents[2]
MANIFEST = REPO / "blender_manifest.toml"
SCRIPTS = Path(bpy.utils.system_resource("SCRIPTS"))
TOOL = SCRIPTS / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
VALID_TAGS = SCRIPTS / "modules" / "_bpy_internal" / "extensions" / "tags.py"
PLATFORMS = {"linux-x64", "windows-x64", "macos-arm64"}


def load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def manifest() -> dict:
    with MANIFEST.open("rb") as f:
        return tomllib.load(f)


@pytest.fixture(scope="module")
def build_extension():
    return load("build_extension", REPO / "tools" / "build_extension.py")


def test_manifest_validates_with_blenders_tool() -> None:
    """`blender_ext.py validate` from the bpy wheel, with Blender's list of valid tags."""
    result = subprocess.run(
        [sys.executable, str(TOOL), "validate", str(REPO), "--valid-tags", str(VALID_TAGS)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_manifest_fields(manifest: dict) -> None:
    """The keys the issue fixes, and only the `files` permission."""
    assert manifest["schema_version"] == "1.0.0"
    assert manifest["id"] == "curve_morph"
    assert manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "4.2.0"
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    assert not manifest["tagline"].endswith((".", "!", "?"))
    assert set(manifest["permissions"]) == {"files"}
    assert PLATFORMS <= set(manifest["platforms"])
    with (REPO / "pyproject.toml").open("rb") as f:
        assert manifest["version"] == tomllib.load(f)["project"]["version"]


def test_wheels_match_the_tested_environment(manifest: dict, build_extension) -> None:
    """Each platform gets one build of every compiled dependency, for CPython 3.11 (official
    Blender 4.2 to 5.0), no numpy (Blender bundles it), and the very versions of JAX, jaxlib
    and optax that the test suite runs on."""
    tool = load("blender_ext", TOOL)
    wheels = [Path(w).name for w in manifest["wheels"]]
    for name in wheels:
        _, _, python, abi, _ = build_extension.wheel_tags(name)
        assert python in ("py3", "cp311") and abi in ("none", "cp311"), name
    for platform in manifest["platforms"]:
        ours = [
            w
            for w in wheels
            if tool.blender_platform_compatible_with_wheel_platform_from_filepath(platform, w)
        ]
        names = sorted(build_extension.wheel_tags(w)[0] for w in ours)
        assert names == sorted(
            ["absl_py", "flatbuffers", "jax", "jaxlib", "ml_dtypes", "opt_einsum", "optax", "scipy"]
        ), (platform, names)
    versions = {build_extension.wheel_tags(w)[0]: build_extension.wheel_tags(w)[1] for w in wheels}
    for dist in ("jax", "jaxlib", "optax", "ml_dtypes", "scipy", "flatbuffers"):
        assert versions[dist] == importlib.metadata.version(dist), dist


@pytest.fixture(scope="module")
def linux_zip(tmp_path_factory: pytest.TempPathFactory, manifest: dict, build_extension) -> Path:
    """The Linux zip, built here from the repository as it is, when the wheels are present."""
    wheels = [Path(w).name for w in manifest["wheels"]]
    missing = [w for w in wheels if not (REPO / "wheels" / w).is_file()]
    if missing:
        pytest.skip(f"{len(missing)} wheels missing from ./wheels: run `make extension` first")
    out = tmp_path_factory.mktemp("dist")
    command = [sys.executable, str(TOOL), "build", "--source-dir", str(REPO)]
    command += ["--output-dir", str(out), "--split-platforms", "--valid-tags", str(VALID_TAGS)]
    subprocess.run(command, check=True, capture_output=True)
    (path,) = out.glob("curve_morph-*-linux_x64.zip")
    build_extension.check_zip(path, wheels)
    return path


# Run in a fresh process: installing registers the extension's classes, which must not leak
# into the other add-on tests, and BLENDER_USER_RESOURCES is read when bpy is imported.
INSTALL = r"""
import json, sys
import bpy
zip_path, report = sys.argv[1:3]
result = bpy.ops.extensions.package_install_files(
    filepath=zip_path, repo="user_default", enable_on_install=True
)
module = "bl_ext.user_default.curve_morph"
try:
    bpy.ops.curve_morph.geodesic_morph.get_rna_type()
    operator = True
except (AttributeError, KeyError):
    operator = False
json.dump({
    "result": sorted(result),
    "enabled": module in bpy.context.preferences.addons,
    "operator": operator,
    "module_file": sys.modules[module].__file__ if module in sys.modules else None,
    "user_extensions": bpy.utils.user_resource("EXTENSIONS"),
}, open(report, "w"))
"""


def test_linux_zip_installs_and_registers(linux_zip: Path, tmp_path: Path) -> None:
    """The built Linux zip installs with `package_install_files`, enables, registers the
    operator from the installed copy, and unpacks its wheels into the user's site-packages."""
    user = tmp_path / "user"
    report = tmp_path / "install.json"
    env = {**os.environ, "BLENDER_USER_RESOURCES": str(user)}
    result = subprocess.run(
        [sys.executable, "-c", INSTALL, str(linux_zip), str(report)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    info = json.loads(report.read_text())
    assert info["result"] == ["FINISHED"] and info["enabled"] and info["operator"], info
    assert info["module_file"].startswith(str(user)), info
    site = user / "extensions" / ".local" / "lib" / "python3.11" / "site-packages"
    for package in ("jax", "jaxlib", "optax", "scipy", "ml_dtypes"):
        assert (site / package).is_dir(), package
    assert not (site / "numpy").exists(), "numpy comes from Blender, not from the zip"
