"""Build the Curve Morph extension zips (`make extension`).

1. Download exactly the wheels that `blender_manifest.toml` lists into `./wheels/`, with pip,
   from the package index, unmodified. The manifest's wheel file names are the only place the
   versions are written: each name says the distribution, version, Python, ABI and platform, and
   that is what pip is asked for.
2. Check the wheel set before building: for every platform and every Python of official
   Blender (3.11 and 3.13), exactly one wheel per distribution, and every requirement of the
   solver (`pyproject.toml`) and of each bundled wheel met by another bundled wheel or by
   Blender's numpy. A set that does not match fails here, not in a user's Blender.
3. Run Blender's own extension tool (`blender_ext.py`, shipped in the `bpy` wheel) to `validate`
   the repository and `build --split-platforms` one zip per platform into `dist/`.
4. Check that each zip holds only what the extension needs and every wheel listed for its
   platform, and print its size.

    python tools/build_extension.py                  download, validate, build
    python tools/build_extension.py --download-only  only fill ./wheels/
"""

from __future__ import annotations

import argparse
import email.parser
import importlib.util
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from collections import defaultdict
from pathlib import Path

from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

REPO = Path(__file__).resolve().parents[1]
MANIFEST = REPO / "blender_manifest.toml"
PYPROJECT = REPO / "pyproject.toml"
WHEELS = REPO / "wheels"
DIST = REPO / "dist"

# The Pythons of official Blender: 3.11 in 4.2 to 5.0, 3.13 from 5.1 on. The manifest lists a
# build of each compiled wheel for each of them; Blender installs only the wheels for its own
# Python (4.2.13 and newer do; docs/packaging.md).
PYTHONS = ("3.11", "3.13")

# What the bundled wheels may need that Blender itself provides: numpy (a second copy would
# clash with Blender's). Which numpy each Blender has is tested by the bpy tiers, not here.
FROM_BLENDER = {"numpy"}

# The marker environment of each platform the manifest may ship, for the wheels' own
# requirement markers (`sys_platform == "win32"` and so on).
PLATFORM_MARKERS = {
    "linux-x64": {"sys_platform": "linux", "platform_system": "Linux", "os_name": "posix",
                  "platform_machine": "x86_64"},
    "windows-x64": {"sys_platform": "win32", "platform_system": "Windows", "os_name": "nt",
                    "platform_machine": "AMD64"},
    "macos-arm64": {"sys_platform": "darwin", "platform_system": "Darwin", "os_name": "posix",
                    "platform_machine": "arm64"},
}  # fmt: skip

# What a zip may hold at its top level; anything else (tests, docs, caches) is a packaging bug.
ALLOWED_TOP_LEVEL = {"__init__.py", "addon", "solver_core", "blender_manifest.toml", "LICENSE"}


def manifest_wheels(manifest: Path = MANIFEST) -> list[str]:
    """Return the wheel file names that the manifest lists, in its order."""
    with manifest.open("rb") as f:
        data = tomllib.load(f)
    return [Path(w).name for w in data.get("wheels", [])]


def manifest_platforms(manifest: Path = MANIFEST) -> list[str]:
    """Return the platforms that the manifest lists."""
    with manifest.open("rb") as f:
        return list(tomllib.load(f).get("platforms", []))


def solver_dependencies(pyproject: Path = PYPROJECT) -> list[str]:
    """The solver's own requirements (`[project] dependencies`): what the zip must provide."""
    with pyproject.open("rb") as f:
        return list(tomllib.load(f)["project"]["dependencies"])


def wheel_tags(filename: str) -> tuple[str, str, str, str, str]:
    """Split a wheel file name into (distribution, version, python, abi, platform) tags."""
    parts = filename.removesuffix(".whl").split("-")
    if len(parts) not in (5, 6) or not filename.endswith(".whl"):
        raise SystemExit(f"build_extension: not a wheel file name: {filename}")
    # A build tag, when present, sits between the version and the Python tag.
    return parts[0], parts[1], parts[-3], parts[-2], parts[-1]


def wheel_pythons(filename: str) -> tuple[str, ...]:
    """The Pythons of official Blender that a wheel is for: all of them for a pure-Python
    `py3-none` wheel, one for a `cpXY-cpXY` wheel. Any other tag fails."""
    _, _, python, abi, _ = wheel_tags(filename)
    if python in ("py3", "py2.py3") and abi == "none":
        return PYTHONS
    version = f"{python[2]}.{python[3:]}" if python.startswith("cp") and len(python) > 3 else ""
    if version in PYTHONS and abi == python:
        return (version,)
    raise SystemExit(
        f"build_extension: {filename} is for {python}-{abi}, which no official Blender runs "
        f"(its Pythons: {', '.join(PYTHONS)})"
    )


def wheel_requirements(path: Path) -> list[Requirement]:
    """The `Requires-Dist` entries of a wheel's metadata."""
    with zipfile.ZipFile(path) as z:
        (metadata,) = (
            n for n in z.namelist() if n.count("/") == 1 and n.endswith(".dist-info/METADATA")
        )
        message = email.parser.BytesParser().parsebytes(z.read(metadata), headersonly=True)
    return [Requirement(r) for r in message.get_all("Requires-Dist") or []]


