# SPDX-License-Identifier: GPL-3.0-or-later
"""The batch command's entry point (what ``blender -c curve_morph ...`` runs), called as a
function under the bpy module."""

from __future__ import annotations

import json
from pathlib import Path

import bpy
import pytest
from curve_helpers import FAST, make_poly, square, star

FAST_FLAGS = ["--steps", "5", "--points", "64", "--max-iterations", str(FAST["max_iterations"])]


@pytest.fixture
def scene_blend(extension, tmp_path: Path) -> Path:
    """A .blend with the curves A, B (a pair) and C, and a mesh M."""
    make_poly("A", square(2.0))
    make_poly("B", star(), location=(3.0, 0.0, 0.0))
    make_poly("C", square(1.0), location=(-3.0, 0.0, 0.0), rotation=(0.0, 0.0, 0.5))
    mesh = bpy.data.objects.new("M", bpy.data.meshes.new("M"))
    bpy.context.scene.collection.objects.link(mesh)
    path = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), copy=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    from addon_env import enable

    enable()
    return path


def _objects_in(path: Path) -> dict[str, int]:
    """Object names in a .blend, each with its number of shape keys (0 if none)."""
    bpy.ops.wm.open_mainfile(filepath=str(path))
    return {
        ob.name: len(ob.data.shape_keys.key_blocks)
        if ob.type == "CURVE" and ob.data.shape_keys
        else 0
        for ob in bpy.data.objects
    }


def _main(extension, *argv: str) -> int:
    return extension.addon.batch.main([str(a) for a in argv])


def _write_jobs(tmp_path: Path, data: object) -> Path:
    path = tmp_path / "jobs.json"
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return path


def test_one_pair(extension, scene_blend: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "out.blend"
    code = _main(
        extension, "--blend", scene_blend, "--source", "A", "--target", "B", *FAST_FLAGS,
        "--out", out,
    )  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "[1/1] A → B: baked 'A → B'" in captured.out
    assert f"wrote {out}" in captured.out
    assert _objects_in(out) == {"A": 0, "B": 0, "C": 0, "M": 0, "A → B": 6}
    # Atomic write: nothing but the input and the output is left in the folder.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.blend", "scene.blend"]


def test_second_start_flag_reaches_the_solver(extension, scene_blend, tmp_path, capsys) -> None:
    # The morph records the solver's message, which names the warm start it kept, and the
    # settings it was made with.
    out = tmp_path / "out.blend"
    code = _main(
        extension, "--blend", scene_blend, "--source", "A", "--target", "B", *FAST_FLAGS,
        "--second-start", "--out", out,
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    bpy.ops.wm.open_mainfile(filepath=str(out))
    record = bpy.data.objects["A → B"].curve_morph
    assert "of the warm starts" in record.message
    assert json.loads(record.settings_json)["second_start"] is True


def test_jobs_file_with_a_failing_pair(extension, scene_blend, tmp_path, capsys) -> None:
    """The bad pair is reported, the others are baked and saved, the exit status is 1."""
    out = tmp_path / "many.blend"
    out.write_bytes(b"an older file, to be replaced")
    jobs = _write_jobs(
        tmp_path,
        {
            "blend": "scene.blend",
            "out": "many.blend",
            "defaults": FAST,
            "jobs": [
                {"source": "A", "target": "B"},
                {"source": "A", "target": "Nope"},
                {"source": "C", "target": "B", "metric": "h2", "name": "C smooth"},
                {"source": "A", "target": "M"},
            ],
        },
    )
    code = _main(extension, "--jobs", jobs)
    captured = capsys.readouterr()
    assert code == 1
    assert "[2/4] A → Nope: FAILED: there is no object called 'Nope'" in captured.out
    assert "[4/4] A → M: FAILED: the target 'M' is a mesh" in captured.out
    assert "2 of 4 pairs failed" in captured.err
    objects = _objects_in(out)
    assert objects == {"A": 0, "B": 0, "C": 0, "M": 0, "A → B": 6, "C smooth": 6}
    assert bpy.data.objects["C smooth"].curve_morph.metric == "h2"


def test_every_pair_failing_writes_nothing(extension, scene_blend, tmp_path, capsys) -> None:
    out = tmp_path / "out.blend"
    jobs = _write_jobs(tmp_path, [{"source": "A", "target": "A"}])
    code = _main(extension, "--jobs", jobs, "--blend", scene_blend, "--out", out)
    assert code == 1
    assert "every pair failed" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("jobs", "message"),
    [
        ("{not json", "is not valid JSON"),
        ({"jobs": [{"source": "A", "target": "B"}], "colour": "red"}, "unknown key(s) 'colour'"),
        ({"jobs": []}, '"jobs" must be a non-empty list'),
        ({"jobs": [{"source": "A"}]}, 'job 1 needs "target"'),
        ({"jobs": [{"source": "A", "target": "B", "steps": "many"}]}, "steps must be a whole"),
        ({"jobs": [{"source": "A", "target": "B", "stepz": 3}]}, "unknown setting(s) 'stepz'"),
        ({"jobs": [{"source": "A", "target": "B", "eps": 0}]}, "eps must be a finite number > 0"),
        ({"defaults": [1], "jobs": [{"source": "A", "target": "B"}]}, '"defaults" must be'),
        ([["A", "B"]], "job 1 must be an object"),
    ],
)
def test_bad_jobs_file(extension, scene_blend, tmp_path, capsys, jobs, message) -> None:
    """A bad jobs file is refused before anything is opened: exit 2, nothing written."""
    out = tmp_path / "out.blend"
    code = _main(extension, "--jobs", _write_jobs(tmp_path, jobs), "--blend", scene_blend,
                 "--out", out)  # fmt: skip
    assert code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--out", "{tmp}/missing/out.blend"], "the folder {tmp}/missing does not exist"),
        (["--out", "{tmp}"], "is a folder"),
        (
            ["--out", "{tmp}/out.blend", "--render", "{tmp}/r", "--render-engine", "povray"],
            "--render: unknown render engine 'POVRAY'",
        ),
        (
            ["--out", "{tmp}/out.blend", "--render", "{tmp}/r", "--render-size", "0", "64"],
            "--render: the image width must be 1 to",
        ),
        (
            ["--out", "{tmp}/out.blend", "--render", "{tmp}/r", "--render-format", "tiff"],
            "--render: unknown frame format 'TIFF'; choose PNG or EXR",
        ),
        (
            ["--out", "{tmp}/out.blend", "--render", "{tmp}/r", "--render-size", "64", "0"],
            "--render: the image height must be 1 to 8192 pixels, not 0",
        ),
        (["--out", "{tmp}/out.blend", "--jobs", "{tmp}/jobs.json"], "either --jobs or --source"),
        (["--out", "{tmp}/out.blend", "--steps", "1"], "steps must be an integer >= 2"),
        (["--out", "{tmp}/out.blend", "--metric", "l2"], "invalid choice: 'l2'"),
        (["--out", "{tmp}/out.blend", "--blend", "{tmp}/nope.blend"], "does not exist"),
    ],
)
def test_bad_arguments(extension, scene_blend, tmp_path, capsys, arguments, message) -> None:
    """Bad arguments, an unwritable output or a missing input: exit 2 before any work."""
    argv = ["--blend", scene_blend, "--source", "A", "--target", "B"]
    argv += [a.format(tmp=tmp_path) for a in arguments]
    assert _main(extension, *argv) == 2
    assert message.format(tmp=tmp_path) in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.blend"]
