# SPDX-License-Identifier: GPL-3.0-or-later
"""Morphs of texts and of curves with several splines, end to end on the real bpy module
and the real solver: one morph object with a spline per part, exact ends, holes kept
inside, the inputs untouched, and a pairing given by hand.

Small solves (4 steps × 32 points, a few iterations): these tests are about the add-on's
reading and bake, not about the solver's accuracy.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from types import SimpleNamespace

import bpy
import numpy as np
import pytest
from curve_helpers import (
    datablock_counts,
    distance_to_polygon,
    filled_area,
    key_points,
    make_curve,
    make_text,
    point_in_polygon,
    regular_polygon,
    select_pair,
    snapshot,
    square,
    star,
    text_fingerprint,
)

SMALL = {"steps": 4, "points": 32, "max_iterations": 10}

# Blender stores keys in float32: 1e-5 relative to the shapes' size (about 1 to 3) is
# rounding, not a different point.
FLOAT32_RTOL = 1e-5


def _run(extension, source: str, target: str, **values):
    """Plan, solve and bake one morph as the operator does: ``(object, result, plan)``."""
    morph, settings = extension.addon.morph, extension.addon.settings
    chosen = settings.MorphSettings(**{**SMALL, **values})
    plan = morph.plan_morph(bpy.context, chosen, source, target)
    ob, result = morph.run_morph(bpy.context, chosen, source_name=source, target_name=target)
    return ob, result, plan


def _key_splines(ob: bpy.types.Object, index: int) -> list[np.ndarray]:
    """One shape key's points (world space), split into the morph's splines."""
    counts = [len(spline.points) or len(spline.bezier_points) for spline in ob.data.splines]
    return np.split(key_points(ob, index), np.cumsum(counts)[:-1])


def _size(*arrays: np.ndarray) -> float:
    points = np.concatenate([a.reshape(-1, a.shape[-1]) for a in arrays])
    return float(np.linalg.norm(np.ptp(points, axis=0)))


def test_text_to_text_bakes_every_letter_exactly_at_both_ends(extension) -> None:
    source = make_text("AB", "AB")
    target = make_text("OP", "OP", location=(0.2, -1.2, 0.0))
    texts = {name: text_fingerprint(bpy.data.objects[name]) for name in ("AB", "OP")}
    counts = datablock_counts()

    ob, result, plan = _run(extension, "AB", "OP")

    # The texts are as they were; the morph is one object with its curve, key and action.
    assert {name: text_fingerprint(bpy.data.objects[name]) for name in texts} == texts
    grown = {kind: counts[kind] + 1 for kind in ("objects", "curves", "shape_keys", "actions")}
    assert datablock_counts() == {**counts, **grown}
    assert ob.type == "CURVE" and ob.data.dimensions == "2D"
    # A: outline + hole; B: outline + two holes. O and P: outline + hole each.
    assert [len(s) for s in (plan.source.splines, plan.target.splines)] == [5, 4]
    splines = ob.data.splines
    assert len(splines) == len(result.paths) == len(result.pairs) >= 5
    assert [len(spline.points) for spline in splines] == [p.shape[1] for p in result.paths]
    assert all(spline.use_cyclic_u and spline.type == "POLY" for spline in splines)
    blocks = ob.data.shape_keys.key_blocks
    assert len(blocks) == 1 + SMALL["steps"]

    size = _size(*plan.source.splines, *plan.target.splines)
    tolerance = FLOAT32_RTOL * size
    first, last = _key_splines(ob, 1), _key_splines(ob, len(blocks) - 1)
    for k, pair in enumerate(result.pairs):
        path_world = plan.plane.from_plane(result.paths[k])
        np.testing.assert_allclose(first[k], path_world[0], atol=tolerance)
        np.testing.assert_allclose(last[k], path_world[-1], atol=tolerance)
        # Paired ends lie on the letters' outlines (the solver resamples them).
        if pair.source is not None:
            outline = plan.source.splines[pair.source]
            assert distance_to_polygon(first[k], outline).max() < tolerance
        if pair.target is not None:
            outline = plan.target.splines[pair.target]
            assert distance_to_polygon(last[k], outline).max() < tolerance

    record = ob.curve_morph
    assert record.parts == len(result.paths)
    assert record.points == sum(p.shape[1] for p in result.paths)
    # Letters by position: A to O, B to P, their holes alike; one hole of B has no partner.
    assert record.pairing == "A→O, A hole→O hole, B→P, B hole→P hole, −1 shrunk"
    summary = json.loads(record.result_json)
    assert len(summary["pairs"]) == record.parts
    assert record.source == source and record.target == target


def _ring(name: str, outer: np.ndarray, hole: np.ndarray, location) -> bpy.types.Object:
    ob = make_curve(name, [outer, hole], location=location)
    ob.data.fill_mode = "BOTH"
    return ob


def _area(points: np.ndarray) -> float:
    x, y = points[:, 0], points[:, 1]
    return 0.5 * abs(float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))


def test_a_ring_keeps_its_hole_inside_and_fills_around_it(extension, tmp_path: Path) -> None:
    _ring("Square Ring", square(2.0), square(0.8), (0.0, 0.0, 0.0))
    _ring(
        "Star Ring", star(5, 1.3, 0.8), regular_polygon(12, 0.35) + np.array([0.1, 0.05]), (3, 0, 0)
    )
    ob, result, _ = _run(extension, "Square Ring", "Star Ring")

    assert [(p.kind, p.how) for p in result.pairs] == [("island", "geodesic"), ("hole", "geodesic")]
    assert len(ob.data.splines) == 2 and ob.data.fill_mode == "BOTH"
    inverse = np.linalg.inv(np.array(ob.matrix_world))
    for index in range(1, len(ob.data.shape_keys.key_blocks)):
        outer, hole = (world_points @ inverse[:3, :3].T + inverse[:3, 3] for world_points in
                       _key_splines(ob, index))  # fmt: skip
        assert point_in_polygon(hole[:, :2], outer[:, :2]).all(), f"step {index - 1}"
        assert not point_in_polygon(outer[:, :2], hole[:, :2]).any(), f"step {index - 1}"
    # Blender fills even-odd: the ring's area, the hole left open, at both ends.
    settings = json.loads(ob.curve_morph.settings_json)
    last = len(ob.data.shape_keys.key_blocks) - 1
    for frame, index in ((settings["frame_start"], 1), (settings["frame_end"], last)):
        bpy.context.scene.frame_set(frame)
        outer, hole = _key_splines(ob, index)
        expected = _area(outer[:, :2]) - _area(hole[:, :2])
        assert filled_area(ob) == pytest.approx(expected, rel=1e-4)

    # The path figure reads the keys back spline by spline.
    path_figure = extension.addon.path_figure
    paths = path_figure.baked_paths(ob)
    assert [p.shape for p in paths] == [(SMALL["steps"], p.shape[1], 2) for p in result.paths]
    if path_figure.matplotlib_available():
        path_figure.write_path_figure(ob, tmp_path / "figure.png", 64, 64)
        assert (tmp_path / "figure.png").stat().st_size > 0


def test_a_pairing_by_hand_grows_and_shrinks_the_holes(extension, capfd) -> None:
    _ring("Square Ring", square(2.0), square(0.8), (0.0, 0.0, 0.0))
    _ring("Circle Ring", regular_polygon(24, 1.2), regular_polygon(12, 0.4), (3.0, 0.0, 0.0))
    before = snapshot()["objects"]
    ob, result, _ = _run(
        extension, "Square Ring", "Circle Ring", pairing="0:0, 1:-, -:1", output_type="bezier"
    )

    assert [(p.source, p.target, p.how) for p in result.pairs] == [
        (0, 0, "geodesic"),
        (1, None, "shrink"),
        (None, 1, "grow"),
    ]
    splines = ob.data.splines
    assert [(s.type, len(s.bezier_points)) for s in splines] == [
        ("BEZIER", path.shape[1]) for path in result.paths
    ]
    # Each spline's handles come from its own closed polygon, in every key.
    smooth_handles = extension.addon.geometry.smooth_handles
    counts = np.cumsum([0] + [len(s.bezier_points) for s in splines])
    for block in ob.data.shape_keys.key_blocks[1:]:
        arrays = {}
        for name in ("co", "handle_left", "handle_right"):
            flat = np.empty(len(block.data) * 3, dtype=np.float32)
            block.data.foreach_get(name, flat)
            arrays[name] = flat.reshape(-1, 3).astype(np.float64)
        for start, end in itertools.pairwise(counts):
            left, right = smooth_handles(arrays["co"][start:end])
            np.testing.assert_allclose(arrays["handle_left"][start:end], left, atol=1e-6)
            np.testing.assert_allclose(arrays["handle_right"][start:end], right, atol=1e-6)
    assert ob.curve_morph.pairing == "0→0, +1 grown, −1 shrunk"
    # The sidebar's Result section lists the parts and the pairing.
    labels = _result_labels(extension, ob)
    assert ["Parts", "3"] == labels[labels.index("Parts") : labels.index("Parts") + 2]
    assert labels[labels.index("Pairing") + 1] == "0→0, +1 grown, −1 shrunk"
    assert json.loads(ob.curve_morph.settings_json)["pairing"] == "0:0, 1:-, -:1"
    # The inputs are untouched.
    after = snapshot()["objects"]
    assert {name: after[name] for name in before} == before

    # The operator (reusing that solve) reports the parts and how they were paired.
    capfd.readouterr()
    options = {**SMALL, "pairing": "0:0, 1:-, -:1", "output_type": "BEZIER"}
    assert bpy.ops.curve_morph.geodesic_morph(
        source="Square Ring", target="Circle Ring", **options
    ) == {"FINISHED"}
    assert "3 parts (0→0, +1 grown, −1 shrunk), distance" in capfd.readouterr().out


class _Layout:
    """Stands in for a bpy UILayout: records the text of every label drawn."""

    def __init__(self, labels: list[str]) -> None:
        self.labels = labels
        self.alignment, self.active = "EXPAND", True

    def _child(self, *args, **kwargs) -> _Layout:
        return _Layout(self.labels)

    column = row = split = _child

    def panel(self, *args, **kwargs) -> tuple[_Layout, _Layout]:
        return _Layout(self.labels), _Layout(self.labels)

    def operator(self, *args, **kwargs):
        return SimpleNamespace()

    def label(self, text: str = "", icon: str = "NONE") -> None:
        self.labels.append(text)


def _result_labels(extension, ob: bpy.types.Object) -> list[str]:
    """The labels the sidebar's Result section draws for the morph ``ob``."""
    labels: list[str] = []
    panel = extension.addon.ui.panel.VIEW3D_PT_curve_morph
    panel._draw_result(_Layout(labels), SimpleNamespace(active_object=ob), None)
    return labels


