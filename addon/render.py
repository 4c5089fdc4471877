# SPDX-License-Identifier: GPL-3.0-or-later
"""Render a baked morph headless: PNG (or OpenEXR) frames, a labelled contact sheet, the
paper-style figure of the path, optionally an MP4.

The user's scene is never changed. Everything renders in a temporary scene that links the
morph object (an object can sit in several scenes), with a temporary orthographic camera
that looks along the morph's plane normal and frames every frame of the range, and a
temporary world for the background. The temporary scene, camera, world and material are
removed again afterwards, whatever happens.

Files are written completely or not at all: everything renders into a hidden temporary
folder beside the outputs, and only when every output is complete is each one renamed into
place. Existing outputs are never replaced unless ``overwrite`` is set; all inputs are
checked before anything is written.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import bpy
import numpy as np
from mathutils import Matrix, Vector

from . import path_figure
from .convert import mesh_vertices
from .errors import MorphError

ENGINES = ("WORKBENCH", "EEVEE", "CYCLES")
BACKGROUNDS = ("WHITE", "TRANSPARENT")
# The frames' file formats, with their file extensions. The contact sheet and the figure are
# always PNG: they are for looking at, EXR frames are for compositing.
FILE_FORMATS = {"PNG": "png", "EXR": "exr"}
# Larger renders are almost certainly a typo (and would take minutes on software GL).
MAX_SIZE = 8192
# Blank border around the morph's extent, as a fraction of it on each side.
MARGIN = 0.08


@dataclass(frozen=True)
class RenderOptions:
    """What to render and where. ``frame_start``/``frame_end`` of ``None``: the morph's.

    ``file_format`` ``"EXR"`` writes the frames as 32-bit float OpenEXR in scene-linear
    colour (no view transform), for compositing. ``path_figure`` draws the paper-style
    picture of the path (:mod:`.path_figure`) when a morph is rendered; it is skipped, with
    a warning in :attr:`RenderResult.warnings`, where matplotlib is not installed.
    """

    directory: Path
    engine: str = "WORKBENCH"
    width: int = 512
    height: int = 512
    frame_start: int | None = None
    frame_end: int | None = None
    background: str = "WHITE"
    color: tuple[float, float, float] = (0.0, 0.0, 0.0)
    overwrite: bool = False
    prefix: str | None = None
    contact_sheet: bool = True
    sheet_tiles: int = 8
    sheet_columns: int = 0
    movie: bool = False
    samples: int = 16
    file_format: str = "PNG"
    path_figure: bool = True


@dataclass(frozen=True)
class Framing:
    """The camera: a world-space rotation (camera looks along its -Z), location and width."""

    rotation: Matrix
    location: Vector
    ortho_scale: float
    clip_end: float


@dataclass
class RenderResult:
    frames: list[Path] = field(default_factory=list)
    contact_sheet: Path | None = None
    movie: Path | None = None
    figure: Path | None = None
    labels_drawn: bool = True
    warnings: list[str] = field(default_factory=list)
    framing: Framing | None = None
    seconds: float = 0.0


def slug(name: str) -> str:
    """A file-name-safe form of an object name (``"A → B"`` becomes ``"A_to_B"``)."""
    text = name.replace("→", " to ")
    text = re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_.")
    return text or "morph"


def resolve_engine(engine: str) -> str:
    """Blender's identifier for ``engine``; Eevee's was renamed between 4.x and 5.0."""
    if engine not in ENGINES:
        raise MorphError(f"unknown render engine {engine!r}; choose one of {', '.join(ENGINES)}")
    if engine == "WORKBENCH":
        return "BLENDER_WORKBENCH"
    if engine == "CYCLES":
        return engine
    available = {
        item.identifier for item in bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items
    }
    for name in ("BLENDER_EEVEE", "BLENDER_EEVEE_NEXT"):
        if name in available:
            return name
    raise MorphError("this Blender has no Eevee render engine")


def morph_object(context: bpy.types.Context, name: str = "") -> bpy.types.Object:
    """The named morph object, or the active one; a clear error otherwise."""
    ob = bpy.data.objects.get(name) if name else context.active_object
    if name and ob is None:
        raise MorphError(f"there is no object named {name!r}")
    if ob is None or not ob.curve_morph.is_morph:
        raise MorphError("select a baked morph (made with Geodesic Morph) to render")
    return ob


def output_paths(
    options: RenderOptions, prefix: str, frames: list[int], figure: bool = False
) -> dict[str, Path]:
    """Every file this render will write, by a key (``frame_0001``, ``sheet``, ``movie``,
    ``figure``); ``figure``: whether a path figure is drawn (only for a morph)."""
    folder = options.directory
    extension = FILE_FORMATS[options.file_format]
    paths = {f"frame_{f:04d}": folder / f"{prefix}_{f:04d}.{extension}" for f in frames}
    if options.contact_sheet:
        paths["sheet"] = folder / f"{prefix}_sheet.png"
    if options.movie:
        paths["movie"] = folder / f"{prefix}.mp4"
    if figure:
        paths["figure"] = folder / f"{prefix}_path.png"
    return paths


def check_options(options: RenderOptions) -> None:
    """Everything about the options that can be checked without the scene."""
    resolve_engine(options.engine)
    if options.background not in BACKGROUNDS:
        raise MorphError(
            f"unknown background {options.background!r}; choose {' or '.join(BACKGROUNDS)}"
        )
    if options.file_format not in FILE_FORMATS:
        raise MorphError(
            f"unknown frame format {options.file_format!r}; choose {' or '.join(FILE_FORMATS)}"
        )
    for label, size in (("width", options.width), ("height", options.height)):
        if not 1 <= size <= MAX_SIZE:
            raise MorphError(f"the image {label} must be 1 to {MAX_SIZE} pixels, not {size}")
    if options.movie and (options.width % 2 or options.height % 2):
        # H.264 in 4:2:0 needs even sides; failing late would waste the whole render.
        raise MorphError("a movie needs an even width and height (H.264)")
    if options.contact_sheet and options.sheet_tiles < 1:
        raise MorphError("the contact sheet needs at least one tile")
    folder = options.directory
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        raise MorphError(f"cannot write to {folder}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise MorphError(f"cannot write to {folder}: {existing} is not writable")


def frame_range(ob: bpy.types.Object, options: RenderOptions) -> list[int]:
    record = ob.curve_morph
    start = record.frame_start if options.frame_start is None else options.frame_start
    end = record.frame_end if options.frame_end is None else options.frame_end
    if end < start:
        raise MorphError(f"the frame range {start} – {end} is empty")
    return list(range(start, end + 1))


def sheet_frames(frames: list[int], tiles: int) -> list[int]:
    """``tiles`` frames spread evenly over ``frames``, first and last included."""
    if tiles >= len(frames):
        return list(frames)
    picks = np.linspace(0, len(frames) - 1, tiles).round().astype(int)
    return [frames[i] for i in dict.fromkeys(picks.tolist())]


def frame_objects(
    scene: bpy.types.Scene,
    objects: list[bpy.types.Object],
    frames: list[int],
    width: int,
    height: int,
) -> Framing:
    """An orthographic view along the first object's local -Z that holds every object at
    every frame (evaluated points), with :data:`MARGIN` to spare."""
    rotation = objects[0].matrix_world.to_quaternion().to_matrix().to_4x4()
    to_camera = np.array(rotation.transposed(), dtype=np.float64)[:3, :3]
    corners = []
    for frame in frames:
        scene.frame_set(frame)
        depsgraph = _depsgraph(scene)
        for ob in objects:
            # The evaluated mesh, not bound_box: a curve's bound_box does not follow its
            # shape keys from frame to frame.
            evaluated = ob.evaluated_get(depsgraph)
            local = mesh_vertices(evaluated)
            matrix = np.array(evaluated.matrix_world, dtype=np.float64)
            corners.append(local @ matrix[:3, :3].T + matrix[:3, 3])
    points = np.concatenate(corners) @ to_camera.T
    low, high = points.min(axis=0), points.max(axis=0)
    extent = np.maximum(high - low, 1e-6)
    centre = (low + high) / 2
    # With sensor fit AUTO, ortho_scale spans the longer side of the image.
    if width >= height:
        scale = max(extent[0], extent[1] * width / height)
    else:
        scale = max(extent[1], extent[0] * height / width)
    scale *= 1 + 2 * MARGIN
    distance = extent[2] + scale + 1.0
    location = rotation @ Vector((centre[0], centre[1], high[2] + distance))
    return Framing(rotation, location, float(scale), float(distance + extent[2] + 1.0))


def _depsgraph(scene: bpy.types.Scene) -> bpy.types.Depsgraph:
    # The temporary scene's own evaluation, at its frame: the context's depsgraph belongs
    # to the user's scene and its current frame.
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
        return bpy.context.evaluated_depsgraph_get()


class _Stage:
    """The temporary scene, camera, world and material; removed newest first on close."""

    def __init__(self) -> None:
        self._made: list[tuple[object, object]] = []

    def add(self, collection: object, block: object) -> object:
        self._made.append((collection, block))
        return block

    def close(self) -> None:
        for collection, block in reversed(self._made):
            try:
                collection.remove(block)
            except (ReferenceError, RuntimeError):
                pass
        self._made.clear()


def _build_scene(
    stage: _Stage,
    objects: list[bpy.types.Object],
    options: RenderOptions,
    engine: str,
) -> bpy.types.Scene:
    scene = stage.add(bpy.data.scenes, bpy.data.scenes.new(".curve_morph_render"))
    for ob in objects:
        scene.collection.objects.link(ob)
    render = scene.render
    render.engine = engine
    render.resolution_x, render.resolution_y = options.width, options.height
    render.resolution_percentage = 100
    render.pixel_aspect_x = render.pixel_aspect_y = 1.0
    render.film_transparent = options.background == "TRANSPARENT"
    render.use_file_extension = True
    # Standard, not AgX: the flat colour and the white background come out exactly.
    view = scene.view_settings
    view.view_transform = "Standard"
    view.look = "None"
    view.exposure, view.gamma = 0.0, 1.0
    scene.display_settings.display_device = "sRGB"

    world = stage.add(bpy.data.worlds, bpy.data.worlds.new(".curve_morph_render"))
    world.color = (1.0, 1.0, 1.0)
    scene.world = world
    colour = (*options.color, 1.0)
    if engine == "BLENDER_WORKBENCH":
        shading = scene.display.shading
        shading.light = "FLAT"
        shading.color_type = "SINGLE"
        shading.single_color = options.color
        shading.show_object_outline = False
        shading.show_shadows = False
        shading.show_cavity = False
        shading.show_specular_highlight = False
    else:
        # An emission override gives the flat colour without touching the object's materials.
        material = stage.add(bpy.data.materials, bpy.data.materials.new(".curve_morph_flat"))
        _emission_nodes(material, colour)
        scene.view_layers[0].material_override = material
        _world_nodes(world)
        if engine == "CYCLES":
            scene.cycles.samples = options.samples
            scene.cycles.device = "CPU"
        else:
            scene.eevee.taa_render_samples = options.samples
    return scene


def _use_nodes(idblock: bpy.types.Material | bpy.types.World) -> None:
    """Give a material or world its node tree. From Blender 5.0 on it always has one, and
    `use_nodes` is deprecated (a DeprecationWarning when read), so it is left alone there."""
    if bpy.app.version < (5, 0, 0) and not idblock.use_nodes:
        idblock.use_nodes = True


def _emission_nodes(material: bpy.types.Material, colour: tuple[float, ...]) -> None:
    _use_nodes(material)
    nodes = material.node_tree.nodes
    nodes.clear()
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Color"].default_value = colour
    emission.inputs["Strength"].default_value = 1.0
    output = nodes.new("ShaderNodeOutputMaterial")
    material.node_tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])


def _world_nodes(world: bpy.types.World) -> None:
    _use_nodes(world)
    nodes = world.node_tree.nodes
    background = next((n for n in nodes if n.type == "BACKGROUND"), None)
    if background is None:
        background = nodes.new("ShaderNodeBackground")
        output = next((n for n in nodes if n.type == "OUTPUT_WORLD"), None)
        output = output or nodes.new("ShaderNodeOutputWorld")
        world.node_tree.links.new(background.outputs[0], output.inputs["Surface"])
    background.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    background.inputs["Strength"].default_value = 1.0


def _add_camera(stage: _Stage, scene: bpy.types.Scene, framing: Framing) -> None:
    data = stage.add(bpy.data.cameras, bpy.data.cameras.new(".curve_morph_render"))
    data.type = "ORTHO"
    data.ortho_scale = framing.ortho_scale
    data.sensor_fit = "AUTO"
    data.clip_start = 0.01
    data.clip_end = framing.clip_end
    camera = stage.add(bpy.data.objects, bpy.data.objects.new(".curve_morph_camera", data))
    scene.collection.objects.link(camera)
    camera.matrix_world = Matrix.Translation(framing.location) @ framing.rotation
    scene.camera = camera


def _has_surface(scene: bpy.types.Scene, ob: bpy.types.Object, frame: int) -> bool:
    scene.frame_set(frame)
    evaluated = ob.evaluated_get(_depsgraph(scene))
    mesh = evaluated.to_mesh()
    try:
        return len(mesh.polygons) > 0
    finally:
        evaluated.to_mesh_clear()


def _render_animation(scene: bpy.types.Scene, start: int, end: int, filepath: str) -> None:
    scene.frame_start, scene.frame_end = start, end
    scene.render.filepath = filepath
    result = bpy.ops.render.render(animation=True, scene=scene.name)
    if "FINISHED" not in result:
        raise MorphError(f"Blender did not finish the render ({result})")


def render_objects(
    objects: list[bpy.types.Object],
    options: RenderOptions,
    frames: list[int],
    prefix: str,
    framing: Framing | None = None,
    morph: bpy.types.Object | None = None,
) -> RenderResult:
    """Render ``objects`` (alone, in a temporary scene) over ``frames`` into
    ``options.directory``; see the module docstring for what is promised.

    Args:
        framing: the camera to use (e.g. the morph's, to render its source alike); by
            default one that frames every object at every frame.
        morph: the baked morph whose path figure to draw (with ``options.path_figure``);
            ``None``: no figure.

    Raises:
        MorphError: bad options, existing outputs, or a failed render; nothing was written.
    """
    started = time.monotonic()
    check_options(options)
    engine = resolve_engine(options.engine)
    if not frames:
        raise MorphError("the frame range is empty")
    draw_figure = options.path_figure and morph is not None
    if draw_figure and not path_figure.matplotlib_available():
        draw_figure = False
        result_warnings = ["matplotlib is not installed here: no path figure was drawn"]
    else:
        result_warnings = []
    paths = output_paths(options, prefix, frames, figure=draw_figure)
    if not options.overwrite:
        taken = [p for p in paths.values() if p.exists()]
        if taken:
            more = f" and {len(taken) - 1} more" if len(taken) > 1 else ""
            raise MorphError(
                f"{taken[0]}{more} already exist(s); turn on Overwrite to replace them"
            )
    user_scene = bpy.context.window.scene if bpy.context.window else bpy.context.scene
    user_frame = user_scene.frame_current
    stage = _Stage()
    scratch: Path | None = None
    result = RenderResult(warnings=result_warnings)
    try:
        scene = _build_scene(stage, objects, options, engine)
        if not any(_has_surface(scene, ob, frames[0]) for ob in objects):
            raise MorphError(
                f"'{objects[0].name}' has no surface to render: give its curve a fill "
                "(2D, Fill Mode Both) or a bevel"
            )
        framing = framing or frame_objects(scene, objects, frames, options.width, options.height)
        result.framing = framing
        _add_camera(stage, scene, framing)

        try:
            options.directory.mkdir(parents=True, exist_ok=True)
            scratch = Path(tempfile.mkdtemp(prefix=f".{prefix}.", dir=options.directory))
        except OSError as error:
            raise MorphError(f"cannot write to {options.directory}: {error.strerror}") from None

        image = scene.render.image_settings
        image.color_mode = "RGBA" if options.background == "TRANSPARENT" else "RGB"
        if options.file_format == "EXR":
            image.file_format = "OPEN_EXR"
            image.color_depth = "32"
            image.exr_codec = "ZIP"  # lossless
        else:
            image.file_format = "PNG"
            image.color_depth = "8"
            image.compression = 15
        _render_animation(scene, frames[0], frames[-1], str(scratch / "frame_"))
        extension = FILE_FORMATS[options.file_format]
        rendered = {f: scratch / f"frame_{f:04d}.{extension}" for f in frames}
        missing = [f for f, p in rendered.items() if not p.is_file()]
        if missing:
            raise MorphError(f"the render did not write frame(s) {missing[:5]}")
        staged = {f"frame_{f:04d}": p for f, p in rendered.items()}

        if options.contact_sheet:
            sheet = scratch / "sheet.png"
            picks = sheet_frames(frames, options.sheet_tiles)
            result.labels_drawn = write_contact_sheet(
                [rendered[f] for f in picks],
                [f"frame {f}" for f in picks],
                sheet,
                columns=options.sheet_columns,
                linear=options.file_format == "EXR",
            )
            staged["sheet"] = sheet
        if draw_figure:
            figure = scratch / "path.png"
            path_figure.write_path_figure(morph, figure, options.width, options.height)
            staged["figure"] = figure
        if options.movie:
            staged["movie"] = _render_movie(scene, frames, scratch, extension)

        # Every output is complete: only now do they take their final names.
        for key, source in staged.items():
            os.replace(source, paths[key])
        result.frames = [paths[f"frame_{f:04d}"] for f in frames]
        result.contact_sheet = paths.get("sheet")
        result.movie = paths.get("movie")
        result.figure = paths.get("figure")
    except OSError as error:
        raise MorphError(f"rendering failed: {error}") from None
    finally:
        stage.close()
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)
        user_scene.frame_set(user_frame)
    result.seconds = time.monotonic() - started
    return result


def render_morph(
    context: bpy.types.Context, ob: bpy.types.Object, options: RenderOptions
) -> RenderResult:
    """Render one baked morph over its frame range (or the options'); see
    :func:`render_objects`."""
    if not ob.curve_morph.is_morph:
        raise MorphError(f"'{ob.name}' is not a baked morph")
    check_options(options)
    frames = frame_range(ob, options)
    prefix = options.prefix or slug(ob.name)
    return render_objects([ob], options, frames, prefix, morph=ob)


def _render_movie(scene: bpy.types.Scene, frames: list[int], scratch: Path, extension: str) -> Path:
    """Encode the rendered frames to MP4/H.264 through Blender's FFmpeg output, by playing
    them in the sequencer (no second 3D render; EXR frames go through the same view
    transform as a PNG render would)."""
    editor = scene.sequence_editor_create()
    strips = editor.strips if hasattr(editor, "strips") else editor.sequences
    first = scratch / f"frame_{frames[0]:04d}.{extension}"
    strip = strips.new_image("frames", str(first), 1, frames[0])
    for f in frames[1:]:
        strip.elements.append(f"frame_{f:04d}.{extension}")
    render = scene.render
    render.use_sequencer = True
    image = render.image_settings
    if hasattr(image, "media_type"):
        image.media_type = "VIDEO"
    image.file_format = "FFMPEG"
    render.ffmpeg.format = "MPEG4"
    render.ffmpeg.codec = "H264"
    render.ffmpeg.constant_rate_factor = "HIGH"
    render.fps = bpy.context.scene.render.fps
    movie_dir = scratch / "movie"
    movie_dir.mkdir()
    _render_animation(scene, frames[0], frames[-1], str(movie_dir / "movie"))
    made = sorted(movie_dir.glob("*.mp4"))
    if not made:
        raise MorphError("Blender's FFmpeg output wrote no movie")
    return made[0]


def _oiio():
    try:
        import OpenImageIO
    except ImportError:
        # Inside Blender, its own OpenImageIO is importable once exposed.
        bpy.utils.expose_bundled_modules()
        import OpenImageIO
    return OpenImageIO


def write_contact_sheet(
    images: list[Path], labels: list[str], out: Path, columns: int = 0, linear: bool = False
) -> bool:
    """Paste ``images`` (all one size) into a grid, each over a label band; write ``out``
    (8-bit PNG).

    Args:
        linear: the images hold scene-linear colour (EXR frames): they are converted to
            sRGB first, so the sheet looks like a PNG render.

    Returns whether the labels could be drawn (OpenImageIO needs a font it can find; if it
    finds none, the bands stay plain).
    """
    oiio = _oiio()
    algo = oiio.ImageBufAlgo
    tiles = [oiio.ImageBuf(str(p)) for p in images]
    if linear:
        tiles = [
            _linear_to_srgb(oiio, tile, path) for tile, path in zip(tiles, images, strict=True)
        ]
    spec = tiles[0].spec()
    width, height, channels = spec.width, spec.height, spec.nchannels
    columns = columns or math.ceil(math.sqrt(len(tiles)))
    columns = min(columns, len(tiles))
    rows = math.ceil(len(tiles) / columns)
    band = max(14, height // 8)
    sheet = oiio.ImageBuf(
        oiio.ImageSpec(columns * width, rows * (height + band), channels, oiio.UINT8)
    )
    algo.fill(sheet, [1.0] * channels)
    labels_drawn = True
    for index, (tile, label) in enumerate(zip(tiles, labels, strict=True)):
        x = (index % columns) * width
        y = (index // columns) * (height + band)
        if not algo.paste(sheet, x, y, 0, 0, tile):
            raise MorphError(f"cannot paste {images[index]}: {sheet.geterror()}")
        text_colour = [0.0] * min(channels, 3) + [1.0] * (channels - 3)
        drawn = algo.render_text(
            sheet, x + 4, y + height + int(band * 0.8), label, int(band * 0.7), "", text_colour
        )
        labels_drawn = labels_drawn and drawn
        sheet.geterror()  # clear a failed font lookup so the write below reports cleanly
    if not sheet.write(str(out)):
        raise MorphError(f"cannot write the contact sheet {out}: {sheet.geterror()}")
    return labels_drawn


def _linear_to_srgb(oiio, tile, path: Path):
    """``tile``'s colour channels from scene-linear to sRGB (alpha untouched)."""
    converted = oiio.ImageBufAlgo.colorconvert(tile, "linear", "sRGB")
    if converted.has_error:
        raise MorphError(f"cannot convert {path} to sRGB: {converted.geterror()}")
    return converted
