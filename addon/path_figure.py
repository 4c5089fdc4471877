# SPDX-License-Identifier: GPL-3.0-or-later
"""The paper-style picture of a baked morph's path, drawn with matplotlib.

Every step of the path is overlaid, coloured from blue (the first) to red (the last); the
source is drawn solid black over them and the target dashed black. The steps are read back
from the morph's shape keys, so the figure shows exactly what was baked (and what renders).

Coordinates are the morph object's local x and y: the render's camera looks along the
morph's local -Z with the same axes (``render.frame_objects``), so the figure and the frames
show the shape the same way up.

matplotlib is used through its object API (``Figure`` on the Agg canvas), never ``pyplot``,
so no global backend or figure state is touched in the host's process. Blender does not
bundle matplotlib: :func:`matplotlib_available` lets the caller skip the figure there.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import bpy
import numpy as np

from .convert import read_shape
from .errors import MorphError

# The figure is at least this many pixels on its shorter side, whatever the frame size, so
# that a small test render or a thumbnail still gives a readable picture.
MIN_FIGURE_SIDE = 600
_DPI = 100


def matplotlib_available() -> bool:
    """Whether matplotlib can be imported here (not in a stock Blender)."""
    return importlib.util.find_spec("matplotlib") is not None


def figure_size(width: int, height: int) -> tuple[int, int]:
    """Pixel size of the figure for frames of ``width`` × ``height``: the same aspect,
    scaled up so the shorter side is at least :data:`MIN_FIGURE_SIDE`."""
    scale = max(1.0, MIN_FIGURE_SIDE / min(width, height))
    return round(width * scale), round(height * scale)


def baked_paths(ob: bpy.types.Object) -> list[np.ndarray]:
    """The morph's steps from its shape keys, in its local x, y: one
    ``(steps, points, 2)`` array per spline of the morph.

    The first key block is the ``Basis``, not a step, and is skipped; a key holds every
    spline's points in spline order.
    """
    key = ob.data.shape_keys
    if key is None or len(key.key_blocks) < 2:
        raise MorphError(f"'{ob.name}' has no baked steps (shape keys) to draw")
    steps = []
    for block in key.key_blocks[1:]:
        co = np.empty(len(block.data) * 3, dtype=np.float64)
        block.data.foreach_get("co", co)
        steps.append(co.reshape(-1, 3)[:, :2])
    path = np.stack(steps)
    counts = [
        len(spline.bezier_points) if spline.type == "BEZIER" else len(spline.points)
        for spline in ob.data.splines
    ]
    return np.split(path, np.cumsum(counts)[:-1], axis=1)


def _local_splines(ob: bpy.types.Object, end: bpy.types.Object | None, role: str):
    """The ``end`` curve's (or text's) splines in ``ob``'s local x, y, each with whether it
    is closed, or ``None`` if it is gone or can no longer be read (the figure then uses the
    path's own end)."""
    if end is None:
        return None
    try:
        shape = read_shape(end, role, bpy.context.evaluated_depsgraph_get())
    except MorphError:
        return None
    inverse = np.linalg.inv(np.array(ob.matrix_world, dtype=np.float64))
    return [
        ((spline @ inverse[:3, :3].T + inverse[:3, 3])[:, :2], shape.is_closed(index))
        for index, spline in enumerate(shape.splines)
    ]


def draw_path_figure(ob: bpy.types.Object, width: int, height: int):
    """The figure of the morph ``ob``'s baked path, for frames of ``width`` × ``height``
    (a matplotlib ``Figure`` on the Agg canvas; see :func:`figure_size`). An open spline's
    steps and ends are drawn open, a closed one's closed.

    Raises:
        MorphError: the morph has no steps, or matplotlib is missing.
    """
    if not matplotlib_available():
        raise MorphError("matplotlib is not installed, so the path figure cannot be drawn")
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    paths = baked_paths(ob)
    steps = len(paths[0])
    cyclic = [spline.use_cyclic_u for spline in ob.data.splines]
    record = ob.curve_morph
    source = _local_splines(ob, record.source, "source")
    target = _local_splines(ob, record.target, "target")
    if source is None:
        source = [(path[0], closed) for path, closed in zip(paths, cyclic, strict=True)]
    if target is None:
        target = [(path[-1], closed) for path, closed in zip(paths, cyclic, strict=True)]

    def drawn(curve: np.ndarray, closed: bool) -> np.ndarray:
        return np.concatenate([curve, curve[:1]]) if closed else curve

    pixels_x, pixels_y = figure_size(width, height)
    figure = Figure(figsize=(pixels_x / _DPI, pixels_y / _DPI), dpi=_DPI, facecolor="white")
    FigureCanvasAgg(figure)
    # Fixed axes, not a tight bounding box: the file must be exactly the size promised.
    axes = figure.add_axes((0.03, 0.03, 0.94, 0.88))
    colours = colormaps["coolwarm"](np.linspace(0.0, 1.0, steps))
    for path, closed in zip(paths, cyclic, strict=True):
        for curve, colour in zip(path, colours, strict=True):
            line = drawn(curve, closed)
            axes.plot(line[:, 0], line[:, 1], color=colour, linewidth=1.0)
    for splines, style in ((source, {"linewidth": 1.8}), (target, {"linewidth": 1.4, "ls": "--"})):
        for curve, closed in splines:
            line = drawn(curve, closed)
            axes.plot(line[:, 0], line[:, 1], color="black", **style)
    axes.set_aspect("equal", adjustable="datalim")
    axes.set_axis_off()
    metric = {"bv2": "BV²", "h2": "H²"}.get(record.metric, record.metric)
    axes.set_title(
        f"{ob.name}: {metric}, {steps} steps, distance {record.distance:.4g}", fontsize=10
    )
    return figure


def write_path_figure(ob: bpy.types.Object, out: Path, width: int, height: int) -> None:
    """Draw the baked path of the morph ``ob`` (:func:`draw_path_figure`) and write it to
    ``out`` (PNG).

    Args:
        ob: a baked morph object.
        out: the PNG to write (the caller makes it atomic: this writes it directly).
        width, height: the size of the rendered frames; see :func:`figure_size`.

    Raises:
        MorphError: the morph has no steps, or matplotlib is missing or cannot write.
    """
    figure = draw_path_figure(ob, width, height)
    try:
        figure.savefig(str(out), dpi=_DPI, format="png", facecolor="white")
    except (OSError, ValueError) as error:
        raise MorphError(f"cannot write the path figure {out}: {error}") from None
