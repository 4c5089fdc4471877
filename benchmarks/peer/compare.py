# SPDX-License-Identifier: GPL-3.0-or-later
"""Side by side: fdasrsf's ``path_straightening`` and ``solver_core.geodesic`` on the same pairs.

Runs in the main environment; fdasrsf runs in ``.venv-peer`` (numpy 2) as a child process
(``benchmarks/peer/run_fdasrsf.py``). Prints a Markdown table and writes the numbers to JSON.

    .venv/bin/python benchmarks/peer/compare.py [--out docs/peer_benchmark.json] [--repeats 3]

Pairs: ``circle-ellipse`` and ``articulated`` of ``solver_core._shapes.PAIRS``, as in the solver
benchmark. Our solver gets the curves as they are; fdasrsf gets the same polygons resampled to
1024 points (``_curves.resample_closed``, corners kept), because it fits a cubic spline through
the given points and would round a 4-vertex rectangle into an oval.

Scoring fdasrsf's path with our metric. Its path lives in its shape space: every curve centred
and of length 1, the target rotated and reparametrised to fit the source, the rotation not
returned. Each of its curves keeps its vertex order (the correspondence it chose), so nothing is
resampled; what is done is what a user must do to get a morph in place:

1. the repeated closing sample is dropped (``run_fdasrsf.py``), leaving ``points`` vertices;
2. each end curve gets the similarity that best puts it on its input polygon: scale from the
   ratio of lengths, translation from the length-weighted centroids, and the rotation that
   minimises the mean squared distance of its vertices to the polygon, anchored at the start
   vertex (fdasrsf keeps the start point: it searches no seed for these calls), which settles
   symmetric shapes such as the circle;
3. the in-betweens get the similarity interpolated between the two: log-scale and angle linear
   in time, centroid linear in time.

Its ends are reparametrised by dynamic programming on a grid, so their vertex spacing jumps from
edge to edge, and our metrics (on parametrised curves, with second derivatives) charge that
to the last step: the table gives the last step's share of each energy (on a geodesic at
constant speed it is ``1/(steps - 1)``). Resampling the curves instead would replace that
correspondence by another and, on the articulated pair, round the corners of every path.

The path's end error is then the largest distance of its last curve's vertices to the target
polygon, over the target's diameter; "as returned" is the same measure before step 2.
Self-crossings are ``solver_core._curves.segment_crossings`` of the in-betweens (ends excluded),
energies are ``solver_core.path_energy`` (normalised units, as ``geodesic`` reports them).
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from solver_core import _curves, _shapes  # noqa: E402

PAIRS = ("circle-ellipse", "articulated")
FED_POINTS = 1024


def _length(curve: np.ndarray) -> float:
    return float(np.linalg.norm(np.roll(curve, -1, axis=0) - curve, axis=1).sum())


def _centroid(curve: np.ndarray) -> np.ndarray:
    """Centroid of the polygon as a wire (edge midpoints weighted by edge length)."""
    following = np.roll(curve, -1, axis=0)
    weights = np.linalg.norm(following - curve, axis=1)
    return (weights[:, None] * (curve + following) / 2).sum(axis=0) / weights.sum()


def _rotation(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _place(curve: np.ndarray, scale: float, angle: float, centre: np.ndarray) -> np.ndarray:
    return scale * (curve - _centroid(curve)) @ _rotation(angle).T + centre


def _fit(curve: np.ndarray, polygon: np.ndarray, anchor: np.ndarray) -> tuple[float, float]:
    """``(scale, angle)`` putting ``curve`` on ``polygon``, its vertex 0 near ``anchor``."""
    scale = _length(polygon) / _length(curve)
    centre = _centroid(polygon)

    def cost(angle: float) -> float:
        placed = _place(curve, scale, angle, centre)
        squared = _curves.distance_to_polygon(placed, polygon) ** 2
        return float(squared.mean() + np.sum((placed[0] - anchor) ** 2) / len(curve))

    grid = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    best = grid[int(np.argmin([cost(a) for a in grid]))]
    low, high = best - np.radians(1.0), best + np.radians(1.0)
    ratio = (np.sqrt(5) - 1) / 2
    for _ in range(40):  # golden section on the bracket around the best grid angle
        a, b = high - ratio * (high - low), low + ratio * (high - low)
        if cost(a) < cost(b):
            high = b
        else:
            low = a
    return scale, float((low + high) / 2)


def place_path(path: np.ndarray, source: np.ndarray, target: np.ndarray, fed: tuple) -> dict:
    """fdasrsf's path mapped onto the caller's curves (module docstring, steps 2 and 3)."""
    s0, a0 = _fit(path[0], source, fed[0][0])
    s1, a1 = _fit(path[-1], target, fed[1][0])
    turn = (a1 - a0 + np.pi) % (2 * np.pi) - np.pi
    c0, c1 = _centroid(source), _centroid(target)
    times = np.linspace(0.0, 1.0, len(path))
    placed = np.stack(
        [
            _place(curve, s0 ** (1 - t) * s1**t, a0 + t * turn, (1 - t) * c0 + t * c1)
            for curve, t in zip(path, times, strict=True)
        ]
    )
    return {"path": placed, "angles_degrees": [np.degrees(a0), np.degrees(a1)]}


def _relative_error(curve: np.ndarray, polygon: np.ndarray) -> float:
    return float(_curves.distance_to_polygon(curve, polygon).max() / _curves.diameter(polygon))


def score(path: np.ndarray, source: np.ndarray, target: np.ndarray) -> dict:
    from solver_core import path_energy

    crossings = [_curves.segment_crossings(curve) for curve in path[1:-1]]
    offset, scale = _curves.normalising_similarity(path[0], path[-1])
    normalised = (path - offset) * scale

    def last_share(metric: str) -> float:
        steps = [
            path_energy(normalised[i : i + 2], metric=metric, normalise=False)
            for i in range(len(path) - 1)
        ]
        return float(steps[-1] / sum(steps))

    return {
        "crossing_inbetweens": int(np.count_nonzero(crossings)),
        "crossing_pairs": int(np.sum(crossings)),
        "inbetweens": len(crossings),
        "energy_bv2": path_energy(path, metric="bv2"),
        "energy_h2": path_energy(path, metric="h2"),
        "last_step_share_bv2": last_share("bv2"),
        "last_step_share_h2": last_share("h2"),
        "start_error": _relative_error(path[0], source),
        "end_error": _relative_error(path[-1], target),
    }


def run_ours(source, target, metric: str, steps: int, points: int, repeats: int) -> dict:
    from solver_core import geodesic

    started = time.perf_counter()
    result = geodesic(source, target, metric=metric, steps=steps, points=points)
    first = time.perf_counter() - started
    warm = []
    for _ in range(repeats):
        started = time.perf_counter()
        result = geodesic(source, target, metric=metric, steps=steps, points=points)
        warm.append(time.perf_counter() - started)
    return {
        "first_seconds": first,
        "warm_seconds": warm,
        "seconds": statistics.median(warm),
        "iterations": result.iterations,
        "converged": bool(result.converged),
        "energy_reported": result.energy,
        "length": result.length,
        "path": result.path,
    }


def run_peer(python: Path, pairs: dict, points: int, repeats: int, runs: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        given, written = Path(folder) / "pairs.json", Path(folder) / "fdasrsf.json"
        payload = [
            {"name": name, "source": fed[0].tolist(), "target": fed[1].tolist()}
            for name, (_, _, fed) in pairs.items()
        ]
        given.write_text(json.dumps({"pairs": payload}))
        script = REPO / "benchmarks/peer/run_fdasrsf.py"
        command = [str(python), str(script), str(given), str(written)]
        command += ["--points", str(points), "--repeats", str(repeats)]
        for spec in runs:
            command += ["--run", spec]
        subprocess.run(command, check=True)
        return json.loads(written.read_text())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(REPO / "docs/peer_benchmark.json"))
    parser.add_argument("--peer-python", default=str(REPO / ".venv-peer/bin/python"))
    parser.add_argument("--repeats", type=int, default=3, help="warm runs per configuration")
    parser.add_argument("--points", type=int, default=256)
    parser.add_argument(
        "--steps",
        type=int,
        default=11,
        help="curves along the path for both tools (fdasrsf's default init needs it odd)",
    )
    args = parser.parse_args(argv)
    started = time.perf_counter()

    pairs = {}
    for name in PAIRS:
        source, target = (np.asarray(make(), dtype=np.float64) for make in _shapes.PAIRS[name])
        fed = tuple(_curves.resample_closed(c, FED_POINTS) for c in (source, target))
        pairs[name] = (source, target, fed)

    runs = [f"rand:{args.steps}", "rand:10", "geod:10"]
    peer = run_peer(Path(args.peer_python), pairs, args.points, args.repeats, runs)

    rows = []
    for name, (source, target, fed) in pairs.items():
        for metric in ("bv2", "h2"):
            ours = run_ours(source, target, metric, args.steps, args.points, args.repeats)
            row = {"pair": name, "tool": f"solver_core {metric}", "steps": args.steps}
            row.update({k: v for k, v in ours.items() if k != "path"})
            row.update(score(ours["path"], source, target))
            rows.append(row)
        for peer_row in (r for r in peer["results"] if r["pair"] == name):
            row = {"pair": name, "tool": f"fdasrsf init={peer_row['init']}"}
            row.update({k: v for k, v in peer_row.items() if k not in ("path", "pair")})
            if "error" not in peer_row:
                returned = np.asarray(peer_row["path"])
                placed = place_path(returned, source, target, fed)
                row.update(score(placed["path"], source, target))
                row["end_error_as_returned"] = _relative_error(returned[-1], target)
                row["fit_angles_degrees"] = placed["angles_degrees"]
            rows.append(row)

    print(f"\n## fdasrsf {peer['fdasrsf_version']} path_straightening against solver_core\n")
    print(
        f"{args.points} points; seconds: median of {args.repeats} warm runs; first: the first "
        "call in its process; crossings: in-betweens that cross themselves; energies: "
        "solver_core.path_energy (normalised units), and the last step's share of each; "
        "start / end error: largest distance of the first / last curve to the source / target "
        "over its diameter, after (and, last column, before) mapping fdasrsf's path back onto "
        "the inputs\n"
    )
    print(
        "| pair | tool | steps | seconds | first (s) | crossings | BV² energy | H² energy "
        "| last step's share | start error | end error | end error as returned |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        head = f"| {row['pair']} | {row['tool']} | {row['steps']} |"
        if "error" in row:
            print(f"{head} fails: `{row['error']}` | | | | | | | | |")
            continue
        returned = row.get("end_error_as_returned")
        print(
            f"{head} {row['seconds']:.3f} | {row['first_seconds']:.2f} | "
            f"{row['crossing_inbetweens']} of {row['inbetweens']} | {row['energy_bv2']:.4g} | "
            f"{row['energy_h2']:.4g} | {100 * row['last_step_share_bv2']:.0f}%, "
            f"{100 * row['last_step_share_h2']:.0f}% | {row['start_error']:.1e} | "
            f"{row['end_error']:.1e} | "
            f"{'—' if returned is None else f'{returned:.2f}'} |"
        )
    elapsed = time.perf_counter() - started
    print(f"\nwhole comparison: {elapsed:.0f} s")

    report = {
        "date": datetime.date.today().isoformat(),
        "command": " ".join(
            [".venv/bin/python benchmarks/peer/compare.py", *(argv or sys.argv[1:])]
        ),
        "machine": f"{platform.machine()}, {platform.python_version()} (main env)",
        "fdasrsf_version": peer["fdasrsf_version"],
        "peer_numpy": peer["numpy_version"],
        "peer_import_seconds": peer["import_seconds"],
        "points": args.points,
        "fed_points": FED_POINTS,
        "repeats": args.repeats,
        "elapsed_seconds": elapsed,
        "rows": rows,
    }
    Path(args.out).write_text(json.dumps(report, indent=1) + "\n")
    print(f"numbers: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
