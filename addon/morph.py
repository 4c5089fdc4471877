# SPDX-License-Identifier: GPL-3.0-or-later
"""One morph from start to end, shared by the operator (modal or blocking) and the batch.

1. :func:`plan_morph` (main thread) checks everything and copies what the solve needs out
   of Blender into plain arrays: after it, the scene is never read again until the bake.
2. A :class:`~.running.SolveRun` solves in a worker thread; :func:`outcome` turns its final
   event into a result or a :class:`MorphError`. The operator steps the run from its modal
   timer in the UI and waits for it elsewhere; :func:`solve_blocking` waits for it. A plan
   whose curves and solver settings were solved earlier in the session reuses that result
   (:func:`reusable_result`) and skips this step.
3. :func:`bake_plan` (main thread) makes the object.

Any failure before the bake changes nothing; the bake removes what it made if it fails.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import bpy
import numpy as np

from .bake import bake_morph
from .convert import SHAPE_TYPES, check_is_curve, curve_object, read_shape
from .errors import MorphCancelled, MorphError
from .geometry import Plane, Shape, shared_plane
from .jobs import JobEvent, SolveRequest, recent_result
from .running import SolveRun
from .settings import MorphSettings, format_pairing

SELECTION_HINT = "select the source curve, then Shift-click the target curve so it is active"


@dataclass(frozen=True)
class MorphPlan:
    """Everything one morph needs, checked and copied out of Blender.

    Attributes:
        source, target: every spline of each, in world space.
        plane: the plane all of them lie in.
        source_xy, target_xy: one ``shape=[m_i, 2]`` array per spline, in the plane's
            coordinates.
        settings: the checked settings.
        frame_start, frame_end: resolved frame range.
        name: the morph object's name.
        pairs: the parts as :func:`solver_core.pair_parts` paired them while checking
            (``None`` for one curve each side with no pairing given: nothing was checked).
    """

    source: Shape
    target: Shape
    plane: Plane
    source_xy: tuple[np.ndarray, ...]
    target_xy: tuple[np.ndarray, ...]
    settings: MorphSettings
    frame_start: int
    frame_end: int
    name: str
    pairs: tuple | None = None

    def request(self, cache_directory: str | None) -> SolveRequest:
        """The worker's input."""
        return SolveRequest(
            source=self.source_xy,
            target=self.target_xy,
            options=self.settings.solver_options(),
            pairing=self.settings.pairs(),
            cache_directory=cache_directory,
            source_closed=self.source.closed_flags,
            target_closed=self.target.closed_flags,
        )

    def describe(self) -> str:
        return f"{self.source.name} → {self.target.name}"


def pick_pair(
    context: bpy.types.Context, source_name: str = "", target_name: str = "", swap: bool = False
) -> tuple[bpy.types.Object, bpy.types.Object]:
    """Source and target: named, or the selection (source selected, target active).

    Raises:
        MorphError: a missing name, a selection of other than two objects, the same object
            twice, or an object that is not a curve.
    """
    if source_name or target_name:
        if not (source_name and target_name):
            missing = "source" if not source_name else "target"
            raise MorphError(f"no {missing} given: name both the source and the target curve")
        source = curve_object(source_name, "source")
        target = curve_object(target_name, "target")
    else:
        selected = list(context.selected_objects)
        active = context.active_object
        if not selected:
            raise MorphError(f"nothing is selected: {SELECTION_HINT}")
        if len(selected) == 1:
            raise MorphError(f"only one object is selected: {SELECTION_HINT}")
        if len(selected) > 2:
            raise MorphError(
                f"{len(selected)} objects are selected; select exactly two curves: {SELECTION_HINT}"
            )
        if active is None or active not in selected:
            raise MorphError(f"no selected object is active: {SELECTION_HINT}")
        target = active
        source = selected[0] if selected[1] == active else selected[1]
    if swap:
        source, target = target, source
    if source == target:
        raise MorphError(
            f"the source and the target are the same object '{source.name}'; "
            "pick two different curves"
        )
    check_is_curve(source, "source")
    check_is_curve(target, "target")
    return source, target


def plan_morph(
    context: bpy.types.Context,
    settings: MorphSettings,
    source_name: str = "",
    target_name: str = "",
    swap: bool = False,
) -> MorphPlan:
    """Check the inputs and copy out what the solve needs; changes nothing.

    Raises:
        MorphError: any bad input, with what to do about it.
    """
    settings = settings.validate()
    source_object, target_object = pick_pair(context, source_name, target_name, swap)
    depsgraph = context.evaluated_depsgraph_get()
    source = read_shape(source_object, "source", depsgraph)
    target = read_shape(target_object, "target", depsgraph)
    plane = shared_plane(source, target)
    scene = context.scene
    frame_start = scene.frame_start if settings.frame_start is None else settings.frame_start
    frame_end = scene.frame_end if settings.frame_end is None else settings.frame_end
    if frame_end <= frame_start:
        raise MorphError(
            f"the frame range is empty: frame end ({frame_end}) must come after frame start "
            f"({frame_start})"
        )
    name = settings.name.strip() or f"{source.name} → {target.name}"
    source_xy = tuple(plane.to_plane(spline) for spline in source.splines)
    target_xy = tuple(plane.to_plane(spline) for spline in target.splines)
    pairs = check_parts(
        source_xy,
        target_xy,
        settings.pairs(),
        f"'{source.name}' → '{target.name}'",
        source.closed_flags,
        target.closed_flags,
    )
    return MorphPlan(
        source=source,
        target=target,
        plane=plane,
        source_xy=source_xy,
        target_xy=target_xy,
        settings=settings,
        frame_start=frame_start,
        frame_end=frame_end,
        name=name,
        pairs=pairs,
    )


