# SPDX-License-Identifier: GPL-3.0-or-later
"""Build ``demo_blend/curve_morph_demo.blend``: several morphs side by side, baked, with a
camera, ready to play and render.

Run from the repository root with the project's venv (the ``bpy`` module)::

    .venv/bin/python demo_blend/build_demo.py [--out FILE] [--render DIR] [--no-movie]

Rows, top to bottom: circle → star; the articulated L (an arm bending at the elbow) with
BV² and, beside it, with H²; square → circle; the letters U → V and L → T, then S → Z and
M → W (in place), outlines of Blender's built-in font; the word "CURVE" → "MORPH", two text
objects morphed whole (every letter and hole a part of one morph); a logo with two holes →
a ring with one. The input curves sit in a collection that is hidden in renders, so
a render shows only the morphs. ``--render DIR`` also renders every morph with
``curve_morph.render_morph`` (frames, a contact sheet, the path figure and an MP4).

What the file holds is declared here as data (:data:`PAIRS`, :func:`expected_scene`), and
``tests/addon/test_demo.py`` checks the committed file against it with
:func:`describe_scene`, so the numbers are written once.

The add-on is enabled exactly as the tests do it (``tests/addon/addon_env.py``: a scratch
``BLENDER_USER_RESOURCES`` with the extension linked in), so no user configuration is
touched.
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "addon"))

import addon_env  # noqa: E402  (must come before bpy)
import bpy  # noqa: E402
import numpy as np  # noqa: E402

DEMO_BLEND = REPO / "demo_blend" / "curve_morph_demo.blend"
FRAMES = (1, 48)
STEPS = 9
ROW = 3.6  # vertical spacing between rows
INPUTS = "Inputs"
MORPHS = "Morphs"
CAMERA = "Camera"
# The render size of each morph's frames (``--render``); the contact sheets show 8 of them.
RENDER = {"width": 256, "height": 256, "sheet_tiles": 8}
# Capitals of Blender's built-in font are 0.7 units tall at size 1: at 3.1 they stand about
# 2.2 units, as tall as the other shapes.
GLYPH_SIZE = 3.1
# The word's letters are smaller, so the five of them fit the width of two letter pairs.
WORD_SIZE = 2.0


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


def _glyph(letter, name, location, collection):
    """The outline of ``letter`` in Blender's built-in font, as a filled 2D Bezier curve
    centred on its object's origin.

    The letter is converted to a curve and only its outer contour is kept (the one with the
    largest extent: holes, as in O or A, lie inside it): these pairs show a single outline's
    morph (the word's row morphs texts whole, holes included: :func:`_text`).
    """
    text = bpy.data.curves.new(name, "FONT")
    text.body = letter
    text.size = GLYPH_SIZE
    ob = bpy.data.objects.new(name, text)
    ob.location = location
    collection.objects.link(ob)
    with bpy.context.temp_override(
        object=ob, active_object=ob, selected_objects=[ob], selected_editable_objects=[ob]
    ):
        if bpy.ops.object.convert(target="CURVE") != {"FINISHED"}:
            raise SystemExit(f"could not convert the letter {letter} to a curve")
    ob = bpy.data.objects[name]  # the same object, now with curve data
    if text.users == 0:  # the text data is left behind, unused
        bpy.data.curves.remove(text)
    curve = ob.data
    curve.name = name

    def extent(spline):
        co = np.array([p.co[:2] for p in spline.bezier_points])
        return float(np.prod(co.max(axis=0) - co.min(axis=0)))

    outer = max(curve.splines, key=extent)
    for spline in [s for s in curve.splines if s != outer]:
        curve.splines.remove(spline)
    # Centre the letter on its origin, as the other shapes are (a text's origin is on
    # its baseline, at the left).
    count = len(outer.bezier_points)
    arrays = {}
    for attribute in ("co", "handle_left", "handle_right"):
        arrays[attribute] = np.empty(count * 3)
        outer.bezier_points.foreach_get(attribute, arrays[attribute])
    co = arrays["co"].reshape(count, 3)
    centre = np.zeros(3)
    centre[:2] = (co[:, :2].min(axis=0) + co[:, :2].max(axis=0)) / 2
    for attribute, flat in arrays.items():
        moved = flat.reshape(count, 3) - centre
        outer.bezier_points.foreach_set(attribute, moved.ravel())
    curve.dimensions = "2D"
    curve.fill_mode = "BOTH"
    return ob


def _text(body, name, location, collection):
    """A text object in Blender's built-in font, centred on its origin, morphed whole: every
    letter's outline and hole is a part of the morph (``convert.read_shape``)."""
    text = bpy.data.curves.new(name, "FONT")
    text.body = body
    text.size = WORD_SIZE
    text.align_x = "CENTER"
    text.align_y = "CENTER"
    ob = bpy.data.objects.new(name, text)
    ob.location = location
    collection.objects.link(ob)
    return ob


def _rounded_square(half, radius, centre=(0.0, 0.0), corner_points=8):
    """A square of half-side ``half`` with corners rounded by ``radius``, counter-clockwise."""
    points = []
    for k, (sx, sy) in enumerate(((1, -1), (1, 1), (-1, 1), (-1, -1))):
        corner = np.array([sx * (half - radius), sy * (half - radius)]) + centre
        angles = -np.pi / 2 + k * np.pi / 2 + np.linspace(0, np.pi / 2, corner_points)
        points.extend(corner + radius * np.stack([np.cos(angles), np.sin(angles)], 1))
    return np.array(points)


def _disc(radius, centre=(0.0, 0.0), count=48):
    angles = 2 * np.pi * np.arange(count) / count
    return np.asarray(centre) + radius * np.stack([np.cos(angles), np.sin(angles)], 1)


def _curves(name, outlines, location, collection):
    """A filled 2D poly curve of several closed splines (an island and its holes)."""
    ob = _poly(name, outlines[0], location, collection)
    for outline in outlines[1:]:
        xyzw = np.zeros((len(outline), 4))
        xyzw[:, :2] = outline
        xyzw[:, 3] = 1.0
        spline = ob.data.splines.new("POLY")
        spline.points.add(len(outline) - 1)
        spline.points.foreach_set("co", xyzw.astype(np.float32).ravel())
        spline.use_cyclic_u = True
    return ob


def _logo(name, location, collection):
    """A logo-like badge: a rounded square with a large round hole and a small one."""
    outlines = [
        _rounded_square(1.1, 0.35),
        _disc(0.42, (-0.3, 0.3)),
        _disc(0.22, (0.5, -0.5), count=32),
    ]
    return _curves(name, outlines, location, collection)


def _ring(name, location, collection):
    """A ring: a disc with one round hole, off centre."""
    return _curves(name, [_disc(1.1, count=64), _disc(0.5, (0.15, 0.1))], location, collection)


@dataclass(frozen=True)
class Shape:
    """An input curve: its object name, how it is made, where it stands."""

    name: str
    make: Callable[[str, tuple[float, float, float], bpy.types.Collection], bpy.types.Object]
    location: tuple[float, float, float]


@dataclass(frozen=True)
class DemoPair:
    """One morph of the demo: ``source`` → ``target`` under ``metric``."""

    metric: str
    source: Shape
    target: Shape
    points: int = 96
    align_translation: bool = True
    # A morph of several parts (texts, curves with holes): the points of each of its
    # splines, in order (the longest outline gets ``points``, shorter ones half or a
    # quarter), and how the add-on pairs them. A single curve's morph is one spline of
    # ``points``, paired 0→0.
    spline_points: tuple[int, ...] = ()
    pairing: str = "0→0"
    # The size of its rendered frames (``--render``), if not :data:`RENDER`'s square.
    render_size: tuple[int, int] | None = None

    @property
    def splines(self) -> tuple[int, ...]:
        return self.spline_points or (self.points,)

    @property
    def morph_name(self) -> str:
        # The name Geodesic Morph gives its result.
        return f"{self.source.name} → {self.target.name}"


def _row(index: int, x: float) -> tuple[float, float, float]:
    return (x, -index * ROW, 0.0)


PAIRS: tuple[DemoPair, ...] = (
    DemoPair("bv2", Shape("Circle", _circle, _row(0, 0.0)), Shape("Star", _star, _row(0, 3.5))),
    # The arms bend in place, their elbows at one point, with Align Position off (the
    # Articulated preset) so the elbow stays put: BV² turns the forearm about it, H² rounds
    # the corner (docs/gallery.md).
    DemoPair(
        "bv2",
        Shape("Arm bent (BV²)", functools.partial(_arm, elbow_degrees=90), _row(1, 0.0)),
        Shape("Arm straight (BV²)", functools.partial(_arm, elbow_degrees=0), _row(1, 0.0)),
        align_translation=False,
    ),
    DemoPair(
        "h2",
        Shape("Arm bent (H²)", functools.partial(_arm, elbow_degrees=90), _row(1, 5.0)),
        Shape("Arm straight (H²)", functools.partial(_arm, elbow_degrees=0), _row(1, 5.0)),
        align_translation=False,
    ),
    DemoPair(
        "bv2", Shape("Square", _square, _row(2, 0.0)), Shape("Circle 2", _circle, _row(2, 3.5))
    ),
    # Letters morph in place, as text animation does, and need more points than the blobs
    # above to keep their thin strokes. S → Z's and M → W's linear blends fold through
    # themselves (and M → W's geodesic: Avoid Crossings keeps it simple; docs/gallery.md).
    DemoPair(
        "bv2",
        Shape("Letter U", functools.partial(_glyph, "U"), _row(3, 0.0)),
        Shape("Letter V", functools.partial(_glyph, "V"), _row(3, 0.0)),
        points=256,
    ),
    DemoPair(
        "bv2",
        Shape("Letter L", functools.partial(_glyph, "L"), _row(3, 5.0)),
        Shape("Letter T", functools.partial(_glyph, "T"), _row(3, 5.0)),
        points=256,
    ),
    DemoPair(
        "bv2",
        Shape("Letter S", functools.partial(_glyph, "S"), _row(4, 0.0)),
        Shape("Letter Z", functools.partial(_glyph, "Z"), _row(4, 0.0)),
        points=256,
    ),
    DemoPair(
        "bv2",
        Shape("Letter M", functools.partial(_glyph, "M"), _row(4, 5.0)),
        Shape("Letter W", functools.partial(_glyph, "W"), _row(4, 5.0)),
        points=256,
    ),
    # A word and a logo with holes, each morphed whole, in place: one morph object with a
    # spline per part. "CURVE" → "MORPH" pairs letter by letter, R's hole with R's, and
    # the holes of O and P grow from points; the logo's large hole becomes the ring's hole
    # and its small one shrinks into a point (docs/gallery.md).
    DemoPair(
        "bv2",
        Shape("CURVE", functools.partial(_text, "CURVE"), _row(5, 1.5)),
        Shape("MORPH", functools.partial(_text, "MORPH"), _row(5, 1.5)),
        points=256,
        spline_points=(256, 256, 128, 256, 64, 256, 64, 256),
        pairing="C→M, U→O, R→R, R hole→R hole, V→P, E→H, +2 grown",
        render_size=(384, 128),  # a word is wide: frames of its shape
    ),
    DemoPair(
        "bv2",
        Shape("Logo", _logo, _row(5, 9.0)),
        Shape("Ring", _ring, _row(5, 9.0)),
        spline_points=(96, 48, 48),
        pairing="0→0, 1 hole→1 hole, −1 shrunk",
    ),
)
# The morph whose MP4 ``--render`` writes (every morph gets frames, a sheet and a figure).
MOVIE_PAIRS = ("Circle → Star", "Letter L → Letter T")


def expected_scene() -> dict:
    """What :func:`build` puts in the file, in the form :func:`describe_scene` reads."""
    morphs = {
        pair.morph_name: {
            "source": pair.source.name,
            "target": pair.target.name,
            "metric": pair.metric,
            "steps": STEPS,
            # The morph's record counts every spline's points together.
            "points": sum(pair.splines),
            "parts": len(pair.splines),
            "pairing": pair.pairing,
            "spline_points": list(pair.splines),
            "shape_keys": STEPS + 1,  # the Basis, then one key per step
            # A key holds every spline's points, in spline order.
            "key_points": sum(pair.splines),
            "frames": FRAMES,
            # Absolute keys sit at eval times 10, 20, …: the first step at the first frame,
            # the last step at the last one.
            "eval_time": (10.0, 10.0 * STEPS),
        }
        for pair in PAIRS
    }
    inputs = sorted(shape.name for pair in PAIRS for shape in (pair.source, pair.target))
    return {
        "frame_range": FRAMES,
        "camera": CAMERA,
        "inputs": inputs,
        "morph_collection": sorted(morphs),
        "objects": sorted([*inputs, *morphs, CAMERA]),
        "morphs": morphs,
    }


def describe_scene(scene: bpy.types.Scene) -> dict:
    """The open file as :func:`expected_scene` describes it (``scene``: the demo's scene)."""
    morphs = {}
    for ob in bpy.data.objects:
        record = ob.curve_morph
        if not record.is_morph:
            continue
        blocks = ob.data.shape_keys.key_blocks
        eval_times = []
        for frame in FRAMES:
            scene.frame_set(frame)
            eval_times.append(round(ob.data.shape_keys.eval_time, 3))
        morphs[ob.name] = {
            "source": record.source.name if record.source else None,
            "target": record.target.name if record.target else None,
            "metric": record.metric,
            "steps": record.steps,
            "points": record.points,
            "parts": record.parts,
            "pairing": record.pairing,
            "spline_points": [len(spline.points) for spline in ob.data.splines],
            "shape_keys": len(blocks),
            "key_points": _one_or_all(len(block.data) for block in blocks),
            "frames": (record.frame_start, record.frame_end),
            "eval_time": tuple(eval_times),
        }
    scene.frame_set(FRAMES[0])
    inputs, morph_collection = (bpy.data.collections.get(name) for name in (INPUTS, MORPHS))
    return {
        "frame_range": (scene.frame_start, scene.frame_end),
        "camera": scene.camera.name if scene.camera else None,
        "inputs": sorted(ob.name for ob in inputs.objects) if inputs else [],
        "morph_collection": sorted(ob.name for ob in morph_collection.objects)
        if morph_collection
        else [],
        "objects": sorted(ob.name for ob in bpy.data.objects),
        "morphs": morphs,
    }


def _one_or_all(values) -> int | list[int]:
    """The value, if every one is the same; otherwise all the distinct ones (a mismatch)."""
    distinct = sorted(set(values))
    return distinct[0] if len(distinct) == 1 else distinct


def bake_pair(
    pair: DemoPair, inputs: bpy.types.Collection, morphs: bpy.types.Collection
) -> bpy.types.Object:
    """Make ``pair``'s two curves in ``inputs``, morph them and move the morph into
    ``morphs``; the baked morph."""
    source = pair.source.make(pair.source.name, pair.source.location, inputs)
    target = pair.target.make(pair.target.name, pair.target.location, inputs)
    result = bpy.ops.curve_morph.geodesic_morph(
        source=source.name, target=target.name, metric=pair.metric.upper(),
        use_scene_frame_range=False, frame_start=FRAMES[0], frame_end=FRAMES[1],
        steps=STEPS, points=pair.points, align_translation=pair.align_translation,
    )  # fmt: skip
    if result != {"FINISHED"}:
        raise SystemExit(f"morph {pair.morph_name} failed")
    morph = bpy.data.objects[pair.morph_name]
    # Geodesic Morph puts the morph beside its source, in Inputs, which renders hide.
    for collection in list(morph.users_collection):
        collection.objects.unlink(morph)
    morphs.objects.link(morph)
    return morph


def new_demo_scene() -> tuple[bpy.types.Scene, bpy.types.Collection, bpy.types.Collection]:
    """An empty file with the add-on enabled, the demo's frame range, its ``Inputs``
    collection (hidden in renders) and its ``Morphs`` collection."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon_env.enable()
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = FRAMES
    scene.render.fps = 24
    inputs = bpy.data.collections.new(INPUTS)
    scene.collection.children.link(inputs)
    inputs.hide_render = True  # the render shows the morphs only
    morphs = bpy.data.collections.new(MORPHS)
    scene.collection.children.link(morphs)
    return scene, inputs, morphs


def scene_bounds(collection: bpy.types.Collection) -> tuple[np.ndarray, np.ndarray]:
    """The world-space x, y box around every object of ``collection`` (the inputs: every
    morph stays between its two, in place or travelling from one to the other)."""
    bpy.context.view_layer.update()
    corners = [
        np.array(ob.matrix_world) @ np.array([*corner, 1.0])
        for ob in collection.objects
        for corner in ob.bound_box
    ]
    xy = np.array(corners)[:, :2]
    return xy.min(axis=0), xy.max(axis=0)


def frame_bounds(
    low: np.ndarray, high: np.ndarray, aspect: float, margin: float = 0.06
) -> tuple[float, tuple[float, float]]:
    """The orthographic scale (the wider side's extent) and the centre of a camera that
    frames the box ``low``–``high`` at ``aspect`` (width / height), with ``margin`` of the
    frame free on each side."""
    width, height = high - low
    scale = max(width, height * aspect) / (1.0 - 2.0 * margin)
    centre = (low + high) / 2
    return float(scale), (float(centre[0]), float(centre[1]))


def _step(message: str, started: float | None = None) -> None:
    # Every line of this script's own starts with "demo: ", so ``make demo`` can pick them
    # out of Blender's render log.
    took = "" if started is None else f" ({time.monotonic() - started:.1f} s)"
    print(f"demo: {message}{took}", flush=True)


def build(out: Path, render_dir: Path | None, movie: bool = True) -> None:
    started = time.monotonic()
    scene, inputs, morph_collection = new_demo_scene()
    morphs = []
    for pair in PAIRS:
        t = time.monotonic()
        morphs.append(bake_pair(pair, inputs, morph_collection))
        _step(f"baked {pair.morph_name} ({pair.metric}, {STEPS} × {pair.points})", t)

    # A top-down orthographic camera over all rows, and a flat Workbench look.
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x, scene.render.resolution_y = 1280, 720
    camera = bpy.data.objects.new(CAMERA, bpy.data.cameras.new(CAMERA))
    camera.data.type = "ORTHO"
    low, high = scene_bounds(inputs)
    aspect = scene.render.resolution_x / scene.render.resolution_y
    camera.data.ortho_scale, centre = frame_bounds(low, high, aspect)
    camera.location = (*centre, 20.0)
    scene.collection.objects.link(camera)
    scene.camera = camera
    scene.display.shading.light = "FLAT"
    scene.display.shading.color_type = "SINGLE"
    scene.display.shading.single_color = (0.05, 0.05, 0.05)
    scene.view_settings.view_transform = "Standard"
    world = bpy.data.worlds.new("White")
    world.color = (1.0, 1.0, 1.0)
    scene.world = world
    scene.frame_set(FRAMES[0])

    out.parent.mkdir(parents=True, exist_ok=True)
    # A copy, so Blender keeps no ``.blend1`` backup of the previous file beside it.
    bpy.ops.wm.save_as_mainfile(filepath=str(out), check_existing=False, copy=True)
    _step(f"scene saved: {out}", started)

    if render_dir is not None:
        render_started = time.monotonic()
        slug = sys.modules[addon_env.MODULE].addon.render.slug
        written: dict[str, list[Path]] = {"contact sheets": [], "path figures": [], "movies": []}
        for pair, morph in zip(PAIRS, morphs, strict=True):
            t = time.monotonic()
            with_movie = movie and morph.name in MOVIE_PAIRS
            options = dict(RENDER)
            if pair.render_size is not None:
                options["width"], options["height"] = pair.render_size
            result = bpy.ops.curve_morph.render_morph(
                object=morph.name, directory=str(render_dir), overwrite=True,
                movie=with_movie, **options,
            )  # fmt: skip
            if result != {"FINISHED"}:
                raise SystemExit(f"render of {morph.name} failed: {result}")
            name = slug(morph.name)
            written["contact sheets"].append(render_dir / f"{name}_sheet.png")
            written["path figures"].append(render_dir / f"{name}_path.png")
            if with_movie:
                written["movies"].append(render_dir / f"{name}.mp4")
            _step(f"rendered {morph.name}: {FRAMES[1] - FRAMES[0] + 1} frames", t)
        _step(f"rendered every morph into {render_dir}", render_started)
        for kind, paths in written.items():
            missing = [path for path in paths if not path.is_file()]
            if missing:
                raise SystemExit(f"the render did not write {missing[0]}")
            if paths:
                _step(f"{kind}: {' '.join(str(path) for path in paths)}")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEMO_BLEND)
    parser.add_argument("--render", type=Path, metavar="DIR", help="also render every morph")
    parser.add_argument(
        "--movie",
        action=argparse.BooleanOptionalAction,
        default=True,
        help=f"with --render, also write MP4s of {' and '.join(MOVIE_PAIRS)} (default: on)",
    )
    args = parser.parse_args(argv)
    build(args.out, args.render, args.movie)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
