# SPDX-License-Identifier: GPL-3.0-or-later
"""The morph-quality suite: how the solved morphs look, beside the linear blend.

    .venv/bin/python benchmarks/quality_bench.py [--pairs NAME ...] [--quick]
        [--metrics bv2 h2] [--steps 10] [--points 256] [--config NAME=JSON ...]
        [--repeats 1] [--subframes 8] [--out docs/quality.json]
        [--sheet docs/images/quality_suite.png] [--markdown]

For every pair of ``benchmarks/suite.py``, metric and option set (``--config``, a JSON dict
passed to ``solver_core.geodesic`` as keyword arguments; the default is one set, ``default``,
of no options), it solves the geodesic and scores it with ``solver_core._quality``: the
in-betweens that cross themselves, the crossing blends Blender shows between neighbouring
keys, how much the in-betweens swell (area and diameter over the larger end's) and how much
the points bunch up. Next to it the linear blend on the same correspondence (the solver's
initial path) is scored the same way, its energy measured with the same metric and options.

Several ``--config`` run side by side in one process, so two option sets compare on the
same machine under the same load, e.g. ``--config new={} --config old='{"weights": [1, 0,
1]}'``. Before timing, each (metric, config) solves two throwaway pairs of the same size, and
briefly a third whose geodesic crosses (its self-avoiding loop): the first solve of a size
compiles, and that would land on whichever pair came first. Seconds are
then those of one solve, compilation of any array size the warm-up missed included
(``--repeats 1``), or the median of the runs after the first (``--repeats 2`` or more).

Writes the JSON (every number, the date, commit and machine), prints a summary per metric
and config (with ``--markdown`` a table per metric too), and draws a contact sheet: one row
per pair, the linear blend and each solved (config, metric) in columns, every curve of the
path overlaid.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from provenance import report_header  # noqa: E402
from suite import QUICK, SUITE, glyph  # noqa: E402

from solver_core import GeodesicSolver, SolverOptions, _quality, _shapes  # noqa: E402

METRICS = ("bv2", "h2")


def _config(text: str) -> tuple[str, dict]:
    """``NAME=JSON`` → ``(name, options)``."""
    name, separator, value = text.partition("=")
    if not separator or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=JSON, got {text!r}")
    try:
        options = json.loads(value) if value.strip() else {}
    except json.JSONDecodeError as error:
        raise argparse.ArgumentTypeError(f"{name}: not JSON ({error})") from None
    if not isinstance(options, dict):
        raise argparse.ArgumentTypeError(f"{name}: expected a JSON object, got {value!r}")
    return name, options


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", nargs="+", choices=sorted(SUITE), metavar="NAME")
    parser.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    parser.add_argument("--metrics", nargs="+", choices=METRICS, default=list(METRICS))
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--points", type=int, default=256)
    parser.add_argument(
        "--config",
        type=_config,
        action="append",
        metavar="NAME=JSON",
        help="a named option set for geodesic(); repeat to compare several (default: default={})",
    )
    parser.add_argument("--repeats", type=int, default=1, help="solves per entry (timing)")
    parser.add_argument("--subframes", type=int, default=8, help="blends checked per step")
    # Into out/ unless told: a partial run must not replace the committed report (make
    # bench-quality writes docs/).
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "quality.json")
    parser.add_argument("--sheet", type=Path, default=ROOT / "out" / "quality_suite.png")
    parser.add_argument("--markdown", action="store_true", help="print a table per metric")
    parser.add_argument(
        "--table",
        type=Path,
        metavar="REPORT",
        help="solve nothing: print a saved report's configs side by side, a table per metric",
    )
    args = parser.parse_args(argv)
    if args.pairs and args.quick:
        parser.error("--pairs and --quick: give one")
    args.pairs = list(QUICK) if args.quick else (args.pairs or list(SUITE))
    args.config = args.config or [("default", {})]
    names = [name for name, _ in args.config]
    if len(set(names)) != len(names):
        parser.error(f"config names must differ, got {names}")
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    return args


def _options(metric: str, args: argparse.Namespace, config: dict) -> SolverOptions:
    return SolverOptions.create(metric=metric, steps=args.steps, points=args.points, **config)


def _linear(source, target, metric: str, args: argparse.Namespace, config: dict):
    """The solver's linear initial path for these options, in the caller's coordinates,
    and its energy in the solver's units (the same metric, weights, ε and rule)."""
    from solver_core import path_energy

    options = _options(metric, args, {**config, "init": "linear"})
    state = GeodesicSolver(options).init(source, target)
    energy = path_energy(
        state.initial_path,
        metric=metric,
        weights=options.weights,
        eps=options.eps,
        rule=options.rule,
        normalise=False,
    )
    return state.initial_path / state.scale + state.offset, energy


