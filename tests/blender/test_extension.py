"""Blender 4.3's own extension tooling on the repository: validate, build, install, enable
(on Python 3.13 and numpy 2.2, with the official zip)."""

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
    add-on and all of that platform's wheels, jaxlib for Python 3.11 and 3.13, and nothing else:
    no tests, docs, demo files or stray wheels."""
    assert set(official_zips) == set(PLATFORMS)
    for platform, path in official_zips.items():
        assert path.is_file(), f"no zip for {platform}"
        build_extension.check_zip(path, wheels, platform)
        names = build_extension.zip_wheels(path)
        pythons = sorted(build_extension.wheel_tags(n)[2] for n in names if n.startswith("jaxlib-"))
        assert pythons == ["cp311", "cp313"], (platform, names)
        assert not any(n.startswith("numpy-") for n in names), "Blender bundles numpy"


def test_official_zip_installs_and_enables_on_py313(chroot, installed: str) -> None:
    """The official Linux zip, installed by Blender 4.3 on Python 3.13 (`installed`), enables
    in a fresh Blender, registers the operator and the "Morph" sidebar panel, does not import
    JAX just to be enabled, and unpacked the cp313 builds of its compiled wheels (not the cp311
    ones it also holds). JAX then imports from them on Debian's numpy 2."""
    chroot.blender_python("check_enabled.py", installed, "/scratch/enabled.json")
    report = json.loads((chroot.scratch / "enabled.json").read_text())
    assert report["enabled"] and report["operator"], report
    assert report["morph_panels"], report
    assert not report["jax_loaded_on_enable"], report
    assert report["python"].startswith("3.13.") and report["numpy"].startswith("2."), report
    site = chroot.scratch / "user/extensions/.local/lib/python3.13/site-packages"
    assert report["jax_file"].startswith("/scratch/user/extensions/.local/lib/python3.13/")
    assert (site / "jax").is_dir() and (site / "jaxlib").is_dir() and (site / "optax").is_dir()
    for dist in ("jaxlib", "ml_dtypes", "scipy"):
        (dist_info,) = site.glob(f"{dist}-*.dist-info")
        tags = [line for line in (dist_info / "WHEEL").read_text().splitlines() if "Tag:" in line]
        assert tags and all("cp313-cp313-" in line for line in tags), (dist, tags)
    assert not (site / "numpy").exists(), "numpy is Debian's, not the zip's"
    assert installed == MODULE
