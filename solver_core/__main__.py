# SPDX-License-Identifier: GPL-3.0-or-later
"""Command line: ``python -m solver_core {solve, figures, bench}``.

python -m solver_core solve source.csv target.json --metric h2 --out path.json
python -m solver_core figures --out docs/figures
python -m solver_core bench [--only SECTION ...]

``figures`` needs matplotlib; ``bench`` needs a source checkout, whose ``benchmarks/`` beside
this package holds the benchmarks (the extension ships neither).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np

from ._errors import InputError
from ._options import SolverOptions


def read_points(path: Path) -> np.ndarray:
    """Points from a CSV file (``x,y`` per line, header allowed) or JSON (``[[x, y], …]``
    or ``{"points": [[x, y], …]}``)."""
    text = path.read_text()
    if path.suffix.lower() == ".json":
        data = json.loads(text)
        return np.asarray(data["points"] if isinstance(data, dict) else data, dtype=float)
    rows = [row for row in csv.reader(text.splitlines()) if row]
    if rows and not _is_number(rows[0][0]):
        rows = rows[1:]  # header
    return np.asarray([[float(value) for value in row[:2]] for row in rows], dtype=float)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _option_arguments(parser: argparse.ArgumentParser) -> None:
    """One ``--name`` flag per solver option, typed from its default."""
    defaults = SolverOptions.create()
    for field in dataclasses.fields(SolverOptions):
        flag = "--" + field.name.replace("_", "-")
        value = getattr(defaults, field.name)
        if isinstance(value, bool):
            parser.add_argument(
                flag, type=lambda s: s.lower() in ("1", "true", "yes"), default=None, metavar="BOOL"
            )
        elif isinstance(value, tuple):
            parser.add_argument(flag, type=float, nargs=3, default=None)
        else:
            parser.add_argument(flag, type=type(value), default=None)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m solver_core",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", required=True)
    solve = commands.add_parser("solve", help="geodesic between two curves")
    solve.add_argument("source", type=Path)
    solve.add_argument("target", type=Path)
    solve.add_argument("--out", type=Path, required=True, help="output JSON file")
    _option_arguments(solve)
    figures = commands.add_parser("figures", help="draw the paper's figures")
    figures.add_argument("--out", type=Path, default=Path("docs/figures"))
    bench = commands.add_parser("bench", help="run the benchmarks")
    bench.add_argument("--repeats", type=int, default=5)
    bench.add_argument("--quick", action="store_true", help="smaller sizes")
    bench.add_argument("--out", type=Path, help="also write the numbers as JSON")
    bench.add_argument(
        "--only",
        nargs="+",
        metavar="SECTION",
        help="run only these sections (docs/benchmarks.md lists them)",
    )
    args = parser.parse_args(argv)

    if args.command == "solve":
        from ._solver import geodesic

        options = {
            field.name: getattr(args, field.name)
            for field in dataclasses.fields(SolverOptions)
            if getattr(args, field.name) is not None
        }
        try:
            source, target = read_points(args.source), read_points(args.target)
            result = geodesic(source, target, **options)
        except (InputError, OSError, ValueError, KeyError) as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
        _write_json(args.out, result.to_dict(include_path=True))
        print(
            f"{result.message}: length {result.length:.6f}, energy {result.energy:.6f}, "
            f"{result.iterations} iterations, {result.seconds:.2f} s -> {args.out}"
        )
        return 0 if result.converged else 1
    if args.command == "figures":
        from ._figures import draw_all

        records = draw_all(args.out)
        _write_json(args.out / "figures.json", records)
        for name in records:
            print(f"wrote {args.out / name}")
        return 0
    benchmarks = _solver_benchmarks()
    if benchmarks is None:
        parser.error(f"the benchmarks are not here: {_BENCHMARKS} comes with a source checkout")
    unknown = [name for name in args.only or () if name not in benchmarks.SECTIONS]
    if unknown:
        parser.error(
            f"unknown section(s) {', '.join(unknown)}; choose from {', '.join(benchmarks.SECTIONS)}"
        )
    report = benchmarks.run(repeats=args.repeats, quick=args.quick, only=args.only)
    if args.out:
        _write_json(args.out, report)
    return 0


# The solver's benchmarks, in the source checkout beside this package.
_BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks" / "solver_bench.py"


def _solver_benchmarks():
    """The benchmarks module, loaded from its file; ``None`` where it is not there."""
    if not _BENCHMARKS.is_file():
        return None
    spec = importlib.util.spec_from_file_location("solver_bench", _BENCHMARKS)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _write_json(path: Path, data: object) -> None:
    """Write completely or not at all: a temporary file, then a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".partial")
    temporary.write_text(json.dumps(data, indent=1))
    temporary.replace(path)


if __name__ == "__main__":
    sys.exit(main())
