"""Build the Curve Morph extension zips (`make extension`).

1. Download exactly the wheels that `blender_manifest.toml` lists into `./wheels/`, with pip,
   from the package index, unmodified. The manifest's wheel file names are the only place the
   versions are written: each name says the distribution, version, Python, ABI and platform, and
   that is what pip is asked for.
2. Run Blender's own extension tool (`blender_ext.py`, shipped in the `bpy` wheel) to `validate`
   the repository and `build --split-platforms` one zip per platform into `dist/`.
3. Check that each zip holds only what the extension needs, and print its size.

    python tools/build_extension.py                  download, validate, build
    python tools/build_extension.py --download-only  only fill ./wheels/
"""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MANIFEST = REPO / "blender_manifest.toml"
WHEELS = REPO / "wheels"
DIST = REPO / "dist"

# Official Blender 4.2 to 5.0 run Python 3.11; the manifest's cp311 wheels are for it.
PYTHON_VERSION = "3.11"

# What a zip may hold at its top level; anything else (tests, docs, caches) is a packaging bug.
ALLOWED_TOP_LEVEL = {"__init__.py", "addon", "solver_core", "blender_manifest.toml", "LICENSE"}


def manifest_wheels(manifest: Path = MANIFEST) -> list[str]:
    """Return the wheel file names that the manifest lists, in its order."""
    with manifest.open("rb") as f:
        data = tomllib.load(f)
    return [Path(w).name for w in data.get("wheels", [])]


def wheel_tags(filename: str) -> tuple[str, str, str, str, str]:
    """Split a wheel file name into (distribution, version, python, abi, platform) tags."""
    parts = filename.removesuffix(".whl").split("-")
    if len(parts) not in (5, 6) or not filename.endswith(".whl"):
        raise SystemExit(f"build_extension: not a wheel file name: {filename}")
    # A build tag, when present, sits between the version and the Python tag.
    return parts[0], parts[1], parts[-3], parts[-2], parts[-1]


def blender_ext_tool() -> tuple[Path, Path]:
    """Find Blender's `blender_ext.py` and its list of valid tags inside the `bpy` wheel.

    The package path is used rather than `import bpy`, which takes seconds and is not needed.
    """
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("build_extension: the bpy wheel is not installed (run `make venv`)")
    package = Path(next(iter(spec.submodule_search_locations)))
    tools = sorted(package.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    tags = sorted(package.glob("*/scripts/modules/_bpy_internal/extensions/tags.py"))
    if not tools or not tags:
        raise SystemExit(f"build_extension: blender_ext.py not found under {package}")
    return tools[-1], tags[-1]


def download_wheels(names: list[str]) -> None:
    """Download the listed wheels that `./wheels/` lacks, and drop any wheel it should not hold."""
    WHEELS.mkdir(exist_ok=True)
    for stray in sorted(set(p.name for p in WHEELS.glob("*.whl")) - set(names)):
        print(f"removing stray wheel wheels/{stray}")
        (WHEELS / stray).unlink()

    # One pip call per (python, abi, platform) group: far quicker than one per wheel.
    groups: dict[tuple[str, str, str], list[str]] = defaultdict(list)
    for name in names:
        if not (WHEELS / name).is_file():
            _, _, python, abi, platform = wheel_tags(name)
            groups[python, abi, platform].append(name)

    for (python, abi, platform), group in groups.items():
        requirements = [f"{wheel_tags(n)[0]}=={wheel_tags(n)[1]}" for n in group]
        command = [
            sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check",
            "--no-deps", "--only-binary=:all:", "--python-version", PYTHON_VERSION,
        ]  # fmt: skip
        if abi != "none":
            command += ["--implementation", python[:2], "--abi", abi]
        if platform != "any":
            # A compressed tag set such as `manylinux_2_27_x86_64.manylinux_2_28_x86_64` names
            # every platform the file is for; asking for each one finds exactly that file.
            for tag in platform.split("."):
                command += ["--platform", tag]
        print(f"downloading {', '.join(requirements)} ({python}, {abi}, {platform})", flush=True)
        with tempfile.TemporaryDirectory(dir=WHEELS) as tmp:
            subprocess.run([*command, "--dest", tmp, *requirements], check=True)
            got = {p.name for p in Path(tmp).glob("*.whl")}
            if missing := set(group) - got:
                raise SystemExit(
                    "build_extension: pip did not return the manifest's files "
                    f"{sorted(missing)}; it returned {sorted(got)}"
                )
            for name in group:
                shutil.move(Path(tmp) / name, WHEELS / name)


def zip_wheels(path: Path) -> list[str]:
    """Return the names of the wheels packed in a built zip."""
    with zipfile.ZipFile(path) as z:
        return sorted(
            m.removeprefix("wheels/")
            for m in z.namelist()
            if m.startswith("wheels/") and m.endswith(".whl")
        )


def check_zip(path: Path, names: list[str]) -> None:
    """Fail if a built zip holds anything besides the add-on and the manifest's wheels."""
    with zipfile.ZipFile(path) as z:
        members = z.namelist()
    top = {m.split("/", 1)[0] for m in members}
    wheels = {
        m.removeprefix("wheels/") for m in members if m.startswith("wheels/") and m != "wheels/"
    }
    bad = sorted(top - ALLOWED_TOP_LEVEL - {"wheels"})
    bad += sorted(m for m in members if "__pycache__" in m or m.endswith(".pyc"))
    bad += sorted(f"wheels/{w}" for w in wheels - set(names))
    if bad:
        raise SystemExit(f"build_extension: {path.name} holds files it should not: {bad}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--download-only", action="store_true", help="only fill ./wheels/")
    args = parser.parse_args()

    names = manifest_wheels()
    download_wheels(names)
    if args.download_only:
        return 0

    tool, valid_tags = blender_ext_tool()
    subprocess.run(
        [sys.executable, str(tool), "validate", str(REPO), "--valid-tags", str(valid_tags)],
        check=True,
    )
    # Old zips (of another version, say) must not be mistaken for this build's.
    DIST.mkdir(exist_ok=True)
    for old in DIST.glob("curve_morph-*.zip"):
        old.unlink()
    subprocess.run(
        [
            sys.executable, str(tool), "build", "--source-dir", str(REPO),
            "--output-dir", str(DIST), "--split-platforms", "--valid-tags", str(valid_tags),
        ],
        check=True,
    )  # fmt: skip

    zips = sorted(DIST.glob("curve_morph-*.zip"))
    if not zips:
        raise SystemExit("build_extension: the build made no zip")
    for path in zips:
        check_zip(path, names)
        print(f"{path.relative_to(REPO)}: {path.stat().st_size / 2**20:.1f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