def reusable_result(plan: MorphPlan) -> Any | None:
    """The result of an earlier solve of this session with the plan's curves (as the
    solver sees them) and solver settings, or ``None``: what a new solve would return."""
    return recent_result(plan.request(None))


def _rejected(error: Exception, what: str = "the input") -> MorphError:
    """The solver's :class:`solver_core.InputError` as the add-on reports it."""
    if str(error).startswith("pairing"):
        return MorphError(f"the pairing does not fit these curves: {error}")
    return MorphError(f"the solver rejected {what}: {error}")


def check_parts(
    source_xy: tuple[np.ndarray, ...],
    target_xy: tuple[np.ndarray, ...],
    pairing: tuple[tuple[int | None, int | None], ...] | None,
    what: str,
    source_closed: tuple[bool, ...] | None = None,
    target_closed: tuple[bool, ...] | None = None,
    always: bool = False,
) -> tuple | None:
    """Check, before any solve, that the splines can be paired (closed ones do not cross
    each other, and a pairing given by hand fits them: no open spline with a closed one): a
    refusal then comes at once, from the main thread, like every other bad input. Returns
    the pairs (:func:`solver_core.pair_parts`).

    NumPy and SciPy only (:func:`solver_core.pair_parts` solves nothing, loads no JAX).
    One curve each side with no pairing has nothing to check, and gives ``None`` unless
    ``always``.

    Raises:
        MorphError: the solver's reason, saying ``what`` it refused ("'A' → 'B'").
    """
    if pairing is None and len(source_xy) == len(target_xy) == 1 and not always:
        return None
    from ..solver_core import InputError, pair_parts

    try:
        return pair_parts(
            source_xy,
            target_xy,
            pairing=pairing,
            source_closed=source_closed,
            target_closed=target_closed,
        )
    except InputError as error:
        raise _rejected(error, what) from None


def outcome(event: JobEvent) -> Any:
    """The result carried by a job's final event, checked.

    Raises:
        MorphCancelled: the solve was cancelled.
        MorphError: the solver raised, or returned something that cannot be baked.
    """
    if event.kind == "failed":
        error = event.error
        if isinstance(error, MorphError):
            raise error
        from ..solver_core import InputError

        if isinstance(error, InputError):
            raise _rejected(error) from error
        if isinstance(error, KeyboardInterrupt):
            raise MorphCancelled("the solve was interrupted; nothing was changed") from error
        raise MorphError(f"the solver failed ({type(error).__name__}: {error})") from error
    result = event.result
    if result.cancelled:
        raise MorphCancelled("the morph was cancelled; nothing was changed")
    paths = [np.asarray(path) for path in result.paths]
    if not paths:
        raise MorphError("the solver returned no curves to bake")
    for path in paths:
        if path.ndim != 3 or path.shape[2] != 2 or path.shape[0] < 2:
            raise MorphError(f"the solver returned a path of shape {path.shape}, not (N, n, 2)")
        if path.shape[0] != paths[0].shape[0]:
            raise MorphError(
                "the solver returned parts with different numbers of steps "
                f"({paths[0].shape[0]} and {path.shape[0]})"
            )
        if not np.all(np.isfinite(path)):
            raise MorphError(
                "the solver failed: its path has NaN or infinite points "
                f"({result.message}); try the other metric, more iterations or a larger ε"
            )
    return result


def spline_looks(source: Shape, pairs: Any) -> list[tuple[int, bool]]:
    """``(material_index, use_smooth)`` of each output spline: its source spline's, or the
    source's first spline's for a part that grows from a point."""
    looks = []
    for pair in pairs:
        index = pair.source if pair.source is not None else 0
        looks.append((source.material_indices[index], source.smooth[index]))
    return looks


def pairing_summary(pairs: Any, source: Shape, target: Shape) -> str:
    """How the parts were paired, short: ``"C→M, U→O, R→R, V→P, E→H, +1 grown"``.

    Parts are named by :attr:`~.geometry.Shape.labels` (a text's letters, else the spline
    numbers), a hole with " hole" after it; the parts that grow from a point or shrink into
    one are counted.
    """
    paired, grown, shrunk = [], 0, 0
    for pair in pairs:
        if pair.source is None:
            grown += 1
        elif pair.target is None:
            shrunk += 1
        else:
            hole = " hole" if pair.kind == "hole" else ""
            paired.append(f"{source.labels[pair.source]}{hole}→{target.labels[pair.target]}{hole}")
    if grown:
        paired.append(f"+{grown} grown")
    if shrunk:
        paired.append(f"−{shrunk} shrunk")
    return ", ".join(paired)