def _solve(source, target, metric: str, args: argparse.Namespace, config: dict):
    from solver_core import geodesic

    runs = [
        geodesic(source, target, metric=metric, steps=args.steps, points=args.points, **config)
        for _ in range(args.repeats)
    ]
    seconds = [run.seconds for run in runs]
    # The first run of an entry can still meet a shape-dependent compile; with repeats, the
    # later runs are the warm ones.
    reported = seconds[0] if len(runs) == 1 else statistics.median(seconds[1:])
    return runs[-1], reported, seconds


# The solver pads each target polygon to one of a few array sizes so that a new target does
# not compile again; at small --points a 10-vertex target and a 256-vertex one land in
# different sizes, so the warm-up solves one of each.
WARM_UP = (
    (lambda: _shapes.circle(256), _shapes.star),
    _shapes.PAIRS["circle-ellipse"],
)
# A pair whose geodesic crosses with either metric (not in the suite), solved briefly: it
# compiles the self-avoiding loop, which otherwise the suite's first crossing pair would.
CROSSING_WARM_UP = (lambda: glyph("Z"), lambda: glyph("S"))
CROSSING_WARM_UP_ITERATIONS = 200


def _warm_up(metrics, args: argparse.Namespace) -> dict:
    """Throwaway solves (and linear energies) per (metric, config), to compile."""
    seconds = {}
    for metric in metrics:
        for name, config in args.config:
            started = time.perf_counter()
            for make_source, make_target in WARM_UP:
                _solve(make_source(), make_target(), metric, _once(args), config)
                _linear(make_source(), make_target(), metric, args, config)
            make_source, make_target = CROSSING_WARM_UP
            brief = {**config, "max_iterations": CROSSING_WARM_UP_ITERATIONS}
            _solve(make_source(), make_target(), metric, _once(args), brief)
            seconds[f"{metric}/{name}"] = time.perf_counter() - started
            print(f"warm-up {metric} {name}: {seconds[f'{metric}/{name}']:.1f} s", flush=True)
    return seconds


def _once(args: argparse.Namespace) -> argparse.Namespace:
    return argparse.Namespace(**{**vars(args), "repeats": 1})


def _entry(pair: str, metric: str, name: str, config: dict, args) -> tuple[dict, dict]:
    """The record of one (pair, metric, config) and the two paths for the sheet."""
    make_source, make_target = SUITE[pair]
    source, target = make_source(), make_target()
    record: dict = {"pair": pair, "metric": metric, "config": name}
    try:
        linear_path, linear_energy = _linear(source, target, metric, args, config)
        record["linear"] = {
            **_quality.path_quality(linear_path, args.subframes),
            "energy": linear_energy,
        }
        result, seconds, runs = _solve(source, target, metric, args, config)
    except Exception as error:  # one failing pair must not lose the rest of a long run
        failure = {"status": "error", "message": f"{type(error).__name__}: {error}"}
        record.setdefault("linear", failure)
        record["solved"] = failure
        drawn = linear_path if "energy" in record["linear"] else None
        return record, {"linear": drawn, "solved": None}
    record["solved"] = {
        **_quality.path_quality(result.path, args.subframes),
        "energy": result.energy,
        "iterations": result.iterations,
        "status": str(result.status),
        "seconds": seconds,
        "seconds_runs": runs,
        "crossings": result.crossings.tolist(),
        "message": result.message,
    }
    return record, {"linear": linear_path, "solved": result.path}


def _crosses(figures: dict) -> bool:
    return bool(figures.get("crossing_inbetweens") or figures.get("subframe_crossings"))


def _figures_of(kind: str, items: list[dict]) -> dict:
    """The crossing and swelling figures of the ``kind`` paths ("solved" or "linear")."""

    def worst(key: str) -> dict | None:
        if not items:
            return None
        top = max(items, key=lambda r: r[kind][key])
        return {"pair": top["pair"], "value": top[kind][key]}

    return {
        "pairs_with_crossing_inbetweens": sum(bool(r[kind]["crossing_inbetweens"]) for r in items),
        "pairs_with_subframe_crossings": sum(bool(r[kind]["subframe_crossings"]) for r in items),
        "pairs_with_any_crossing": sum(_crosses(r[kind]) for r in items),
        "subframe_crossings": sum(r[kind]["subframe_crossings"] for r in items),
        "worst_area_ratio": worst("area_ratio"),
        "worst_diameter_ratio": worst("diameter_ratio"),
    }