def test_the_pairing_preview_is_the_pairing_the_morph_then_uses(extension) -> None:
    source = make_text("AB", "AB")
    target = make_text("OP", "OP", location=(0.2, -1.2, 0.0))
    select_pair(source, target)
    settings = bpy.context.scene.curve_morph
    before, counts = snapshot(), datablock_counts()

    assert bpy.ops.curve_morph.preview_pairing() == {"FINISHED"}

    # Nothing but the preview changed: no object, curve or key made, the texts untouched.
    assert snapshot() == before and datablock_counts() == counts
    ob, result, _ = _run(extension, "AB", "OP")
    assert settings.pairing_preview == ob.curve_morph.pairing
    assert settings.pairing_preview == "A→O, A hole→O hole, B→P, B hole→P hole, −1 shrunk"
    numbers = ",".join(
        ":".join("-" if index is None else str(index) for index in (pair.source, pair.target))
        for pair in result.pairs
    )
    assert settings.pairing_preview_numbers == numbers
    # The Pairing field reads those numbers back as the pairing the morph used.
    parse = extension.addon.settings.parse_pairing
    assert parse(numbers) == tuple((pair.source, pair.target) for pair in result.pairs)

    # The sidebar shows it under the pair it was made for, and not once another is chosen.
    draw = extension.addon.ui.panel._draw_preview
    labels: list[str] = []
    draw(_Layout(labels), settings, source, target)
    assert labels[labels.index("Will pair") + 1] == "A→O, A hole→O hole, B→P"
    assert labels[labels.index("As numbers") + 1] == numbers
    labels = []
    draw(_Layout(labels), settings, target, source)
    assert labels == []
    settings.pairing = "0:0,1:1,2:2,3:3,4:-"  # an override: the preview is of the old field
    labels = []
    draw(_Layout(labels), settings, source, target)
    assert labels == []

    # A pair that cannot be paired says why and leaves no stale preview.
    settings.pairing = "0:7"
    with pytest.raises(RuntimeError, match="pairing"):
        bpy.ops.curve_morph.preview_pairing()
    assert settings.pairing_preview == settings.pairing_preview_of == ""
    settings.pairing = ""


