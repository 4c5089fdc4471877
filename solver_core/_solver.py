# SPDX-License-Identifier: GPL-3.0-or-later
r"""The geodesic solver (the paper's §4; docs/method.md, "Optimisation") as a step machine,
and :func:`geodesic` and :func:`path_energy`.

The problem is

.. math::
    \min_{Γ_2 … Γ_N}\; w_H\, H(Γ_N, γ_1) + E_ε(Γ), \qquad Γ_1 = γ_0,

solved in *stages* (:func:`plan_stages`): for BV² a continuation in ε (each stage
warm-starts the next), for H² one stage; then, with ``exact_ends``, the end is moved onto
the target and the energy re-minimised with both ends fixed. Each stage runs Optax's L-BFGS
(or the paper's gradient descent) inside a jitted ``while_loop`` of at most ``chunk``
iterations (:mod:`._objective`), so the host can report progress and cancel between chunks
without paying Python overhead per iteration.

Promises: :class:`GeodesicSolver`'s ``step`` returns a new :class:`SolverState` and never
changes the one it is given; a state taken at any point gives a result (``postprocess``);
a second solve of the same size compiles nothing.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import _contact, _curves
from ._embedded import embed_open, embedded_path
from ._errors import InputError
from ._jit import compile_ahead, enable_compilation_cache, enable_x64, f64
from ._objective import (
    distance,
    empty_window,
    evaluator,
    forget_value,
    free_and_path_of,
    gap_floors,
    path_energy_jit,
    runners,
    self_inner,
    slide_balance,
)
from ._options import SolverOptions
from ._precondition import (
    end_identity,
    end_stiffening,
    mean_edges,
    position_curvature,
    precondition_inverse,
    preconditioner,
    slide_scale,
)
from ._problem import Fidelity, Problem
from ._result import GeodesicResult, Progress, Status
from ._start import initial_path, match_direction, match_ends

ProgressCallback = Callable[[Progress], object]

# Self-avoidance (docs/method.md, "Self-avoidance"): the trust radius in clearances, points
# this many steps apart along a curve or fewer are neighbours (no barrier between them), and
# room per point of the contact curves for the crossing test's candidate edge pairs (on the
# device: every iteration's line search tests them all), for the host's pool the barrier
# picks from, and for the barrier's own.
_TRUST = 1.0
_NEIGHBOURS = 4
_SWEPT_PAIRS_PER_POINT = 3
_POOL_PAIRS_PER_POINT = 12
_BARRIER_PAIRS_PER_POINT = 1

# The runners and sizes compiled ahead in this process (GeodesicSolver._compile_ahead).
_AHEAD_SIZES: set[tuple] = set()
_AHEAD_LOCK = threading.Lock()


@dataclass(frozen=True)
class Stage:
    """One stage of a solve (see :func:`plan_stages`).

    Attributes:
        name: shown in progress reports, e.g. ``"relax ε=0.01"``.
        eps: the stage's BV² smoothing.
        end: ``"relaxed"``, ``"fixed"`` or ``"slide"``: how the path's end is made
            (:func:`._objective.assemble_path`).
        long: limited by ``max_iterations`` (else ``relax_iterations``): a branch's last.
        share: the part of ``max_iterations`` a long stage may use: at most half for the
            first slide of BV²'s slide continuation (``SolverOptions.slide_continuation``),
            whose unused iterations the slide after it gets.
        stiffen: a relaxed stage whose preconditioner models the end fidelity's stiffening
            (:func:`._precondition.end_stiffening`).
        branch: which warm start the stage belongs to; a new branch restarts from the
            initial path.
        avoid: a self-avoiding stage (the barrier of :mod:`._contact`); its branch starts
            from a path whose curves and blends do not cross, and runs only when the
            branches before it ended in a path that crosses.
    """

    name: str
    eps: float
    end: str
    long: bool = False
    share: float = 1.0
    stiffen: bool = False
    branch: int = 0
    avoid: bool = False


class FinishedBranch(NamedTuple):
    """A warm start's final iterate, kept while the next one runs."""

    branch: int
    variables: jax.Array
    data: Problem
    met_tolerance: bool


@dataclass(frozen=True)
class SolverState:
    """Where a solve stands; made by :meth:`GeodesicSolver.init`, advanced by ``step`` into
    a new state (never changed in place)."""

    options: SolverOptions
    stages: tuple[Stage, ...]
    offset: np.ndarray
    scale: float
    # The target's centre minus the source's, travelled in a straight line (align_translation).
    shift: np.ndarray
    target_polygon: np.ndarray
    initial_energy: float
    data: Problem
    variables: jax.Array
    optimiser_state: object
    started: float
    # Where each branch starts from, and the problem data it starts with.
    initial_path: np.ndarray
    initial_data: Problem
    stage_index: int = 0
    stage_iterations: int = 0
    # The current stage's convergence window (the last objective values, and iterations
    # seen: _objective.empty_window); None before the stage's first chunk.
    window: tuple | None = None
    iterations: int = 0
    last_value: float = math.inf  # the last objective value reached, for progress reports
    history: tuple[np.ndarray, ...] = ()  # the objective after each iteration, per chunk
    final_stage_met_tolerance: bool = False
    # Iterations the current branch's long stages with a share of the limit used: the
    # branch's last stage has the rest.
    shared_iterations: int = 0
    cancelled: bool = False
    failure: str | None = None
    # With a second warm start: each finished branch, and why earlier branches failed.
    finished: tuple[FinishedBranch, ...] = ()
    branch_failures: tuple[str, ...] = ()
    # The branch the current variables belong to (the self-avoiding one is skipped when
    # the geodesic does not cross).
    branch: int = 0
    # Which end curves cross themselves ("the source", "the target", "both ends"), "" when
    # neither does: then no path avoids crossings, and the self-avoiding branch is skipped.
    crossing_ends: str = ""
    # Open curves whose linear start crosses and whose crossing-free start could not be made
    # (an end that does not straighten without crossing itself, :func:`._embedded.embed_open`):
    # the self-avoiding branch is skipped.
    no_crossing_free_start: bool = False
    # Open curves whose linear start crosses: the crossing-free start made for them at init
    # (:func:`._embedded.embed_open`), which the self-avoiding branch starts from.
    open_start: np.ndarray | None = None


