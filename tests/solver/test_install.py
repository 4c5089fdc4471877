"""`pip install` of the solver from this checkout, offline, on the Python and the stack these
tests run on. `make test` runs it on Python 3.11 with numpy 1.26.4 (`.venv`) and on Python 3.13
with numpy 2 (`.venv-py313`): the ranges `pyproject.toml` declares must admit both."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PIP = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input"]

# Run away from the checkout: the installed package alone, on this environment's JAX.
SOLVE = """
import json, math, solver_core
from solver_core import _shapes, geodesic
result = geodesic(_shapes.square(2.0), _shapes.circle(64, 1.1), steps=3, points=32,
                  max_iterations=5)
print(json.dumps({"file": solver_core.__file__, "shape": list(result.path.shape),
                  "length": result.length, "status": result.status}))
"""


def _pip(*args: str) -> subprocess.CompletedProcess[str]:
    result = subprocess.run([*PIP, *args], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return result


def test_pip_installs_the_solver_on_this_stack(tmp_path: Path) -> None:
    # The wheel holds the solver alone, built with this environment's setuptools, from a copy
    # (a build in the checkout would leave its egg-info and build/ folders there).
    source = tmp_path / "source"
    shutil.copytree(REPO / "solver_core", source / "solver_core",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    for name in ("pyproject.toml", "LICENSE"):
        shutil.copy2(REPO / name, source / name)
    _pip("wheel", "--no-deps", "--no-index", "--no-build-isolation", "-q", "-w", str(tmp_path),
         str(source))  # fmt: skip
    (wheel,) = tmp_path.glob("curve_morph-*-py3-none-any.whl")
    with zipfile.ZipFile(wheel) as z:
        top = {name.split("/", 1)[0] for name in z.namelist()}
    assert top == {"solver_core", wheel.name.split("-py3")[0] + ".dist-info"}, top

    # With no index, pip can only take what is installed here: it refuses unless this Python
    # and every installed dependency lie in the declared ranges.
    report = tmp_path / "report.json"
    _pip("install", "--dry-run", "--no-index", "--report", str(report), str(wheel))
    installs = json.loads(report.read_text())["install"]
    assert [item["metadata"]["name"] for item in installs] == ["curve-morph"], installs

    # Installed into a folder of its own, it imports from there and solves.
    site = tmp_path / "site"
    _pip("install", "--no-deps", "--no-index", "-q", "--target", str(site), str(wheel))
    env = {**os.environ, "PYTHONPATH": str(site)}
    result = subprocess.run(
        [sys.executable, "-c", SOLVE], cwd=tmp_path, env=env, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert Path(report["file"]).is_relative_to(site), report
    assert report["shape"] == [3, 32, 2], report
    assert report["status"] == "iteration_limit" and math.isfinite(report["length"]), report
