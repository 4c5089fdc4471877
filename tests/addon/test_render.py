# SPDX-License-Identifier: GPL-3.0-or-later
"""Rendering a baked morph (real bpy, Workbench through Mesa, real solver): the pictures are
compared with OpenImageIO, and bad input must leave no files."""

from __future__ import annotations

import importlib
import os
from pathlib import Path

import bpy
import numpy as np
import OpenImageIO as oiio
import pytest
from curve_helpers import FAST, make_poly, snapshot, square, star

SIZE = 128
FRAMES = (1, 9)  # 5 steps over 9 frames: steps sit on frames 1, 3, 5, 7, 9


def _render_module(extension):
    return importlib.import_module(f"{extension.__name__}.addon.render")


def _morph() -> bpy.types.Object:
    """A filled square "A" morphed into a filled star "B" beside it, in one plane."""
    source = make_poly("A", square(1.6), location=(0.0, 0.0, 0.0))
    target = make_poly("B", star(), location=(2.5, 0.4, 0.0))
    source.data.fill_mode = target.data.fill_mode = "BOTH"
    result = bpy.ops.curve_morph.geodesic_morph(
        source="A", target="B", use_scene_frame_range=False,
        frame_start=FRAMES[0], frame_end=FRAMES[1], **FAST,
    )  # fmt: skip
    assert result == {"FINISHED"}
    return bpy.data.objects["A → B"]


def _pixels(path) -> np.ndarray:
    image = oiio.ImageBuf(str(path))
    assert not image.has_error, image.geterror()
    return image.get_pixels(oiio.FLOAT)