class GeodesicSolver:
    """The solver as a step machine: ``init``, ``step`` until ``terminate``, ``postprocess``.

    :func:`geodesic` drives it; use it directly to interleave other work (a progress bar,
    a cancel button) between chunks of iterations::

        solver = GeodesicSolver(SolverOptions.create(metric="h2"))
        state = solver.init(source, target)
        while not solver.terminate(state):
            state = solver.step(state)
            print(solver.progress(state))
        result = solver.postprocess(state)
    """

    def __init__(self, options: SolverOptions | None = None) -> None:
        self.options = options if options is not None else SolverOptions.create()
        config = (
            self.options.metric,
            self.options.rule,
            self.options.fidelity,
            self.options.method,
            self.options.lbfgs_memory,
            self.options.chunk,
        )
        closed = self.options.closed
        # A fold of the sliding end is a crossing: BV²'s points, whose merging its order-0
        # term rewards, are held apart where crossings are avoided (_objective.end_crowding).
        # H²'s slide is compiled as it was.
        self._spaced = self.options.self_avoid and self.options.metric == "bv2"
        self._init, self._run_chunk = runners(*config, False, closed, self._spaced)
        # The self-avoiding stages' loop (compiled only when a solve needs it).
        self._init_avoiding, self._run_avoiding = runners(*config, True, closed, self._spaced)
        self._path_program = free_and_path_of(closed)

    def _free_and_path(self, variables, data: Problem):
        """The free curves and the path of an iterate (one compiled call, whichever
        stage's contact data ``data`` holds)."""
        return self._path_program(variables, _contact.without_contact(data))

    def init(self, source: object, target: object) -> SolverState:
        """Validate and normalise the inputs, build the initial path and the first stage."""
        enable_x64()
        started = time.perf_counter()
        opts = self.options
        closed = opts.closed
        source_polygon = _curves.as_curve(source, "source", closed)
        target_polygon = _curves.as_curve(target, "target", closed)
        if closed:
            # An open stroke keeps its direction: match_ends may reverse the target instead.
            source_polygon = _curves.orient_counter_clockwise(source_polygon)
            target_polygon = _curves.orient_counter_clockwise(target_polygon)
        # With align_translation the target is solved on the source's centre and the centre's
        # straight travel is added back in postprocess.
        shift = np.zeros(2)
        if opts.align_translation:
            shift = _curves.centroid(target_polygon, closed) - _curves.centroid(
                source_polygon, closed
            )
            target_polygon = target_polygon - shift
        offset, scale = _curves.normalising_similarity(source_polygon, target_polygon)
        source_polygon = (source_polygon - offset) * scale
        target_polygon = (target_polygon - offset) * scale
        start = _curves.resample(source_polygon, opts.points, opts.corner_angle, closed)
        target = _curves.resample(target_polygon, opts.points, opts.corner_angle, closed)
        stages = plan_stages(opts)
        sigma, delta = opts.kernel_sigma, opts.kernel_delta
        weights = f64(opts.weights)
        first_eps = f64(stages[0].eps)
        # The iteration loop compiles on a background thread from here, while the rest of
        # the set-up runs (its own small programs included).
        size, placeholder = self._send_ahead(start, target, target_polygon)
        self._compile_helpers_ahead(placeholder)
        bucket = size[2]
        if closed:
            target, angle = match_ends(start, target, opts)
        else:
            target, angle, reversed_target = match_direction(start, target, opts)
            if reversed_target:
                # The end lands on the polygon reversed: its arc length runs with the target.
                target_polygon = target_polygon[::-1].copy()
        initial = initial_path(start, target, opts.steps, opts.init, angle)
        crossing_ends = _crossing_ends(initial[0], initial[-1], closed)
        no_crossing_free_start, open_start = False, None
        if (
            not closed
            and opts.self_avoid
            and not crossing_ends
            and bool(np.any(_contact.blend_crossings(initial, closed)))
        ):
            embedding = embed_open(initial[0], initial[-1], opts.steps)
            no_crossing_free_start = embedding.failed_gaps > 0
            open_start = None if no_crossing_free_start else embedding.path

        terms = Fidelity(
            target=f64(target),
            target_self=self_inner(opts.fidelity, closed)(f64(target), f64(sigma), f64(delta)),
            sigma=f64(sigma),
            delta=f64(delta),
        )
        target_polygon = _curves.subdivide_to(target_polygon, bucket, closed)
        # Figures of the initial path at the final ε, reported as `initial_energy`. The
        # end-fidelity weight is relative to the linear path's energy over the kernel
        # distance of the two curves, so it means the same for any pair of shapes: with
        # weight w the relaxed end stops roughly 1/(1 + w) of the way short of the target in
        # shape (f²E against w(1 − f)²E), while sliding along it is free (the kernel
        # distance ignores parametrisation).
        final_eps = f64(stages[-1].eps)
        initial_energy = _energy(initial, weights, final_eps, terms, opts)
        if opts.init == "linear":
            linear_energy = initial_energy
        else:
            linear = initial_path(start, target, opts.steps, "linear", angle)
            linear_energy = _energy(linear, weights, final_eps, terms, opts)
        start_distance = float(distance(opts.fidelity, closed)(f64(start), terms))
        fidelity_weight = f64(opts.fidelity_weight * linear_energy / max(start_distance, 1e-300))
        stiffening = self._end_stiffening(
            stages[0], initial, weights, first_eps, fidelity_weight, terms
        )
        data = _first_problem(
            start,
            target,
            _end_polygon(target_polygon, closed),
            initial,
            weights,
            first_eps,
            fidelity_weight,
            terms,
            stiffening,
            opts,
        )
        # A path that crosses now will likely still cross after the first branch: the
        # self-avoiding loop is then compiled ahead too.
        if not no_crossing_free_start:
            self._compile_avoiding_ahead(lambda: initial, data, crossing_ends, size)
        variables = f64(precondition_inverse(initial[1:], data, closed))
        return SolverState(
            options=opts,
            stages=stages,
            offset=offset,
            scale=scale,
            shift=shift,
            target_polygon=target_polygon,
            initial_energy=initial_energy,
            data=data,
            variables=variables,
            optimiser_state=self._init(variables, data),
            started=started,
            initial_path=initial,
            initial_data=data,
            crossing_ends=crossing_ends,
            no_crossing_free_start=no_crossing_free_start,
            open_start=open_start,
        )

    def compile_ahead(self, target: object) -> None:
        """Start compiling this solver's iteration loop on a background thread for a solve
        whose target is ``target`` (its vertex count picks the program), so that a later
        :meth:`init` of that size finds it compiled; :func:`solver_core.morph_parts` does
        this for each part's size while the parts before it solve. Nothing is computed for
        ``target`` itself; a bad curve raises :class:`InputError` as :meth:`init` would."""
        enable_x64()
        opts = self.options
        target_polygon = _curves.as_curve(target, "target", opts.closed)
        angles = 2.0 * np.pi * np.arange(opts.points) / opts.points
        # Any curves of the solve's sizes stand in for the ends: only the sizes matter.
        curve = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
        self._compile_helpers_ahead(self._send_ahead(curve, 0.5 * curve, target_polygon)[1])

    def _send_ahead(self, start, target, target_polygon) -> tuple[tuple, Problem | None]:
        """Compile the iteration loop ahead (:meth:`_compile_ahead`) for resampled ends
        ``start`` and ``target`` and the target's polygon, with placeholders for the values
        a solve computes later; the size that picks the program, and the placeholder problem
        (None where the loop was sent before)."""
        opts = self.options
        stages = plan_stages(opts)
        # The target polygon gets a vertex count from a few fixed sizes, so a new target
        # does not compile again (geometrically the same polygon).
        bucket = max(4 * opts.points, 1 << (len(target_polygon) - 1).bit_length())
        size = (opts.steps, opts.points, bucket)
        placeholder = self._compile_ahead(
            self._init,
            self._run_chunk,
            size,
            lambda: _first_problem(
                start,
                target,
                _end_polygon(
                    _curves.subdivide_to(target_polygon, bucket, opts.closed), opts.closed
                ),
                initial_path(start, target, opts.steps, "linear", 0.0),
                f64(opts.weights),
                f64(stages[0].eps),
                f64(1.0),
                Fidelity(f64(target), f64(0.0), f64(opts.kernel_sigma), f64(opts.kernel_delta)),
                None,
                opts,
            ),
        )
        return size, placeholder

    def _compile_ahead(
        self, init, run, size: tuple, placeholder: Callable[[], Problem]
    ) -> Problem | None:
        """Compile ``run`` (a runner's chunk of iterations) on a background thread
        (:func:`._jit.compile_ahead`) for the shapes of the problem ``placeholder()`` makes,
        with placeholder variables, a fresh optimiser state and an iteration budget of 0;
        once per ``size`` (steps, points, target vertices) and runner in a process, as the
        program then is compiled. The placeholder problem, or None where nothing was sent."""
        if not self.options.compile_ahead:
            return None
        with _AHEAD_LOCK:
            if (id(run), size) in _AHEAD_SIZES:
                return None
            _AHEAD_SIZES.add((id(run), size))
        data = placeholder()
        opts = self.options
        variables = f64(np.zeros((opts.steps - 1, opts.points, 2)))
        arguments = _chunk_arguments(
            variables, init(variables, data), data, 0, opts, avoid=run is self._run_avoiding
        )
        compile_ahead(run, arguments)
        return data

    def _compile_helpers_ahead(self, data: Problem | None) -> None:
        """Compile ahead, after the loop, what the first stages change run: the path of an
        iterate and, for a sliding end, the band of its preconditioner and the balance (of
        one program for either loop's problems: their contact data is no input of these)."""
        if data is None:
            return
        opts = self.options
        variables = f64(np.zeros((opts.steps - 1, opts.points, 2)))
        compile_ahead(self._path_program, (variables, _contact.without_contact(data)))
        if opts.precondition and any(stage.end == "slide" for stage in plan_stages(opts)):
            path = f64(np.zeros((opts.steps, opts.points, 2)))
            curvature = position_curvature(opts.metric, opts.rule, opts.closed)
            compile_ahead(curvature, (path, path[0], data.weights, data.eps))
            if opts.balance_slide:
                probes = f64(np.zeros((BALANCE_PROBES, *variables.shape)))
                balance = slide_balance(opts.metric, opts.rule, opts.closed)
                compile_ahead(balance, (variables, _contact.without_contact(data), probes))

    def _compile_avoiding_ahead(
        self, path_of: Callable[[], np.ndarray], data: Problem, crossing_ends: str, size: tuple
    ) -> None:
        """Compile the self-avoiding stages' loop ahead, once per size, when the path
        ``path_of()`` gives crosses (and the solve has such stages that can run); the path
        is not asked for once the loop of that size is on its way."""
        opts = self.options
        if (
            not opts.compile_ahead
            or not opts.self_avoid
            or crossing_ends
            or (id(self._run_avoiding), size) in _AHEAD_SIZES
        ):
            return
        path = path_of()
        if not path_crosses(path, opts.closed):
            return
        # Placeholder contact data, of the shapes the stages' own have (every candidate list
        # is padded to its capacity): built at the source held still, with a clearance so
        # small that next to no pair is a candidate, it costs nothing to find.
        contact = _contact.no_contact()._replace(margin_sq=f64(1e-12), weight=f64(1.0))
        still = np.repeat(path[:1], len(path), axis=0)
        self._compile_ahead(
            self._init_avoiding,
            self._run_avoiding,
            size,
            lambda: _contact_problem(still, data._replace(contact=contact), opts.closed),
        )

    def terminate(self, state: SolverState) -> bool:
        """True once every stage has run, or the solve failed or was cancelled."""
        return (
            state.cancelled or state.failure is not None or state.stage_index >= len(state.stages)
        )

    def step(self, state: SolverState) -> SolverState:
        """The state after one chunk of iterations of the current stage (and the move to the
        next stage when it ends); ``state`` itself is left as it was."""
        if self.terminate(state):
            return state
        opts = self.options
        limit = self._stage_limit(state)
        stage = state.stages[state.stage_index]
        budget = min(opts.chunk, limit - state.stage_iterations)
        run = self._run_chunk
        if stage.avoid:
            # A chunk ends early once a point has moved half the trust radius; the candidates
            # are rebuilt then (or when the stage has none yet), and are kept otherwise: the
            # objective, and L-BFGS's memory of it, stay as they are.
            path = self._free_and_path(state.variables, state.data)[1]
            if _contact_stale(path, state.data.contact):
                # The objective is the same function near the path (the barrier's terms are
                # zero beyond the clearance, and every pair within it is a candidate before
                # and after), so the convergence window runs on; the stored value is
                # evaluated afresh all the same, as the candidates themselves changed.
                state = dataclasses.replace(
                    state,
                    data=_contact_problem(np.asarray(path), state.data, opts.closed),
                    optimiser_state=forget_value(state.optimiser_state),
                )
            run = self._run_avoiding
        arguments = _chunk_arguments(
            state.variables, state.optimiser_state, state.data, budget, opts, state.window,
            stage.avoid,
        )  # fmt: skip
        variables, optimiser_state, value, history, done, window, met = run(*arguments)
        done = int(done)
        value = float(value)
        history = np.asarray(history)[:done]
        if stage.avoid and done and not math.isfinite(history[0]):
            # Refused from its first iteration: the guard lets a blend between the keys come
            # within rounding of touching (no barrier holds it apart), and the path had
            # stopped there, pressed against it; re-expressing it in this stage's variables
            # (a new end mode or preconditioner) moved it by rounding across the guard's
            # line. The path as it was is crossing-free: the stage ends on it.
            return self._next_stage(state)
        state = dataclasses.replace(
            state,
            history=(*state.history, history),
            iterations=state.iterations + done,
            stage_iterations=state.stage_iterations + done,
        )
        if not math.isfinite(value):
            failure = (
                f"the objective became {value} in stage '{state.stages[state.stage_index].name}'"
                " (a curve collapsed); try more points, a larger eps or init='linear'"
            )
            branch = state.stages[state.stage_index].branch
            later = [i for i, s in enumerate(state.stages) if s.branch > branch]
            if not later:
                return dataclasses.replace(state, failure=failure)
            # A warm start that failed is dropped; the next one may still succeed.
            state = dataclasses.replace(
                state,
                branch_failures=(*state.branch_failures, failure),
                stage_index=later[0],
                stage_iterations=0,
            )
            return self._start_branch(state, state.stages[later[0]], keep=False)
        state = dataclasses.replace(
            state,
            variables=variables,
            optimiser_state=optimiser_state,
            last_value=value if done else state.last_value,
            window=window,
        )
        met = bool(met)
        if met or state.stage_iterations >= limit:
            if state.stages[state.stage_index].long:
                state = dataclasses.replace(state, final_stage_met_tolerance=met)
            return self._next_stage(state)
        if opts.precondition:
            return self._rescale_if_needed(state)
        return state

    def _crosses(self, variables, data: Problem) -> bool:
        path = np.asarray(self._free_and_path(variables, data)[1])
        return path_crosses(path, self.options.closed)

    def _stage_limit(self, state: SolverState) -> int:
        # Relaxed stages before a branch's last are warm starts: a short budget is enough.
        limit = self.options.max_iterations
        stage = state.stages[min(state.stage_index, len(state.stages) - 1)]
        if not stage.long:
            return min(self.options.relax_iterations, limit)
        if stage.share < 1.0:
            return max(1, round(stage.share * limit))
        return max(1, limit - state.shared_iterations)

    def _next_stage(self, state: SolverState) -> SolverState:
        finished = state.stages[state.stage_index]
        branch = finished.branch
        shared = state.shared_iterations
        if finished.long and finished.share < 1.0:
            shared += state.stage_iterations
        state = dataclasses.replace(
            state,
            stage_index=state.stage_index + 1,
            stage_iterations=0,
            window=None,
            shared_iterations=shared,
        )
        if state.stage_index >= len(state.stages):
            return state
        stage = state.stages[state.stage_index]
        if stage.branch == branch and stage.end == "slide" and self._slide_would_cross(state):
            # A geodesic that crosses with its ends fixed crossed after the slide too, on every
            # pair of the quality suite, both metrics (docs/method.md, "Self-avoidance"): its
            # slide would be thrown away. The next branch starts at once.
            later = next(i for i, s in enumerate(state.stages) if s.branch > branch)
            state = dataclasses.replace(state, stage_index=later)
            # Known to cross, with simple ends: the next branch runs, the test not repeated.
            return self._start_branch(state, state.stages[later])
        if stage.branch != branch:
            # The geodesic found crosses nowhere: it is the answer. With an end that crosses
            # itself every path crosses: there is nothing to avoid, and no embedded start.
            if stage.avoid and (
                state.crossing_ends
                or state.no_crossing_free_start
                or not self._crosses(state.variables, state.data)
            ):
                return dataclasses.replace(state, stage_index=len(state.stages))
            return self._start_branch(state, stage)
        if not state.no_crossing_free_start:
            self._compile_avoiding_ahead(
                lambda: np.asarray(self._free_and_path(state.variables, state.data)[1]),
                state.data,
                state.crossing_ends,
                (self.options.steps, self.options.points, len(state.target_polygon)),
            )
        return self._enter_stage(state, stage)

    def _slide_would_cross(self, state: SolverState) -> bool:
        """Whether the branch about to slide its end holds a path that crosses, with a
        self-avoiding branch after it that can run (the ends simple, a crossing-free start
        known)."""
        stage = state.stages[state.stage_index]
        return (
            not stage.avoid
            and any(later.avoid for later in state.stages[state.stage_index :])
            and not state.crossing_ends
            and not state.no_crossing_free_start
            and self._crosses(state.variables, state.data)
        )

    def _enter_stage(self, state: SolverState, stage: Stage) -> SolverState:
        """The state set up for ``stage``: its ε and end mode, and fresh variables."""
        data = state.data._replace(eps=f64(stage.eps))
        free, path = (np.array(x) for x in self._free_and_path(state.variables, state.data))
        curves = path[1:]  # what each slot stands for (the end slot may hold positions)
        closed = self.options.closed
        if stage.end == "fixed":
            # Land the relaxed end on the target polygon itself, keeping its order, so the
            # morph ends exactly on the target; then the end is fixed. An open end's two
            # endpoints land on the target's.
            land = _curves.arclength_in_order if closed else _curves.arclength_in_order_open
            positions, at_corner = land(free[-1], state.target_polygon, self.options.corner_angle)
            end = _curves.evaluate_at_arclength(state.target_polygon, positions, closed)
            data = data._replace(
                fixed_end=f64(end),
                end_free=f64(0.0),
                fidelity_weight=f64(0.0),
                corner_mask=f64(at_corner),
                corner_positions=f64(positions),
            )
            free[-1] = curves[-1] = end
        elif stage.end == "slide":
            # The end slot now holds arc-length positions along the target (first column):
            # those of the fixed end, or a slide's at the coarser ε where it goes on.
            if not float(state.data.end_slide):
                data = data._replace(end_slide=f64(1.0))
                positions = np.asarray(data.corner_positions)
                free[-1] = np.stack([positions, np.zeros_like(positions)], axis=-1)
            if self._spaced:
                # Each gap's floor, from where this slide starts (_objective.end_crowding,
                # compiled in only then). Where an end crosses itself no crossing is avoided:
                # floors no gap can be below, so the term is zero and the sums the paper's.
                floors = gap_floors(free, data, closed)
                floors = np.pad(floors, (0, len(free[-1]) - len(floors)))
                if state.crossing_ends:
                    floors = np.full_like(floors, -1e300)
                data = data._replace(end_gap_floors=f64(floors))
            if self.options.precondition:
                scale = slide_scale(path, data, state.target_polygon, self.options)
                data = data._replace(end_matrix=f64(scale))
        # The objective changed: old curvature pairs would mislead L-BFGS.
        balance = stage.end == "slide" and self.options.precondition and self.options.balance_slide
        state = dataclasses.replace(state, data=data)
        return self._reset_variables(state, free, curves, balance=balance)

    def _balanced(self, free: np.ndarray, data: Problem) -> Problem:
        """``data`` with the end's change of variables (about the identity,
        :func:`._precondition.slide_scale`) scaled so that its block of the Hessian has a
        share of the interior's mean curvature (:func:`._objective.slide_balance`), in the
        interior's change of variables ``data.scales``."""
        opts = self.options
        variables = f64(precondition_inverse(free, data, opts.closed))
        probes = np.random.default_rng(BALANCE_SEED).choice(
            [-1.0, 1.0], size=(BALANCE_PROBES, *variables.shape)
        )
        probes[:, -1] = 0.0
        curvature = slide_balance(opts.metric, opts.rule, opts.closed)
        mean = float(curvature(variables, _contact.without_contact(data), f64(probes)))
        if not (math.isfinite(mean) and mean > 0.0):
            return data  # a path where the energy is not convex: the band's own scale
        # Only ever stiffer: the band already makes the end's block about the identity, and
        # an interior that reads softer (at the paper's weights the interior's model is about
        # right) is left as it is.
        factor = max(1.0, BALANCE_SHARE[opts.metric] * math.sqrt(mean))
        return data._replace(end_matrix=f64(factor * np.asarray(data.end_matrix)))

    def _start_branch(self, state: SolverState, stage: Stage, keep: bool = True) -> SolverState:
        """Keep the finished branch's solution (``keep``) and restart from the initial path."""
        finished = state.finished
        if keep:
            branch = state.stages[state.stage_index - 1].branch
            met = state.final_stage_met_tolerance
            finished = (*finished, FinishedBranch(branch, state.variables, state.data, met))
        state = dataclasses.replace(
            state,
            finished=finished,
            final_stage_met_tolerance=False,
            shared_iterations=0,
            data=state.initial_data._replace(eps=f64(stage.eps)),
            branch=stage.branch,
        )
        if stage.avoid:
            return self._start_avoiding(state, stage)
        curves = state.initial_path[1:]
        return self._reset_variables(state, curves.copy(), curves)

    def _start_avoiding(self, state: SolverState, stage: Stage) -> SolverState:
        """The self-avoiding branch's start: a path whose curves and blends do not cross
        (the linear one if it qualifies), its end on the target, and the barrier's scale."""
        initial = state.initial_path
        # The guard refuses any path with a crossing blend, so the start must have none at
        # any s (the embedded start's promise), not only at the keys and mid-blends.
        closed = self.options.closed
        # (Open curves reach here only with a linear start that crosses at no s, or with
        # the crossing-free start made at init.)
        if state.open_start is not None:
            initial = state.open_start
        elif closed and np.any(_contact.blend_crossings(initial)):
            initial = embedded_path(initial[0], initial[-1], self.options.steps)
        spacing = 0.5 * (mean_edges(initial[[0, -1]], closed).sum())
        data = state.data
        energy = _energy(initial, data.weights, data.eps, data.fidelity, self.options)
        contact = _contact.no_contact()._replace(
            margin_sq=f64((self.options.clearance * spacing) ** 2),
            weight=f64(self.options.barrier_weight * energy),
        )
        # The relaxed slot holds the end curve itself: entering the fixed-end stage lands it
        # on the target polygon, as after a relaxed stage.
        state = dataclasses.replace(
            state,
            data=data._replace(contact=contact),
            variables=f64(precondition_inverse(initial[1:], data, closed)),
        )
        return self._enter_stage(state, stage)

    def _end_stiffening(
        self, stage: Stage, path: np.ndarray, weights, eps, fidelity_weight, terms: Fidelity
    ) -> np.ndarray | None:
        """``r_ω`` of :func:`._precondition.preconditioner` at ``path``, in the stages that
        model it (``stage.stiffen``, see :func:`plan_stages`), else ``None``.

        Without it the end fidelity puts the largest eigenvalue of the relaxed problem's
        Hessian, in the preconditioned variables, at ~2e5 times the median (those directions
        translate the end), and it converges slowly. With ``exact_ends=False`` the relaxed
        stages are the whole solve, the paper's own problem: with the paper's weights the
        stiffening gave BV² lower energies on every pair measured, the articulated arm's at
        less than half, and for H² it helped on the arm but, from the constant start, ran
        circle → ellipse into a self-crossing path (method.md, "Relaxed stages"); at the
        default weights it helps neither metric (bench section "The relaxed problem"). In
        the short relaxed stages that warm-start the exact ends it is left out: a
        well-relaxed end drifts from the target where the kernel does not look (corners,
        fine detail), and the projection back lands in other basins, lower on some pairs
        and higher, or self-crossing, on others (method.md, "Relaxed stages");
        ``second_start`` tries the paper's problem as a warm start and keeps the better path.
        """
        if not self.options.precondition or not stage.stiffen:
            return None
        return end_stiffening(path, weights, eps, fidelity_weight, terms, self.options)

    def _reset_variables(
        self, state: SolverState, free: np.ndarray, curves: np.ndarray, balance: bool = False
    ) -> SolverState:
        """New preconditioned variables for ``free`` (scaled for ``curves``), fresh L-BFGS;
        ``balance``: a slide that starts, whose end is balanced against the interior
        (:meth:`_balanced`; not when a slide's preconditioner is only rebuilt)."""
        stage = state.stages[state.stage_index]
        relaxed = stage.end == "relaxed"
        data = state.data
        stiffening = None
        if relaxed:
            path = np.concatenate([np.asarray(data.start)[None], curves])
            stiffening = self._end_stiffening(
                stage, path, data.weights, data.eps, data.fidelity_weight, data.fidelity
            )
        data = data._replace(scales=preconditioner(curves, self.options, not relaxed, stiffening))
        if balance:
            data = self._balanced(free, data)
        variables = f64(precondition_inverse(free, data, self.options.closed))
        init = self._init_avoiding if stage.avoid else self._init
        return dataclasses.replace(
            state,
            data=data,
            variables=variables,
            optimiser_state=init(variables, data),
            window=None,
        )

    def _rescale_if_needed(self, state: SolverState) -> SolverState:
        """Re-derive the preconditioner when the curves' sizes have drifted from its own.

        In-betweens can grow or shrink a lot during a stage (H² inflates them around
        corners); a preconditioner built for the old size makes the fine modes stiff or
        soft by the fourth power of the ratio. Changing variables drops L-BFGS's memory, so
        it is done only past a 25% drift.
        """
        free, path = (np.array(x) for x in self._free_and_path(state.variables, state.data))
        curves = path[1:]
        edges = mean_edges(curves, self.options.closed)
        drift = np.max(np.abs(np.log(edges / np.asarray(state.data.scales.edge_scale))))
        if drift > math.log(1.25):
            return self._reset_variables(state, free, curves)
        return state

    def cancel(self, state: SolverState) -> SolverState:
        """The state marked as cancelled; ``postprocess`` still returns its current path."""
        return dataclasses.replace(state, cancelled=True)

    def progress(self, state: SolverState) -> Progress:
        """A snapshot for a progress bar."""
        stages = len(state.stages)
        index = min(state.stage_index, stages - 1)
        within = (
            min(state.stage_iterations / self._stage_limit(state), 1.0)
            if (state.stage_index < stages)
            else 1.0
        )
        fraction = 1.0 if self.terminate(state) else (state.stage_index + within) / stages
        # Past the last stage (or the self-avoiding ones skipped): no stage is running.
        name = state.stages[index].name if state.stage_index < stages else "finished"
        return Progress(state.iterations, state.last_value, fraction, name)

    def postprocess(self, state: SolverState) -> GeodesicResult:
        """The result: the path in the caller's coordinates and its quality figures.

        With ``second_start``, of the branches' paths the one without self-crossings and of
        lowest energy (the current one counts only if it ended well, or is all there is).
        Called before :meth:`terminate` says the solve is over, the result is that of a
        solve cancelled there: status ``cancelled``, and with ``second_start`` in its second
        branch, the first branch's finished path.
        """
        opts = self.options
        branch = state.branch
        stopped_early = not self.terminate(state)
        ended_well = not state.finished or (
            state.failure is None and state.stage_index >= len(state.stages)
        )
        candidates = list(state.finished)
        if ended_well:
            met = state.final_stage_met_tolerance
            candidates.append(FinishedBranch(branch, state.variables, state.data, met))
        figures = [self._figures(state, variables, data) for _, variables, data, _ in candidates]
        ranks = [
            (
                not figure["finite"],
                bool(np.any(figure["crossings"]) or np.any(figure["blend_crossings"])),
                figure["energy"],
            )
            for figure in figures
        ]
        best = min(range(len(candidates)), key=ranks.__getitem__)
        chosen, (_, _, _, met) = figures[best], candidates[best]
        path, speeds, finite = chosen["path"], chosen["speeds"], chosen["finite"]
        status = Status.ITERATION_LIMIT
        if state.cancelled:
            message, status = "cancelled", Status.CANCELLED
        elif stopped_early:
            # Between chunks a stage has either begun, or just ended (and the next not begun).
            if state.stage_iterations or state.stage_index == 0:
                where = f"in stage '{state.stages[state.stage_index].name}'"
            else:
                where = f"after stage '{state.stages[state.stage_index - 1].name}'"
            message = f"cancelled: taken {where}, after {state.iterations} iterations"
            status = Status.CANCELLED
        elif state.failure is not None and not state.finished:
            message, status = state.failure, Status.FAILED
        elif not finite:
            message, status = "the path contains non-finite values", Status.FAILED
        elif not met:
            message = (
                f"stopped at max_iterations={opts.max_iterations} while the energy was still "
                f"falling by more than tolerance={opts.tolerance:g} per iteration; the path is "
                "usable, and a higher max_iterations brings it closer to the geodesic"
            )
        else:
            message, status = f"converged in {state.iterations} iterations", Status.CONVERGED
        if len(candidates) > 1 or (opts.second_start and opts.exact_ends):
            energies = ", ".join(
                f"{self._start_name(candidate.branch)} {figure['energy']:.6g}"
                + _branch_remark(rank[1], _unslid(candidate, state.stages))
                for candidate, figure, rank in zip(candidates, figures, ranks, strict=True)
            )
            message += (
                f"; of the warm starts, {self._start_name(candidates[best].branch)} gave the "
                f"path kept (energies: {energies})"
            )
        # Also with one path left: a self-avoiding branch that failed leaves only the first.
        failures = [*state.branch_failures, *([state.failure] if state.failure else [])]
        message += "".join(
            f"; a warm start failed: {failure}" for failure in failures if failure != message
        )
        avoiding = any(stage.avoid for stage in state.stages)
        if state.crossing_ends and avoiding:
            verb = "cross themselves" if state.crossing_ends == "both ends" else "crosses itself"
            message += f"; {state.crossing_ends} {verb}, so crossings were not avoided"
        elif avoiding and state.no_crossing_free_start:
            message += (
                "; the linear start of these open curves crosses itself and an end could not "
                "be straightened without crossing itself (no crossing-free start), so "
                "crossings were not avoided"
            )
        elif avoiding and ranks[best][1] and not (state.cancelled or stopped_early):
            message += "; the path kept crosses itself at some frame (see blend_crossings)"
        cancelled = state.cancelled or stopped_early
        converged = finite and met and not cancelled and status is not Status.FAILED
        history = np.concatenate(state.history) if state.history else np.zeros(0)
        return GeodesicResult(
            path=self._caller_path(path, state),
            energy=chosen["energy"],
            length=float(np.sum(speeds) / (opts.steps - 1)),
            speeds=speeds,
            fidelity=chosen["fidelity"],
            initial_energy=state.initial_energy,
            iterations=state.iterations,
            converged=converged,
            status=status,
            cancelled=cancelled,
            message=message,
            seconds=time.perf_counter() - state.started,
            history=history,
            crossings=chosen["crossings"],
            blend_crossings=chosen["blend_crossings"],
            min_edge_ratio=min(_curves.min_edge_ratio(curve, opts.closed) for curve in path),
            options=opts,
        )

    @staticmethod
    def _caller_path(path: np.ndarray, state: SolverState) -> np.ndarray:
        """A normalised path in the caller's coordinates, the centres' travel added back."""
        travel = np.linspace(0.0, 1.0, len(path))[:, None, None] * state.shift
        return path / state.scale + state.offset + travel

    def _start_name(self, branch: int) -> str:
        stages = [stage for stage in plan_stages(self.options) if stage.branch == branch]
        if stages and stages[0].avoid:
            return "the crossing-free start"
        return "the paper's relaxed problem" if branch else "the default start"

    def _figures(self, state: SolverState, variables, data: Problem) -> dict:
        """A branch's path (normalised) and its figures, at the final ε."""
        opts = self.options
        path = np.asarray(self._free_and_path(variables, data)[1])
        evaluate = evaluator(opts.metric, opts.rule, opts.fidelity, opts.closed)
        figures = evaluate(f64(path), data.weights, f64(state.stages[-1].eps), data.fidelity)
        speeds, fidelity = (np.asarray(x) for x in figures)
        return {
            "path": path,
            "speeds": speeds,
            "fidelity": float(fidelity),
            "energy": float(np.sum(speeds**2) / (opts.steps - 1)),
            "crossings": np.array(
                [_curves.segment_crossings(curve, opts.closed) for curve in path]
            ),
            "blend_crossings": _contact.blend_crossings(path, opts.closed),
            "finite": bool(np.all(np.isfinite(path)) and np.all(np.isfinite(speeds))),
        }


