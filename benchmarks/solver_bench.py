# SPDX-License-Identifier: GPL-3.0-or-later
"""Benchmarks of the solver (``python -m solver_core bench``, which loads this file from a
source checkout: the benchmarks are not part of the extension); never run by the tests.

Each decision is compared with its alternative through the solver's options; the cost of one
evaluation and the conditioning read the objective through ``solver_core._objective``. Every
number is a median over repeated warm runs in this process, next to its baseline in the same
run, because these machines are noisy. Cold-start and memory figures come from fresh child
processes, one per configuration.
"""

from __future__ import annotations

import functools
import json
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

from solver_core import _shapes

_CHILD = textwrap.dedent(
    """
    import json, resource, sys, time
    started = time.perf_counter()
    import jax
    from solver_core import _shapes, enable_compilation_cache, geodesic
    config = json.loads(sys.argv[1])
    if config.get("cache"):
        enable_compilation_cache(config["cache"])
    if config.get("ahead_workers"):
        from solver_core import _jit
        _jit.AHEAD_WORKERS = config["ahead_workers"]
    source, target = (make() for make in _shapes.PAIRS[config["pair"]])
    t = time.perf_counter()
    result = geodesic(source, target, **config["options"])
    solve = time.perf_counter() - t
    # Later solves in the same process, each of its own options: the warm call of the same
    # size, or a first call of another size after one has compiled.
    later = []
    for options in config.get("later", []):
        t = time.perf_counter()
        geodesic(source, target, **options)
        later.append(time.perf_counter() - t)
    # The peak resident memory of this process. Linux keeps ru_maxrss across exec, so a
    # child started by fork would report the parent's peak if larger; the kernel's own
    # high-water mark of this program (VmHWM) starts afresh at exec.
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    peak = int(line.split()[1]) / 1024
    except OSError:
        pass
    print(json.dumps({"solve": solve, "process": time.perf_counter() - started,
                      "iterations": result.iterations, "peak_mib": peak, "later": later}))
    """
)