def _silhouette(path) -> np.ndarray:
    # Black shape on white: anti-aliased edge pixels count where they are more than half ink.
    return _pixels(path)[..., :3].mean(axis=2) < 0.5


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def test_ends_match_the_curves_and_the_sheet_holds_the_frames(extension, tmp_path) -> None:
    render = _render_module(extension)
    ob = _morph()
    # The user's own camera must be neither used nor changed.
    camera = bpy.data.objects.new("User Camera", bpy.data.cameras.new("User Camera"))
    bpy.context.scene.collection.objects.link(camera)
    bpy.context.scene.camera = camera
    before = snapshot()
    counts = (len(bpy.data.scenes), len(bpy.data.cameras), len(bpy.data.worlds))

    options = render.RenderOptions(
        directory=tmp_path / "morph", width=SIZE, height=SIZE, sheet_tiles=4, movie=True
    )
    result = render.render_morph(bpy.context, ob, options)

    assert snapshot() == before
    assert (len(bpy.data.scenes), len(bpy.data.cameras), len(bpy.data.worlds)) == counts
    assert bpy.context.scene.camera == camera
    assert [p.name for p in result.frames] == [f"A_to_B_{f:04d}.png" for f in range(1, 10)]
    # Nothing but the outputs: the temporary folder is gone.
    assert sorted(p.name for p in (tmp_path / "morph").iterdir()) == sorted(
        [p.name for p in result.frames] + ["A_to_B_sheet.png", "A_to_B_path.png", "A_to_B.mp4"]
    )

    # The source and the target alone, through the morph's own camera.
    source, target = bpy.data.objects["A"], bpy.data.objects["B"]
    alone = render.RenderOptions(
        directory=tmp_path / "alone", width=SIZE, height=SIZE, contact_sheet=False
    )
    source_png = render.render_objects([source], alone, [1], "source", result.framing).frames[0]
    target_png = render.render_objects([target], alone, [1], "target", result.framing).frames[0]
    first, middle, last = (_silhouette(result.frames[i]) for i in (0, 4, 8))
    source_mask, target_mask = _silhouette(source_png), _silhouette(target_png)
    # 0.99: the ends are the curves resampled to 64 points (corners may be cut by a chord)
    # and the last step lies on the target only up to the fidelity term; at 128² one pixel
    # of boundary is ~2% of the square's and ~4% of the star's perimeter pixels, so this
    # allows about a quarter-pixel average boundary error.
    assert _iou(first, source_mask) >= 0.99
    assert _iou(last, target_mask) >= 0.99
    # The middle frame is a genuinely different shape (and place) from both ends.
    assert _iou(middle, source_mask) < 0.9
    assert _iou(middle, target_mask) < 0.9

    # Contact sheet: 4 tiles (frames 1, 4, 6, 9) in a 2×2 grid, each over a 16-px label
    # band (SIZE // 8); every tile is, pixel for pixel, the frame it names.
    sheet = _pixels(result.contact_sheet)
    band = SIZE // 8
    assert sheet.shape == (2 * (SIZE + band), 2 * SIZE, 3)
    for index, frame in enumerate(render.sheet_frames(list(range(1, 10)), 4)):
        y, x = (index // 2) * (SIZE + band), (index % 2) * SIZE
        tile = sheet[y : y + SIZE, x : x + SIZE]
        np.testing.assert_array_equal(tile, _pixels(result.frames[frame - 1]))
    assert render.sheet_frames(list(range(1, 10)), 4) == [1, 4, 6, 9]

    # The movie holds every frame (read back through Blender's own FFmpeg).
    clip = bpy.data.movieclips.load(str(result.movie))
    assert (clip.size[0], clip.size[1], clip.frame_duration) == (SIZE, SIZE, 9)

    # A second render refuses to replace the files; with overwrite it replaces them.
    stamp = result.frames[0].stat().st_mtime_ns
    with pytest.raises(render.MorphError, match="already exist"):
        render.render_morph(bpy.context, ob, options)
    assert result.frames[0].stat().st_mtime_ns == stamp
    again = render.render_morph(
        bpy.context, ob, render.RenderOptions(
            directory=tmp_path / "morph", width=SIZE, height=SIZE, sheet_tiles=4,
            frame_start=1, frame_end=2, overwrite=True,
        ),
    )  # fmt: skip
    assert len(again.frames) == 2


def test_transparent_background(extension, tmp_path) -> None:
    render = _render_module(extension)
    ob = _morph()
    options = render.RenderOptions(
        directory=tmp_path, width=64, height=64, frame_start=1, frame_end=1,
        background="TRANSPARENT", contact_sheet=False,
    )  # fmt: skip
    pixels = _pixels(render.render_morph(bpy.context, ob, options).frames[0])
    assert pixels.shape == (64, 64, 4)
    alpha = pixels[..., 3]
    # The corners are background (alpha 0); the centre of the square is solid ink.
    assert alpha[0, 0] == 0.0 and alpha[-1, -1] == 0.0
    assert alpha.max() == 1.0


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"engine": "POVRAY"}, "unknown render engine 'POVRAY'"),
        ({"width": 0}, "width must be 1 to 8192 pixels, not 0"),
        ({"height": 100_000}, "height must be 1 to 8192 pixels, not 100000"),
        ({"frame_start": 10, "frame_end": 3}, "the frame range 10 – 3 is empty"),
        ({"background": "PINK"}, "unknown background 'PINK'"),
        ({"movie": True, "width": 65}, "even width and height"),
        ({"file_format": "TIFF"}, "unknown frame format 'TIFF'; choose PNG or EXR"),
        ({"sheet_tiles": 0}, "the contact sheet needs at least one tile"),
    ],
)
def test_bad_options_write_nothing(extension, tmp_path, changes, message) -> None:
    render = _render_module(extension)
    ob = _morph()
    options = render.RenderOptions(directory=tmp_path / "out", width=64, height=64)
    options = render.RenderOptions(**{**options.__dict__, **changes})
    with pytest.raises(render.MorphError, match=message):
        render.render_morph(bpy.context, ob, options)
    assert list(tmp_path.iterdir()) == []


def test_bad_folder_and_selection_through_the_operator(extension, tmp_path) -> None:
    _morph()
    blocker = tmp_path / "file.txt"
    blocker.write_text("not a folder")
    with pytest.raises(RuntimeError, match="is not a folder"):
        bpy.ops.curve_morph.render_morph(object="A → B", directory=str(blocker / "sub"))
    if os.geteuid() != 0:  # root may write anywhere: the check would be meaningless
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        with pytest.raises(RuntimeError, match="is not writable"):
            bpy.ops.curve_morph.render_morph(object="A → B", directory=str(locked))
        locked.chmod(0o700)
    elif Path("/proc/self").is_dir() and Path("/sys").is_dir():
        # As root (as in CI containers), Linux's /proc/self refuses even root (found up
        # front), and /sys lets the check pass but refuses the mkdir (found late, before
        # anything is rendered): both are clear messages.
        with pytest.raises(RuntimeError, match="/proc/self is not writable"):
            bpy.ops.curve_morph.render_morph(object="A → B", directory="/proc/self/frames")
        with pytest.raises(RuntimeError, match="cannot write to /sys/curve_morph_frames"):
            bpy.ops.curve_morph.render_morph(object="A → B", directory="/sys/curve_morph_frames")
    # A curve that is not a morph, then nothing active at all.
    with pytest.raises(RuntimeError, match="select a baked morph"):
        bpy.ops.curve_morph.render_morph(object="A", directory=str(tmp_path / "x"))
    bpy.context.view_layer.objects.active = None
    with pytest.raises(RuntimeError, match="select a baked morph"):
        bpy.ops.curve_morph.render_morph(directory=str(tmp_path / "x"))
    # The operator's own properties reach the same checks (no silent clamping).
    for changes, message in (
        ({"width": 0}, "width must be 1 to 8192 pixels, not 0"),
        ({"height": 9000}, "height must be 1 to 8192 pixels, not 9000"),
        ({"use_morph_frame_range": False, "frame_start": 5, "frame_end": 2},
         "the frame range 5 – 2 is empty"),
    ):  # fmt: skip
        with pytest.raises(RuntimeError, match=message):
            bpy.ops.curve_morph.render_morph(
                object="A → B", directory=str(tmp_path / "x"), **changes
            )
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["file.txt"] + (
        ["locked"] if os.geteuid() != 0 else []
    )