def _summary(records: list[dict], metric: str, name: str) -> dict:
    """Per metric and config: the solved paths' worst figures, and the linear blend's."""
    rows = [r for r in records if r["metric"] == metric and r["config"] == name]
    solved = [r for r in rows if r["solved"]["status"] != "error"]
    blended = [r for r in rows if r["linear"].get("status") != "error"]
    return {
        "metric": metric,
        "config": name,
        "pairs": len(rows),
        "errors": len(rows) - len(solved),
        **_figures_of("solved", solved),
        "converged": sum(r["solved"]["status"] == "converged" for r in solved),
        "median_seconds": statistics.median(r["solved"]["seconds"] for r in solved)
        if solved
        else None,
        "linear": _figures_of("linear", blended),
    }


def _summary_line(summary: dict) -> str:
    def worst(item: dict | None) -> str:
        return "–" if item is None else f"{item['value']:.2f}× ({item['pair']})"

    seconds = summary["median_seconds"]
    linear = summary["linear"]
    return (
        f"{summary['metric']} {summary['config']}: {summary['pairs_with_any_crossing']} of "
        f"{summary['pairs']} pairs with a crossing ({summary['pairs_with_crossing_inbetweens']} "
        f"at keys, {summary['subframe_crossings']} crossing sub-frames in all); worst area "
        f"{worst(summary['worst_area_ratio'])}, diameter {worst(summary['worst_diameter_ratio'])}; "
        f"{summary['converged']} of {summary['pairs']} converged"
        + (f", {summary['errors']} errors" if summary["errors"] else "")
        + ("" if seconds is None else f"; median {seconds:.2f} s")
        + f". Linear blend: {linear['pairs_with_any_crossing']} pairs with a crossing "
        f"({linear['pairs_with_crossing_inbetweens']} at keys, {linear['subframe_crossings']} "
        f"sub-frames), worst area {worst(linear['worst_area_ratio'])}, diameter "
        f"{worst(linear['worst_diameter_ratio'])}."
    )


def _markdown(records: list[dict], metric: str, inbetweens: int, blends: int) -> str:
    header = (
        f"| pair | path | crossing in-betweens (of {inbetweens}) | crossing sub-frames "
        f"(of {blends}) | area × | diameter × | smallest / mean edge | inside out | energy | "
        "iterations | status | seconds |"
    )
    lines = [f"### {metric}", "", header, "|" + "---|" * 12]
    done_linear: set[tuple[str, str]] = set()
    for record in (r for r in records if r["metric"] == metric):
        rows = []
        key = (record["pair"], json.dumps(record["linear"], sort_keys=True))
        failed = record["linear"].get("status") == "error"
        if key not in done_linear and not failed:  # the same blend for all configs: once
            done_linear.add(key)
            rows.append(("linear", record["linear"], "–", "–", "–"))
        solved = record["solved"]
        if solved["status"] == "error":
            lines.extend(_rows(record["pair"], rows))
            lines.append(f"| {record['pair']} | {record['config']} | error: {solved['message']} |")
            continue
        rows.append(
            (
                record["config"],
                solved,
                str(solved["iterations"]),
                solved["status"],
                f"{solved['seconds']:.2f}",
            )
        )
        lines.extend(_rows(record["pair"], rows))
    return "\n".join(lines)


def _side_by_side(records: list[dict], metric: str) -> str:
    """One row per pair: the linear blend, then each config, as ``crossing keys / crossing
    blends, area ×, diameter ×`` (and, solved, ``energy, status, seconds``)."""
    rows = [r for r in records if r["metric"] == metric]
    configs = list(dict.fromkeys(r["config"] for r in rows))
    lines = [
        f"### {metric}",
        "",
        "| pair | linear blend | " + " | ".join(configs) + " |",
        "|" + "---|" * (2 + len(configs)),
    ]

    def figures(f: dict) -> str:
        return (
            f"{f['crossing_inbetweens']} / {f['subframe_crossings']}, {f['area_ratio']:.2f}, "
            f"{f['diameter_ratio']:.2f}"
        )

    for pair in dict.fromkeys(r["pair"] for r in rows):
        entries = {r["config"]: r for r in rows if r["pair"] == pair}
        cells = [figures(entries[configs[0]]["linear"])]
        for config in configs:
            solved = entries[config]["solved"] if config in entries else {"status": "error"}
            if solved["status"] == "error":
                cells.append("error")
                continue
            cells.append(
                f"{figures(solved)}, {solved['energy']:.4g}, {solved['status']}, "
                f"{solved['seconds']:.1f} s"
            )
        lines.append(f"| {pair} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _rows(pair: str, rows) -> list[str]:
    return [
        f"| {pair} | {label} | {f['crossing_inbetweens']} | {f['subframe_crossings']} | "
        f"{f['area_ratio']:.3f} | {f['diameter_ratio']:.3f} | {f['min_edge_ratio']:.3f} | "
        f"{f['inside_out']} | {f['energy']:.4g} | {iterations} | {status} | {seconds} |"
        for label, f, iterations, status, seconds in rows
    ]


def _draw_path(axes, path: np.ndarray, limits: tuple[np.ndarray, np.ndarray]) -> None:
    import matplotlib.pyplot as plt

    crossing = _quality.crossing_curves(path)
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, len(path)))
    for index, (curve, colour) in enumerate(zip(path, colours, strict=True)):
        closed = np.concatenate([curve, curve[:1]])
        end = index in (0, len(path) - 1)
        axes.plot(
            closed[:, 0],
            closed[:, 1],
            color=colour,
            linewidth=2.2 if end else 0.9,
            linestyle="--" if crossing[index] and not end else "-",
            zorder=3 if end else 2,
        )
    low, high = limits
    axes.set_xlim(low[0], high[0])
    axes.set_ylim(low[1], high[1])
    axes.set_axis_off()


