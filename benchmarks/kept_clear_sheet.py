# SPDX-License-Identifier: GPL-3.0-or-later
"""A word morph's keys, filled as Blender fills them, beside the parts' own geodesics.

    .venv/bin/python benchmarks/kept_clear_sheet.py [--words To:oT] [--steps 10]
        [--points 256] [--out docs/images/parts_kept_clear.png]

Every contour of each DejaVu Sans word (``suite.text_contours``) morphed by
``solver_core.morph_parts`` at its defaults. Two rows per pair, every key filled even-odd
(where two parts overlap, the overlap shows as a hole, as in Blender): the morph as baked
(its parts kept clear of each other), and the solved parts' own geodesics as each part's
solve gave them, with the parts that only grow or shrink as baked. The title of each row
gives the edge pairs of two parts that cross, at any ``s`` between the keys.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from suite import text_contours  # noqa: E402

from solver_core import _embedded, morph_parts  # noqa: E402


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--words", nargs="+", default=["To:oT"], metavar="SOURCE:TARGET")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--points", type=int, default=256, help="points of the longest part")
    parser.add_argument("--out", type=Path, default=ROOT / "docs/images/parts_kept_clear.png")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = _arguments(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as Outline

    rows = []
    for words in args.words:
        source, _, target = words.partition(":")
        morph = morph_parts(
            text_contours(source), text_contours(target), steps=args.steps, points=args.points
        )
        closed = [pair.closed for pair in morph.pairs]
        own = [
            path if part is None else part.path
            for path, part in zip(morph.paths, morph.parts, strict=True)
        ]
        label = words.replace(":", " → ")
        rows.append((f"{label}, as baked", list(morph.paths), closed))
        rows.append((f"{label}, each part's own geodesic", own, closed))
        print(f"{label}: {morph.message}", flush=True)

    figure, axes = plt.subplots(
        len(rows), args.steps, figsize=(1.6 * args.steps, 1.4 * len(rows)), squeeze=False
    )
    for (title, paths, closed), row in zip(rows, axes, strict=True):
        every = np.concatenate([path.reshape(-1, 2) for path in paths])
        low, high = every.min(axis=0), every.max(axis=0)
        for key, ax in enumerate(row):
            vertices, codes = [], []
            for path in paths:
                curve = path[key]
                vertices += [*curve, curve[0]]
                codes += [Outline.MOVETO] + [Outline.LINETO] * (len(curve) - 1)
                codes += [Outline.CLOSEPOLY]
            shape = Outline(np.array(vertices), codes)
            ax.add_patch(PathPatch(shape, facecolor="0.25", edgecolor="darkorange", lw=0.6))
            ax.set_xlim(low[0], high[0])
            ax.set_ylim(low[1], high[1])
            ax.set_aspect("equal")
            ax.set_axis_off()
        crossing = int(_embedded.crossings_between(paths, closed, _embedded.TOUCHING).sum())
        row[0].set_title(
            f"{title}: {crossing} crossing edge pairs between parts, between the keys",
            loc="left",
            fontsize=11,
            color="firebrick" if crossing else "black",
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(args.out, dpi=80, bbox_inches="tight")
    plt.close(figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
