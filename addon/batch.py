# SPDX-License-Identifier: GPL-3.0-or-later
"""The batch command: ``blender -c curve_morph --blend IN --source A --target B --out OUT``.

Registered with ``bpy.utils.register_cli_command``; :func:`main` is also a plain function,
so tests (and scripts under the ``bpy`` module) run exactly what the command runs.

Every pair goes through the same plan, worker and bake as the operator. A pair that fails
changes nothing (that is the bake's promise), is reported, and the others go on; the output
is written to a temporary file beside it and renamed into place, so it is never half
written. With ``--render DIR`` every baked morph is then rendered into DIR (see
:mod:`.render`). Exit status: 0 when every pair was baked (and rendered), 1 when some failed
(the file then holds the others), 2 for bad arguments or a bad jobs file (nothing is read or
written).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import bpy

from .errors import MorphError
from .morph import run_morph
from .paths import compilation_cache_directory
from .progress import describe
from .render import RenderOptions, check_options, render_morph
from .running import ProgressThrottle
from .settings import MORPH_SETTINGS, Kind, MorphSettings, Setting, settings_from_mapping

COMMAND = "curve_morph"

EXIT_OK = 0
EXIT_SOME_FAILED = 1
EXIT_BAD_INPUT = 2

_JOBS_FILE_KEYS = {"blend", "out", "defaults", "jobs"}
_JOB_KEYS = {"source", "target"}


def _setting_flag_keywords(setting: Setting) -> dict[str, Any]:
    """``argparse`` keywords of a setting's flag (values are checked with the jobs file's)."""
    keywords: dict[str, Any] = {"help": setting.help}
    if setting.kind is Kind.CHOICE:
        return {**keywords, "choices": list(setting.values), "type": str.lower}
    if setting.kind is Kind.BOOLEAN:
        return {**keywords, "action": argparse.BooleanOptionalAction}
    if setting.kind is Kind.WEIGHTS:
        return {**keywords, "type": float, "nargs": 3, "metavar": "W"}
    types = {
        Kind.INTEGER: int,
        Kind.FRAME: int,
        Kind.FLOAT: float,
        Kind.TEXT: str,
        Kind.PAIRING: str,
    }
    return {**keywords, "type": types[setting.kind]}


class BatchError(Exception):
    """Bad arguments or a bad jobs file: nothing was read or written."""


@dataclass(frozen=True)
class Job:
    """One pair to morph, with its settings."""

    source: str
    target: str
    settings: MorphSettings


@dataclass(frozen=True)
class Batch:
    """What the command will do, fully checked before any file is opened."""

    blend: Path
    out: Path
    jobs: tuple[Job, ...]
    render: RenderOptions | None


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        # argparse would exit the whole process; the caller decides instead.
        raise BatchError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=f"blender -c {COMMAND}",
        description=(
            "Morph curves of a .blend file along shape-space geodesics and save the result. "
            "One pair with --source/--target, or many with --jobs (see docs/user_guide.md)."
        ),
    )
    parser.add_argument("--blend", type=Path, help="the .blend file to read")
    parser.add_argument("--out", type=Path, help="where to write the result (.blend)")
    parser.add_argument("--source", help="name of the source curve or text object")
    parser.add_argument("--target", help="name of the target curve or text object")
    parser.add_argument("--jobs", type=Path, help="a JSON jobs file with many pairs")
    parser.add_argument(
        "--render",
        type=Path,
        metavar="DIR",
        help="after saving, render every baked morph into DIR (frames, contact sheet, figure)",
    )
    parser.add_argument(
        "--render-engine",
        default="WORKBENCH",
        type=str.upper,
        help="WORKBENCH (default), EEVEE or CYCLES",
    )
    parser.add_argument("--render-size", type=int, nargs=2, default=(512, 512), metavar=("W", "H"))
    parser.add_argument(
        "--render-format",
        default="PNG",
        type=str.upper,
        help="the frames' format: PNG (default) or EXR (float, scene-linear)",
    )
    parser.add_argument("--render-movie", action="store_true", help="also write an MP4")
    parser.add_argument(
        "--render-figure",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="draw the paper-style figure of each path (default: on; needs matplotlib)",
    )
    parser.add_argument(
        "--render-overwrite", action="store_true", help="replace existing render files"
    )
    settings = parser.add_argument_group("settings (defaults for every pair)")
    for setting in MORPH_SETTINGS:
        settings.add_argument(
            setting.flag,
            dest=f"setting_{setting.name}",
            default=None,
            **_setting_flag_keywords(setting),
        )
    return parser


def parse(argv: list[str]) -> Batch:
    """Read the command line (and the jobs file) into a checked :class:`Batch`.

    Raises:
        BatchError: anything wrong, with the reason.
    """
    args = build_parser().parse_args(argv)
    overrides = {
        setting.name: getattr(args, f"setting_{setting.name}")
        for setting in MORPH_SETTINGS
        if getattr(args, f"setting_{setting.name}") is not None
    }
    render = None
    if args.render is not None:
        render = RenderOptions(
            directory=args.render,
            engine=args.render_engine,
            width=args.render_size[0],
            height=args.render_size[1],
            movie=args.render_movie,
            overwrite=args.render_overwrite,
            file_format=args.render_format,
            path_figure=args.render_figure,
        )
        try:
            check_options(render)
        except MorphError as error:
            raise BatchError(f"--render: {error}") from None

    blend, out = args.blend, args.out
    if args.jobs is not None:
        if args.source or args.target:
            raise BatchError("give either --jobs or --source and --target, not both")
        file_blend, file_out, jobs = read_jobs_file(args.jobs, overrides)
        blend = blend or file_blend
        out = out or file_out
    else:
        if not (args.source and args.target):
            raise BatchError("name the pair with --source and --target, or give --jobs")
        jobs = (Job(args.source, args.target, _settings(overrides, "command line")),)
    if blend is None:
        raise BatchError('no input file: give --blend (or "blend" in the jobs file)')
    if out is None:
        raise BatchError('no output file: give --out (or "out" in the jobs file)')
    _check_paths(blend, out)
    return Batch(blend=blend, out=out, jobs=jobs, render=render)


def read_jobs_file(
    path: Path, overrides: dict[str, Any]
) -> tuple[Path | None, Path | None, tuple[Job, ...]]:
    """Read and check a jobs file: ``(blend, out, jobs)``; paths relative to the file.

    Settings combine as: the file's ``defaults``, then the command line's options, then
    each job's own values.

    Raises:
        BatchError: the file is missing, not JSON, or holds a bad job (all are checked
            before any is run).
    """
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise BatchError(f"cannot read the jobs file {path}: {error.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise BatchError(f"the jobs file {path} is not valid JSON: {error}") from None
    if isinstance(data, list):
        data = {"jobs": data}
    if not isinstance(data, dict):
        raise BatchError(f'the jobs file {path} must hold an object with a "jobs" list')
    unknown = sorted(set(data) - _JOBS_FILE_KEYS)
    if unknown:
        raise BatchError(
            f"{path}: unknown key(s) {', '.join(map(repr, unknown))}; valid keys are "
            f"{', '.join(sorted(_JOBS_FILE_KEYS))}"
        )
    defaults = data.get("defaults", {})
    if not isinstance(defaults, dict):
        raise BatchError(f'{path}: "defaults" must be an object of settings')
    entries = data.get("jobs")
    if not isinstance(entries, list) or not entries:
        raise BatchError(f'{path}: "jobs" must be a non-empty list of pairs')
    jobs = []
    for index, entry in enumerate(entries):
        where = f"{path}: job {index + 1}"
        if not isinstance(entry, dict):
            raise BatchError(f'{where} must be an object with "source" and "target"')
        for key in ("source", "target"):
            if not isinstance(entry.get(key), str) or not entry[key]:
                raise BatchError(f'{where} needs "{key}": the name of a curve or text object')
        values = {**defaults, **overrides, **{k: v for k, v in entry.items() if k not in _JOB_KEYS}}
        jobs.append(Job(entry["source"], entry["target"], _settings(values, where)))
    base = path.parent
    blend = _relative_path(data.get("blend"), base, path, "blend")
    out = _relative_path(data.get("out"), base, path, "out")
    return blend, out, tuple(jobs)


def _relative_path(value: object, base: Path, path: Path, key: str) -> Path | None:
    if value is None:
        return None
    if not isinstance(value, str) or not value:
        raise BatchError(f'{path}: "{key}" must be a file path')
    return base / value


def _settings(values: dict[str, Any], where: str) -> MorphSettings:
    try:
        return settings_from_mapping(values, where)
    except MorphError as error:
        raise BatchError(str(error)) from None


def _check_paths(blend: Path, out: Path) -> None:
    if not blend.is_file():
        raise BatchError(f"the input file {blend} does not exist")
    if out.is_dir():
        raise BatchError(f"the output path {out} is a folder; give a .blend file name")
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise BatchError(f"cannot write {out}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise BatchError(f"cannot write {out}: the folder {folder} is not writable")
    if out.exists() and not os.access(out, os.W_OK):
        raise BatchError(f"cannot write {out}: the file is read-only")


def save_atomically(out: Path) -> None:
    """Save the open file to ``out`` through a temporary file in the same folder.

    The rename is atomic on one file system, so ``out`` is either the old file or the
    complete new one, never a partial write.
    """
    temporary = out.with_name(f".{out.stem}.{os.getpid()}.tmp.blend")
    try:
        result = bpy.ops.wm.save_as_mainfile(
            filepath=str(temporary), copy=True, check_existing=False
        )
        if "FINISHED" not in result or not temporary.is_file():
            raise MorphError(f"Blender could not save {temporary}")
        os.replace(temporary, out)
    finally:
        if temporary.exists():
            temporary.unlink()


def _print(message: str) -> None:
    print(f"curve_morph: {message}", flush=True)


def main(argv: list[str]) -> int:
    """Run the batch command; returns the exit status (see the module docstring).

    Args:
        argv: the arguments after ``blender -c curve_morph``.
    """
    try:
        batch = parse(list(argv))
    except BatchError as error:
        print(f"curve_morph: error: {error}", file=sys.stderr, flush=True)
        return EXIT_BAD_INPUT
    except SystemExit as exit_request:  # --help
        return int(exit_request.code or 0)

    try:
        bpy.ops.wm.open_mainfile(filepath=str(batch.blend))
    except RuntimeError as error:
        print(f"curve_morph: error: cannot open {batch.blend}: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT

    cache_directory = compilation_cache_directory()
    failures: list[str] = []
    baked: list[str] = []
    total = len(batch.jobs)
    for number, job in enumerate(batch.jobs, start=1):
        label = f"[{number}/{total}] {job.source} → {job.target}"
        _print(
            f"{label}: starting ({job.settings.metric}, {job.settings.steps} steps × "
            f"{job.settings.points} points)"
        )
        started = time.monotonic()
        throttle = ProgressThrottle()

        def on_progress(
            progress: Any, label: str = label, throttle: ProgressThrottle = throttle
        ) -> None:
            if throttle.due(progress):
                _print(f"{label}: {describe(progress)}")

        try:
            ob, result = run_morph(
                bpy.context,
                job.settings,
                source_name=job.source,
                target_name=job.target,
                cache_directory=cache_directory,
                on_progress=on_progress,
            )
        except MorphError as error:
            failures.append(f"{label}: {error}")
            _print(f"{label}: FAILED: {error}")
            continue
        except Exception as error:  # one broken pair must not stop the rest
            failures.append(f"{label}: unexpected {type(error).__name__}: {error}")
            _print(f"{label}: FAILED: unexpected {type(error).__name__}: {error}")
            continue
        baked.append(ob.name)
        state = {
            "converged": "converged",
            "iteration_limit": f"at the iteration limit ({result.message})",
        }.get(result.status, f"NOT converged ({result.message})")
        record = ob.curve_morph
        parts = f"{record.parts} parts ({record.pairing}), " if record.parts > 1 else ""
        _print(
            f"{label}: baked '{ob.name}' in {time.monotonic() - started:.1f} s: {parts}distance "
            f"{result.length:.5g}, {result.iterations} iterations, {state}"
        )

    if len(failures) == total:
        print(
            f"curve_morph: error: every pair failed, {batch.out} was not written:\n  "
            + "\n  ".join(failures),
            file=sys.stderr,
            flush=True,
        )
        return EXIT_SOME_FAILED
    try:
        save_atomically(batch.out)
    except (MorphError, OSError, RuntimeError) as error:
        print(f"curve_morph: error: cannot write {batch.out}: {error}", file=sys.stderr)
        return EXIT_SOME_FAILED
    _print(f"wrote {batch.out} ({total - len(failures)} of {total} pairs baked)")
    pair_failures = len(failures)
    if batch.render is not None:
        failures += _render_all(batch.render, baked)
    if failures:
        print(
            f"curve_morph: error: {pair_failures} of {total} pairs failed, "
            f"{len(failures) - pair_failures} renders failed:\n  " + "\n  ".join(failures),
            file=sys.stderr,
            flush=True,
        )
        return EXIT_SOME_FAILED
    return EXIT_OK


def _render_all(options: RenderOptions, names: list[str]) -> list[str]:
    """Render each baked morph into its own files in ``options.directory``; the failures."""
    failures = []
    for name in names:
        try:
            result = render_morph(bpy.context, bpy.data.objects[name], options)
        except MorphError as error:
            failures.append(f"render '{name}': {error}")
            _print(f"render '{name}': FAILED: {error}")
            continue
        sheet = f", sheet {result.contact_sheet}" if result.contact_sheet else ""
        movie = f", movie {result.movie}" if result.movie else ""
        figure = f", figure {result.figure}" if result.figure else ""
        _print(
            f"rendered '{name}': {len(result.frames)} frames to {options.directory}"
            f"{sheet}{figure}{movie} in {result.seconds:.1f} s"
        )
        for warning in result.warnings:
            _print(f"render '{name}': warning: {warning}")
    return failures


_handle: Any = None


def register() -> None:
    global _handle
    _handle = bpy.utils.register_cli_command(COMMAND, main)


def unregister() -> None:
    global _handle
    if _handle is not None:
        bpy.utils.unregister_cli_command(_handle)
        _handle = None
