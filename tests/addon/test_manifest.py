"""The shipped manifest, and the Linux zip built from it, checked with the `bpy` wheel.

Blender's extension tool (`blender_ext.py`, in the `bpy` wheel) validates the manifest with
Blender's own list of tags; the wheel set is complete for every platform and Python of
official Blender (the build's own check, which must also fail on sets that are not); the zip
built by `make extension`'s steps installs with `bpy.ops.extensions.package_install_files`
into a scratch `BLENDER_USER_RESOURCES`, takes the cp311 builds on this Python 3.11 and
registers the operator. The tests that read the wheels need the ones `make extension`
downloads, and are skipped, saying so, without them.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import json
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import bpy
import pytest
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parents[2]
MANIFEST = REPO / "blender_manifest.toml"
SCRIPTS = Path(bpy.utils.system_resource("SCRIPTS"))
TOOL = SCRIPTS / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
VALID_TAGS = SCRIPTS / "modules" / "_bpy_internal" / "extensions" / "tags.py"
PLATFORMS = {"linux-x64", "windows-x64", "macos-arm64"}
# The versions the solver's tests run on, for each Python of official Blender.
REQUIREMENTS = {"3.11": REPO / "requirements.txt", "3.13": REPO / "requirements-py313.txt"}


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
    # Not 4.2.0: it ignores the wheels' Python tags and installs the cp313 builds into its
    # Python 3.11 (measured with bpy 4.2.0; 4.2.13, the next on PyPI, installs the right ones).
    assert manifest["blender_version_min"] == "4.2.13"
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    assert not manifest["tagline"].endswith((".", "!", "?"))
    assert set(manifest["permissions"]) == {"files"}
    assert PLATFORMS <= set(manifest["platforms"])
    with (REPO / "pyproject.toml").open("rb") as f:
        assert manifest["version"] == tomllib.load(f)["project"]["version"]


def _pins(path: Path) -> dict[str, str]:
    pins = {}
    for line in path.read_text().splitlines():
        if "==" in line and not line.startswith("#"):
            name, version = line.split("==")
            pins[canonicalize_name(name)] = version.strip()
    return pins


def test_wheels_are_the_tested_versions(manifest: dict, build_extension) -> None:
    """Each Python's wheels are the very versions the solver's tests run on for that Python:
    requirements.txt (this venv, Python 3.11) and requirements-py313.txt (`make test-py313`);
    cp311 and cp313 builds only, and no numpy (Blender bundles it)."""
    wheels = [Path(w).name for w in manifest["wheels"]]
    assert not any(build_extension.wheel_tags(w)[0] == "numpy" for w in wheels)
    for python, path in REQUIREMENTS.items():
        pins = _pins(path)
        for platform in manifest["platforms"]:
            for name in build_extension.wheels_for(wheels, platform, python):
                dist, version, tag, abi, _ = build_extension.wheel_tags(name)
                assert pins[canonicalize_name(dist)] == version, (python, name)
                assert (tag, abi) in {("py3", "none"), ("cp" + python.replace(".", ""),) * 2}
    for dist in ("jax", "jaxlib", "optax", "ml_dtypes", "scipy", "flatbuffers"):
        pinned = _pins(REQUIREMENTS["3.11"])[canonicalize_name(dist)]
        assert importlib.metadata.version(dist) == pinned, dist


@pytest.fixture(scope="module")
def wheel_files(manifest: dict) -> list[str]:
    wheels = [Path(w).name for w in manifest["wheels"]]
    missing = [w for w in wheels if not (REPO / "wheels" / w).is_file()]
    if missing:
        pytest.skip(f"{len(missing)} wheels missing from ./wheels: run `make extension` first")
    return wheels


def test_each_platform_and_python_gets_one_complete_set(
    manifest: dict, build_extension, wheel_files: list[str]
) -> None:
    """The build's check passes on the shipped manifest: for each of the three platforms and
    both Pythons, one wheel of each of the eight distributions, every requirement met."""
    build_extension.check_wheel_set(
        wheel_files, manifest["platforms"], build_extension.solver_dependencies()
    )
    for platform in manifest["platforms"]:
        for python in build_extension.PYTHONS:
            names = sorted(
                build_extension.wheel_tags(w)[0]
                for w in build_extension.wheels_for(wheel_files, platform, python)
            )
            assert names == sorted(
                ["absl_py", "flatbuffers", "jax", "jaxlib", "ml_dtypes", "opt_einsum", "optax",
                 "scipy"]
            ), (platform, python, names)  # fmt: skip


def _fake_wheel(directory: Path, filename: str, *requires: str) -> str:
    """A wheel file holding only its metadata, which is all the set check reads."""
    dist, version = filename.split("-")[:2]
    metadata = f"Metadata-Version: 2.1\nName: {dist}\nVersion: {version}\n"
    metadata += "".join(f"Requires-Dist: {r}\n" for r in requires)
    with zipfile.ZipFile(directory / filename, "w") as z:
        z.writestr(f"{dist}-{version}.dist-info/METADATA", metadata)
    return filename


GOOD = {
    "app-1.0-py3-none-any.whl": ("lib==1.0", "numpy>=1.26", "docs; extra == 'docs'"),
    "lib-1.0-cp311-cp311-win_amd64.whl": ("numpy",),
    "lib-1.0-cp313-cp313-win_amd64.whl": ("numpy", "winonly; sys_platform == 'linux'"),
}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"lib-1.0-cp313-cp313-win_amd64.whl": None},
         "windows-x64, Python 3.13: app-1.0-py3-none-any.whl requires lib==1.0, which is not"),
        ({"lib-1.0-cp313-cp313-win_amd64.whl": None, "lib-1.1-cp313-cp313-win_amd64.whl": ()},
         "requires lib==1.0, but lib-1.1-cp313-cp313-win_amd64.whl is bundled"),
        ({"lib-1.0-1-cp311-cp311-win_amd64.whl": ()}, "Python 3.11: 2 wheels of lib"),
        ({"lib-1.0-cp312-cp312-win_amd64.whl": ()}, "cp312-cp312, which no official Blender"),
        ({"extra-1.0-py3-none-any.whl": ()}, "extra-1.0-py3-none-any.whl is bundled but nothing"),
        ({"lib-1.0-cp311-cp311-macosx_11_0_arm64.whl": ()},
         "lib-1.0-cp311-cp311-macosx_11_0_arm64.whl is installed by no platform"),
    ],
)  # fmt: skip
def test_a_wheel_set_that_does_not_match_fails_the_build(
    build_extension, tmp_path: Path, change: dict, message: str
) -> None:
    """The check `make extension` runs before building: a missing build for one Python, a
    version that breaks a pin, two builds for one Python, a Python no Blender has, a wheel
    nothing needs, a wheel for no shipped platform. numpy is Blender's; extras and markers
    for other platforms are not followed."""
    good = [_fake_wheel(tmp_path, name, *requires) for name, requires in GOOD.items()]
    build_extension.check_wheel_set(good, ["windows-x64"], ["app"], wheels_dir=tmp_path)
    wheels = {**GOOD, **change}
    names = [_fake_wheel(tmp_path, n, *r) for n, r in wheels.items() if r is not None]
    with pytest.raises(SystemExit, match=message):
        build_extension.check_wheel_set(names, ["windows-x64"], ["app"], wheels_dir=tmp_path)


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
    build_extension.check_zip(path, wheels, "linux-x64")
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
    operator from the installed copy, and unpacks into the user's site-packages the wheels for
    this Python 3.11 (the zip holds cp313 builds as well)."""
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
    for dist in ("jaxlib", "ml_dtypes", "scipy"):
        (dist_info,) = site.glob(f"{dist}-*.dist-info")
        tags = [line for line in (dist_info / "WHEEL").read_text().splitlines() if "Tag:" in line]
        assert tags and all("cp311-cp311-" in line for line in tags), (dist, tags)
    assert not (site / "numpy").exists(), "numpy comes from Blender, not from the zip"