def _end_polygon(target_polygon: np.ndarray, closed: bool) -> np.ndarray:
    """The polygon the sliding end moves along, its first point repeated at the end when it
    is closed (the positions wrap around it)."""
    return np.concatenate([target_polygon, target_polygon[:1]]) if closed else target_polygon


def _first_problem(
    start, target, end_polygon, initial, weights, eps, fidelity_weight, terms, stiffening, opts
) -> Problem:
    """The problem a solve starts with (the first stage's: relaxed end, no contact)."""
    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(end_polygon, axis=0), axis=1))])
    return Problem(
        start=f64(start),
        fixed_end=f64(target),
        end_free=f64(1.0),
        end_slide=f64(0.0),
        end_polygon=f64(end_polygon),
        end_knots=f64(knots),
        corner_mask=jnp.zeros(opts.points),
        corner_positions=jnp.zeros(opts.points),
        end_matrix=f64(end_identity(opts.points)),
        end_gap_floors=jnp.zeros(opts.points),
        weights=weights,
        eps=eps,
        fidelity_weight=fidelity_weight,
        fidelity=terms,
        scales=preconditioner(initial[1:], opts, False, stiffening),
        contact=_contact.no_contact(),
    )


def _chunk_arguments(
    variables, optimiser_state, data, budget, opts, window=None, avoid: bool = False
):
    """A runner's arguments for a chunk of at most ``budget`` iterations; ``window`` as the
    last chunk returned it (None for a stage's first), of the self-avoiding runner where
    ``avoid``."""
    return (
        variables,
        optimiser_state,
        data,
        empty_window(avoid) if window is None else window,
        # Scalars as NumPy values: jit takes them on its fast path, where a device array
        # made for each chunk (`f64`) costs a few hundred microseconds apiece.
        np.int32(budget),
        np.float64(opts.tolerance),
    )