# A solved cell whose path spans more than this times its ends' box (in width or height)
# gets its own scale: beside a morph that swells fivefold the others would be too small to
# read, and its thick ends still show how far it swells.
OWN_SCALE_SWELL = 1.5


def _row_limits(paths: list[np.ndarray], aspect: float) -> tuple[np.ndarray, np.ndarray]:
    """Limits holding all the given paths, widened to the cells' width / height.

    The solved cells of a row that keep about their ends' size share these limits in boxes
    of the same size, so one scale, equal in x and y: the ends look alike across them and a
    morph that swells a little shows it. The linear blend gets its own, as does a solved
    cell that swells past ``OWN_SCALE_SWELL`` (its title says so).
    """
    if not paths:  # every solve of the row failed: any limits do
        return np.zeros(2), np.ones(2)
    points = np.concatenate([path.reshape(-1, 2) for path in paths])
    low, high = points.min(axis=0), points.max(axis=0)
    centre, size = (low + high) / 2, (high - low) * 1.04
    size = np.maximum(size, [size[1] * aspect, size[0] / aspect])
    return centre - size / 2, centre + size / 2


def _swells(path: np.ndarray) -> bool:
    """Whether a path spans more than ``OWN_SCALE_SWELL`` times its two ends' box."""
    ends = path[[0, -1]].reshape(-1, 2)
    every = path.reshape(-1, 2)
    span = np.ptp(every, axis=0)
    return bool(np.any(span > OWN_SCALE_SWELL * np.maximum(np.ptp(ends, axis=0), 1e-12)))


def _cell_title(figures: dict, inbetweens: int, own_scale: bool = False) -> str:
    status = figures.get("status", "converged")
    first = (
        f"{figures['crossing_inbetweens']}/{inbetweens} cross · {figures['subframe_crossings']} sub"
    )
    second = f"area {figures['area_ratio']:.2f} · diam. {figures['diameter_ratio']:.2f}"
    notes = [note for note in (status != "converged" and status, own_scale and "own scale") if note]
    return f"{first}\n{second}" + (f"\n{', '.join(notes)}" if notes else "")


