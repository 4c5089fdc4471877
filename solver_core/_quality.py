# SPDX-License-Identifier: GPL-3.0-or-later
"""How good a morph looks: crossings, ballooning and bunching of a path of curves.

A path is ``shape=[N, n, 2]``: ``N`` curves, the source first and the target last, each with
the same ``n`` vertices in corresponding order, last point not repeated. The curves are
closed, or with ``closed=False`` open strokes, whose size is their diameter alone (an open
curve encloses no area). Every figure here is
a ratio or a count, so it does not change when the whole path is moved, turned or scaled: a
path in the solver's normalised coordinates scores the same as in the caller's.

Plain numpy, like ``_curves``: these are run on finished paths, once each, never traced.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from . import _contact, _curves


def _as_path(path: object) -> np.ndarray:
    array = np.asarray(path, dtype=np.float64)
    if array.ndim != 3 or array.shape[0] < 2 or array.shape[1] < 3 or array.shape[2] != 2:
        raise ValueError(
            f"a path has shape (N, n, 2) with N >= 2 and n >= 3, got {np.shape(array)}"
        )
    return array


def _require_inbetweens(curves: int) -> None:
    # The ratios compare the in-betweens with the ends: without any there is nothing to say,
    # and 0 or 1 would read as a verdict.
    if curves < 3:
        raise ValueError(f"the path has {curves} curves: no in-betweens to measure")


def crossing_curves(path: object, closed: bool = True) -> np.ndarray:
    """Whether each curve of the path crosses itself, ``shape=[N]`` bool."""
    return np.array([_curves.segment_crossings(curve, closed) > 0 for curve in _as_path(path)])


def subframe_crossings(path: object, subframes: int = 8, closed: bool = True) -> int:
    """Crossing curves among the blends Blender shows between neighbouring keys.

    Blender plays a baked morph as linear blends ``(1 − s) Γ_k + s Γ_{k+1}`` of neighbouring
    shape keys, so a path whose keys are all clean can still show a crossing on screen. Each
    of the ``N − 1`` steps is checked at ``s = j / subframes`` for ``j = 1 … subframes − 1``
    (the keys themselves are :func:`crossing_curves`' business).

    Returns:
        How many of the ``(N − 1)(subframes − 1)`` blends cross themselves.
    """
    array = _as_path(path)
    if int(subframes) != subframes or subframes < 1:
        raise ValueError(f"subframes must be a whole number >= 1, got {subframes!r}")
    s = np.arange(1, int(subframes))[:, None, None] / subframes
    count = 0
    for first, second in itertools.pairwise(array):
        for blend in (1.0 - s) * first + s * second:
            count += _curves.segment_crossings(blend, closed) > 0
    return int(count)


def _areas(path: np.ndarray) -> np.ndarray:
    return np.array([_curves.signed_area(curve) for curve in path])


def size_ratios(path: object) -> tuple[float, float]:
    """How much the in-betweens balloon: ``(area_ratio, diameter_ratio)``.

    ``area_ratio`` is the largest ``|signed area|`` of the in-betweens (curves ``1 … N − 2``)
    over the larger of the two ends'; ``diameter_ratio`` the same for the diameter. Above 1
    the morph swells past both shapes; a morph between shapes of equal size that stays
    their size reads 1.
    """
    array = _as_path(path)
    _require_inbetweens(len(array))
    areas = np.abs(_areas(array))
    diameters = np.array([_curves.diameter(curve) for curve in array])
    area_ratio = np.max(areas[1:-1]) / max(areas[0], areas[-1])
    return float(area_ratio), _diameter_ratio(diameters)


def diameter_ratio(path: object) -> float:
    """The ``diameter_ratio`` of :func:`size_ratios` alone: the size figure of a path of
    open curves, which enclose no area."""
    array = _as_path(path)
    _require_inbetweens(len(array))
    return _diameter_ratio(np.array([_curves.diameter(curve) for curve in array]))


def _diameter_ratio(diameters: np.ndarray) -> float:
    return float(np.max(diameters[1:-1]) / max(diameters[0], diameters[-1]))


def shape_size_ratios(
    paths: Sequence[object], holes: Sequence[bool], closed: Sequence[bool]
) -> tuple[float | None, float]:
    """:func:`size_ratios` of a shape of several parts, as Blender fills it.

    ``paths[k]`` is part ``k``'s path (``[N, n_k, 2]``, closed curves counter-clockwise),
    ``holes[k]`` whether it is a hole and ``closed[k]`` whether it is closed. A key's area is
    its islands' less their holes' (the even-odd fill of islands with holes; an open part
    encloses none), its diameter that of all its parts' points together. ``None`` for the
    area ratio when no part is closed.
    """
    arrays = [_as_path(path) for path in paths]
    if not arrays or len({len(array) for array in arrays}) != 1:
        raise ValueError("the parts' paths must be given, each with the same number of curves")
    _require_inbetweens(len(arrays[0]))
    diameters = np.array(
        [_curves.diameter(np.concatenate(key)) for key in zip(*arrays, strict=True)]
    )
    if not any(closed):
        return None, _diameter_ratio(diameters)
    areas = sum(
        (-1.0 if hole else 1.0) * np.abs(_areas(array))
        for array, hole, is_closed in zip(arrays, holes, closed, strict=True)
        if is_closed
    )
    area_ratio = np.max(areas[1:-1]) / max(areas[0], areas[-1])
    return float(area_ratio), _diameter_ratio(diameters)


def inside_out(path: object) -> int:
    """In-betweens whose signed area has the opposite sign to both ends'.

    Such a curve has turned inside out on the way (its winding reversed). Ends of opposite
    orientation force a sign change somewhere, which is not a fault of the in-betweens, so
    then nothing is counted; a curve of zero area is not counted either.
    """
    areas = _areas(_as_path(path))
    _require_inbetweens(len(areas))
    ends = np.sign(areas[[0, -1]])
    if ends[0] != ends[1] or ends[0] == 0:
        return 0
    return int(np.sum(np.sign(areas[1:-1]) == -ends[0]))


def path_quality(path: object, subframes: int = 8, closed: bool = True) -> dict:
    """Every figure of the path's quality, as plain ``int``/``float`` (JSON-ready).

    With ``closed=False`` (open curves) ``area_ratio`` and ``inside_out`` are ``None``: an
    open curve has no area nor winding, and its size is its diameter.

    Keys:
        inbetweens: ``N − 2``, the curves between the ends.
        crossing_inbetweens: how many in-betweens cross themselves.
        subframe_blends: ``(N − 1)(subframes − 1)``, the blends :func:`subframe_crossings`
            checks.
        subframe_crossings: how many of them cross themselves.
        crossing_steps: how many of the ``N − 1`` steps have a blend that crosses itself
            for some ``s`` in ``[0, 1]``, keys included, decided exactly
            (:func:`~solver_core._contact.blend_crossings`), not at sampled ``s``.
        area_ratio, diameter_ratio: :func:`size_ratios`.
        min_edge_ratio: smallest edge over mean edge of a curve, the lowest over all curves
            (near 0: points bunch up).
        inside_out: :func:`inside_out`.
    """
    array = _as_path(path)
    crossing = crossing_curves(array, closed)
    if closed:
        area_ratio, diameters = size_ratios(array)
    else:
        area_ratio, diameters = None, diameter_ratio(array)
    return {
        "inbetweens": len(array) - 2,
        "crossing_inbetweens": int(np.sum(crossing[1:-1])),
        "subframe_blends": (len(array) - 1) * (int(subframes) - 1),
        "subframe_crossings": subframe_crossings(array, subframes, closed),
        "crossing_steps": int(np.count_nonzero(_contact.blend_crossings(array, closed))),
        "area_ratio": area_ratio,
        "diameter_ratio": diameters,
        "min_edge_ratio": float(min(_curves.min_edge_ratio(curve, closed) for curve in array)),
        "inside_out": inside_out(array) if closed else None,
    }