def platform_compatible(platform: str, filename: str) -> bool:
    """Whether Blender's extension tool puts this wheel into that platform's zip."""
    tool, _ = blender_ext_tool()
    spec = importlib.util.spec_from_file_location("blender_ext", tool)
    module = sys.modules.get("blender_ext")
    if module is None:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules["blender_ext"] = module
    return module.blender_platform_compatible_with_wheel_platform_from_filepath(platform, filename)


def wheels_for(names: list[str], platform: str, python: str) -> list[str]:
    """The wheels a Blender on that platform and Python installs from the list."""
    return [n for n in names if platform_compatible(platform, n) and python in wheel_pythons(n)]


def check_wheel_set(
    names: list[str],
    platforms: list[str],
    dependencies: list[str],
    wheels_dir: Path = WHEELS,
) -> None:
    """Fail unless, for every platform and every Python of official Blender, the listed wheels
    are exactly one per distribution and meet every requirement of the solver and of each
    other (markers evaluated for that platform and Python, extras not taken), with numpy left
    to Blender; and every wheel is installed by some platform and Python."""
    errors: list[str] = []
    used: set[str] = set()
    for name in names:
        wheel_pythons(name)  # fails on a tag that no official Blender takes
    for platform in platforms:
        if platform not in PLATFORM_MARKERS:
            errors.append(f"no marker environment for the platform {platform}")
            continue
        for python in PYTHONS:
            where = f"{platform}, Python {python}"
            by_dist: dict[str, list[str]] = defaultdict(list)
            for name in wheels_for(names, platform, python):
                by_dist[canonicalize_name(wheel_tags(name)[0])].append(name)
            for dist, found in sorted(by_dist.items()):
                if len(found) > 1:
                    errors.append(f"{where}: {len(found)} wheels of {dist}: {found}")
            environment = {
                **default_environment(),
                **PLATFORM_MARKERS[platform],
                "python_version": python,
                "python_full_version": f"{python}.0",
                "implementation_name": "cpython",
                "platform_python_implementation": "CPython",
                "extra": "",
            }
            pending = [(Requirement(d), "pyproject.toml") for d in dependencies]
            reached: set[str] = set()
            while pending:
                requirement, by = pending.pop()
                if requirement.marker is not None and not requirement.marker.evaluate(environment):
                    continue
                dist = canonicalize_name(requirement.name)
                if dist in FROM_BLENDER:
                    continue
                if dist not in by_dist:
                    errors.append(f"{where}: {by} requires {requirement}, which is not bundled")
                    continue
                wheel = by_dist[dist][0]
                version = Version(wheel_tags(wheel)[1])
                if not requirement.specifier.contains(version, prereleases=True):
                    errors.append(f"{where}: {by} requires {requirement}, but {wheel} is bundled")
                if dist not in reached:
                    reached.add(dist)
                    used.add(wheel)
                    pending += [(r, wheel) for r in wheel_requirements(wheels_dir / wheel)]
            for dist in sorted(set(by_dist) - reached):
                errors.append(f"{where}: {by_dist[dist][0]} is bundled but nothing requires it")
    for name in names:
        if name not in used and not any(name in e for e in errors):
            errors.append(f"{name} is installed by no platform and Python of the manifest")
    if errors:
        raise SystemExit(
            "build_extension: the manifest's wheels do not match:\n  " + "\n  ".join(errors)
        )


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
        # A cpXY wheel is asked for as Python X.Y; a pure one for the first of them.
        python_version = wheel_pythons(group[0])[0]
        command = [
            sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check",
            "--no-deps", "--only-binary=:all:", "--python-version", python_version,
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


def zip_platform(path: Path) -> str:
    """The platform of a zip that `--split-platforms` built: `..._linux_x64.zip` -> `linux-x64`."""
    return "-".join(path.stem.rsplit("-", 1)[-1].split("_", 1))


def check_zip(path: Path, names: list[str], platform: str | None = None) -> None:
    """Fail if a built zip holds anything besides the add-on and the manifest's wheels, or,
    given its platform, lacks any wheel that the manifest lists for that platform."""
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
    if platform is not None:
        expected = {n for n in names if platform_compatible(platform, n)}
        if missing := sorted(expected - wheels):
            raise SystemExit(f"build_extension: {path.name} lacks the wheels {missing}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--download-only", action="store_true", help="only fill ./wheels/")
    args = parser.parse_args()

    names = manifest_wheels()
    download_wheels(names)
    if args.download_only:
        return 0

    check_wheel_set(names, manifest_platforms(), solver_dependencies())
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
    if sorted(zip_platform(p) for p in zips) != sorted(manifest_platforms()):
        raise SystemExit(
            f"build_extension: the zips {[p.name for p in zips]} are not one per platform"
        )
    for path in zips:
        check_zip(path, names, zip_platform(path))
        print(f"{path.relative_to(REPO)}: {path.stat().st_size / 2**20:.1f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
