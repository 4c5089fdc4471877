# SPDX-License-Identifier: GPL-3.0-or-later
"""The committed demo scene (``demo_blend/curve_morph_demo.blend``) against what
``demo_blend/build_demo.py`` declares and makes, on the real ``bpy`` module.

A failure here after a change to the solver or the bake usually means the demo is stale:
rebuild it with ``.venv/bin/python demo_blend/build_demo.py`` (a few minutes).
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import bpy
import numpy as np
import pytest
from curve_helpers import distance_to_polygon, point_in_polygon, world

BUILD_DEMO = Path(__file__).resolve().parents[2] / "demo_blend" / "build_demo.py"


@pytest.fixture(scope="module")
def build_demo():
    """``build_demo.py`` as a module (its import only defines things; it builds nothing)."""
    spec = importlib.util.spec_from_file_location("build_demo", BUILD_DEMO)
    module = importlib.util.module_from_spec(spec)
    sys.modules["build_demo"] = module  # dataclasses look their module up by name
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop("build_demo", None)


def _keys(ob: bpy.types.Object) -> np.ndarray:
    """The morph's steps (its shape keys after the Basis): ``(steps, points, 3)``."""
    steps = []
    for block in ob.data.shape_keys.key_blocks[1:]:
        co = np.empty(len(block.data) * 3)
        block.data.foreach_get("co", co)
        steps.append(co.reshape(-1, 3))
    return np.stack(steps)


def test_the_committed_demo_is_what_build_demo_declares(extension, build_demo) -> None:
    assert build_demo.DEMO_BLEND.is_file(), "the demo .blend is not committed"
    bpy.ops.wm.open_mainfile(filepath=str(build_demo.DEMO_BLEND))
    scene = bpy.context.scene
    expected = build_demo.expected_scene()
    # Compared as one dictionary, so a failure shows every difference at once.
    assert build_demo.describe_scene(scene) == expected
    # The glyph pairs (letters, what text animation morphs) are in it, and every declared
    # pair is a different morph.
    assert {
        "Letter U → Letter V", "Letter L → Letter T", "Letter S → Letter Z", "Letter M → Letter W"
    } <= set(expected["morphs"])  # fmt: skip
    # So are a word morphed whole and a logo with holes: one object, a spline per part.
    assert expected["morphs"]["CURVE → MORPH"]["parts"] == 8
    assert expected["morphs"]["Logo → Ring"]["parts"] == 3
    assert len(expected["morphs"]) == len(build_demo.PAIRS) == 10
    # Renders show the morphs, not their inputs; the camera is the scene's.
    assert bpy.data.collections[build_demo.INPUTS].hide_render
    assert not bpy.data.collections[build_demo.MORPHS].hide_render
    assert scene.camera.data.type == "ORTHO"


def _polygon_world(ob: bpy.types.Object) -> np.ndarray:
    """A poly curve's points in world space: ``(points, 3)``."""
    (spline,) = ob.data.splines
    co = np.empty(len(spline.points) * 4)
    spline.points.foreach_get("co", co)
    return world(ob, co.reshape(-1, 4)[:, :3])


def test_one_pair_rebuilds_as_committed(extension, build_demo) -> None:
    """Baking the first declared pair again (circle → star, a few seconds) gives the morph
    the committed file holds, on any machine: the same description, ends exactly on the
    inputs, and in-betweens within the solver's stated agreement between machines."""
    pair = build_demo.PAIRS[0]
    bpy.ops.wm.open_mainfile(filepath=str(build_demo.DEMO_BLEND))
    committed = build_demo.describe_scene(bpy.context.scene)["morphs"][pair.morph_name]
    committed_keys = _keys(bpy.data.objects[pair.morph_name])

    scene, inputs, morphs = build_demo.new_demo_scene()
    ob = build_demo.bake_pair(pair, inputs, morphs)
    assert build_demo.describe_scene(scene)["morphs"] == {pair.morph_name: committed}
    assert ob.curve_morph.status == "converged"
    rebuilt = _keys(ob)
    assert rebuilt.shape == committed_keys.shape == (build_demo.STEPS, pair.points, 3)
    # The first step is the source resampled: the same numbers on every machine, up to
    # the float32 rounding of stored keys.
    np.testing.assert_allclose(rebuilt[0], committed_keys[0], atol=1e-5)
    # The last step lies on the target, here and in the committed file (whose points may
    # sit elsewhere along it: the end's parametrisation is solved too).
    target = _polygon_world(bpy.data.objects[pair.target.name])
    for keys in (rebuilt, committed_keys):
        assert distance_to_polygon(world(ob, keys[-1]), target).max() < 1e-5
    # The in-betweens: one converged solve of the same problem, which two machines end
    # within 1% of the curves' size of each other (tests/solver/test_reproducible.py).
    size = np.ptp(np.concatenate([rebuilt[0], rebuilt[-1]]), axis=0).max()
    apart = np.linalg.norm(rebuilt - committed_keys, axis=-1).max() / size
    assert apart < 0.01


def _key_splines(ob: bpy.types.Object, keys: np.ndarray) -> list[np.ndarray]:
    """``keys`` (``(steps, points, 3)``, local) split into the morph's splines."""
    counts = [len(spline.points) for spline in ob.data.splines]
    return np.split(keys, np.cumsum(counts)[:-1], axis=1)


def test_the_word_and_the_logo_keep_their_holes_and_end_on_their_inputs(
    extension, build_demo
) -> None:
    """The committed morphs of several parts (the word, the logo): at every step each hole
    lies inside its island; the first step is the source's splines and the last the
    target's, each part on the spline it is paired with, and a part that grows (or shrinks)
    starts (or ends) as a point."""
    bpy.ops.wm.open_mainfile(filepath=str(build_demo.DEMO_BLEND))
    read_shape = extension.addon.convert.read_shape
    depsgraph = bpy.context.evaluated_depsgraph_get()
    several = [pair for pair in build_demo.PAIRS if len(pair.splines) > 1]
    assert [pair.morph_name for pair in several] == ["CURVE → MORPH", "Logo → Ring"]
    for pair in several:
        ob = bpy.data.objects[pair.morph_name]
        pairs = json.loads(ob.curve_morph.result_json)["pairs"]
        parts = _key_splines(ob, _keys(ob))
        assert [part.shape[1] for part in parts] == list(pair.splines)
        ends = [
            read_shape(bpy.data.objects[shape.name], role, depsgraph).splines
            for shape, role in ((pair.source, "source"), (pair.target, "target"))
        ]
        size = np.ptp(np.concatenate([*ends[0], *ends[1]]), axis=0).max()
        # Blender keeps keys in float32.
        tolerance = 1e-5 * size
        for k, (record, path) in enumerate(zip(pairs, parts, strict=True)):
            for end, index, splines in ((path[0], record["source"], ends[0]),
                                        (path[-1], record["target"], ends[1])):  # fmt: skip
                end = world(ob, end)
                if index is None:  # grows from, or shrinks into, a point
                    assert np.ptp(end, axis=0).max() < 1e-2 * size, (pair.morph_name, k)
                else:
                    assert distance_to_polygon(end, splines[index]).max() < tolerance
            if record["kind"] == "hole":
                island = parts[record["island"]]
                for step in range(len(path)):
                    inside = point_in_polygon(path[step, :, :2], island[step, :, :2])
                    assert inside.all(), f"{pair.morph_name}: hole {k} at step {step}"
