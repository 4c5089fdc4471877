# SPDX-License-Identifier: GPL-3.0-or-later
"""Time fdasrsf's closed-curve elastic geodesic (``path_straightening``) on given pairs.

Runs in the peer environment (``.venv-peer``, numpy 2, ``benchmarks/peer/requirements.txt``), never
in the main one, and imports nothing from ``solver_core``. ``benchmarks/peer/compare.py`` writes the
input, calls this script and scores what it writes.

    .venv-peer/bin/python benchmarks/peer/run_fdasrsf.py pairs.json out.json \\
        --points 256 --repeats 3 --run rand:11 --run geod:10

Input JSON: ``{"pairs": [{"name": ..., "source": [[x, y], ...], "target": [[x, y], ...]}]}``,
closed curves with the last point not repeated (as ``solver_core.geodesic`` takes them).

What is done to the input before fdasrsf sees it (all of it is written to the output):

- the first point is repeated at the end, because fdasrsf's curves are sampled on ``[0, 1]``
  with both ends stored (``T = points + 1`` samples; the repeated one is dropped again from
  the returned path, and the gap between the two is reported as ``closure_gap``);
- ``fdasrsf.curve_functions.resamplecurve`` reverses (``fliplr``) any curve whose first step
  points in -x. With the end point repeated this reverses the orientation; if it happens to
  one curve of a pair and not the other, fdasrsf matches a clockwise curve with a
  counter-clockwise one. Such a curve is rotated by 180 degrees about its mean point first
  (``pre_rotated``): that keeps its orientation and start point, and fdasrsf works modulo
  rotation anyway. The returned path stays in fdasrsf's frame (see below).

What fdasrsf returns, and is written here unchanged apart from the transposition to
``(steps, points, 2)``: a path in *its* shape space, i.e. every curve centred and scaled to
length 1, the target rotated (and reparametrised) to best match the source. It does not
return that rotation; ``compare.py`` maps the path back onto the caller's curves.

Known defects of fdasrsf 2.7.3, measured rather than worked around: ``init="rand"`` (the
default; despite its name it is a deterministic piecewise geodesic through the unaligned
target, and ``betamid`` is ignored) raises ``IndexError`` for an even number of steps, and
``init="geod"`` unpacks ``geod_sphere``'s return value in the wrong order, so it treats curves
as SRV functions and its path does not end on the target. A run that raises is recorded with
its error message.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
import traceback

started = time.perf_counter()
import fdasrsf  # noqa: E402
import numpy as np  # noqa: E402
from fdasrsf.geodesic import path_straightening  # noqa: E402

IMPORT_SECONDS = time.perf_counter() - started


def _prepare(points: list) -> tuple[np.ndarray, bool]:
    """``(2, m + 1)`` closed curve for fdasrsf, and whether it was rotated by 180 degrees."""
    curve = np.asarray(points, dtype=np.float64)
    if curve.ndim != 2 or curve.shape[1] != 2 or len(curve) < 3:
        raise ValueError(f"expected a list of [x, y] points, got shape {curve.shape}")
    rotated = bool(curve[1, 0] - curve[0, 0] < 0)
    if rotated:
        curve = 2.0 * curve.mean(axis=0) - curve
    closed = np.concatenate([curve, curve[:1]])
    return np.ascontiguousarray(closed.T), rotated


def _solve(beta1: np.ndarray, beta2: np.ndarray, init: str, steps: int, samples: int):
    started = time.perf_counter()
    dist, path, sequence, energy = path_straightening(beta1, beta2, init=init, T=samples, k=steps)
    return time.perf_counter() - started, dist, path, sequence, energy


def run_one(pair: dict, init: str, steps: int, points: int, repeats: int) -> dict:
    beta1, rotated1 = _prepare(pair["source"])
    beta2, rotated2 = _prepare(pair["target"])
    samples = points + 1
    row: dict = {
        "pair": pair["name"],
        "init": init,
        "steps": steps,
        "points": points,
        "samples_T": samples,
        "pre_rotated": [rotated1, rotated2],
    }
    try:
        first, dist, path, sequence, energy = _solve(beta1, beta2, init, steps, samples)
    except Exception as error:  # a defect of the peer is a result here, not a crash
        row["error"] = f"{type(error).__name__}: {error}"
        row["traceback_tail"] = traceback.format_exc().strip().splitlines()[-3:]
        return row
    warm = [_solve(beta1, beta2, init, steps, samples)[0] for _ in range(repeats)]
    curves = np.transpose(path, (2, 1, 0))  # (2, T, k) -> (k, T, 2)
    row.update(
        first_seconds=first,
        warm_seconds=warm,
        seconds=statistics.median(warm) if warm else first,
        fdasrsf_distance=float(dist),
        # path_straightening's own energy per iteration (its SRV metric, its units)
        fdasrsf_energy=np.atleast_1d(energy).astype(float).tolist(),
        iterations=int(sequence.shape[-1] - 1),
        closure_gap=float(np.abs(curves[:, 0] - curves[:, -1]).max()),
        path=curves[:, :-1].tolist(),
    )
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("pairs", help="input JSON (see the module docstring)")
    parser.add_argument("out", help="output JSON: timings and paths")
    parser.add_argument("--points", type=int, default=256, help="distinct points per curve")
    parser.add_argument("--repeats", type=int, default=3, help="warm runs after the first")
    parser.add_argument(
        "--run",
        action="append",
        metavar="INIT:STEPS",
        help="an fdasrsf init and number of curves along the path (repeatable; default "
        "rand:10, rand:11, geod:10)",
    )
    args = parser.parse_args(argv)
    runs = [(spec.split(":")[0], int(spec.split(":")[1])) for spec in args.run or []] or [
        ("rand", 10),
        ("rand", 11),
        ("geod", 10),
    ]
    with open(args.pairs) as handle:
        pairs = json.load(handle)["pairs"]
    results = []
    for pair in pairs:
        for init, steps in runs:
            row = run_one(pair, init, steps, args.points, args.repeats)
            status = (
                row.get("error") or f"{row['seconds']:.3f} s (first {row['first_seconds']:.3f})"
            )
            print(f"fdasrsf {pair['name']} init={init} k={steps}: {status}", file=sys.stderr)
            results.append(row)
    report = {
        "fdasrsf_version": getattr(fdasrsf, "__version__", "unknown"),
        "numpy_version": np.__version__,
        "python": platform.python_version(),
        "import_seconds": IMPORT_SECONDS,
        "repeats": args.repeats,
        "results": results,
    }
    with open(args.out, "w") as handle:
        json.dump(report, handle)
    return 0


if __name__ == "__main__":
    sys.exit(main())
