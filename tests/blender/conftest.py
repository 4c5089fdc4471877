"""The real-Blender tier: Debian's Blender 4.3.2 (Python 3.13, numpy 2.2) in the chroot that
`make blender` sets up, with the official zip installed into it.

The `bpy` module cannot run `invoke`, modal operators or timers, nor Blender's own command line,
so these tests drive a real Blender, headless and in a window under Xvfb. Each Blender runs
inside the chroot in a private mount namespace, with the repository bind-mounted read-only at
/repo and a scratch folder of this test session at /scratch; nothing stays mounted afterwards.

The whole tier is skipped, with the reason, when the chroot is absent or we are not root.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BASE = REPO / ".blender"
ROOT = BASE / "root"
SCRIPTS = "/repo/tests/blender/scripts"
EXTENSION_ID = "curve_morph"
MODULE = f"bl_ext.user_default.{EXTENSION_ID}"
PLATFORMS = ("linux-x64", "windows-x64", "macos-arm64")
# Headless Blender with factory settings: what a user's own preferences hold must not matter.
BACKGROUND = ("blender", "-b", "--factory-startup")


def _missing_reason() -> str | None:
    if not any(BASE.glob("ready-*")) or not (ROOT / "usr/bin/blender").exists():
        return "no real Blender: run `make blender` (tools/setup_blender.sh, as root) first"
    if os.geteuid() != 0:
        return "the real-Blender tier needs root (chroot and mount namespaces)"
    if not (REPO / "__init__.py").is_file() or not (REPO / "addon").is_dir():
        return "the add-on is not in the repository yet (no __init__.py or addon/)"
    return None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    reason = _missing_reason()
    if reason is None:
        return
    here = Path(__file__).parent
    for item in items:
        if here in Path(str(item.path)).parents:
            item.add_marker(pytest.mark.skip(reason=reason))


# Mounts /proc, /sys and /dev, the repository read-only at /repo and the scratch folder at
# /scratch, then runs the command in the chroot with a clean environment. The namespace, and
# with it every mount, ends with the command.
_ENTER = r"""
root=$1; repo=$2; scratch=$3; shift 3
mount -t proc proc "$root/proc"
mount --rbind /sys "$root/sys"
mount --rbind /dev "$root/dev"
mkdir -p "$root/repo" "$root/scratch"
mount --bind "$repo" "$root/repo"
mount -o remount,bind,ro "$root/repo"
mount --bind "$scratch" "$root/scratch"
exec chroot "$root" "$@"
"""


@dataclass
class Chroot:
    """Runs commands in the chroot; `scratch` is the host folder seen there as /scratch."""

    scratch: Path

    def run(
        self,
        args: list[str],
        *,
        env: dict[str, str] | None = None,
        timeout: float = 600,
        check: bool = True,
    ) -> subprocess.CompletedProcess[str]:
        base_env = {
            "HOME": "/root",
            "LANG": "C.UTF-8",
            "PATH": "/usr/local/bin:/usr/bin:/bin",
            # Nothing a test does may touch a real user's Blender configuration.
            "BLENDER_USER_RESOURCES": "/scratch/user",
        }
        command = [
            *"unshare --mount --propagation private -- /bin/sh -euc".split(),
            *(_ENTER, "sh", str(ROOT), str(REPO), str(self.scratch)),
            *("/usr/bin/env", "-i"),
            *(f"{k}={v}" for k, v in {**base_env, **(env or {})}.items()),
            *args,
        ]
        result = subprocess.run(
            command, capture_output=True, text=True, timeout=timeout, check=False
        )
        # Blender's output is the evidence when something fails: keep it in the test log.
        sys.stdout.write(f"$ {' '.join(args)}\n{result.stdout}{result.stderr}")
        if check and result.returncode != 0:
            pytest.fail(
                f"exit {result.returncode}: {' '.join(args)}\n{result.stdout}\n{result.stderr}"
            )
        return result

    def blender_python(
        self, script: str, *script_args: str, extra: tuple[str, ...] = (), **kwargs
    ) -> subprocess.CompletedProcess[str]:
        """Run a script from tests/blender/scripts in background Blender; it fails the test on
        any uncaught exception (`--python-exit-code`)."""
        return self.run(
            [
                *BACKGROUND,
                *extra,
                "--python-exit-code",
                "1",
                "--python",
                f"{SCRIPTS}/{script}",
                "--",
                *script_args,
            ],
            **kwargs,
        )


def load_build_extension():
    """The packaging checks of tools/build_extension.py, so both tiers check zips alike."""
    spec = importlib.util.spec_from_file_location(
        "build_extension", REPO / "tools" / "build_extension.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def build_extension():
    return load_build_extension()


@pytest.fixture(scope="session")
def chroot(tmp_path_factory: pytest.TempPathFactory) -> Chroot:
    scratch = tmp_path_factory.mktemp("blender")
    (scratch / "user").mkdir()
    return Chroot(scratch)


@pytest.fixture(scope="session")
def wheels() -> list[str]:
    """The manifest's wheel names; skips when `make extension` has not downloaded them."""
    names = load_build_extension().manifest_wheels(REPO / "blender_manifest.toml")
    missing = [n for n in names if not (REPO / "wheels" / n).is_file()]
    if missing:
        pytest.skip(f"{len(missing)} of the manifest's wheels are missing: run `make extension`")
    return names


@pytest.fixture(scope="session")
def official_zips(chroot: Chroot, wheels: list[str]) -> dict[str, Path]:
    """The extension built by Blender 4.3's own `blender -c extension build`, one zip per
    platform, from the repository as it is (host paths, by platform)."""
    out = chroot.scratch / "dist"
    out.mkdir()
    chroot.run(
        [
            *BACKGROUND,
            *"-c extension build --source-dir /repo --output-dir /scratch/dist".split(),
            "--split-platforms",
        ],
        timeout=300,
    )
    zips = {p: sorted(out.glob(f"{EXTENSION_ID}-*-{p.replace('-', '_')}.zip")) for p in PLATFORMS}
    return {p: paths[0] for p, paths in zips.items() if len(paths) == 1}


@pytest.fixture(scope="session")
def installed(chroot: Chroot, official_zips: dict[str, Path]) -> str:
    """Installs and enables the official Linux zip in the scratch user resources, as a user
    would from Blender's command line; returns the add-on's module name. The chroot has no JAX
    of its own: the zip's cp313 wheels bring it."""
    result = chroot.run(
        [
            *"blender -b -c extension install-file -r user_default -e".split(),
            f"/scratch/dist/{official_zips['linux-x64'].name}",
        ],
        timeout=300,
    )
    assert "incompatible" not in result.stdout + result.stderr
    return MODULE


@pytest.fixture(scope="session")
def scene_blend(chroot: Chroot) -> str:
    """A .blend with two closed planar curves, "A" (the source) and "B" (the target)."""
    chroot.blender_python("make_scene.py", "/scratch/in.blend", timeout=120)
    return "/scratch/in.blend"
