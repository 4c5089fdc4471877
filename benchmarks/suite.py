# SPDX-License-Identifier: GPL-3.0-or-later
"""The morph-quality suite's shapes: letters, a horse, a star and a bending arm.

None of them was drawn for this project, so the solver cannot have been tuned to them:
single-contour glyphs of DejaVu Sans (the font matplotlib ships), the horse silhouette that
scikit-image bundles, and the solver's own circle → star and articulated arm for continuity
with the other benchmarks. Every shape is a closed polygon, ``shape=[m, 2]``, counter-clockwise,
last point not repeated, checked not to cross itself.

    from benchmarks.suite import SUITE, QUICK
    make_source, make_target = SUITE["S-Z"]
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solver_core import _curves, _shapes

FONT_FAMILY = "DejaVu Sans"

# Points per quadratic or cubic Bezier piece of a glyph outline: a DejaVu letter has at most
# a few dozen pieces, and the solver resamples to its own count anyway, so this only needs to
# be dense enough that the resampled curve follows the arcs rather than their chords.
BEZIER_SAMPLES = 16

# The horse's outline is kept to within this many pixels of find_contours' pixel-step
# outline: about 200 points of the 328 × 400 image, enough for the legs and ears, while the
# pixel staircase (which a finer tolerance keeps) is gone.
HORSE_TOLERANCE = 0.75


def _checked(curve: np.ndarray, name: str) -> np.ndarray:
    """The curve cleaned of repeated points, counter-clockwise, refused if it crosses."""
    curve = _curves.orient_counter_clockwise(_curves.as_curve(curve, name))
    crossings = _curves.segment_crossings(curve)
    if crossings:
        raise ValueError(f"{name}: the outline crosses itself ({crossings} edge pairs)")
    return curve


def _contours(text: str) -> list[np.ndarray]:
    """The closed contours of ``text`` in DejaVu Sans, one size for all (font units, y up),
    as the font draws them: lines by their ends (corners stay exact), curves sampled."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.path import Path as MplPath
    from matplotlib.textpath import TextPath

    outline = TextPath((0.0, 0.0), text, size=100.0, prop=FontProperties(family=FONT_FAMILY))
    contours: list[list[np.ndarray]] = []
    for segment, code in outline.iter_bezier():
        if code == MplPath.MOVETO:
            contours.append([segment.control_points[0]])
            continue
        samples = 1 if segment.degree == 1 else BEZIER_SAMPLES
        contours[-1].extend(segment(np.arange(1, samples + 1) / samples))
    return [np.array(points) for points in contours]


@functools.cache
def glyph(character: str) -> np.ndarray:
    """The outline of one DejaVu Sans character as a closed polygon (font units, y up).

    Raises:
        ValueError: the character's outline has more than one contour (a hole, as in "A" or
            "O", or separate parts, as in "i"): a morph here is between single closed curves.
    """
    contours = _contours(character)
    if len(contours) != 1:
        raise ValueError(
            f"glyph {character!r} of {FONT_FAMILY} has {len(contours)} contours; the suite "
            "takes single-contour glyphs only (no holes, no separate parts)"
        )
    return _checked(contours[0], f"glyph {character!r}")


def text_contours(text: str) -> list[np.ndarray]:
    """Every closed contour of a string in DejaVu Sans, islands and holes alike (font units,
    y up, one scale and origin for the whole string, so the letters keep their places).

    Each contour is a closed polygon, ``shape=[m, 2]``, counter-clockwise (which curve is a
    hole is for the morph to find, by containment), checked not to cross itself; contours
    in the order the font draws them.

    Raises:
        ValueError: a contour crosses itself.
    """
    contours = _contours(text)
    return [_checked(points, f"{text!r} contour {index}") for index, points in enumerate(contours)]


@functools.cache
def horse() -> np.ndarray:
    """scikit-image's bundled horse silhouette: its outer outline, simplified, y up."""
    from skimage import data, measure

    image = data.horse()
    # The horse is the dark (False) region; padding keeps its outline closed at the border.
    mask = np.pad(~image, 1).astype(float)
    outline = max(measure.find_contours(mask, 0.5), key=len)
    outline = measure.approximate_polygon(outline, tolerance=HORSE_TOLERANCE)
    # (row, column) to (x, y) with y up; find_contours repeats the first point at the end.
    return _checked(np.stack([outline[:-1, 1], -outline[:-1, 0]], -1), "horse")


def equal_area_ellipse(curve: np.ndarray, points: int = 256) -> np.ndarray:
    """An axis-aligned ellipse with the curve's area, bounding-box aspect and centroid."""
    width, height = np.ptp(curve, axis=0)
    area = abs(_curves.signed_area(curve))
    # π a b = area with a / b = width / height.
    b = np.sqrt(area * height / (np.pi * width))
    a = b * width / height
    return _shapes.ellipse(points, a, b, centre=tuple(_centroid(curve)))


def _centroid(curve: np.ndarray) -> np.ndarray:
    """Centre of the enclosed region (not of the vertices, which bunch where it bends)."""
    x, y = curve[:, 0], curve[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    factor = 1.0 / (6.0 * _curves.signed_area(curve))
    return factor * np.array(
        [np.sum((x + np.roll(x, -1)) * cross), np.sum((y + np.roll(y, -1)) * cross)]
    )


# Letter pairs whose straight blend is known to fold (S → Z, M → W), whose strokes change
# topology of their turns (2 → 5, C → G), or that differ by one stroke (E → F, L → T).
GLYPH_PAIRS = (
    "SZ",
    "MW",
    "25",
    "EF",
    "KX",
    "CG",
    "LT",
    "UV",
    "17",
    "NZ",
    "3S",
    "VW",
)


def _glyph_pair(pair: str):
    return (lambda: glyph(pair[0]), lambda: glyph(pair[1]))


SUITE = {
    **{f"{pair[0]}-{pair[1]}": _glyph_pair(pair) for pair in GLYPH_PAIRS},
    "horse-ellipse": (horse, lambda: equal_area_ellipse(horse())),
    "circle-star": (lambda: _shapes.circle(256), _shapes.star),
    "articulated": _shapes.PAIRS["articulated"],
}
"""Name → (source, target) callables, each returning a closed polygon."""

QUICK = ("S-Z", "M-W", "circle-star")
"""A few pairs for a quick check of the suite: two letter pairs known to fold, and a star."""
