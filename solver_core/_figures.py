# SPDX-License-Identifier: GPL-3.0-or-later
"""The paper's figures (its §4.6; docs/method.md, "Figures"), drawn with matplotlib from real
solves."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import _shapes
from ._options import PAPER_PROBLEM


def draw_path(axes, path: np.ndarray, source: np.ndarray, target: np.ndarray, title: str):
    """Paper style: curves blue (i = 1) to red (i = N), source black, target dashed."""
    from matplotlib import colormaps

    colours = colormaps["coolwarm"](np.linspace(0, 1, len(path)))
    for curve, colour in zip(path, colours, strict=True):
        closed = np.concatenate([curve, curve[:1]])
        axes.plot(closed[:, 0], closed[:, 1], color=colour, lw=1.0)
    for curve, style in (
        (source, dict(color="black", lw=1.6)),
        (target, dict(color="black", lw=1.2, ls="--")),
    ):
        closed = np.concatenate([curve, curve[:1]])
        axes.plot(closed[:, 0], closed[:, 1], **style)
    axes.set_aspect("equal")
    axes.set_axis_off()
    axes.set_title(title, fontsize=9)


# The paper's figures are the paper's problem (its weights, no term against crossings), drawn
# at the ε continuation down to 1e-3 and the iteration limit they were first made with; the
# defaults (docs/method.md, "Energies" and "Weights") converge sooner and keep the size.
PAPER_SETTINGS = {**PAPER_PROBLEM, "eps": 1e-3, "max_iterations": 1000}


def _solve(pair: str, metric: str, **options):
    from ._solver import geodesic

    make_source, make_target = _shapes.PAIRS[pair]
    source, target = make_source(), make_target()
    return source, target, geodesic(source, target, metric=metric, **options)


def figure_geodesics(out: Path) -> list[dict]:
    """BV² (left) against H² (right): a simple pair from the constant start (top) and the
    articulated arm from the linear start (bottom)."""
    import matplotlib.pyplot as plt

    rows = [("circle-ellipse", "constant"), ("articulated", "linear")]
    figure, grid = plt.subplots(2, 2, figsize=(7, 7))
    records = []
    for row, (pair, init) in enumerate(rows):
        for column, metric in enumerate(("bv2", "h2")):
            # The paper's own problem: the relaxed end, without exact ends (docs/method.md,
            # "Optimisation"). On the arm, BV²'s relaxed solve is the articulated motion
            # (docs/method.md, "Relaxed stages").
            source, target, result = _solve(
                pair, metric, init=init, exact_ends=False, **PAPER_SETTINGS
            )
            title = (
                f"{metric.upper()}, {pair}, init={init}\n"
                f"d={result.length:.3f}, crossings={len(result.self_intersections)}"
            )
            draw_path(grid[row, column], result.path, source, target, title)
            records.append(_record(pair, metric, result, init=init))
    figure.tight_layout()
    figure.savefig(out, dpi=130)
    plt.close(figure)
    return records


def figure_mu2_sweep(out: Path) -> list[dict]:
    """BV² with (μ0, μ1, μ2) = (1, 1, μ2) for three μ2: the paper's figure "lastone"."""
    import matplotlib.pyplot as plt

    figure, grid = plt.subplots(1, 3, figsize=(10, 3.8))
    records = []
    for axes, mu2 in zip(grid, (1e-5, 1e-3, 1e-2), strict=True):
        # With exact ends: the relaxed end makes small loops at the star's tips, which the
        # kernel fidelity does not see and which would hide what μ2 does.
        source, target, result = _solve(
            "star-blob", "bv2", **{**PAPER_SETTINGS, "weights": (1.0, 1.0, mu2)}
        )
        draw_path(axes, result.path, source, target, f"(1, 1, {mu2:g})\nd={result.length:.3f}")
        records.append(_record("star-blob", "bv2", result, weights=(1.0, 1.0, mu2)))
    figure.tight_layout()
    figure.savefig(out, dpi=130)
    plt.close(figure)
    return records


def figure_second_start(out: Path) -> list[dict]:
    """BV² on the articulated arm with exact ends and the paper's weights: the default start
    against ``second_start=True`` (not a figure of the paper: this project's exact ends)."""
    import matplotlib.pyplot as plt

    figure, grid = plt.subplots(1, 2, figsize=(7, 3.9))
    records = []
    for axes, second in zip(grid, (False, True), strict=True):
        # The paper's problem with exact ends: at its weights the default start misses the
        # turn about the elbow (the default weights find it without a second start).
        source, target, result = _solve("articulated", "bv2", second_start=second, **PAPER_PROBLEM)
        title = (
            f"BV², exact ends, second_start={second}\n"
            f"d={result.length:.3f}, E={result.energy:.1f}, "
            f"crossings={len(result.self_intersections)}"
        )
        draw_path(axes, result.path, source, target, title)
        records.append(_record("articulated", "bv2", result, second_start=second))
    figure.tight_layout()
    figure.savefig(out, dpi=130)
    plt.close(figure)
    return records


def _record(pair: str, metric: str, result, **settings) -> dict:
    return {
        "pair": pair,
        "metric": metric,
        **{k: list(v) if isinstance(v, tuple) else v for k, v in settings.items()},
        "length": result.length,
        "energy": result.energy,
        "iterations": result.iterations,
        "converged": result.converged,
        "self_intersections": list(result.self_intersections),
        "seconds": result.seconds,
    }


def draw_all(directory: Path) -> dict[str, list[dict]]:
    """Write ``geodesics.png``, ``lastone.png`` (the paper's) and ``second_start.png``
    into ``directory``; return their figures."""
    import matplotlib

    matplotlib.use("Agg")
    directory.mkdir(parents=True, exist_ok=True)
    return {
        "geodesics.png": figure_geodesics(directory / "geodesics.png"),
        "lastone.png": figure_mu2_sweep(directory / "lastone.png"),
        "second_start.png": figure_second_start(directory / "second_start.png"),
    }