def contact_sheet(records: list[dict], paths: dict, args, path: Path) -> None:
    """One row per pair: the linear blend, then each solved (config, metric)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = [(name, metric) for name, _ in args.config for metric in args.metrics]
    single = len(args.config) == 1
    headers = ["linear blend\n(own scale)"] + [
        metric if single else f"{name} · {metric}" for name, metric in columns
    ]
    # Inches: 16 wide at 100 dpi is 1600 px; a band for the pair names on the left, a title
    # band above each cell, and a header band on top.
    width, label, title, header = 16.0, 0.4, 0.62, 1.0
    cell = (width - label) / len(headers)
    row_height = title + 0.92 * cell
    height = header + row_height * len(args.pairs)
    figure = plt.figure(figsize=(width, height), dpi=100)
    inbetweens = args.steps - 2
    by_key = {(r["pair"], r["config"], r["metric"]): r for r in records}
    for row, pair in enumerate(args.pairs):
        # The linear column shows the first (config, metric)'s blend: the correspondence the
        # first solved column starts from.
        first = by_key[(pair, *columns[0])]
        cells = [(paths[(pair, *columns[0])]["linear"], first["linear"])]
        cells += [
            (paths[(pair, *key)]["solved"], by_key[(pair, *key)]["solved"]) for key in columns
        ]
        aspect = cell / (row_height - title)
        kept = [p for p, _ in cells[1:] if p is not None and not _swells(p)]
        solved_limits = _row_limits(kept, aspect)
        top = height - header - row * row_height
        for column, (curves, figures) in enumerate(cells):
            box = [
                (label + column * cell) / width,
                (top - row_height) / height,
                cell / width,
                (row_height - title) / height,
            ]
            axes = figure.add_axes(box)
            if curves is None:
                axes.set_axis_off()
                axes.set_title(f"error: {figures.get('message', '')[:50]}", fontsize=9)
                continue
            own_scale = column > 0 and _swells(curves)
            limits = _row_limits([curves], aspect) if column == 0 or own_scale else solved_limits
            _draw_path(axes, curves, limits)
            axes.set_title(
                _cell_title(figures, inbetweens, own_scale),
                fontsize=8,
                color="firebrick" if _crosses(figures) else "black",
            )
        figure.text(
            0.5 * label / width,
            (top - 0.5 * row_height) / height,
            pair,
            rotation=90,
            ha="center",
            va="center",
            fontsize=14,
            weight="bold",
        )
    for column, text in enumerate(headers):
        figure.text(
            (label + (column + 0.5) * cell) / width,
            1.0 - 0.85 / height,
            text,
            ha="center",
            va="baseline",
            fontsize=12,
            weight="bold",
        )
    figure.text(
        0.5,
        1.0 - 0.25 / height,
        f"{args.steps} curves × {args.points} points, first to last dark to light; dashed: an "
        f"in-between that crosses itself; red title: a crossing at a key or in one of the "
        f"{args.subframes - 1} blends between neighbouring keys",
        ha="center",
        va="baseline",
        fontsize=11,
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path)
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    args = _arguments(argv)
    if args.table is not None:
        report = json.loads(args.table.read_text())
        print(f"{report['date']} · commit {report['commit']} · {report['machine']}")
        for metric in dict.fromkeys(r["metric"] for r in report["records"]):
            print()
            print(_side_by_side(report["records"], metric))
        print()
        for summary in report.get("summaries", []):
            print(_summary_line(summary))
        return 0
    for metric in args.metrics:  # bad option names or values fail before any solve
        for _, config in args.config:
            _options(metric, args, config)
    started = time.perf_counter()
    warm_up = _warm_up(args.metrics, args)
    records: list[dict] = []
    paths: dict = {}
    report = {
        **report_header(),
        "steps": args.steps,
        "points": args.points,
        "subframes": args.subframes,
        "repeats": args.repeats,
        "configs": {
            name: {
                "given": config,
                "options": {
                    metric: dataclasses.asdict(_options(metric, args, config))
                    for metric in args.metrics
                },
            }
            for name, config in args.config
        },
        "warm_up_seconds": warm_up,
        "records": records,
    }
    for pair in args.pairs:
        for metric in args.metrics:
            for name, config in args.config:
                record, drawn = _entry(pair, metric, name, config, args)
                records.append(record)
                paths[(pair, name, metric)] = drawn
                solved = record["solved"]
                if solved["status"] == "error":
                    print(f"{pair} {metric} {name}: {solved['message']}", flush=True)
                    continue
                print(
                    f"{pair} {metric} {name}: {solved['crossing_inbetweens']} crossing, "
                    f"{solved['subframe_crossings']} sub-frames, "
                    f"{solved['crossing_steps']} crossing steps (exact), area "
                    f"{solved['area_ratio']:.2f}×, diameter {solved['diameter_ratio']:.2f}×, "
                    f"{solved['status']} in {solved['iterations']} iterations, "
                    f"{solved['seconds']:.1f} s (linear: {record['linear']['crossing_inbetweens']}"
                    f" crossing, {record['linear']['subframe_crossings']} sub-frames)",
                    flush=True,
                )
        # Written after every pair, so a long run that is stopped keeps what it did.
        _write(args.out, report)
    report["summaries"] = [
        _summary(records, metric, name) for metric in args.metrics for name, _ in args.config
    ]
    report["total_seconds"] = time.perf_counter() - started
    _write(args.out, report)
    contact_sheet(records, paths, args, args.sheet)
    if args.markdown:
        for metric in args.metrics:
            print()
            print(
                _markdown(records, metric, args.steps - 2, (args.steps - 1) * (args.subframes - 1))
            )
    print()
    for summary in report["summaries"]:
        print(_summary_line(summary))
    print(f"wrote {args.out} and {args.sheet}")
    return 1 if any(s["errors"] for s in report["summaries"]) else 0


def _write(path: Path, report: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=1) + "\n")


if __name__ == "__main__":
    sys.exit(main())
