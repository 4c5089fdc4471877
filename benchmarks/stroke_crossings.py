# SPDX-License-Identifier: GPL-3.0-or-later
"""Open strokes whose linear blend passes through itself, morphed with and without
self-avoidance, at the default grid (10 × 256).

    python benchmarks/stroke_crossings.py [--sheet docs/images/stroke_morphs.png] [--markdown]

For each pair and metric, solves with ``self_avoid=False`` (no term against crossing) and at
the defaults, each timed as a second solve after a warm-up solve of the same pair (so the
seconds are a warm solve's), and prints per solve: the steps of the linear start and of
the result whose frames cross (exact in ``s``, every blend Blender plays between two keys),
the energy, status, iterations and seconds; with ``--sheet``, one row per pair and metric,
every step overlaid, the two configurations side by side (docs/method.md, "Open curves").
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from solver_core import GeodesicSolver, SolverOptions, _contact, _curves, geodesic  # noqa: E402


def _spiral(turns: float, sign: float = 1.0, points: int = 200) -> np.ndarray:
    """An open spiral from radius 0.3 out to 1, turning counter-clockwise for ``sign`` 1."""
    t = np.linspace(0.3, 1.0, points)
    angle = sign * 2 * np.pi * turns * t
    return np.stack([t * np.cos(angle), t * np.sin(angle)], axis=-1)


# Two turns into the mirror image, outer end to outer end: the winding must reverse. A curl
# of a turn and a quarter into itself turned half a turn and drawn from its other end: the
# inner end must come out.
PAIRS = {
    "spiral-mirror": (_spiral(2.0), (_spiral(2.0) * [1.0, -1.0])[::-1]),
    "curl-uncurl": (_spiral(1.25), _curves.rotate(_spiral(1.25), np.pi)[::-1]),
}
CONFIGS = {"no self-avoidance": {"self_avoid": False}, "default": {}}


def _crossing_steps(path: np.ndarray) -> int:
    return int(np.count_nonzero(_contact.blend_crossings(path, closed=False)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sheet", type=Path, default=None, help="contact sheet PNG")
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    args = parser.parse_args()
    rows, paths = [], {}
    for name, (source, target) in PAIRS.items():
        for metric in ("bv2", "h2"):
            for config, options in CONFIGS.items():
                settings = {"metric": metric, "closed": False, **options}
                geodesic(source, target, **settings)  # warm-up: compile this size
                started = time.perf_counter()
                result = geodesic(source, target, **settings)
                seconds = time.perf_counter() - started
                # The start as the solver makes it (resampled, its direction matched).
                linear = GeodesicSolver(SolverOptions.create(**settings)).init(source, target)
                linear = linear.initial_path
                row = {
                    "pair": name,
                    "metric": metric,
                    "config": config,
                    "linear start": _crossing_steps(linear),
                    "result": _crossing_steps(result.path),
                    "energy": result.energy,
                    "status": str(result.status),
                    "iterations": result.iterations,
                    "seconds": seconds,
                }
                rows.append(row)
                paths[name, metric, config] = result.path
                print(
                    f"{name:14s} {metric} {config:18s} crossing steps: linear start "
                    f"{row['linear start']}, result {row['result']} of 9; energy "
                    f"{result.energy:.6g}, {result.status}, {result.iterations} iterations, "
                    f"{seconds:.1f} s",
                    flush=True,
                )
    if args.markdown:
        print("\n| pair | metric | configuration | crossing steps: linear start / result (of 9) "
              "| energy | status | iterations | seconds |")  # fmt: skip
        print("|---|---|---|---|---|---|---|---|")
        for row in rows:
            print(
                f"| {row['pair']} | {row['metric']} | {row['config']} | {row['linear start']} / "
                f"{row['result']} | {row['energy']:.6g} | {row['status']} | "
                f"{row['iterations']} | {row['seconds']:.1f} |"
            )
    if args.sheet is not None:
        _sheet(paths, args.sheet)
        print(f"wrote {args.sheet}")


def _sheet(paths: dict, out: Path) -> None:
    """Every step of each morph overlaid, first dark, last light; the configurations side
    by side, one row per pair and metric; a step whose frames cross is dashed."""
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rows = list(dict.fromkeys((name, metric) for name, metric, _ in paths))
    figure = Figure(figsize=(3.2 * len(CONFIGS), 3.0 * len(rows)), dpi=80)
    FigureCanvasAgg(figure)
    axes = figure.subplots(len(rows), len(CONFIGS), squeeze=False)
    for r, (name, metric) in enumerate(rows):
        for c, config in enumerate(CONFIGS):
            path = paths[name, metric, config]
            crossing = _contact.blend_crossings(path, closed=False)
            colours = colormaps["viridis"](np.linspace(0.0, 0.9, len(path)))
            ax = axes[r, c]
            for k, (curve, colour) in enumerate(zip(path, colours, strict=True)):
                # A step is dashed when a frame next to it (before or after) crosses.
                near = crossing[max(k - 1, 0) : k + 1]
                style = "--" if np.any(near) else "-"
                ax.plot(curve[:, 0], curve[:, 1], style, color=colour, linewidth=0.9)
            ax.set_aspect("equal")
            ax.set_axis_off()
            label = {"bv2": "BV²", "h2": "H²"}[metric]
            ax.set_title(f"{name}, {label}: {config}", fontsize=8)
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out)


if __name__ == "__main__":
    main()