def _child(
    pair: str,
    options: dict,
    cache: str | None = None,
    later=(),
    env: dict | None = None,
    ahead_workers: int | None = None,
) -> dict:
    root = Path(__file__).resolve().parents[1]  # the checkout, where solver_core is
    config = json.dumps(
        {
            "pair": pair,
            "options": options,
            "cache": cache,
            "later": list(later),
            "ahead_workers": ahead_workers,
        }
    )
    output = subprocess.run(
        [sys.executable, "-c", _CHILD, config],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return json.loads(output.strip().splitlines()[-1])


def _median_solve(pair: str, repeats: int, **options) -> tuple[float, object]:
    from solver_core import geodesic

    source, target = (make() for make in _shapes.PAIRS[pair])
    result = geodesic(source, target, **options)  # warm-up: compile
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        result = geodesic(source, target, **options)
        times.append(time.perf_counter() - started)
    return statistics.median(times), result


def _timed_ms(function, *args, repeats: int) -> float:
    function(*args)[0].block_until_ready()  # compile
    times = []
    for _ in range(max(repeats, 20)):
        started = time.perf_counter()
        function(*args)[0].block_until_ready()
        times.append(time.perf_counter() - started)
    return 1e3 * statistics.median(times)


def _interleaved_medians(calls, rounds: int) -> list[float]:
    """Median seconds of each call, the calls taking turns ``rounds`` times, so that this
    machine's drifts in speed hit them alike. Each call must block until its work is done."""
    times: list[list[float]] = [[] for _ in calls]
    for _ in range(rounds):
        for call, own in zip(calls, times, strict=True):
            started = time.perf_counter()
            call()
            own.append(time.perf_counter() - started)
    return [statistics.median(own) for own in times]


def _fidelity_of(curve, data):
    from solver_core._energies import fidelity_jax

    terms = data.fidelity
    return fidelity_jax(curve, terms.target, terms.target_self, terms.sigma, terms.delta)


def _energy_of(path, data, metric):
    from solver_core._energies import path_energy_jax

    return path_energy_jax(path, metric, data.weights, data.eps, "midpoint")


def _evaluation_cost(repeats: int) -> dict:
    """Milliseconds of one jitted value-and-gradient at 10 × 256, by part of the objective."""
    import functools

    import jax

    from solver_core import GeodesicSolver, SolverOptions
    from solver_core._objective import objective as stage_objective

    print("\n## Cost of one value-and-gradient at 10 x 256 (ms, median)\n")
    print("| metric | whole objective | kernel fidelity | path energy |")
    print("|---|---|---|---|")
    rows = {}
    for metric in ("bv2", "h2"):
        source, target = (make() for make in _shapes.PAIRS["circle-ellipse"])
        solver = GeodesicSolver(SolverOptions.create(metric=metric))
        state = solver.init(source, target)
        data = state.data
        objective = jax.jit(
            jax.value_and_grad(
                functools.partial(stage_objective, metric=metric, rule="midpoint", kind="currents")
            )
        )
        fidelity = jax.jit(jax.value_and_grad(_fidelity_of))
        energy = jax.jit(jax.value_and_grad(_energy_of), static_argnums=2)
        path = jax.numpy.asarray(np.stack([data.start] * 10))
        row = {
            "objective": _timed_ms(objective, state.variables, data, repeats=repeats),
            "fidelity": _timed_ms(fidelity, data.fidelity.target * 1.01, data, repeats=repeats),
            "energy": _timed_ms(energy, path + 0.01, data, metric, repeats=repeats),
        }
        rows[metric] = row
        print(
            f"| {metric} | {row['objective']:.3f} | {row['fidelity']:.3f} | {row['energy']:.3f} |"
        )
    return rows


def _ten_calls(function, *args):
    """A call of ``function(*args)`` ten times back to back (as the solver's loop calls a
    program), for :func:`_interleaved_medians`; ``function`` is compiled first."""
    import jax

    function(*args)

    def call():
        for _ in range(10):
            jax.block_until_ready(function(*args))

    return call


def _arm_at_last_slide():
    """Options, solver and state of the articulated arm's BV² solve at 10 × 256 once its last
    self-avoiding slide (at the final ε) has run 50 iterations (a stage of the branch that
    most default solves of the quality suite end in), and the keyword settings of
    ``_objective.objective`` for that solve."""
    from solver_core import GeodesicSolver, SolverOptions

    source, target = (make() for make in _shapes.PAIRS["articulated"])
    options = SolverOptions.create(metric="bv2")
    solver = GeodesicSolver(options)
    state = solver.init(source, target)
    while not solver.terminate(state):
        stage = state.stages[state.stage_index]
        last_slide = stage.avoid and stage.end == "slide" and float(stage.eps) == options.eps
        if last_slide and state.stage_iterations >= 50:
            settings = {
                "metric": "bv2",
                "rule": options.rule,
                "kind": options.fidelity,
                "spaced": solver._spaced,
            }
            return solver, state, settings
        state = solver.step(state)
    raise RuntimeError("the arm's solve ended before a self-avoiding slide at the last ε")


# The problem's fields that a batched solve of several parts in one stage would share: the
# stage's weights, ε and end mode. Batched (one per part) they turn the objective's
# `lax.cond` on the fidelity weight into a select that evaluates both branches.
_STAGE_FIELDS = ("weights", "eps", "fidelity_weight", "end_free", "end_slide")
BATCH_SIZES = (1, 2, 5)


def _batched_cost(repeats: int) -> dict:
    """Milliseconds per part of one jitted value-and-gradient at 10 × 256, one part alone
    against ``jax.vmap`` over ``B`` parts of one size in one program (the letters of a word
    solved together): the arm's path at its last self-avoiding slide, copied ``B`` times,
    the stage's fields shared; without and with self-avoidance."""
    import functools

    import jax
    import jax.numpy as jnp

    from solver_core._objective import objective

    print("\n## Several parts in one program: value and gradient at 10 x 256 (ms per part)\n")
    _, state, settings = _arm_at_last_slide()
    variables, data = state.variables, state.data
    programs, labels = [], []
    for avoid in (False, True):
        gradient = jax.value_and_grad(functools.partial(objective, avoid=avoid, **settings))
        alone = jax.jit(gradient)
        programs.append(_ten_calls(alone, variables, data))
        labels.append((avoid, 0))
        axes = jax.tree.map(lambda _: 0, data)._replace(**dict.fromkeys(_STAGE_FIELDS))
        together = jax.jit(jax.vmap(gradient, in_axes=(0, axes)))
        for size in BATCH_SIZES:
            stacked = jax.tree.map(lambda leaf, size=size: jnp.stack([leaf] * size), data)
            batch = (
                jnp.stack([variables] * size),
                stacked._replace(**{name: getattr(data, name) for name in _STAGE_FIELDS}),
            )
            programs.append(_ten_calls(together, *batch))
            labels.append((avoid, size))
    medians = _interleaved_medians(programs, rounds=max(repeats, 20) * 2)
    rows = [
        {"avoid": avoid, "parts": size, "ms_per_part": 1e2 * median / max(size, 1)}
        for (avoid, size), median in zip(labels, medians, strict=True)
    ]
    print(
        "| objective | one part alone | "
        + " | ".join(f"{b} in one program" for b in BATCH_SIZES)
        + " |"
    )
    print("|---|---|" + "---|" * len(BATCH_SIZES))
    for avoid in (False, True):
        own = [row["ms_per_part"] for row in rows if row["avoid"] == avoid]
        name = "self-avoiding" if avoid else "without self-avoidance"
        print(f"| {name} | " + " | ".join(f"{ms:.3f}" for ms in own) + " |")
    return rows


def _avoidance_cost(repeats: int) -> dict:
    """Milliseconds of one jitted value-and-gradient of the self-avoiding objective at
    10 × 256, by part, beside the same objective without self-avoidance, and of one rebuild
    of its candidates on the host: at the articulated arm's path (BV²) once its last slide
    has run 50 iterations (its geodesic crosses with the ends fixed, so it slides in the
    self-avoiding branch)."""
    import functools

    import jax

    from solver_core import _contact, _solver
    from solver_core._objective import objective

    print("\n## Cost of the self-avoiding objective at 10 x 256 (ms, median)\n")
    solver, state, parts = _arm_at_last_slide()
    options = solver.options
    variables, data = state.variables, state.data

    def value_and_gradient(avoid):
        return jax.jit(jax.value_and_grad(functools.partial(objective, avoid=avoid, **parts)))

    path = solver._free_and_path(variables, data)[1]
    curves = _contact.contact_curves(path)
    guard = jax.jit(lambda path, contact: (_contact.blends_cross(path, contact),))
    host_path = np.asarray(path)

    # In turns of ten calls each (back to back, as the solver's loop calls them), so that
    # this machine's drifts in speed hit them alike.
    programs = {
        "plain": _ten_calls(value_and_gradient(False), variables, data),
        "avoiding": _ten_calls(value_and_gradient(True), variables, data),
        "barrier": _ten_calls(jax.jit(jax.value_and_grad(_contact.barrier)), curves, data.contact),
        "barrier_autodiff": _ten_calls(
            jax.jit(jax.value_and_grad(_contact._barrier_sum)), curves, data.contact
        ),
        "guard": _ten_calls(guard, path, data.contact),
    }
    medians = _interleaved_medians(list(programs.values()), rounds=max(repeats, 20) * 2)
    rows = {name: 1e2 * median for name, median in zip(programs, medians, strict=True)}

    def rebuild():
        started = time.perf_counter()
        _solver._contact_problem(host_path, data, options.closed)
        return time.perf_counter() - started

    rows["rebuild"] = 1e3 * statistics.median(rebuild() for _ in range(max(repeats, 20)))
    contact = data.contact
    rows["guard_room"], rows["guard_used"] = len(contact.pair_valid), int(contact.pair_valid.sum())
    rows["barrier_room"] = len(contact.near_valid)
    rows["barrier_used"] = int(contact.near_valid.sum())
    print("| part | ms |")
    print("|---|---|")
    print(f"| objective without self-avoidance (value and gradient) | {rows['plain']:.3f} |")
    print(f"| self-avoiding objective (value and gradient) | {rows['avoiding']:.3f} |")
    print(f"| of which the barrier (value and gradient) | {rows['barrier']:.3f} |")
    print(f"| the barrier's gradient by autodiff instead | {rows['barrier_autodiff']:.3f} |")
    print(f"| of which the crossing test between keys | {rows['guard']:.3f} |")
    print(f"| the candidates rebuilt on the host | {rows['rebuild']:.3f} |")
    print(
        f"\ncandidates: crossing test {rows['guard_used']} of room {rows['guard_room']},"
        f" barrier {rows['barrier_used']} of {rows['barrier_room']}"
    )
    return rows


def _preconditioner_effect() -> dict:
    """H² circle-ellipse at 10 × 256 with and without the preconditioner."""
    from solver_core import geodesic

    print("\n## Preconditioner (H², circle-ellipse, 10 x 256, default limits)\n")
    print("| preconditioner | iterations | energy | converged |")
    print("|---|---|---|---|")
    source, target = (make() for make in _shapes.PAIRS["circle-ellipse"])
    rows = {}
    for on in (True, False):
        result = geodesic(source, target, metric="h2", precondition=on)
        rows["on" if on else "off"] = {
            "iterations": result.iterations,
            "energy": result.energy,
            "converged": result.converged,
        }
        print(
            f"| {'on' if on else 'off'} | {result.iterations} | {result.energy:.4f} | "
            f"{result.converged} |"
        )
    return rows


def _conditioning() -> dict:
    """How well the change of variables conditions the problem, at the solution.

    At 6 × 64, each solve run to the tolerance (or 4000 iterations). With both ends fixed (no
    slide: the Hessian is then over the interior curves alone), the condition number of the
    Hessian of the objective (i) in the optimiser's variables and (ii) in the curves'
    coordinates after scaling each curve's own block of the Hessian to the identity (block
    Jacobi: the best any change of variables acting on one curve at a time can do, at the
    price of a dense 2n × 2n matrix per curve): circle → ellipse for H² and for BV² at the
    continuation's start and its default final ε, and BV² on the articulated arm, whose
    corners move. With the sliding end (the default), circle → ellipse in the optimiser's
    variables: the interior curves, the end's arc-length positions, and both.
    """
    import jax
    import jax.numpy as jnp

    from solver_core import GeodesicSolver, SolverOptions
    from solver_core._energies import path_energy_jax
    from solver_core._objective import free_and_path
    from solver_core._objective import objective as stage_objective

    print("\n## Conditioning at the solution (6 x 64)\n")
    print("| pair | metric (ends fixed) | ε | iterations | optimiser's variables | blocks scaled |")
    print("|---|---|---|---|---|---|")
    steps, points = 6, 64

    def condition(hessian: np.ndarray) -> float:
        eigenvalues = np.linalg.eigvalsh(hessian)
        return float(eigenvalues.max() / eigenvalues.min())

    def inverse_square_root(block: np.ndarray) -> np.ndarray:
        values, vectors = np.linalg.eigh(block)
        return (vectors * values**-0.5) @ vectors.T

    rows = []
    # The articulated pair too: what a per-curve change of variables could do with corners.
    cases = (
        ("circle-ellipse", "h2", None),
        ("circle-ellipse", "bv2", 1e-2),
        ("circle-ellipse", "bv2", 1e-3),
        ("articulated", "bv2", 1e-3),
    )
    for pair, metric, eps in cases:
        source, target = (make() for make in _shapes.PAIRS[pair])
        options = {"eps": eps} if eps is not None else {}
        solver = GeodesicSolver(
            SolverOptions.create(
                metric=metric, steps=steps, points=points, slide_end=False,
                max_iterations=4000, relax_iterations=300, **options,
            )
        )  # fmt: skip
        state = solver.init(source, target)
        while not solver.terminate(state):
            state = solver.step(state)
        data, interior = state.data, (steps - 2) * points * 2
        objective = functools.partial(
            stage_objective, metric=metric, rule="midpoint", kind="currents"
        )

        def flat(x, objective=objective, shape=state.variables.shape, data=data):
            return objective(x.reshape(shape), data)

        in_variables = jax.hessian(flat)(state.variables.ravel())
        # The end slot is ignored once the end is fixed: the interior curves alone.
        in_variables = np.asarray(in_variables)[:interior, :interior]
        _, path = (np.asarray(x) for x in free_and_path(state.variables, data))
        ends = jnp.asarray(path[:1]), jnp.asarray(path[-1:])

        def energy(curves, ends=ends, data=data, metric=metric):
            inner = curves.reshape(steps - 2, points, 2)
            whole = jnp.concatenate([ends[0], inner, ends[1]])
            return path_energy_jax(whole, metric, data.weights, data.eps, "midpoint")

        in_coordinates = np.asarray(jax.hessian(energy)(jnp.asarray(path[1:-1].ravel())))
        block = 2 * points
        scale = np.zeros_like(in_coordinates)
        for start in range(0, interior, block):
            own = slice(start, start + block)
            scale[own, own] = inverse_square_root(in_coordinates[own, own])
        row = {
            "pair": pair,
            "metric": metric,
            "eps": eps,
            "iterations": state.iterations,
            "optimiser_variables": condition(in_variables),
            "block_jacobi": condition(scale @ in_coordinates @ scale),
        }
        rows.append(row)
        print(
            f"| {pair} | {metric} | {'—' if eps is None else f'{eps:g}'} | {row['iterations']} | "
            f"{row['optimiser_variables']:.3g} | {row['block_jacobi']:.3g} |"
        )

    # With the sliding end (the default): the end slot holds the end's arc-length positions
    # (its first column; the second is unused), with a change of variables of its own.
    source, target = (make() for make in _shapes.PAIRS["circle-ellipse"])
    print("\n| metric (sliding end) | iterations | interior curves | end positions | all |")
    print("|---|---|---|---|---|")
    sliding = []
    for metric in ("h2", "bv2"):
        solver = GeodesicSolver(
            SolverOptions.create(metric=metric, steps=steps, points=points, max_iterations=4000)
        )
        state = solver.init(source, target)
        while not solver.terminate(state):
            state = solver.step(state)
        objective = functools.partial(
            stage_objective, metric=metric, rule="midpoint", kind="currents"
        )

        def flat(x, objective=objective, shape=state.variables.shape, data=state.data):
            return objective(x.reshape(shape), data)

        hessian = np.asarray(jax.hessian(flat)(state.variables.ravel()))
        interior = np.arange((steps - 2) * points * 2)
        positions = interior[-1] + 1 + 2 * np.arange(points)
        both = np.concatenate([interior, positions])
        row = {
            "metric": metric,
            "iterations": state.iterations,
            "interior": condition(hessian[np.ix_(interior, interior)]),
            "end_positions": condition(hessian[np.ix_(positions, positions)]),
            "all": condition(hessian[np.ix_(both, both)]),
        }
        sliding.append(row)
        print(
            f"| {metric} | {row['iterations']} | {row['interior']:.3g} | "
            f"{row['end_positions']:.3g} | {row['all']:.3g} |"
        )
    return {"rows": rows, "sliding": sliding}


def _slide_balance() -> dict:
    """The sliding end's balance against the interior (docs/method.md, "The slide balance"):
    off, and the end's factor at shares of its measured value, on six suite pairs of
    different kinds (two whose geodesic crosses: E → F, K → X), at 10 × 256, one warm solve
    each after a warm-up of the same pair. The share is the solver's constant, set here for
    the measurement."""
    from solver_core import _solver, geodesic

    sys.path.insert(0, str(Path(__file__).parent))
    from suite import SUITE

    print("\n## Slide balance (10 x 256, one warm solve each)\n")
    print("| pair | metric | balance | iterations | energy | status | seconds |")
    print("|---|---|---|---|---|---|---|")
    shares = (None, 0.2, 1 / 3, 0.5, 1.0)
    chosen = dict(_solver.BALANCE_SHARE)
    rows = []
    try:
        for pair in ("L-T", "U-V", "V-W", "circle-star", "E-F", "K-X"):
            source, target = (make() for make in SUITE[pair])
            for metric in ("bv2", "h2"):
                geodesic(source, target, metric=metric, max_iterations=50)
                for share in shares:
                    options = {"balance_slide": share is not None}
                    if share is not None:
                        _solver.BALANCE_SHARE[metric] = share
                    started = time.perf_counter()
                    result = geodesic(source, target, metric=metric, **options)
                    seconds = time.perf_counter() - started
                    label = "off" if share is None else f"{share:.2g}"
                    if share == chosen[metric]:
                        label += " (default)"
                    row = {"pair": pair, "metric": metric, "share": share,
                           "iterations": result.iterations, "energy": result.energy,
                           "status": str(result.status), "seconds": seconds}  # fmt: skip
                    rows.append(row)
                    print(
                        f"| {pair} | {metric} | {label} | {result.iterations} | "
                        f"{result.energy:.6g} | {result.status} | {seconds:.1f} |"
                    )
    finally:
        _solver.BALANCE_SHARE.update(chosen)
    return {"rows": rows}


def _quality(solved: dict) -> dict:
    """The figures docs/method.md quotes: symmetry, rotation invariance, BV² against H²."""
    from solver_core import geodesic
    from solver_core._curves import distance_to_polygon, rotate, turning_concentration

    report: dict = {}
    print("\n## Symmetry d(a, b) against d(b, a) (circle-ellipse variant, 10 x 256)\n")
    print("| metric | slide_end | d(a, b) | d(b, a) | relative difference |")
    print("|---|---|---|---|---|")
    a = _shapes.circle(200)
    b = _shapes.ellipse(200, 1.5, 0.5, centre=(0.3, 0.1))
    for metric in ("bv2", "h2"):
        for slide in (True, False):
            forward = geodesic(a, b, metric=metric, slide_end=slide).length
            backward = geodesic(b, a, metric=metric, slide_end=slide).length
            gap = abs(forward - backward) / min(forward, backward)
            report[f"symmetry_{metric}_slide_{slide}"] = {
                "forward": forward,
                "backward": backward,
                "relative": gap,
            }
            print(f"| {metric} | {slide} | {forward:.4f} | {backward:.4f} | {100 * gap:.1f}% |")
    small = {"metric": "h2", "steps": 8, "points": 128}

    print("\n## Rotation, scale and translation of both inputs (H², 8 x 128)\n")
    angle, scale, shift = 0.8, 3.5, np.array([10.0, -4.0])

    def move(x):
        return scale * rotate(x, angle) + shift

    def deviation(path, reference):
        return max(
            distance_to_polygon(m, b).max() for m, b in zip(path, reference, strict=True)
        ) / (2.0 * scale)

    ellipse = _shapes.ellipse(200, 1.4, 0.6)
    pairs = {
        # Mirror-symmetric: two mirror-image geodesics of the same length exist.
        "square-ellipse": (_shapes.square(2.0), ellipse),
        # No symmetry (the test's pair): one geodesic.
        "square-tilted-ellipse": (
            _shapes.square(2.0),
            rotate(ellipse, 0.3) + np.array([0.25, 0.1]),
        ),
    }
    print(
        "| pair | largest distance of a moved in-between (% of size) | from the mirror image "
        "| lengths |"
    )
    print("|---|---|---|---|")
    for name, (source, target) in pairs.items():
        base = geodesic(source, target, **small)
        moved = geodesic(move(source), move(target), **small)
        plain = deviation(moved.path, move(base.path))
        mirrored = deviation(moved.path, move(base.path * np.array([1.0, -1.0])))
        report.setdefault("rotation_shape_deviation", {})[name] = {
            "deviation": plain,
            "from_mirror": mirrored,
            "lengths": [base.length, moved.length],
        }
        print(
            f"| {name} | {100 * plain:.2f}% | {100 * mirrored:.2f}% | {base.length:.4f} and "
            f"{moved.length:.4f} |"
        )

    print("\n## BV² against H² on the articulated arm (10 x 256, from the warm solves)\n")
    print(
        "| metric | turning at the 6 sharpest vertices (in-betweens) | largest in-between "
        "/ largest end (diameter) |"
    )
    print("|---|---|---|")
    for metric in ("bv2", "h2"):
        path = solved["articulated", metric].path
        shares = [turning_concentration(curve, corners=6) for curve in path[1:-1]]
        sizes = np.ptp(path, axis=1).max(axis=1)
        inflation = float(sizes[1:-1].max() / max(sizes[0], sizes[-1]))
        report[f"articulated_{metric}"] = {
            "turning_share_min": min(shares),
            "turning_share_max": max(shares),
            "inflation": inflation,
        }
        print(f"| {metric} | {100 * min(shares):.0f}–{100 * max(shares):.0f}% | {inflation:.2f} |")
    return report


def _choices() -> dict:
    """The solver's own decisions (docs/method.md), each against its alternative."""
    from solver_core import geodesic

    print("\n## Decisions, each against its alternative (10 x 256, one warm solve each)\n")
    print(
        "| pair | metric | setting | seconds | energy | initial energy | iterations | converged |"
    )
    print("|---|---|---|---|---|---|---|---|")
    settings = {
        "defaults": {},
        'match="correlation"': {"match": "correlation"},
        "slide_end=False": {"slide_end": False},
        # The relaxed BV² continuation run down to the last ε before the exact ends.
        "relaxed down to the last ε (eps=1e-3)": {"relax_to_final_eps": True, "eps": 1e-3},
        # A smaller final ε: a continuation of two stages (BV² only).
        "eps=1e-3": {"eps": 1e-3},
        "eps=3e-3": {"eps": 3e-3},
        "second_start=True": {"second_start": True},
        "max_iterations=3000": {"max_iterations": 3000},
        # Both warm-start stages cut to one iteration: the slide starts from the linear path.
        "relax_iterations=1": {"relax_iterations": 1},
    }
    rows = []
    for pair in ("circle-ellipse", "articulated"):
        source, target = (make() for make in _shapes.PAIRS[pair])
        for metric in ("bv2", "h2"):
            # Compile first (a few iterations of the same programs), so that the first row
            # times a warm solve when this section runs alone.
            geodesic(source, target, metric=metric, max_iterations=2, relax_iterations=1)
            for label, options in settings.items():
                if "eps" in options and metric != "bv2":
                    continue  # H² has no ε
                result = geodesic(source, target, metric=metric, **options)
                rows.append(
                    {
                        "pair": pair,
                        "metric": metric,
                        "setting": label,
                        "seconds": result.seconds,
                        "energy": result.energy,
                        "initial_energy": result.initial_energy,
                        "iterations": result.iterations,
                        "converged": result.converged,
                    }
                )
                print(
                    f"| {pair} | {metric} | {label} | {result.seconds:.3f} | {result.energy:.4f} | "
                    f"{result.initial_energy:.4f} | {result.iterations} | {result.converged} |"
                )
    return {"rows": rows}


def _relaxed_problem(quick: bool = False) -> dict:
    """The paper's own problem (``exact_ends=False``), with and without the end stiffening
    (the option ``end_stiffening``: on or off whatever the metric)."""
    from solver_core import geodesic

    print("\n## The relaxed problem, exact_ends=False (10 x 256, one solve each)\n")
    print("| pair | init | metric | end stiffening | distance | energy | iterations | crossings |")
    print("|---|---|---|---|---|---|---|---|")
    rows = []
    cases = [
        ("circle-ellipse", "linear"),
        ("circle-ellipse", "constant"),
        ("articulated", "linear"),
    ]
    if quick:
        cases = cases[:1]
    for pair, init in cases:
        source, target = (make() for make in _shapes.PAIRS[pair])
        for metric in ("bv2", "h2"):
            for on in (True, False):
                result = geodesic(
                    source, target, metric=metric, init=init, exact_ends=False,
                    end_stiffening="on" if on else "off",
                )  # fmt: skip
                default = on == (metric == "bv2")
                label = ("on" if on else "off") + (" (default)" if default else "")
                crossings = int(np.sum(result.crossings))
                rows.append(
                    {
                        "pair": pair,
                        "init": init,
                        "metric": metric,
                        "stiffening": on,
                        "default": default,
                        "length": result.length,
                        "energy": result.energy,
                        "iterations": result.iterations,
                        "crossings": crossings,
                    }
                )
                print(
                    f"| {pair} | {init} | {metric} | {label} | {result.length:.4f} | "
                    f"{result.energy:.4f} | {result.iterations} | {crossings} |"
                )
    return {"rows": rows}


def _stage_times(repeats: int) -> dict:
    """Where a warm solve's time goes: each stage's seconds and iterations (median)."""
    from solver_core import GeodesicSolver, SolverOptions

    print("\n## Time per stage of a warm solve (10 x 256, median of the repeats)\n")
    print("| pair | metric | stage | seconds | iterations | ms per iteration |")
    print("|---|---|---|---|---|---|")
    rows = []
    # S → Z's geodesic crosses itself: its solve shows the self-avoiding ("untangle") stages.
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from suite import SUITE

    pairs = {**_shapes.PAIRS, "S-Z": SUITE["S-Z"]}
    cases = (
        ("circle-ellipse", "bv2"),
        ("circle-ellipse", "h2"),
        ("articulated", "bv2"),
        ("S-Z", "bv2"),
    )
    for pair, metric in cases:
        source, target = (make() for make in pairs[pair])
        solver = GeodesicSolver(SolverOptions.create(metric=metric))
        runs = []
        for _ in range(repeats + 1):  # the first compiles
            times: dict[str, list[float]] = {}
            start = time.perf_counter()
            state = solver.init(source, target)
            times["set-up"] = [time.perf_counter() - start, 0]
            while not solver.terminate(state):
                # A stage's last chunk also makes the next stage ready: counted to its own.
                name, before = state.stages[state.stage_index].name, state.iterations
                start = time.perf_counter()
                state = solver.step(state)
                entry = times.setdefault(name, [0.0, 0])
                entry[0] += time.perf_counter() - start
                entry[1] += state.iterations - before
            start = time.perf_counter()
            solver.postprocess(state)
            times["result"] = [time.perf_counter() - start, 0]
            runs.append(times)
        for name in runs[-1]:
            seconds = statistics.median(run[name][0] for run in runs[1:])
            iterations = runs[-1][name][1]
            per = f"{1e3 * seconds / iterations:.2f}" if iterations else "—"
            rows.append({"pair": pair, "metric": metric, "stage": name, "seconds": seconds,
                         "iterations": iterations})  # fmt: skip
            print(f"| {pair} | {metric} | {name} | {seconds:.3f} | {iterations} | {per} |")
    return {"rows": rows}


def _optimiser_overhead(repeats: int) -> dict:
    """Milliseconds per iteration of L-BFGS itself, at the solver's size.

    The objective is a diagonal quadratic of 9 × 256 × 2 variables (the free curves of a
    10 × 256 solve), whose value and gradient cost microseconds: what is left is the
    optimiser (its direction from the memory, the zoom line search). Optax's L-BFGS (its
    two-loop recursion) over the shape the solver keeps its variables in and over the flat
    vector it hands the optimiser, at two memories, and the solver's own (the compact form,
    ``solver_core._lbfgs``) on the flat vector.
    """
    import jax
    import jax.numpy as jnp
    import optax

    from solver_core._jit import enable_x64
    from solver_core._lbfgs import lbfgs

    enable_x64()
    print("\n## Optimiser overhead: L-BFGS on a trivial objective of 9 x 256 x 2 variables\n")
    print("| L-BFGS | memory | variables | ms per iteration |")
    print("|---|---|---|---|")
    size, iterations = 9 * 256 * 2, 50

    def quadratic(variables, data):
        return 0.5 * jnp.sum(data * variables * variables)

    cases = (
        ("Optax, two loops", 30, (9, 256, 2)),
        ("Optax, two loops", 30, (size,)),
        ("Optax, two loops", 10, (size,)),
        ("compact form (the solver's)", 30, (size,)),
    )
    loops = []
    for name, memory, shape in cases:
        optimiser = lbfgs(memory) if name.startswith("compact") else optax.lbfgs(memory_size=memory)
        value_and_grad = optax.value_and_grad_from_state(quadratic)
        curvature = jnp.linspace(1.0, 100.0, size).reshape(shape)

        def iterate(_, carry, optimiser=optimiser, value_and_grad=value_and_grad, data=curvature):
            variables, state = carry
            value, grad = value_and_grad(variables, data, state=state)
            updates, state = optimiser.update(
                grad, state, variables, value=value, grad=grad, value_fn=quadratic, data=data
            )
            return optax.apply_updates(variables, updates), state

        loop = jax.jit(
            lambda carry, iterate=iterate: jax.lax.fori_loop(0, iterations, iterate, carry)
        )
        start = jnp.ones(shape)
        carry = jax.block_until_ready(loop((start, optimiser.init(start))))  # compile, fill memory
        loops.append(lambda loop=loop, carry=carry: jax.block_until_ready(loop(carry)))
    rows = []
    medians = _interleaved_medians(loops, max(repeats, 5))
    for (name, memory, shape), seconds in zip(cases, medians, strict=True):
        milliseconds = 1e3 * seconds / iterations
        label = "flat" if len(shape) == 1 else " x ".join(map(str, shape))
        rows.append(
            {"lbfgs": name, "memory": memory, "variables": label, "ms_per_iteration": milliseconds}
        )
        print(f"| {name} | {memory} | {label} | {milliseconds:.3f} |")
    return {"rows": rows, "inner_products": _inner_product_cost(repeats)}


def _inner_product_cost(repeats: int) -> list[dict]:
    """Microseconds per step of a loop over 9 × 256 × 2 numbers, by how it takes a product.

    Each of L-BFGS's two loops runs one step per memory pair: an inner product of the
    gradient with a stored vector and an update of the gradient along another. The rows
    time a loop step with the update alone, with an inner product summed by XLA's fused
    multiply-and-sum, and with it taken as Optax takes it (``optax.tree.vdot``: a ``dot``
    operation), so their differences are what one inner product costs each way.
    """
    import jax
    import jax.numpy as jnp
    import optax

    print("\n## One step of a loop over 9 x 256 x 2 numbers (microseconds per step)\n")
    print("| step | microseconds |")
    print("|---|---|")
    size, steps = 9 * 256 * 2, 2000
    stored = jnp.linspace(-1.0, 1.0, size)
    cases = {
        "update only": lambda vector: 0.999 * vector + 1e-3 * stored,
        "update with a fused multiply-and-sum": lambda vector: (
            vector - 1e-3 * jnp.sum(stored * vector) * stored
        ),
        "update with optax.tree.vdot": lambda vector: (
            vector - 1e-3 * optax.tree.vdot(stored, vector) * stored
        ),
    }
    loops = []
    for step in cases.values():
        loop = jax.jit(
            lambda vector, step=step: jax.lax.fori_loop(0, steps, lambda _, v: step(v), vector)
        )
        start = jnp.ones(size)
        jax.block_until_ready(loop(start))  # compile
        loops.append(lambda loop=loop, start=start: jax.block_until_ready(loop(start)))
    rows = []
    for label, seconds in zip(cases, _interleaved_medians(loops, max(repeats, 7)), strict=True):
        microseconds = 1e6 * seconds / steps
        rows.append({"step": label, "microseconds": microseconds})
        print(f"| {label} | {microseconds:.2f} |")
    return rows


# The sections of `python -m solver_core bench`, in the order they run and print, each with
# its key in the JSON report; `--only` picks some of them (docs/benchmarks.md lists them).
_REPORT_KEYS = {
    "warm": "warm",
    "evaluation": "evaluation_ms",
    "avoidance": "avoidance_ms",
    "batched": "batched_ms",
    "optimiser": "optimiser_ms",
    "stages": "stages",
    "preconditioner": "preconditioner",
    "conditioning": "conditioning",
    "quality": "quality",
    "decisions": "choices",
    "balance": "slide_balance",
    "relaxed": "relaxed_problem",
    "gd": "gd_vs_lbfgs",
    "first-call": "first_call",
    "machines": "machines",
    "scaling": "scaling",
}
SECTIONS = tuple(_REPORT_KEYS)


def run(repeats: int = 5, quick: bool = False, only: tuple[str, ...] | None = None) -> dict:
    """Run the benchmarks (all, or the sections named in ``only``) and return the numbers,
    also printed as Markdown tables. "quality" reads the warm solves, so it runs them too."""
    chosen = SECTIONS if only is None else tuple(only)
    unknown = [name for name in chosen if name not in SECTIONS]
    if unknown:
        raise ValueError(f"unknown benchmark section {unknown}; choose from {', '.join(SECTIONS)}")
    report: dict = {"repeats": repeats}
    solved = None
    if "warm" in chosen or "quality" in chosen:
        report["warm"], solved = _warm_solves(repeats)
    sections = {
        "evaluation": lambda: _evaluation_cost(repeats),
        "avoidance": lambda: _avoidance_cost(repeats),
        "batched": lambda: _batched_cost(repeats),
        "optimiser": lambda: _optimiser_overhead(repeats),
        "stages": lambda: _stage_times(min(repeats, 3)),
        "preconditioner": _preconditioner_effect,
        "conditioning": _conditioning,
        "quality": lambda: _quality(solved),
        "decisions": _choices,
        "balance": _slide_balance,
        "relaxed": lambda: _relaxed_problem(quick),
        "gd": lambda: _gradient_descent(repeats, quick),
        "first-call": _first_call,
        "machines": _machines,
        "scaling": lambda: _scaling(quick),
    }
    for name in SECTIONS[1:]:  # "warm" ran above
        if name in chosen:
            report[_REPORT_KEYS[name]] = sections[name]()
    return report


def _warm_solves(repeats: int) -> tuple[list[dict], dict]:
    print(f"## Warm solves at 10 x 256 (median of {repeats})\n")
    print("| pair | metric | seconds | iterations | energy | converged |")
    print("|---|---|---|---|---|---|")
    warm, solved = [], {}
    for pair in ("circle-ellipse", "articulated"):
        for metric in ("bv2", "h2"):
            seconds, result = _median_solve(pair, repeats, metric=metric)
            solved[pair, metric] = result
            row = {
                "pair": pair,
                "metric": metric,
                "seconds": seconds,
                "iterations": result.iterations,
                "energy": result.energy,
                "converged": result.converged,
            }
            warm.append(row)
            print(
                f"| {pair} | {metric} | {seconds:.3f} | {result.iterations} | "
                f"{result.energy:.4f} | {result.converged} |"
            )
    return warm, solved


def _gradient_descent(repeats: int, quick: bool) -> dict:
    print("\n## The paper's gradient descent against L-BFGS (H², circle-ellipse, 10 x 64)\n")
    small = {"metric": "h2", "points": 64}
    lbfgs_seconds, lbfgs = _median_solve("circle-ellipse", repeats, **small)
    gd_limit = 500 if quick else 3000
    gd_seconds, gd = _median_solve(
        "circle-ellipse",
        1,
        method="gd",
        max_iterations=gd_limit,
        relax_iterations=gd_limit,
        **small,
    )
    print("| method | seconds | iterations | energy |")
    print("|---|---|---|---|")
    print(f"| L-BFGS | {lbfgs_seconds:.3f} | {lbfgs.iterations} | {lbfgs.energy:.5f} |")
    print(f"| gradient descent | {gd_seconds:.3f} | {gd.iterations} | {gd.energy:.5f} |")
    return {
        "lbfgs": {"seconds": lbfgs_seconds, "iterations": lbfgs.iterations, "energy": lbfgs.energy},
        "gd": {"seconds": gd_seconds, "iterations": gd.iterations, "energy": gd.energy},
    }


def _first_call(repeats: int = 3) -> dict:
    """A first solve in a fresh process against the warm solve that follows it there: with
    the iteration loops compiled ahead (the default) and without (``compile_ahead=False``,
    the baseline, run alternately with it) and ahead on one worker instead of two, for a
    smooth pair and for one that runs the self-avoiding stages too; with the persistent
    compilation cache warm; and a first solve of another size in a process that has
    compiled one. Medians of ``repeats`` processes."""
    print(f"\n## First call in a fresh process, 10 x 256 (median of {repeats} processes)\n")
    other = {"steps": 12, "points": 200}
    rows: dict[str, list] = {}

    def measure(label, pair, options, cache=None, later=None, ahead_workers=None):
        row = _child(
            pair, options, cache=cache, later=later or [options], ahead_workers=ahead_workers
        )
        if later:  # a first solve of another size, after one of the default size
            row = {**row, "solve": row["later"][0], "later": row["later"][1:]}
        rows.setdefault(label, []).append(row)

    for _ in range(repeats):
        for ahead in (False, True):
            name = "ahead" if ahead else "not ahead"
            for pair in ("circle-ellipse", "articulated"):
                options = {"metric": "bv2", "compile_ahead": ahead}
                measure(f"{pair} | {name} | none", pair, options)
                if ahead:  # the programs sent ahead queued on one worker instead of two
                    measure(f"{pair} | ahead, one worker | none", pair, options, ahead_workers=1)
            options = {"metric": "bv2", "compile_ahead": ahead}
            bigger = {**options, **other}
            measure(f"circle-ellipse, then 12 x 200 | {name} | none", "circle-ellipse",
                    options, later=[bigger, bigger])  # fmt: skip
        with tempfile.TemporaryDirectory() as cache:
            _child("circle-ellipse", {"metric": "bv2"}, cache=cache)  # fills the cache
            measure("circle-ellipse | ahead | persistent, warm", "circle-ellipse",
                    {"metric": "bv2"}, cache=cache)  # fmt: skip
    print("| pair | iteration loops | compilation cache | first solve (s) | warm solve (s) |"
          " first minus warm (s) |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    report = {}
    for label, runs in rows.items():
        first = statistics.median(run["solve"] for run in runs)
        warm = statistics.median(run["later"][0] for run in runs)
        overhead = statistics.median(run["solve"] - run["later"][0] for run in runs)
        report[label] = {"first": first, "warm": warm, "overhead": overhead, "runs": runs}
        print(f"| {label} | {first:.2f} | {warm:.2f} | {overhead:.2f} |")
    return report


_OTHER_CPU_CHILD = textwrap.dedent(
    """
    import json, sys
    from solver_core import _shapes, geodesic
    config = json.loads(sys.argv[1])
    source, target = (make() for make in _shapes.PAIRS[config["pair"]])
    result = geodesic(source, target, **config["options"])
    print(json.dumps({"path": result.path.tolist(), "status": str(result.status)}))
    """
)


def _machines() -> dict:
    """The same solve here and in a process whose XLA may use SSE4.2 alone (another CPU's
    vector code, so other last-bit rounding): how far apart the two morphs end."""
    import os

    from solver_core import geodesic

    print("\n## The same morph on another CPU's vector code (XLA limited to SSE4.2)\n")
    print("| pair | metric | size | status here, there | largest vertex distance / size |")
    print("|---|---|---|---|---|")
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "XLA_FLAGS": "--xla_cpu_max_isa=SSE4_2"}
    rows = []
    for pair, metric, steps, points in (
        ("circle-ellipse", "bv2", 10, 256),
        ("articulated", "bv2", 10, 256),
        ("articulated", "h2", 10, 256),
        ("star-blob", "bv2", 9, 96),
    ):
        options = {"metric": metric, "steps": steps, "points": points}
        source, target = (make() for make in _shapes.PAIRS[pair])
        here = geodesic(source, target, **options)
        config = json.dumps({"pair": pair, "options": options})
        output = subprocess.run(
            [sys.executable, "-c", _OTHER_CPU_CHILD, config],
            cwd=root, env=env, capture_output=True, text=True, check=True,
        ).stdout  # fmt: skip
        there = json.loads(output.strip().splitlines()[-1])
        path = np.asarray(there["path"])
        ends = np.concatenate([here.path[0], here.path[-1]])
        size = float(np.ptp(ends, axis=0).max())
        apart = float(np.linalg.norm(path - here.path, axis=-1).max() / size)
        rows.append(
            {"pair": pair, "metric": metric, "steps": steps, "points": points,
             "status": [str(here.status), there["status"]], "apart": apart}
        )  # fmt: skip
        print(
            f"| {pair} | {metric} | {steps} x {points} | {here.status}, {there['status']} | "
            f"{apart:.4%} |"
        )
    return {"rows": rows}


def _scaling(quick: bool = False) -> list[dict]:
    """Solve time (compilation included) and peak memory for N in {10, 32}, n up to 4096."""
    print("\n## Scaling: 20 iterations per stage, in a fresh process each\n")
    print("| N | n | solve incl. compile (s) | iterations | peak memory (MiB) |")
    print("|---|---|---|---|---|")
    scaling = []
    sizes = (64, 256) if quick else (64, 256, 1024, 4096)
    for steps in (10, 32):
        for points in sizes:
            row = _child(
                "circle-ellipse",
                {
                    "metric": "h2",
                    "steps": steps,
                    "points": points,
                    "max_iterations": 20,
                    "relax_iterations": 20,
                },
            )
            row.update(steps=steps, points=points)
            scaling.append(row)
            print(
                f"| {steps} | {points} | {row['solve']:.2f} | {row['iterations']} | "
                f"{row['peak_mib']:.0f} |"
            )
    return scaling
