# SPDX-License-Identifier: GPL-3.0-or-later
"""Morphs of several parts: a word into a word, against its letters morphed one by one.

    .venv/bin/python benchmarks/parts_bench.py [--words CURVE:MORPH BOA:PEG B:% Hi:iH To:oT]
        [--steps 10] [--points 256] [--markdown] [--out FILE.json] [--sheet FILE.png]

Each word is every closed contour of its DejaVu Sans outline (``suite.text_contours``:
islands and holes, one scale for the whole word), morphed by ``solver_core.morph_parts``
with its automatic pairing. Beside it, the same letters alone: for each island pair of the
word's morph, its island and holes on each side morphed by their own ``morph_parts`` (the
letter pairs the word's pairing made, solved separately), twice: each letter at ``--points``
for its own longest outline (as a user would morph it alone), and each at the points the
word's morph gave it (its parts are sized against the word's longest outline, so a short
letter gets half or a quarter): the same solves, so the word / letters ratio is the cost of
morphing them as one word.

Timing: each measurement runs in a fresh child process (``--child``), so that its peak
memory (the kernel's high-water mark of that process, as ``solver_bench`` reads it) is its
own and its first morph compiles the solver from nothing. A child morphs once (cold:
compilation included) and again (warm); compile time is cold minus warm, beside that of
the same word in a child whose loops are not compiled ahead (``compile_ahead=False``: each
where its solve first needs it, the baseline). The letters'
child does the same for all its letters in one process, cold pass then warm pass, and
their times are summed: the cold sum compiles each array size once, as the word's morph
does. The ratio word / letters (at the word's points) is of the cold times and of the warm
ones (the solves themselves).

Quality, per step of the word's morph: edge pairs where a part crosses itself, edge pairs
where two parts cross each other (and of those, a hole and its own island), and holes
outside their islands (first vertex outside,
as ``MorphResult.holes_outside`` counts them); beside them, the edge pairs of two parts that
cross between the keys in the parts' own geodesics (before any part was made smaller or
moved to keep clear of another) and which solved parts were so changed.

Writes the JSON (every number, the date, commit and machine), prints a summary (with
``--markdown`` a table) and draws a contact sheet: per word pair, every step of every part
overlaid, coloured first to last.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from provenance import report_header  # noqa: E402
from suite import text_contours  # noqa: E402

from solver_core import _curves, _embedded, _parts, pair_parts  # noqa: E402

# Two five- and three-letter words, and two pairs whose parts would pass through each other
# (the slash of a % growing where a B's bowl sweeps; the dot of an i crossing an H).
WORDS = ("CURVE:MORPH", "BOA:PEG", "B:%", "Hi:iH", "To:oT")


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--words", nargs="+", default=list(WORDS), metavar="SOURCE:TARGET")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--points", type=int, default=256, help="points of the longest part")
    parser.add_argument("--markdown", action="store_true", help="print a markdown table")
    parser.add_argument("--out", type=Path, help="save every number as JSON")
    parser.add_argument("--sheet", type=Path, help="draw a contact sheet (PNG)")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    for words in args.words:
        source, separator, target = words.partition(":")
        if not separator or not source.strip() or not target.strip():
            parser.error(f"--words: expected SOURCE:TARGET, got {words!r}")
    return args


def letter_groups(source: list, target: list) -> list[tuple[int, tuple[list[int], list[int]]]]:
    """Per island pair of the word's morph, its index among the word's pairs and its island
    and holes on each side as input indices, ``(index, (source_indices, target_indices))``:
    the letter pairs to morph alone."""
    pairs = pair_parts(source, target)
    groups = []
    for index, pair in enumerate(pairs):
        if pair.kind != "island":
            continue
        members = [p for p in pairs if p.island == index]
        groups.append(
            (
                index,
                (
                    [p.source for p in members if p.source is not None],
                    [p.target for p in members if p.target is not None],
                ),
            )
        )
    return groups


def word_part_points(source: list, target: list, points: int) -> list[int]:
    """The points each part of the word's morph gets (by its outline's length against the
    word's longest, as ``morph_parts`` sizes them), in its pairs' order."""
    lengths = [
        max(
            0.0 if p.source is None else _curves.curve_length(source[p.source]),
            0.0 if p.target is None else _curves.curve_length(target[p.target]),
        )
        for p in pair_parts(source, target)
    ]
    return _parts.part_points(lengths, points)


def _peak_mib() -> float:
    # Linux keeps ru_maxrss across exec, so a child started by fork may report its parent's
    # peak if larger; the kernel's high-water mark of this program (VmHWM) starts afresh.
    import resource

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                peak = int(line.split()[1]) / 1024
    except OSError:
        pass
    return peak


def _run_child(config: dict) -> dict:
    """One measurement in this (fresh) process: ``config["what"]`` is ``"word"`` or
    ``"letters"``."""
    from solver_core import morph_parts

    source, target = text_contours(config["source"]), text_contours(config["target"])
    options = {"steps": config["steps"], "points": config["points"], **config.get("options", {})}
    if config["what"] == "word":
        jobs = [(source, target, options["points"])]
    else:
        matched = config["what"] == "letters at the word's points"
        word_points = word_part_points(source, target, options["points"])
        jobs = [
            ([source[i] for i in s], [target[i] for i in t], word_points[island] if matched
             else options["points"])
            for island, (s, t) in letter_groups(source, target)
            # A letter that only grows or shrinks has nothing to solve; a morph needs a
            # curve on each side.
            if s and t
        ]  # fmt: skip
    passes, result = [], None
    for _ in ("cold", "warm"):
        seconds = []
        for job_source, job_target, points in jobs:
            started = time.perf_counter()
            result = morph_parts(job_source, job_target, **options | {"points": points})
            seconds.append(time.perf_counter() - started)
        passes.append(seconds)
    record = {"cold": passes[0], "warm": passes[1], "peak_mib": _peak_mib(), "jobs": len(jobs)}
    if config["what"] == "word":
        record["result"] = result.to_dict(include_path=True)
        # What the parts' own geodesics would show between the keys, before any part was
        # made smaller or stepped aside (the morph's paths are what it bakes).
        solved = [part.path for part in result.parts if part is not None]
        record["solved_alone_between_keys"] = _embedded.crossings_between(
            solved, [pair.closed for pair in result.pairs if pair.how == "geodesic"]
        ).tolist()
        # The solved parts made smaller or moved so (islands kept clear, holes held inside).
        record["reshaped"] = [
            index
            for index, (part, path) in enumerate(zip(result.parts, result.paths, strict=True))
            if part is not None and path is not part.path
        ]
    return record


def _child(
    what: str, source: str, target: str, args: argparse.Namespace, options: dict | None = None
) -> dict:
    config = {"what": what, "source": source, "target": target, "options": options or {}}
    config |= {"steps": args.steps, "points": args.points}
    output = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--child", json.dumps(config)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return json.loads(output.strip().splitlines()[-1])


def step_quality(paths: list[np.ndarray], pairs: list[dict]) -> dict:
    """Per step: self-crossing edge pairs of all parts, edge pairs of two parts crossing,
    holes outside their islands; each ``shape=[N]`` as a list."""
    steps = len(paths[0])
    within = [sum(_curves.segment_crossings(path[k]) for path in paths) for k in range(steps)]
    between = [
        len(_parts.crossing_edge_pairs([path[k] for path in paths])[0]) for k in range(steps)
    ]
    part_pairs = [_parts.PartPair(**pair) for pair in pairs]
    outside = _parts.holes_outside(paths, part_pairs).tolist()
    # A hole crossing its own island: what keeps a hole inside should make this 0.
    hole_island = [
        sum(
            len(_parts.crossing_edge_pairs([path[k], paths[pair.island][k]])[0])
            for path, pair in zip(paths, part_pairs, strict=True)
            if pair.kind == "hole"
        )
        for k in range(steps)
    ]
    # Between the keys too: two parts' blends at the same s, for every s (per gap, N − 1).
    between_keys = _embedded.crossings_between(paths, [pair.closed for pair in part_pairs])
    return {
        "within": within,
        "between": between,
        "between_keys": between_keys.tolist(),
        "hole_island": hole_island,
        "holes_outside": outside,
    }


def measure(words: str, args: argparse.Namespace) -> tuple[dict, list[np.ndarray]]:
    source, target = words.split(":")
    word = _child("word", source, target, args)
    # The baseline of the compilation figure: the same word with every loop compiled where
    # the solve first needs it.
    not_ahead = _child("word", source, target, args, {"compile_ahead": False})
    letters = _child("letters", source, target, args)
    matched = _child("letters at the word's points", source, target, args)
    result = word.pop("result")
    paths = [np.array(path) for path in result.pop("paths")]
    cold, warm = word["cold"][0], word["warm"][0]
    letters_cold, letters_warm = sum(letters["cold"]), sum(letters["warm"])
    record = {
        "words": words,
        "parts": len(result["pairs"]),
        "solved_parts": sum(pair["how"] == "geodesic" for pair in result["pairs"]),
        "pairs": result["pairs"],
        "part_points": [len(path[0]) for path in paths],
        "cold_s": cold,
        "warm_s": warm,
        "compile_s": cold - warm,
        "not_ahead_cold_s": not_ahead["cold"][0],
        "not_ahead_compile_s": not_ahead["cold"][0] - not_ahead["warm"][0],
        "peak_mib": word["peak_mib"],
        "letters": letters["jobs"],
        "letters_cold_s": letters_cold,
        "letters_warm_s": letters_warm,
        "letters_peak_mib": letters["peak_mib"],
        "ratio_warm": warm / letters_warm,
        "ratio_cold": cold / letters_cold,
        "matched_cold_s": sum(matched["cold"]),
        "matched_warm_s": sum(matched["warm"]),
        "matched_peak_mib": matched["peak_mib"],
        "matched_ratio_warm": warm / sum(matched["warm"]),
        "matched_ratio_cold": cold / sum(matched["cold"]),
        "status": result["status"],
        "message": result["message"],
        "iterations": result["iterations"],
        "quality": step_quality(paths, result["pairs"]),
        "solved_alone_between_keys": word["solved_alone_between_keys"],
        "reshaped": word["reshaped"],
    }
    return record, paths


def _per_step(values: list[int]) -> str:
    return f"{sum(values)} ({' '.join(map(str, values))})"


def markdown(records: list[dict]) -> str:
    """Two tables: time and memory, then the quality per step."""
    lines = [
        "| words | parts (solved) | word: total s | compile s | not ahead: total s | "
        "compile s | warm s | peak MiB | letters alone, own points: total s | warm s | "
        "at the word's points: total s | warm s | peak MiB | word / letters at its points: "
        "total | warm |",
        "|" + "---|" * 15,
    ]
    for r in records:
        lines.append(
            f"| {r['words'].replace(':', ' → ')} | {r['parts']} ({r['solved_parts']}) | "
            f"{r['cold_s']:.1f} | {r['compile_s']:.1f} | {r['not_ahead_cold_s']:.1f} | "
            f"{r['not_ahead_compile_s']:.1f} | {r['warm_s']:.1f} | "
            f"{r['peak_mib']:.0f} | {r['letters_cold_s']:.1f} ({r['letters']}) | "
            f"{r['letters_warm_s']:.1f} | {r['matched_cold_s']:.1f} | "
            f"{r['matched_warm_s']:.1f} | {r['matched_peak_mib']:.0f} | "
            f"{r['matched_ratio_cold']:.2f} | {r['matched_ratio_warm']:.2f} |"
        )
    lines += [
        "",
        "| words | crossings within parts, per step | between parts | between parts, "
        "between the keys (per gap, any s) | of them a hole and its island | holes outside "
        "| parts' own geodesics: between parts, between the keys | parts made smaller or "
        "moved | status |",
        "|" + "---|" * 9,
    ]
    for r in records:
        q = r["quality"]
        lines.append(
            f"| {r['words'].replace(':', ' → ')} | {_per_step(q['within'])} | "
            f"{_per_step(q['between'])} | {_per_step(q['between_keys'])} | "
            f"{_per_step(q['hole_island'])} | {_per_step(q['holes_outside'])} | "
            f"{_per_step(r['solved_alone_between_keys'])} | "
            f"{', '.join(map(str, r['reshaped'])) or 'none'} | {r['status']} |"
        )
    return "\n".join(lines)


def contact_sheet(records: list[dict], paths: dict, args: argparse.Namespace, path: Path):
    """One panel per word pair: every step of every part overlaid, first to last dark to
    light, the ends thick (as ``quality_bench``'s sheet)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(len(records), 1, figsize=(16, 4.2 * len(records)), dpi=100)
    axes = np.atleast_1d(axes)
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, args.steps))
    for ax, record in zip(axes, records, strict=True):
        for part in paths[record["words"]]:
            for index, (curve, colour) in enumerate(zip(part, colours, strict=True)):
                closed = np.concatenate([curve, curve[:1]])
                end = index in (0, len(part) - 1)
                ax.plot(*closed.T, color=colour, linewidth=2.0 if end else 0.8,
                        zorder=3 if end else 2)  # fmt: skip
        q = record["quality"]
        ax.set_title(
            f"{record['words'].replace(':', ' → ')}: {record['parts']} parts, "
            f"{record['solved_parts']} solved; crossings within {sum(q['within'])}, between "
            f"parts {sum(q['between'])} at the keys, {sum(q['between_keys'])} between them, "
            f"holes outside {sum(q['holes_outside'])} (all steps)",
            fontsize=13,
        )
        ax.set_aspect("equal")
        ax.set_axis_off()
    figure.suptitle(
        f"{args.steps} steps × up to {args.points} points per part, first to last dark to light",
        fontsize=12,
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, bbox_inches="tight")
    plt.close(figure)