def _contact_stale(path, contact) -> bool:
    """Whether the self-avoidance data must be rebuilt before the next chunk at ``path``:
    none built for this path yet (a branch's placeholder), or a point has moved half the
    trust radius from where they were built (the loop's own test for ending a chunk)."""
    if contact.reference.shape != (path.shape[0] * path.shape[1], 2):
        return True
    return bool(_contact.displacement_sq(path, contact) > 0.25 * contact.trust_sq)


def _unslid(candidate: FinishedBranch, stages: tuple[Stage, ...]) -> bool:
    """Whether a finished branch was left before its end slid (it crossed with the ends
    fixed): its plan has a slide, and its last problem never slid."""
    planned = any(stage.branch == candidate.branch and stage.end == "slide" for stage in stages)
    return planned and not float(candidate.data.end_slide)


def _branch_remark(crosses: bool, unslid: bool) -> str:
    """What the message says after a warm start's energy."""
    remarks = [text for text, said in (("crosses", crosses), ("its end not slid", unslid)) if said]
    return f" ({', '.join(remarks)})" if remarks else ""


def _contact_problem(path: np.ndarray, data: Problem, closed: bool) -> Problem:
    """``data`` with the self-avoidance data built at ``path`` (``[N, n, 2]``), keeping its
    clearance and weight."""
    margin = math.sqrt(float(data.contact.margin_sq))
    points = path.shape[1] * 2 * (path.shape[0] - 1)
    return data._replace(
        contact=_contact.build_path_contact(
            path,
            margin=margin,
            trust=_TRUST * margin,
            exclude=_NEIGHBOURS,
            capacity=_SWEPT_PAIRS_PER_POINT * points,
            barrier_capacity=_BARRIER_PAIRS_PER_POINT * points,
            weight=data.contact.weight,
            closed=closed,
            pool_capacity=_POOL_PAIRS_PER_POINT * points,
        )
    )