def test_the_jobs_file_takes_texts_and_a_pairing(extension, tmp_path: Path, capsys) -> None:
    make_text("AB", "AB")
    _ring("Square Ring", square(2.0), square(0.8), (0.0, 3.0, 0.0))
    make_text("Ring", "O", location=(3.0, 3.0, 0.0))
    scene = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(scene), copy=True)
    jobs = tmp_path / "jobs.json"
    jobs.write_text(
        json.dumps(
            {
                "blend": "scene.blend",
                "out": "out.blend",
                "defaults": SMALL,
                "jobs": [
                    {"source": "Square Ring", "target": "Ring", "pairing": [[0, 0], [1, 1]]},
                    {"source": "AB", "target": "Ring", "pairing": [[0, 0], [1, 1]]},
                ],
            }
        )
    )
    code = extension.addon.batch.main(["--jobs", str(jobs)])
    captured = capsys.readouterr()
    # The second job leaves B and its holes out of the pairing: refused, the first baked.
    assert code == 1
    assert "[1/2] Square Ring → Ring: baked" in captured.out
    assert "2 parts (0→O, 1 hole→O hole), distance" in captured.out
    assert "[2/2] AB → Ring: FAILED: the pairing does not fit these curves" in captured.out
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "out.blend"))
    morph = bpy.data.objects["Square Ring → Ring"]
    assert morph.curve_morph.pairing == "0→O, 1 hole→O hole"
    assert "AB → Ring" not in bpy.data.objects
