# SPDX-License-Identifier: GPL-3.0-or-later
"""Open splines (strokes) end to end on the real bpy module and the real solver: read,
solved open, baked as open splines with exact first and last keys, sources untouched."""

from __future__ import annotations

import importlib

import bpy
import numpy as np
from curve_helpers import FAST, fingerprint, key_points, make_curve, make_poly, world

# Keys and matrices are float32 in Blender: 1e-6 is rounding for shapes of size ~1-4.
FLOAT32_ATOL = 1e-6


def _stroke(bend: float, dx: float = 0.0, dy: float = 0.0, points: int = 30) -> np.ndarray:
    """A stroke of length about 2 bent by ``bend``, from ``(dx, dy)`` rightwards."""
    t = np.linspace(0.0, 1.0, points)
    return np.stack([2.0 * t + dx, bend * np.sin(np.pi * t) + dy], -1)


def _distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance of each point ``(k, 3)`` to the open polyline ``(m, 3)``."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    t = np.clip(
        np.einsum("kmi,mi->km", points[:, None] - a[None], ab) / np.sum(ab * ab, axis=1), 0, 1
    )
    nearest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None] - nearest, axis=-1).min(axis=1)


def _morph(**options) -> set[str]:
    values = {**FAST, "use_scene_frame_range": False, "frame_start": 1, "frame_end": 24}
    return bpy.ops.curve_morph.geodesic_morph(**{**values, **options})


def test_an_open_stroke_pair_bakes_open_splines_with_exact_ends(extension) -> None:
    source = make_poly("Stroke A", _stroke(0.3), cyclic=False)
    # The target drawn the other way: the morph matches it end to end instead of flipping.
    target = make_poly("Stroke B", _stroke(-0.5, 0.5, 2.0)[::-1], cyclic=False)
    before = {ob.name: fingerprint(ob) for ob in (source, target)}
    assert _morph(source="Stroke A", target="Stroke B") == {"FINISHED"}
    ob = bpy.data.objects["Stroke A → Stroke B"]
    (spline,) = ob.data.splines
    assert (spline.type, spline.use_cyclic_u, len(spline.points)) == ("POLY", False, 64)
    blocks = ob.data.shape_keys.key_blocks
    source_world = world(source, np.c_[_stroke(0.3), np.zeros(30)])
    target_world = world(target, np.c_[_stroke(-0.5, 0.5, 2.0)[::-1], np.zeros(30)])
    first, last = key_points(ob, 1), key_points(ob, len(blocks) - 1)
    # First key: the source stroke resampled, from its first point to its last.
    assert _distance_to_polyline(first, source_world).max() < FLOAT32_ATOL
    np.testing.assert_allclose(first[[0, -1]], source_world[[0, -1]], atol=FLOAT32_ATOL)
    # Last key: on the target stroke, the source's first point on the target's near end.
    assert _distance_to_polyline(last, target_world).max() < FLOAT32_ATOL
    np.testing.assert_allclose(last[[0, -1]], target_world[[-1, 0]], atol=FLOAT32_ATOL)
    assert {name: fingerprint(bpy.data.objects[name]) for name in before} == before


def test_a_curve_of_open_and_closed_splines_morphs_part_by_part(extension) -> None:
    ring = np.stack([np.cos(np.linspace(0, 2 * np.pi, 24, endpoint=False)),
                     np.sin(np.linspace(0, 2 * np.pi, 24, endpoint=False))], -1)  # fmt: skip
    source = make_curve("Mixed A", [ring, _stroke(0.2, 2.0)], cyclic=[True, False])
    target = make_curve(
        "Mixed B", [1.3 * ring + np.array([0.0, 0.5]), _stroke(-0.4, 2.5)], cyclic=[True, False]
    )
    before = {ob.name: fingerprint(ob) for ob in (source, target)}
    assert _morph(source="Mixed A", target="Mixed B", output_type="BEZIER") == {"FINISHED"}
    ob = bpy.data.objects["Mixed A → Mixed B"]
    assert [(s.type, s.use_cyclic_u) for s in ob.data.splines] == [
        ("BEZIER", True),
        ("BEZIER", False),
    ]
    # The stroke's first key starts and ends on the source stroke's endpoints.
    points = len(ob.data.splines[0].bezier_points)
    stroke_first = key_points(ob, 1)[points:]
    stroke_world = world(source, np.c_[_stroke(0.2, 2.0), np.zeros(30)])
    np.testing.assert_allclose(stroke_first[[0, -1]], stroke_world[[0, -1]], atol=FLOAT32_ATOL)
    assert {name: fingerprint(bpy.data.objects[name]) for name in before} == before


def test_the_path_figure_draws_a_stroke_open(extension) -> None:
    """Every step, the source and the target of an open stroke's morph are drawn open: no
    line of the figure returns to its first point (a closed spline's lines do)."""
    path_figure = importlib.import_module(f"{extension.__name__}.addon.path_figure")
    make_poly("Stroke A", _stroke(0.3), cyclic=False)
    make_poly("Stroke B", _stroke(-0.5, 0.5, 2.0), cyclic=False)
    assert _morph(source="Stroke A", target="Stroke B") == {"FINISHED"}
    ob = bpy.data.objects["Stroke A → Stroke B"]
    figure = path_figure.draw_path_figure(ob, 128, 64)
    lines = [line.get_xydata() for line in figure.axes[0].get_lines()]
    steps = len(ob.data.shape_keys.key_blocks) - 1
    assert len(lines) == steps + 2  # the steps, then the source and the target
    for line in lines:
        assert np.linalg.norm(line[0] - line[-1]) > 1.0  # the stroke's two ends, ~2 apart
