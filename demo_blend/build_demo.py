# SPDX-License-Identifier: GPL-3.0-or-later
"""Build ``demo_blend/curve_morph_demo.blend``: several morphs side by side, baked, with a
camera, ready to play and render.

Run from the repository root with the project's venv (the ``bpy`` module)::

    .venv/bin/python demo_blend/build_demo.py [--out FILE] [--render DIR]

Rows, top to bottom: circle → star; the articulated L (an arm bending at the elbow) with
BV² and, beside it, with H²; square → circle. The input curves sit in a collection that is
hidden in renders, so a render shows only the morphs. ``--render DIR`` also renders every
morph (frames and a contact sheet) with ``curve_morph.render_morph``.

The add-on is enabled exactly as the tests do it (``tools/addon_env.py``: a scratch
``BLENDER_USER_RESOURCES`` with the extension linked in), so no user configuration is
touched.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))

import addon_env  # noqa: E402  (must come before bpy)
import bpy  # noqa: E402
import numpy as np  # noqa: E402

FRAMES = (1, 48)
SETTINGS = {"steps": 9, "points": 96}
ROW = 3.6  # vertical spacing between rows


def _poly(name, points, location, collection):
    points = np.asarray(points, dtype=np.float64)
    xyzw = np.zeros((len(points), 4))
    xyzw[:, :2] = points
    xyzw[:, 3] = 1.0
    curve = bpy.data.curves.new(name, "CURVE")
    curve.dimensions = "2D"
    curve.fill_mode = "BOTH"  # filled, so it renders as a flat silhouette
    spline = curve.splines.new("POLY")
    spline.points.add(len(points) - 1)
    spline.points.foreach_set("co", xyzw.astype(np.float32).ravel())
    spline.use_cyclic_u = True
    ob = bpy.data.objects.new(name, curve)
    ob.location = location
    collection.objects.link(ob)
    return ob


def _circle(name, location, collection, radius=1.0):
    angles = 2 * np.pi * np.arange(64) / 64
    return _poly(name, radius * np.stack([np.cos(angles), np.sin(angles)], 1), location,
                 collection)  # fmt: skip


def _star(name, location, collection, tips=5, outer=1.1, inner=0.5):
    angles = np.pi / 2 + np.arange(2 * tips) * np.pi / tips
    radii = np.where(np.arange(2 * tips) % 2 == 0, outer, inner)
    points = np.stack([radii * np.cos(angles), radii * np.sin(angles)], 1)
    return _poly(name, points, location, collection)


def _square(name, location, collection, size=1.8):
    h = size / 2
    return _poly(name, [(-h, -h), (h, -h), (h, h), (-h, h)], location, collection)


def _arm(name, location, collection, elbow_degrees):
    """An arm of two 0.4-wide segments of length 1.6 meeting at the elbow (the origin);
    ``elbow_degrees`` is the forearm's angle from the upper arm's line (0: straight)."""
    w, length = 0.2, 1.6
    theta = math.radians(elbow_degrees)
    # Upper arm points up from the elbow; the forearm leaves downwards, turned by theta.
    down = np.array([math.sin(theta), -math.cos(theta)])
    side = np.array([-down[1], down[0]])
    upper = [(-w, length), (-w, 0.0)]
    forearm = [tuple(-w * side + length * down), tuple(w * side + length * down)]
    # The inner corner of the bend: where the two inner edges meet.
    inner = (w, w * math.tan(theta / 2))
    points = (
        [*upper, *forearm, inner, (w, length)]
        if elbow_degrees
        else [(-w, length), (-w, -length), (w, -length), (w, length)]
    )
    return _poly(name, points, location, collection)


def build(out: Path, render_dir: Path | None) -> None:
    started = time.monotonic()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_env.enable()
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = FRAMES
    scene.render.fps = 24
    inputs = bpy.data.collections.new("Inputs")
    scene.collection.children.link(inputs)
    inputs.hide_render = True  # the render shows the morphs only

    pairs = [
        ("bv2", _circle("Circle", (0, 0, 0), inputs), _star("Star", (3.5, 0, 0), inputs)),
        (
            "bv2",
            _arm("Arm bent (BV²)", (0, -ROW, 0), inputs, 90),
            _arm("Arm straight (BV²)", (3.5, -ROW, 0), inputs, 0),
        ),
        (
            "h2",
            _arm("Arm bent (H²)", (8.0, -ROW, 0), inputs, 90),
            _arm("Arm straight (H²)", (11.5, -ROW, 0), inputs, 0),
        ),
        (
            "bv2",
            _square("Square", (0, -2 * ROW, 0), inputs),
            _circle("Circle 2", (3.5, -2 * ROW, 0), inputs),
        ),
    ]
    morphs = []
    for metric, source, target in pairs:
        t = time.monotonic()
        result = bpy.ops.curve_morph.geodesic_morph(
            source=source.name, target=target.name, metric=metric.upper(),
            use_scene_frame_range=False, frame_start=FRAMES[0], frame_end=FRAMES[1],
            **SETTINGS,
        )  # fmt: skip
        if result != {"FINISHED"}:
            raise SystemExit(f"morph {source.name} → {target.name} failed")
        morph = bpy.data.objects[f"{source.name} → {target.name}"]
        morphs.append(morph)
        print(f"baked {morph.name} ({metric}) in {time.monotonic() - t:.1f} s", flush=True)

    # A top-down orthographic camera over all rows, and a flat Workbench look.
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    camera.data.type = "ORTHO"
    camera.data.ortho_scale = 18.0  # 18 × 10 units at 16:9: all three rows
    camera.location = (5.75, -ROW, 20.0)
    scene.collection.objects.link(camera)
    scene.camera = camera
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = 1280, 720
    scene.display.shading.light = "FLAT"
    scene.display.shading.color_type = "SINGLE"
    scene.display.shading.single_color = (0.05, 0.05, 0.05)
    scene.view_settings.view_transform = "Standard"
    world = bpy.data.worlds.new("White")
    world.color = (1.0, 1.0, 1.0)
    scene.world = world

    out.parent.mkdir(parents=True, exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(out), check_existing=False)
    print(f"wrote {out} in {time.monotonic() - started:.1f} s", flush=True)

    if render_dir is not None:
        for morph in morphs:
            t = time.monotonic()
            result = bpy.ops.curve_morph.render_morph(
                object=morph.name, directory=str(render_dir), width=256, height=256,
                sheet_tiles=8, overwrite=True,
            )  # fmt: skip
            print(f"rendered {morph.name} in {time.monotonic() - t:.1f} s: {result}", flush=True)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "demo_blend" / "curve_morph_demo.blend")
    parser.add_argument("--render", type=Path, metavar="DIR", help="also render every morph")
    args = parser.parse_args(argv)
    build(args.out, args.render)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