def path_crosses(path: np.ndarray, closed: bool = True) -> bool:
    """Whether some frame Blender can play of ``path`` (``[N, n, 2]``) crosses itself: a
    key, or a blend ``(1 − s) Γ_k + s Γ_{k+1}`` for any ``s`` in ``[0, 1]``. This decides
    whether the self-avoiding branch runs, so a geodesic whose keys are clean but whose
    blends between them cross is untangled too (the contact curves' count is asked as
    well, should rounding ever tell the two tests apart)."""
    return bool(
        np.any(_contact.blend_crossings(path, closed))
        or np.any(_contact.contact_crossings(path, closed))
    )


def _crossing_ends(source: np.ndarray, target: np.ndarray, closed: bool = True) -> str:
    """Which of the resampled ends crosses itself (or has no positive area, so it cannot
    be a simple counter-clockwise curve): ``"the source"``, ``"the target"``, ``"both
    ends"``, or ``""``.

    Hand-drawn strokes may cross themselves; they are morphed as they are, with the
    crossing term off, and the result's message says so (docs/method.md, "Self-avoidance").
    """
    crossing = [
        _curves.segment_crossings(curve, closed) > 0
        or (closed and _curves.signed_area(curve) <= 0)  # an open stroke bounds no area
        for curve in (source, target)
    ]
    return {
        (True, True): "both ends",
        (True, False): "the source",
        (False, True): "the target",
    }.get((crossing[0], crossing[1]), "")