def test_operator_renders_into_the_folder(extension, tmp_path) -> None:
    _morph()
    result = bpy.ops.curve_morph.render_morph(
        object="A → B", directory=str(tmp_path), width=32, height=32, sheet_tiles=3
    )
    assert result == {"FINISHED"}
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [f"A_to_B_{f:04d}.png" for f in range(1, 10)] + [
        "A_to_B_path.png",
        "A_to_B_sheet.png",
    ]


def test_batch_render(extension, tmp_path, capsys) -> None:
    """``--render DIR``: the batch bakes, saves, then renders each morph into DIR."""
    _morph()
    bpy.data.objects.remove(bpy.data.objects["A → B"])
    blend = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    frames = tmp_path / "frames"
    argv = ["--blend", blend, "--source", "A", "--target", "B", "--out", tmp_path / "out.blend"]
    argv += ["--steps", "5", "--points", "64", "--max-iterations", str(FAST["max_iterations"])]
    argv += ["--frame-start", "1", "--frame-end", "4", "--render", frames]
    argv += ["--render-size", "32", "32", "--render-format", "exr", "--no-render-figure"]
    assert extension.addon.batch.main([str(a) for a in argv]) == 0
    names = sorted(p.name for p in frames.iterdir())
    assert names == [f"A_to_B_{f:04d}.exr" for f in range(1, 5)] + ["A_to_B_sheet.png"]
    assert "rendered 'A → B': 4 frames" in capsys.readouterr().out
    # Run again: the frames exist, so the render step fails (exit 1) and keeps them.
    assert extension.addon.batch.main([str(a) for a in argv]) == 1
    assert sorted(p.name for p in frames.iterdir()) == names


def test_exr_frames_are_float_and_the_sheet_is_png(extension, tmp_path) -> None:
    render = _render_module(extension)
    ob = _morph()
    options = render.RenderOptions(
        directory=tmp_path, width=64, height=48, frame_start=1, frame_end=3,
        file_format="EXR", sheet_tiles=3, path_figure=False,
    )  # fmt: skip
    result = render.render_morph(bpy.context, ob, options)
    assert [p.name for p in result.frames] == [f"A_to_B_{f:04d}.exr" for f in (1, 2, 3)]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [p.name for p in result.frames] + ["A_to_B_sheet.png"]
    )
    for path in result.frames:
        image = oiio.ImageBuf(str(path))
        spec = image.spec()
        assert (spec.width, spec.height, spec.nchannels) == (64, 48, 3)
        assert spec.format == oiio.FLOAT  # 32-bit float, as asked: not half, not 8-bit
    pixels = _pixels(result.frames[0])
    # Scene-linear: the background is white (1 up to the renderer's half-float film,
    # ~0.998) and the shape black, with anti-aliased edge pixels in between.
    assert pixels.max() > 0.99 and pixels.min() == 0.0
    assert ((pixels > 0.02) & (pixels < 0.98)).any()

    # The sheet is still an 8-bit PNG, its tiles converted from linear to sRGB: each
    # tile is the EXR frame through the sRGB transfer function. Thresholded alike, only
    # pixels within 8-bit rounding of the threshold may differ: IoU 0.99.
    sheet = oiio.ImageBuf(str(result.contact_sheet))
    assert sheet.spec().format == oiio.UINT8
    band = max(14, 48 // 8)
    assert (sheet.spec().width, sheet.spec().height) == (2 * 64, 2 * (48 + band))
    tile = sheet.get_pixels(oiio.FLOAT)[:48, :64, :3].mean(axis=2)
    linear = np.clip(pixels[..., :3], 0.0, 1.0)
    srgb = np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1 / 2.4) - 0.055)
    assert _iou(tile < 0.5, srgb.mean(axis=2) < 0.5) >= 0.99