def main(argv: list[str] | None = None) -> int:
    args = _arguments(argv)
    if args.child:
        print(json.dumps(_run_child(json.loads(args.child))))
        return 0
    report = {
        **report_header(),
        "steps": args.steps,
        "points": args.points,
        "records": [],
    }
    paths = {}
    for words in args.words:
        record, paths[words] = measure(words, args)
        report["records"].append(record)
        q = record["quality"]
        print(
            f"{words}: {record['parts']} parts ({record['solved_parts']} solved), "
            f"{record['cold_s']:.1f} s (compile {record['compile_s']:.1f} s, warm "
            f"{record['warm_s']:.1f} s), peak {record['peak_mib']:.0f} MiB; letters alone "
            f"{record['letters_cold_s']:.1f} s (warm {record['letters_warm_s']:.1f} s), at "
            f"the word's points {record['matched_cold_s']:.1f} s (warm "
            f"{record['matched_warm_s']:.1f} s); word / those "
            f"{record['matched_ratio_cold']:.2f} (warm {record['matched_ratio_warm']:.2f}); "
            f"crossings within {sum(q['within'])}, between {sum(q['between'])}, holes "
            f"outside {sum(q['holes_outside'])}; {record['message']}",
            flush=True,
        )
    if args.markdown:
        print(f"\n{report['date']} · commit {report['commit']} · {report['machine']}\n")
        print(markdown(report["records"]))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=1) + "\n")
    if args.sheet:
        contact_sheet(report["records"], paths, args, args.sheet)
    return 0


if __name__ == "__main__":
    sys.exit(main())