def plan_stages(opts: SolverOptions) -> tuple[Stage, ...]:
    """The stages of a solve: relaxed (a continuation in ε for BV²), then the exact ends.

    With exact ends and a sliding end the relaxed stages are only a warm start (the slide
    re-finds the end's parametrisation): the continuation's last ε is reached in the
    exact-ends stages instead, whose iterations skip the O(n²) kernel and cost less than
    half as much; for the same time the cornered pairs end lower (``relax_to_final_eps`` is
    the alternative, docs/benchmarks.md "Decisions"). Without the slide the end keeps the
    parametrisation the relaxed stages reach, so they run down to the last ε.

    With ``second_start`` a second branch follows: the paper's relaxed problem solved in
    full (as with ``exact_ends=False``), then the same exact-ends stages from there.
    """
    schedule = opts.eps_schedule()
    if not opts.exact_ends:
        return _branch(opts, schedule, paper=True, branch=0)
    relaxed = schedule
    if opts.slide_end and len(schedule) > 1 and not opts.relax_to_final_eps:
        relaxed = schedule[:-1]
    stages = _branch(opts, relaxed, paper=False, branch=0)
    if opts.second_start:
        stages += _branch(opts, schedule, paper=True, branch=1)
    if opts.self_avoid:
        branch = stages[-1].branch + 1
        final = schedule[-1]
        # The same end as the first branch's: sliding after a fixed stage, or fixed throughout.
        stages += (
            Stage("untangle", final, "fixed", long=not opts.slide_end, avoid=True, branch=branch),
        )
        if opts.slide_end:
            stages += _slides(opts, "untangle: slide ends", branch, avoid=True)
    return stages