def test_path_figure(extension, tmp_path) -> None:
    """The paper-style figure: written beside the frames, exactly its promised size, and
    drawn (blue first steps, red last ones, black ends) on a white page."""
    render = _render_module(extension)
    ob = _morph()
    options = render.RenderOptions(directory=tmp_path, width=SIZE, height=SIZE // 2)
    result = render.render_morph(bpy.context, ob, options)
    assert result.figure == tmp_path / "A_to_B_path.png"
    assert result.warnings == []
    image = oiio.ImageBuf(str(result.figure))
    # 128 × 64 frames: scaled up so the shorter side is 600 px, the aspect kept.
    assert (image.spec().width, image.spec().height) == (1200, 600)
    rgb = image.get_pixels(oiio.FLOAT)[..., :3]
    red, green, blue = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    # Mostly white page; lines of a few hundred pixels' length each (1 px wide at 100
    # dpi): thresholds far below what 5 curves of that length make, far above noise.
    assert (rgb.min(axis=2) > 0.95).mean() > 0.8
    assert ((blue - red) > 0.3).sum() > 300  # the first steps (coolwarm's blue end)
    assert ((red - blue) > 0.3).sum() > 300  # the last steps (its red end)
    assert ((red < 0.2) & (green < 0.2) & (blue < 0.2)).sum() > 500  # the black ends
    assert rgb.std() > 0.05

    # The figure follows the frames' own overwrite rule.
    with pytest.raises(render.MorphError, match="already exist"):
        render.render_morph(bpy.context, ob, options)


def test_a_failure_midway_leaves_no_files(extension, tmp_path, monkeypatch) -> None:
    """Every frame is rendered, then the contact sheet fails: no frame, sheet or figure
    appears, the temporary folder is gone and the temporary scene too."""
    render = _render_module(extension)
    ob = _morph()
    counts = (len(bpy.data.scenes), len(bpy.data.cameras), len(bpy.data.worlds))

    def failing_sheet(*args, **kwargs):
        raise render.MorphError("the sheet failed")

    # Our own pure-Python step, not bpy: the frames before it are really rendered.
    monkeypatch.setattr(render, "write_contact_sheet", failing_sheet)
    options = render.RenderOptions(directory=tmp_path / "out", width=32, height=32)
    with pytest.raises(render.MorphError, match="the sheet failed"):
        render.render_morph(bpy.context, ob, options)
    assert list((tmp_path / "out").iterdir()) == []
    assert (len(bpy.data.scenes), len(bpy.data.cameras), len(bpy.data.worlds)) == counts


def test_operator_exr_without_figure(extension, tmp_path) -> None:
    _morph()
    result = bpy.ops.curve_morph.render_morph(
        object="A → B", directory=str(tmp_path), width=32, height=32, file_format="EXR",
        path_figure=False, contact_sheet=False, use_morph_frame_range=False, frame_start=2,
        frame_end=3,
    )  # fmt: skip
    assert result == {"FINISHED"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["A_to_B_0002.exr", "A_to_B_0003.exr"]


@pytest.mark.parametrize("engine", ["CYCLES", "EEVEE"])
def test_eevee_and_cycles_render_the_same_silhouettes_as_workbench(
    extension, tmp_path, engine
) -> None:
    # Both run here on the CPU (Cycles) and on software OpenGL (Eevee). Each engine's
    # frames must show the shape Workbench shows: the same flat ink on the same background.
    render = _render_module(extension)
    ob = _morph()
    frames = {"frame_start": 1, "frame_end": 5, "width": SIZE, "height": SIZE}
    common = {**frames, "contact_sheet": False, "path_figure": False}
    reference = render.render_morph(
        bpy.context, ob, render.RenderOptions(directory=tmp_path / "workbench", **common)
    )
    result = render.render_morph(
        bpy.context,
        ob,
        render.RenderOptions(directory=tmp_path / engine, engine=engine, samples=8, **common),
    )
    assert len(result.frames) == len(reference.frames) == 5
    for ours, theirs in zip(result.frames, reference.frames, strict=True):
        # Each engine filters edges its own way (Cycles a 1.5-pixel Blackman-Harris, Eevee
        # its own jitter): at 128² a star's rim is a few percent of its area (measured
        # 0.96–0.99), while a wrong frame or framing would fall far below.
        assert _iou(_silhouette(ours), _silhouette(theirs)) >= 0.94