def preview_key(source_name: str, target_name: str, pairing: str) -> str:
    """What a pairing preview was made for: the panel shows it only while that pair is
    selected and the Pairing field reads as it did."""
    return f"{source_name}\n{target_name}\n{pairing}"


def planned_pairing(plan: MorphPlan) -> tuple[str, str]:
    """How the plan's parts will pair, before any solve: as the morph's record will say it
    (:func:`pairing_summary`, ``"C→M, U→O, …"``) and in the Pairing field's form
    (``"0:0,1:1,-:5"``, source spline : target spline, ``-`` for a part that grows from a
    point or shrinks into one), which can be edited into an override.

    The pairs :func:`plan_morph` checked (paired here only for one curve each side, which
    it does not check): those :func:`solver_core.morph_parts` makes from the same curves
    and settings.

    Raises:
        MorphError: the parts cannot be paired (as :func:`check_parts` says).
    """
    pairs = plan.pairs
    if pairs is None:
        pairs = check_parts(
            plan.source_xy,
            plan.target_xy,
            plan.settings.pairs(),
            f"'{plan.source.name}' → '{plan.target.name}'",
            plan.source.closed_flags,
            plan.target.closed_flags,
            always=True,
        )
    numbers = format_pairing(tuple((pair.source, pair.target) for pair in pairs))
    return pairing_summary(pairs, plan.source, plan.target), numbers


def solve_blocking(
    plan: MorphPlan,
    cache_directory: str | None,
    on_progress: Callable[[Any], None] | None = None,
    should_cancel: Callable[[], bool] | None = None,
    solve: Callable[..., Any] | None = None,
) -> Any:
    """Run the solve to the end on the calling thread's behalf; return the checked result.

    The same worker thread and events as the modal operator (a :class:`~.running.SolveRun`),
    waited for in a loop: the batch command's path, and the benchmark's.

    Raises:
        MorphCancelled: ``should_cancel`` said so, or Ctrl-C.
        MorphError: the solve failed.
    """
    run = SolveRun(plan.describe(), plan.request(cache_directory), on_progress, solve)
    run.start()
    return outcome(run.wait(should_cancel))


def bake_plan(plan: MorphPlan, result: Any) -> bpy.types.Object:
    """Bake a solved plan into a new morph object (main thread).

    The curves (or texts) are looked up again by name: in the UI the user may have deleted
    one while the solve ran. The morph object gets one spline per part of the result.

    Raises:
        MorphError: a curve is gone, or the bake failed (nothing is left behind).
    """
    objects = []
    for shape, role in ((plan.source, "source"), (plan.target, "target")):
        ob = bpy.data.objects.get(shape.name)
        if ob is None or ob.type not in SHAPE_TYPES:
            raise MorphError(f"the {role} '{shape.name}' was removed while the solve ran")
        objects.append(ob)
    source, target = objects
    paths_world = [
        plan.plane.from_plane(np.asarray(path, dtype=np.float64)) for path in result.paths
    ]
    settings = dataclasses.replace(
        plan.settings, frame_start=plan.frame_start, frame_end=plan.frame_end
    )
    return bake_morph(
        name=plan.name,
        source=source,
        target=target,
        matrix_world=plan.source.matrix_world,
        paths_world=paths_world,
        looks=spline_looks(plan.source, result.pairs),
        cyclic=[getattr(pair, "closed", True) for pair in result.pairs],
        pairing=pairing_summary(result.pairs, plan.source, plan.target),
        flat=plan.source.is_2d,
        frame_start=plan.frame_start,
        frame_end=plan.frame_end,
        timing=plan.settings.timing,
        output_type=plan.settings.output_type,
        settings=settings.to_dict(),
        result=result,
    )


def run_morph(
    context: bpy.types.Context,
    settings: MorphSettings,
    source_name: str = "",
    target_name: str = "",
    swap: bool = False,
    cache_directory: str | None = None,
    on_progress: Callable[[Any], None] | None = None,
    should_cancel: Callable[[], bool] | None = None,
    solve: Callable[..., Any] | None = None,
) -> tuple[bpy.types.Object, Any]:
    """Plan, solve (blocking) and bake one morph: ``(object, result)``.

    With the real solver (``solve`` is ``None``) a plan solved earlier in the session
    reuses that result.

    Raises:
        MorphError: anything went wrong; the scene is as it was.
    """
    plan = plan_morph(context, settings, source_name, target_name, swap)
    result = reusable_result(plan) if solve is None else None
    if result is None:
        result = solve_blocking(plan, cache_directory, on_progress, should_cancel, solve)
    return bake_plan(plan, result), result