def _slides(opts: SolverOptions, name: str, branch: int, avoid: bool = False) -> tuple:
    """A branch's sliding stages: at the last ε; for BV² with ``slide_continuation`` first
    at ten times it, with at most half of ``max_iterations``, the rest left to the slide at
    the last ε (docs/method.md, "Optimisation").
    """
    final = opts.eps_schedule()[-1]
    if not (opts.slide_continuation and opts.metric == "bv2"):
        return (Stage(name, final, "slide", long=True, avoid=avoid, branch=branch),)
    coarse = COARSE_SLIDE * final
    settings = {"end": "slide", "long": True, "avoid": avoid, "branch": branch}
    return (
        Stage(f"{name} ε={coarse:g}", coarse, share=0.5, **settings),
        Stage(f"{name} ε={final:g}", final, **settings),
    )


# The sliding end's balance (GeodesicSolver._balanced): its probes, their seed, and the
# part of the matching factor it takes. BV²'s interior spectrum is broad (its mean sits among
# the stiff modes), so its end goes a quarter of the way up in curvature (half the factor);
# H²'s is narrow: the mean itself (docs/benchmarks.md, "Slide balance").
BALANCE_PROBES = 2
BALANCE_SEED = 20161
BALANCE_SHARE = {"bv2": 0.5, "h2": 1.0}
# BV²'s slide continuation starts at this multiple of the last ε.
COARSE_SLIDE = 10.0


