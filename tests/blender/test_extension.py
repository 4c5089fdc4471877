"""Blender 4.3's own extension tooling on the repository: validate, build, install, enable."""

from __future__ import annotations

import json

# The platforms the manifest ships, and the add-on's module once installed from a zip.
PLATFORMS = ("linux-x64", "windows-x64", "macos-arm64")
MODULE = "bl_ext.user_default.curve_morph"


def test_validate(chroot, wheels: list[str]) -> None:
    """`blender -c extension validate` accepts the repository as it is."""
    result = chroot.run(
        ["blender", "-b", "--factory-startup", "-c", "extension", "validate", "/repo"]
    )
    assert "Success" in result.stdout


def test_build_split_platforms(official_zips: dict, wheels: list[str], build_extension) -> None:
    """`blender -c extension build --split-platforms` makes one zip per platform, each with the
    add-on and only that platform's wheels: no tests, docs, demo files or stray wheels."""
    assert set(official_zips) == set(PLATFORMS)
    for platform, path in official_zips.items():
        assert path.is_file(), f"no zip for {platform}"
        build_extension.check_zip(path, wheels)
        names = build_extension.zip_wheels(path)
        assert sum(n.startswith("jaxlib-") for n in names) == 1, (platform, names)
        assert not any(n.startswith("numpy-") for n in names), "Blender bundles numpy"


def test_official_zip_refused_on_py313(chroot, official_zips: dict) -> None:
    """Guards what docs/packaging.md says: a Blender on Python 3.13 installs the official cp311
    zip but refuses to enable it, naming the Python version."""
    linux = official_zips["linux-x64"]
    result = chroot.run(
        [
            *"blender -b -c extension install-file -r user_default -e".split(),
            f"/scratch/dist/{linux.name}",
        ],
        env={"BLENDER_USER_RESOURCES": "/scratch/user-refused"},
        check=False,
    )
    out = result.stdout + result.stderr
    assert "isn't compatible with (3.11)" in out, out


def test_install_and_enable(chroot, installed: str) -> None:
    """The installed zip enables in a fresh Blender, registers the operator and the "Morph"
    sidebar panel, unpacks its wheels, and does not import JAX just to be enabled."""
    chroot.blender_python("check_enabled.py", installed, "/scratch/enabled.json")
    report = json.loads((chroot.scratch / "enabled.json").read_text())
    assert report["enabled"] and report["operator"], report
    assert report["morph_panels"], report
    assert not report["jax_loaded_on_enable"], report
    site = chroot.scratch / "user/extensions/.local/lib/python3.13/site-packages"
    assert (site / "jax").is_dir() and (site / "jaxlib").is_dir() and (site / "optax").is_dir()
    assert installed == MODULE