def _branch(opts: SolverOptions, relaxed_eps, paper: bool, branch: int) -> tuple[Stage, ...]:
    """One warm start's stages. ``paper``: its relaxed stages solve the paper's problem.

    The paper's problem runs its last relaxed stage to ``max_iterations`` and models the end
    fidelity's stiffening in the preconditioner: for BV² by default, as ``end_stiffening``
    says (``GeodesicSolver._end_stiffening`` gives the reasons).
    """
    final = opts.eps_schedule()[-1]
    label = " (2nd start)" if branch else ""
    by_default = opts.end_stiffening == "auto" and opts.metric == "bv2"
    stiffen = paper and (opts.end_stiffening == "on" or by_default)
    stages = [
        Stage(
            (f"relax ε={eps:g}" if opts.metric == "bv2" else "relax") + label,
            eps,
            "relaxed",
            long=paper and index == len(relaxed_eps) - 1,
            stiffen=stiffen,
            branch=branch,
        )
        for index, eps in enumerate(relaxed_eps)
    ]
    if opts.exact_ends:
        stages.append(
            Stage("exact ends" + label, final, "fixed", long=not opts.slide_end, branch=branch)
        )
        if opts.slide_end:
            # From a smooth interior (after the fixed stage), sliding converges; straight
            # after the projection the end's roughness stalls the line search.
            stages.extend(_slides(opts, "slide ends" + label, branch))
    return tuple(stages)


def _energy(path: np.ndarray, weights, eps, terms: Fidelity, opts: SolverOptions) -> float:
    """Discrete energy ``Δt Σ ‖v_i‖²`` of a normalised path."""
    evaluate = evaluator(opts.metric, opts.rule, opts.fidelity, opts.closed)
    speeds, _ = evaluate(f64(path), weights, eps, terms)
    return float(jnp.sum(speeds**2)) / (opts.steps - 1)


def geodesic(
    source: object,
    target: object,
    metric: str = "bv2",
    steps: int = 10,
    points: int = 256,
    weights: object = None,
    eps: float | None = None,
    init: str = "linear",
    exact_ends: bool = True,
    progress: ProgressCallback | None = None,
    **options: object,
) -> GeodesicResult:
    """Geodesic between two planar curves under the BV² or H² metric: closed curves, or with
    ``closed=False`` two open polylines (strokes).

    Args:
        source: ``shape=[m, 2]``, any ``m >= 3``, closed (last point not repeated), either
            orientation, any start point; with ``closed=False`` an open polyline of ``m >= 2``
            distinct points, from its first point to its last.
        target: ``shape=[k, 2]``, likewise; ``k`` need not equal ``m``. An open target may
            be morphed to end to end reversed, whichever matches the source best; either way
            the path ends exactly on it, endpoints on endpoints.
        metric: ``"bv2"`` (Finsler; keeps corners sharp) or ``"h2"`` (Sobolev; smooths).
        steps: ``N``, curves in the path, both ends included.
        points: ``n``, vertices of each curve.
        weights: ``(μ0, μ1, μ2)`` / ``(λ0, λ1, λ2)``; default the metric's
            :data:`~solver_core.DEFAULT_WEIGHTS`, which keep the in-betweens about the size of
            the ends; ``**solver_core.PAPER_PROBLEM`` gives the paper's weights and problem.
        eps: final BV² smoothing ε; default ``1e-2``.
        init: ``"linear"`` or ``"constant"``.
        exact_ends: land the end exactly on the target (docs/method.md, "Optimisation").
        progress: called between chunks as ``progress(Progress(...))``; a true return value
            stops the solve (the result then has ``cancelled=True``).
        **options: any other field of :class:`SolverOptions`, such as ``closed``.

    Returns:
        A :class:`GeodesicResult`.

    Raises:
        InputError: bad curves or options (a ``ValueError``); nothing is computed.
    """
    settings = SolverOptions.create(
        metric=metric,
        steps=steps,
        points=points,
        weights=weights,
        eps=eps,
        init=init,
        exact_ends=exact_ends,
        **options,
    )
    solver = GeodesicSolver(settings)
    state = solver.init(source, target)
    while not solver.terminate(state):
        state = solver.step(state)
        if progress is not None and progress(solver.progress(state)):
            state = solver.cancel(state)
    return solver.postprocess(state)


def path_energy(
    path: object,
    metric: str = "bv2",
    weights: object = None,
    eps: float | None = None,
    rule: str = "midpoint",
    normalise: bool = True,
    closed: bool = True,
) -> float:
    """Discrete geodesic energy ``Δt Σ ‖v_i‖²`` of any path (docs/method.md, "Energies").

    Use it to score a path made elsewhere (a linear shape-key blend, another tool's
    geodesic) with the same yardstick as :func:`geodesic`.

    Args:
        path: ``shape=[N, n, 2]``, ``N >= 2``, every curve with the same ``n`` vertices in
            corresponding order.
        metric, weights, eps, rule: as for :func:`geodesic`.
        normalise: first map the path by the similarity that normalises its two end curves
            (docs/method.md, "Objects and normalisation"), so the value is in the units
            :func:`geodesic` reports.
        closed: ``False``: the curves are open polylines (the open forms of the metrics).
    """
    enable_x64()
    settings = SolverOptions.create(
        metric=metric, weights=weights, eps=eps, rule=rule, closed=closed
    )
    try:
        array = np.array(path, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InputError(f"path: could not read it as numbers ({error})") from None
    if array.ndim != 3 or array.shape[0] < 2 or array.shape[1] < 3 or array.shape[2] != 2:
        raise InputError(
            f"path: expected shape (N, n, 2) with N >= 2 and n >= 3, got {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise InputError("path: contains NaN or infinite coordinates")
    if normalise:
        offset, scale = _curves.normalising_similarity(array[0], array[-1])
        array = (array - offset) * scale
    eps_value = settings.eps if settings.metric == "bv2" else 0.0
    return float(
        path_energy_jit(settings.metric, settings.rule, settings.closed)(
            jnp.asarray(array), jnp.asarray(settings.weights), eps_value
        )
    )


__all__ = [
    "GeodesicSolver",
    "SolverState",
    "enable_compilation_cache",
    "geodesic",
    "path_energy",
]
