# SPDX-License-Identifier: GPL-3.0-or-later
r"""The geodesic solver (the paper's §4; docs/method.md, "Optimisation") as a step machine,
and :func:`geodesic`.

The problem is

.. math::
    \min_{Γ_2 … Γ_N}\; w_H\, H(Γ_N, γ_1) + E_ε(Γ), \qquad Γ_1 = γ_0,

solved in *stages*: for BV² a continuation in ε (each stage warm-starts the next), for H²
one stage; then, with ``exact_ends``, the end is moved onto the target and the energy
re-minimised with both ends fixed (for BV² at the continuation's last ε, see
:func:`_stages`). Each stage runs Optax's L-BFGS (or the paper's gradient
descent) inside a jitted ``while_loop`` of at most ``chunk`` iterations, so the host can
report progress and cancel between chunks without paying Python overhead per iteration.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import math
import os
import re
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import jax
import jax.export
import jax.numpy as jnp
import jaxlib.version
import numpy as np
import optax
import optax.tree_utils as otu

from . import _curves
from ._energies import fidelity_jax, kernel_inner, path_energy_jax, step_speeds
from ._errors import InputError
from ._options import SolverOptions
from ._result import GeodesicResult, Progress

ProgressCallback = Callable[[Progress], object]


def _enable_x64() -> None:
    # The solver's tolerances assume float64; set at entry, never at import.
    if not jax.config.read("jax_enable_x64"):
        jax.config.update("jax_enable_x64", True)


# --------------------------------------------------------------------------------------
# The objective and the jitted chunk runners.


# Numeric inputs of the objective, as a dict of arrays: all traced, so changing a weight,
# ε or the fixed end never recompiles.
_Data = dict


def _f64(value: object) -> jax.Array:
    """A float64 array with a fixed ("strong") dtype.

    ``jnp.asarray(0.5)`` is weakly typed while ``jnp.asarray(np.float64(0.5))`` is not, and
    jit compiles separately for each: every array the jitted runners see goes through here
    (or is a NumPy float64, strongly typed too: the per-chunk scalars of ``step``), so a solve
    compiles each runner once.
    """
    return jnp.asarray(np.asarray(value, dtype=np.float64))


def _assemble_path(free: jax.Array, data: _Data) -> jax.Array:
    """The full path from the free curves ``Γ_2 … Γ_N`` and the end mode of the stage.

    The last slot holds the end curve itself (relaxed stages), is ignored in favour of
    ``fixed_end`` (exact ends, fixed), or holds the end's arc-length positions along the
    target polygon in its first column (exact ends, sliding): then the end lies on the
    target by construction while its parametrisation is optimised, except at the points
    pinned to the target's corners.
    """
    slot = free[-1]
    pinned = data["corner_mask"]
    positions = (1.0 - pinned) * slot[:, 0] + pinned * data["corner_positions"]
    knots, polygon = data["end_knots"], data["end_polygon"]
    s = jnp.mod(positions, knots[-1])
    slid = jnp.stack([jnp.interp(s, knots, polygon[:, 0]), jnp.interp(s, knots, polygon[:, 1])], -1)
    fixed = 1.0 - data["end_free"] - data["end_slide"]
    end = data["end_free"] * slot + data["end_slide"] * slid + fixed * data["fixed_end"]
    return jnp.concatenate([data["start"][None], free[:-1], end[None]])


def _precondition(variables: jax.Array, data: _Data) -> jax.Array:
    """The free curves from the optimiser's variables: ``free = A^{-1/2} (T_ω^{-1/2} ⊗ I) y``.

    ``T_ω`` is the energy's coupling in time (a second difference), per Fourier mode ``ω``
    along the curves (the relaxed problem's end fidelity stiffens the end's smoothest
    modes), and ``A`` block-diagonal, one circulant model per curve of its coupling along
    the curve, at that curve's edge length (see :func:`_preconditioner`). In these
    variables the Hessian is close to a multiple of the identity, so L-BFGS needs tens of
    iterations where it needed thousands: the raw problem's condition number grows like
    ``n⁴``.

    While the end slides, its slot holds arc-length positions (first column) and has a
    change of variables of its own, ``end_matrix`` (see ``GeodesicSolver._fit_slide``).
    """
    n = variables.shape[-2]
    # The coupling in time is per Fourier mode: in relaxed stages the end fidelity stiffens
    # the end curve's smoothest modes (see _preconditioner).
    spectrum = _mix_in_time(
        jnp.fft.rfft(variables, axis=-2), data["time_scale_low"], data["time_scale"], jnp
    )
    free = jnp.fft.irfft(spectrum * data["space_scale"][:, :, None], n=n, axis=-2)
    end_scale = data["end_matrix"]  # a matrix, or a vector (diagonal) for long curves (static)
    # While sliding, the end slot is decoupled in time: its variables are its own.
    if end_scale.ndim == 2:
        positions = end_scale @ variables[-1][:, 0]
    else:
        positions = end_scale * variables[-1][:, 0]
    slid = jnp.stack([positions, jnp.zeros_like(positions)], axis=-1)
    end = data["end_slide"] * slid + (1.0 - data["end_slide"]) * free[-1]
    return free.at[-1].set(end)


class _PersistentJit:
    """``jax.jit(function)`` that keeps its traced program on disk beside JAX's cache.

    JAX's persistent compilation cache keys compiled code by the lowered program, so a fresh process
    still traces and lowers every function to look it up, most of it the iteration loop
    (docs/method.md, "Compilation"). While a cache directory is set
    (:func:`enable_compilation_cache`, or JAX's own option), each program is exported once with
    ``jax.export`` (its lowered StableHLO, serialised) into ``curve_morph/`` in that directory,
    under a key of everything the trace depends on (:func:`_export_key`). A later process
    deserialises it and goes straight to the cached compilation. Without a cache directory it is
    plain ``jax.jit``; so it is for a program that cannot be loaded, saved or run from disk (its
    file is removed, and the plain function runs for the rest of the process).

    ``config`` is what the function closes over; by default its closure's values and its
    defaults, when they are all plain settings (strings, numbers, tuples of them), else the
    function is never kept on disk. Module constants changed at run time are not seen: keep
    them constant. ``outputs(args)``, for a function whose arguments or results hold pytree
    nodes that ``jax.export`` cannot serialise (Optax's states), gives a pytree with the
    structure of ``function(*args)``'s result; the program is then exported on flat lists
    of arrays.
    """

    def __init__(self, function, config=None, outputs=None, compiler_options=None) -> None:
        self._function = function
        self._options = compiler_options
        self._jitted = self._jit(function)
        self._config = _closure_settings(function) if config is None else config
        self._code = _code_digest(function.__code__)
        self._outputs = outputs
        # A file name: "_runners.<locals>.run_chunk" -> "runners_run_chunk".
        qualname = function.__qualname__.replace(".<locals>", "")
        self._name = re.sub(r"\W+", "_", qualname).strip("_")
        self._calls: dict[str, Callable | None] = {}  # None: run the plain function

    def _jit(self, function):
        return jax.jit(function, compiler_options=self._options)

    def __call__(self, *args):
        directory = jax.config.jax_compilation_cache_dir
        if not directory or self._config is None or _source_digest() is None:
            return self._jitted(*args)
        leaves, tree = jax.tree.flatten(args)
        config = (self._code, self._config, self._options)
        key = _export_key(self._name, config, tree, leaves)
        if key in self._calls:
            call = self._calls[key]
            return self._jitted(*args) if call is None else self._run(call, args, leaves)
        # The source digest in the name: a new version of the package prunes the old files.
        version = str(_source_digest())[:12]
        path = Path(directory) / "curve_morph" / f"{self._name}-{version}-{key}.jaxexport"
        try:
            call = self._jit(self._exported(path, args).call)
            results = self._run(call, args, leaves)
        except Exception:  # a program from disk must never cost a solve: run the plain one
            with contextlib.suppress(OSError):
                path.unlink(missing_ok=True)
            self._calls[key] = None
            return self._jitted(*args)
        self._calls[key] = call
        return results

    def _run(self, call, args, leaves):
        if self._outputs is None:
            return call(*args)
        return jax.tree.unflatten(jax.tree.structure(self._outputs(args)), call(*leaves))

    def _exported(self, path: Path, args):
        try:
            return jax.export.deserialize(bytearray(path.read_bytes()))
        except Exception:  # missing, unreadable, damaged or foreign: export it anew
            pass
        if self._outputs is None:
            exported = jax.export.export(self._jitted)(*args)
        else:
            leaves, tree = jax.tree.flatten(args)
            structure = jax.tree.structure(self._outputs(args))

            def flat(*leaves):
                results = self._function(*jax.tree.unflatten(tree, leaves))
                if jax.tree.structure(results) != structure:
                    raise AssertionError(f"{self._name}: outputs() is out of date")
                return jax.tree.leaves(results)

            exported = jax.export.export(self._jit(flat))(*leaves)
        _write_whole(path, exported)
        _prune_other_versions(path)
        return exported


def _write_whole(path: Path, exported) -> None:
    """Save ``exported`` at ``path``: written to a file of its own, then renamed, so a
    process reading it never sees half a file. A cache that cannot be written costs the
    next process time, not this solve."""
    partial = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        descriptor, partial = tempfile.mkstemp(dir=path.parent, prefix=".", suffix=".tmp")
        with os.fdopen(descriptor, "wb") as file:
            file.write(exported.serialize())
        os.replace(partial, path)
    except (OSError, ImportError):  # ImportError: jax.export's flatbuffers is missing
        if partial is not None:
            with contextlib.suppress(OSError):
                os.unlink(partial)


def _prune_other_versions(path: Path) -> None:
    """Remove this program's files saved by other versions of the package (the name's second
    part is the source digest): they can never be loaded again, and the folder would grow
    with every upgrade."""
    name, version, _ = path.name.split("-", 2)
    for old in path.parent.glob(f"{name}-*.jaxexport"):
        if old.name.split("-", 2)[1] != version:
            with contextlib.suppress(OSError):
                old.unlink()


def _closure_settings(function) -> tuple | None:
    """The values ``function`` closes over, by name, and its defaults, if all are plain
    settings; else None."""
    cells = function.__closure__ or ()
    settings = tuple(
        (name, cell.cell_contents)
        for name, cell in zip(function.__code__.co_freevars, cells, strict=True)
    )
    settings += (("defaults", function.__defaults__ or ()),)
    return settings if all(_is_setting(value) for _, value in settings) else None


def _is_setting(value) -> bool:
    if isinstance(value, tuple):
        return all(_is_setting(item) for item in value)
    return value is None or isinstance(value, str | int | float | bool)


def _code_digest(code) -> str:
    """A function's own code, nested functions included (two lambdas of one scope differ)."""
    digest = hashlib.sha256(code.co_code + str(code.co_firstlineno).encode())
    for constant in code.co_consts:
        if hasattr(constant, "co_code"):
            text = _code_digest(constant)
        elif isinstance(constant, frozenset):  # its order changes with the hash seed
            text = repr(sorted(map(repr, constant)))
        else:
            text = repr(constant)
        digest.update(text.encode())
    return digest.hexdigest()


def _export_key(name: str, config: tuple, tree, leaves) -> str:
    """What a traced program depends on, hashed (see :class:`_PersistentJit`): the name,
    ``config``, the arguments' structure, shapes and dtypes, JAX's flags that change a
    trace, the versions of JAX, jaxlib, Optax and numpy, this package's source and the
    backend."""
    parts = [name, repr(config), str(tree), *(str(jax.typeof(leaf)) for leaf in leaves)]
    parts += [
        f"x64={jax.config.jax_enable_x64}",
        f"matmul={jax.config.jax_default_matmul_precision}",
        jax.__version__,
        jaxlib.version.__version__,
        optax.__version__,
        np.__version__,
        str(_source_digest()),
        jax.default_backend(),
    ]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:32]


@functools.cache
def _source_digest() -> str | None:
    """A hash of this package's Python source: any edit invalidates exported programs.
    ``None`` (nothing kept on disk) where the source is not there to read."""
    sources = sorted(Path(__file__).parent.glob("*.py"))
    if not sources:
        return None
    digest = hashlib.sha256()
    for source in sources:
        digest.update(source.name.encode() + b"\0" + source.read_bytes())
    return digest.hexdigest()


def _host_jit(function):
    """``jax.jit`` for functions run a few times per solve (set-up, stage changes, figures).

    XLA's CPU fusion emitters make faster code that takes about twice as long to compile;
    these functions run a handful of times, so the older emitters' shorter compilation is
    the better trade (docs/benchmarks.md, first call). The iteration loop keeps the
    default. The option is XLA's, checked with the pinned jaxlib. Kept on disk with the
    compilation cache, as the loop is (:class:`_PersistentJit`).
    """
    return _PersistentJit(function, compiler_options={"xla_cpu_use_fusion_emitters": False})


def _mix_in_time(spectrum, low, shared, xp):
    """``T_ω^{-1/2}`` (or its inverse) applied to each Fourier mode of ``shape=[N-1, W, 2]``.

    Only the smoothest modes (``low``, one matrix each) can differ; the rest share one.
    ``xp`` is ``jax.numpy`` or ``numpy``.
    """
    count = low.shape[0]
    smooth = xp.einsum("wij,jwc->iwc", low, spectrum[:, :count])
    fine = xp.einsum("ij,jwc->iwc", shared, spectrum[:, count:])
    return xp.concatenate([smooth, fine], axis=1)


@_host_jit
def _free_and_path(variables: jax.Array, data: _Data) -> tuple[jax.Array, jax.Array]:
    """The free curves and the full path of an iterate, for the host (one compiled call)."""
    free = _precondition(variables, data)
    return free, _assemble_path(free, data)


def _objective(variables: jax.Array, data: _Data, *, metric: str, rule: str, kind: str):
    path = _assemble_path(_precondition(variables, data), data)
    energy = path_energy_jax(path, metric, data["weights"], data["eps"], rule)

    def with_fidelity():
        return data["fidelity_weight"] * fidelity_jax(
            path[-1], data["target"], data["target_self"], data["sigma"], data["delta"], kind
        )

    # The exact-ends stage sets the weight to 0: skip the O(n²) kernel there.
    fidelity = jax.lax.cond(
        data["fidelity_weight"] > 0, with_fidelity, lambda: jnp.zeros((), path.dtype)
    )
    return energy + fidelity


@functools.cache
def _position_curvature(metric: str, rule: str):
    """Jitted band of the path energy's Hessian in the sliding end's arc-length positions.

    A point at arc length ``s`` on a segment with unit tangent ``t`` moves by ``t ds``, so
    the Hessian in positions is ``tᵢᵀ H_ij t_j`` with ``H`` the Hessian in the end's
    points. The H² energy couples points at most two apart (second differences along the
    curve), so probing every fifth point at once gives disjoint columns per product: five
    Hessian-vector products (one more per point left over when ``n`` is not a multiple of
    five, so that no colour meets itself across the closing edge) give the band exactly.
    The BV² norm is squared, and its rank-one part adds a little of every same-coloured
    point to each entry: close enough for a preconditioner (``test_preconditioner``).

    Returns ``products[c, i] = Σ_{j of colour c} tᵢᵀ H_ij t_j``; :func:`_banded_hessian`
    reads the band from it.
    """

    def curvature(path, tangents, weights, eps):
        def gradient(end):
            energy = functools.partial(path_energy_jax, metric=metric, weights=weights, eps=eps,
                                       rule=rule)  # fmt: skip
            return jax.grad(lambda end: energy(path.at[-1].set(end)))(end)

        colours = _colours(path.shape[1])
        masks = colours[None, :] == np.arange(colours.max() + 1)[:, None]
        probes = jnp.asarray(masks, path.dtype)[:, :, None] * tangents[None]
        # Central differences of the gradient, batched: a reverse-mode graph compiles in a
        # fraction of the time of forward-over-reverse products, and a preconditioner
        # needs no more than their ~1e-8 relative accuracy.
        step = 1e-5 * jnp.mean(jnp.linalg.norm(jnp.roll(path[-1], -1, 0) - path[-1], axis=-1))
        ends = path[-1][None] + step * jnp.concatenate([probes, -probes])
        gradients = jax.vmap(gradient)(ends)
        count = probes.shape[0]
        products = (gradients[:count] - gradients[count:]) / (2.0 * step)
        return jnp.sum(products * tangents[None], axis=-1)

    return _host_jit(curvature)


# The end fidelity's stiffening of the end curve is measured for its Fourier modes up to this
# one: translations and the first mode are thousands of times stiffer than the energy alone
# says; correcting finer modes too changes little, and costs probes.
_STIFF_MODES = 1


@functools.cache
def _end_stiffness(metric: str, rule: str, kind: str):
    """Jitted ``r_ω``: the end fidelity's curvature over the energy's, per smooth mode.

    Each mode ``ω ≤ _STIFF_MODES`` of a displacement of the end curve is probed along x
    and y, as a cosine and (for ``ω > 0``) a sine; the curvatures ``uᵀ H u`` of the
    weighted fidelity and of the path energy in the end curve come from central differences
    of their gradients, one probe at a time (``lax.map``: memory of one gradient). A metric
    without an order-0 weight does not see translations: like the curve model's symbol,
    the energy's curvature of mode 0 is floored at 1e-2 of mode 1's.
    """

    def stiffness(path, data):
        n = path.shape[1]
        angles = 2.0 * np.pi * np.arange(n) / n
        probes, modes = [], []
        for mode in range(_STIFF_MODES + 1):
            waves = [np.cos(mode * angles)] + ([np.sin(mode * angles)] if mode else [])
            for wave in waves:
                for axis in (0, 1):
                    probe = np.zeros((n, 2))
                    probe[:, axis] = wave
                    probes.append(probe / np.linalg.norm(probe))
                    modes.append(mode)
        probes = jnp.asarray(np.stack(probes))
        # Averages over each mode's probes.
        average = np.asarray(np.arange(_STIFF_MODES + 1)[:, None] == np.asarray(modes)[None])
        average = jnp.asarray(average / average.sum(axis=1, keepdims=True))

        def energy(end):
            full = path.at[-1].set(end)
            return path_energy_jax(full, metric, data["weights"], data["eps"], rule)

        def fidelity(end):
            return data["fidelity_weight"] * fidelity_jax(
                end, data["target"], data["target_self"], data["sigma"], data["delta"], kind
            )

        end = path[-1]
        step = 1e-5 * jnp.mean(jnp.linalg.norm(jnp.roll(end, -1, 0) - end, axis=-1))

        def curvatures(probe):
            def along(function):
                ahead = jax.grad(function)(end + step * probe)
                behind = jax.grad(function)(end - step * probe)
                return jnp.sum((ahead - behind) * probe) / (2.0 * step)

            return along(energy), along(fidelity)

        energies, fidelities = jax.lax.map(curvatures, probes)
        energies, fidelities = average @ energies, average @ fidelities
        floor = 1e-2 * energies[1] if _STIFF_MODES >= 1 else 1e-300
        energies = jnp.maximum(energies, jnp.maximum(floor, 1e-300))
        return fidelities / energies

    jitted = _host_jit(stiffness)
    keys = ("weights", "eps", "fidelity_weight", "target", "target_self", "sigma", "delta")
    # One pytree shape (the data dict grows between stages): one compile.
    return lambda path, data: jitted(path, {key: data[key] for key in keys})


def _colours(n: int) -> np.ndarray:
    """Colour of each of ``n`` cyclic points: points of one colour are 5 or more apart."""
    regular = n - n % 5
    return np.where(np.arange(n) < regular, np.arange(n) % 5, 5 + np.arange(n) - regular)


def _banded_hessian(products: np.ndarray) -> np.ndarray:
    """The (cyclic, five-diagonal) band from :func:`_position_curvature`'s products."""
    n = products.shape[1]
    colours = _colours(n)
    band = np.zeros((n, n))
    rows = np.arange(n)
    for offset in range(-2, 3):
        columns = (rows + offset) % n
        band[rows, columns] = products[colours[columns], rows]
    return 0.5 * (band + band.T)


def _inverse_square_root(matrix: np.ndarray) -> np.ndarray:
    """``M^{-1/2}`` of a symmetric matrix, its eigenvalues floored at 1e-4 of their median.

    Pinned points have zero rows and the energy is not convex everywhere: the floor keeps
    the change of variables finite there (those directions are then merely not rescaled
    well, which L-BFGS absorbs).
    """
    values, vectors = np.linalg.eigh(matrix)
    floor = 1e-4 * np.median(np.abs(values))
    return (vectors * np.maximum(values, floor) ** -0.5) @ vectors.T


# Up to this many points the sliding end's change of variables is a dense matrix; above, its
# diagonal (see GeodesicSolver._fit_slide).
_DENSE_SLIDE_POINTS = 1024


def _end_identity(points: int) -> np.ndarray:
    """The sliding end's change of variables before a slide: the identity."""
    return np.eye(points) if points <= _DENSE_SLIDE_POINTS else np.ones(points)


# Convergence is judged over windows of this many iterations.
_WINDOW = 10


@functools.cache
def _runners(metric: str, rule: str, kind: str, method: str, memory: int, chunk: int):
    """Jitted ``init`` and ``run_chunk`` for one configuration (cached: no retrace).

    The optimiser sees the variables as one flat vector: Optax's L-BFGS takes inner
    products of its memory with the gradient, and over a ``[N-1, n, 2]`` array XLA's CPU
    code for them costs 14–33% more per iteration than over the same numbers flat (three
    runs of docs/benchmarks.md's "Optimiser overhead"). The objective reshapes them back.
    """
    objective = functools.partial(_objective, metric=metric, rule=rule, kind=kind)

    if method == "lbfgs":
        optimiser = optax.lbfgs(memory_size=memory)

        def init(variables, data):
            # Strong dtypes, as the state returned by a chunk has: else the first chunk of a
            # stage would compile apart from the later ones.
            return jax.tree.map(
                lambda leaf: jax.lax.convert_element_type(leaf, leaf.dtype),
                optimiser.init(variables.reshape(-1)),
            )

        def iterate(value_fn, variables, state, data):
            value, grad = optax.value_and_grad_from_state(value_fn)(variables, data, state=state)
            updates, state = optimiser.update(
                grad, state, variables, value=value, grad=grad, value_fn=value_fn, data=data
            )
            variables = optax.apply_updates(variables, updates)
            return variables, state, otu.tree_get(state, "value")

    else:

        def init(variables, data):
            # Gradient descent's only state is the last accepted step size.
            return jnp.asarray(1e-3, variables.dtype)

        def iterate(value_fn, variables, step, data):
            value, grad = jax.value_and_grad(value_fn)(variables, data)
            slope = jnp.sum(grad * grad)

            def too_long(carry):
                trial, tries = carry
                lowered = value_fn(variables - trial * grad, data)
                armijo = lowered <= value - 0.5 * trial * slope
                return (~armijo | ~jnp.isfinite(lowered)) & (tries < 40)

            # Backtracking from twice the last step (Armijo), as a careful paper-style
            # gradient descent with "an adaptive line search strategy" would.
            step, _ = jax.lax.while_loop(
                too_long, lambda c: (0.5 * c[0], c[1] + 1), (2.0 * step, 0)
            )
            variables = variables - step * grad
            return variables, step, value_fn(variables, data)

    def run_chunk(variables, state, data, window, budget, tolerance):
        shape = variables.shape

        def on_flat(flat, data):
            return objective(flat.reshape(shape), data)

        history = jnp.full((chunk,), jnp.nan, variables.dtype)
        reference, counted = window

        def keep_going(carry):
            k, _, _, _, _, _, done = carry
            return (k < budget) & ~done

        def body(carry):
            k, variables, state, _, history, (reference, counted), _ = carry
            variables, state, value = iterate(on_flat, variables, state, data)
            counted = counted + 1
            # Converged once the last _WINDOW iterations together lowered the objective by
            # less than `tolerance` each on average: one short step (a cautious line search,
            # a fresh L-BFGS memory) does not stop a stage, a long slow creep does.
            full = counted >= _WINDOW
            decrease = (reference - value) / jnp.maximum(jnp.abs(value), 1e-300)
            converged = full & (decrease < _WINDOW * tolerance)
            reference = jnp.where(full, value, reference)
            counted = jnp.where(full, 0, counted)
            done = converged | ~jnp.isfinite(value)
            window = (reference, counted)
            return k + 1, variables, state, value, history.at[k].set(value), window, done

        value = jnp.asarray(reference, variables.dtype)
        flat = variables.reshape(-1)
        carry = (0, flat, state, value, history, (reference, counted), jnp.asarray(False))
        k, flat, state, value, history, window, done = jax.lax.while_loop(keep_going, body, carry)
        return flat.reshape(shape), state, value, history, k, window, done & jnp.isfinite(value)

    def outputs(args):
        # run_chunk's results: variables and state shaped as given, then scalars.
        variables, state = args[0], args[1]
        return variables, state, 0, 0, 0, (0, 0), 0

    config = (metric, rule, kind, method, memory, chunk)
    return jax.jit(init), _PersistentJit(run_chunk, config, outputs)


@functools.cache
def _evaluator(metric: str, rule: str, kind: str):
    """Jitted figures of a finished path: step speeds and end fidelity."""

    def evaluate(path, data):
        data = {key: data[key] for key in _EVALUATOR_KEYS}  # one pytree shape: one compile
        speeds = step_speeds(path, metric, data["weights"], data["eps"], rule)
        fidelity = fidelity_jax(
            path[-1], data["target"], data["target_self"], data["sigma"], data["delta"], kind
        )
        return speeds, fidelity

    jitted = _host_jit(evaluate)
    return lambda path, data: jitted(path, {key: data[key] for key in _EVALUATOR_KEYS})


_EVALUATOR_KEYS = ("weights", "eps", "target", "target_self", "sigma", "delta")


@functools.cache
def _distance(kind: str):
    """Jitted kernel distance of a curve to the problem's target."""
    return _host_jit(
        lambda curve, data: fidelity_jax(
            curve, data["target"], data["target_self"], data["sigma"], data["delta"], kind
        )
    )


@functools.cache
def _self_inner(kind: str):
    return _host_jit(lambda curve, sigma, delta: kernel_inner(curve, curve, sigma, delta, kind))


# --------------------------------------------------------------------------------------
# The host side: preparing the problem and driving the stages.


@dataclass(frozen=True)
class _Stage:
    name: str
    eps: float
    end: str  # "relaxed", "fixed" or "slide": see _assemble_path
    long: bool = False  # limited by max_iterations (else relax_iterations): a branch's last
    stiffen: bool = False  # relaxed: model the end fidelity's stiffening (_end_stiffening)
    branch: int = 0  # warm starts: a new branch restarts from the initial path


@dataclass
class SolverState:
    """Where a solve stands; produced by :meth:`GeodesicSolver.init`, advanced by ``step``."""

    options: SolverOptions
    stages: tuple[_Stage, ...]
    offset: np.ndarray
    scale: float
    target_polygon: np.ndarray
    initial_energy: float
    data: _Data
    variables: jax.Array
    optimiser_state: object
    started: float
    stage_index: int = 0
    stage_iterations: int = 0
    # The objective where the current convergence window began, and iterations since.
    window: tuple[float, int] = (math.inf, 0)
    iterations: int = 0
    last_value: float = math.inf  # the last objective value reached, for progress reports
    history: list[np.ndarray] = field(default_factory=list)
    final_stage_met_tolerance: bool = False
    cancelled: bool = False
    failure: str | None = None
    # For a second warm start: where a branch starts, each finished branch's (branch,
    # variables, data, met tolerance), and why earlier branches failed.
    initial_path: np.ndarray | None = None
    initial_data: _Data = field(default_factory=dict)
    finished: list[tuple[int, jax.Array, _Data, bool]] = field(default_factory=list)
    branch_failures: list[str] = field(default_factory=list)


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
        self.options = options if options is not None else SolverOptions()
        self._init, self._run_chunk = _runners(
            self.options.metric,
            self.options.rule,
            self.options.fidelity,
            self.options.method,
            self.options.lbfgs_memory,
            self.options.chunk,
        )

    def init(self, source: object, target: object) -> SolverState:
        """Validate and normalise the inputs, build the initial path and the first stage."""
        _enable_x64()
        started = time.perf_counter()
        opts = self.options
        source_polygon = _curves.orient_counter_clockwise(_curves.as_curve(source, "source"))
        target_polygon = _curves.orient_counter_clockwise(_curves.as_curve(target, "target"))
        offset, scale = _curves.normalising_similarity(source_polygon, target_polygon)
        source_polygon = (source_polygon - offset) * scale
        target_polygon = (target_polygon - offset) * scale
        start = _curves.resample_closed(source_polygon, opts.points, opts.corner_angle)
        target = _curves.resample_closed(target_polygon, opts.points, opts.corner_angle)
        target, angle = _match_ends(start, target, opts)
        initial = _initial_path(start, target, opts.steps, opts.init, angle)

        stages = _stages(opts)

        sigma, delta = opts.kernel_sigma, opts.kernel_delta
        target_self = _self_inner(opts.fidelity)(_f64(target), _f64(sigma), _f64(delta))
        # The target with a vertex count from a few fixed sizes, so a new target does not
        # compile again; geometrically the same polygon.
        bucket = max(4 * opts.points, 1 << (len(target_polygon) - 1).bit_length())
        target_polygon = _curves.subdivide_to(target_polygon, bucket)
        closed = np.concatenate([target_polygon, target_polygon[:1]])
        knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])
        data = _Data(
            start=_f64(start),
            fixed_end=_f64(target),
            end_free=_f64(1.0),
            end_slide=_f64(0.0),
            end_polygon=_f64(closed),
            end_knots=_f64(knots),
            corner_mask=jnp.zeros(opts.points),
            corner_positions=jnp.zeros(opts.points),
            target=_f64(target),
            target_self=target_self,
            weights=_f64(opts.weights),
            eps=_f64(stages[0].eps),
            sigma=_f64(sigma),
            delta=_f64(delta),
            fidelity_weight=_f64(0.0),
            end_matrix=_f64(_end_identity(opts.points)),
        )
        # Figures of the initial path at the final ε, reported as `initial_energy`. The
        # end-fidelity weight is relative to the linear path's energy over the kernel
        # distance of the two curves, so it means the same for any pair of shapes: with
        # weight w the relaxed end stops roughly 1/(1 + w) of the way short of the target in
        # shape (f²E against w(1 − f)²E), while sliding along it is free (the kernel
        # distance ignores parametrisation).
        probe = _Data(data, eps=_f64(stages[-1].eps))
        initial_energy = _energy(initial, probe, opts)
        if opts.init == "linear":
            linear_energy = initial_energy
        else:
            linear = _initial_path(start, target, opts.steps, "linear", angle)
            linear_energy = _energy(linear, probe, opts)
        distance = float(_distance(opts.fidelity)(_f64(start), probe))
        data["fidelity_weight"] = _f64(opts.fidelity_weight * linear_energy / max(distance, 1e-300))
        stiffening = self._end_stiffening(initial, data, stages[0])
        data.update(_preconditioner(initial[1:], opts, False, stiffening))
        variables = _f64(_precondition_inverse(initial[1:], data))
        state = SolverState(
            options=opts,
            stages=stages,
            offset=offset,
            scale=scale,
            target_polygon=target_polygon,
            initial_energy=initial_energy,
            data=data,
            variables=variables,
            optimiser_state=self._init(variables, data),
            started=started,
            initial_path=initial,
            initial_data=_Data(data),
        )
        return state

    def terminate(self, state: SolverState) -> bool:
        """True once every stage has run, or the solve failed or was cancelled."""
        return (
            state.cancelled or state.failure is not None or state.stage_index >= len(state.stages)
        )

    def step(self, state: SolverState) -> SolverState:
        """Run one chunk of iterations of the current stage (and move on when it ends)."""
        if self.terminate(state):
            return state
        opts = self.options
        limit = self._stage_limit(state)
        budget = min(opts.chunk, limit - state.stage_iterations)
        variables, optimiser_state, value, history, done, window, met = self._run_chunk(
            state.variables,
            state.optimiser_state,
            state.data,
            # Scalars as NumPy values: jit takes them on its fast path, where a device array
            # made for each chunk (`_f64`) costs a few hundred microseconds apiece.
            (np.float64(state.window[0]), np.int32(state.window[1])),
            np.int32(budget),
            np.float64(opts.tolerance),
        )
        done = int(done)
        value = float(value)
        state.history.append(np.asarray(history)[:done])
        state.iterations += done
        state.stage_iterations += done
        if not math.isfinite(value):
            failure = (
                f"the objective became {value} in stage '{state.stages[state.stage_index].name}'"
                " (a curve collapsed); try more points, a larger eps or init='linear'"
            )
            branch = state.stages[state.stage_index].branch
            later = [i for i, s in enumerate(state.stages) if s.branch > branch]
            if not later:
                state.failure = failure
                return state
            # A warm start that failed is dropped; the next one may still succeed.
            state.branch_failures.append(failure)
            state.stage_index, state.stage_iterations = later[0], 0
            self._start_branch(state, state.stages[later[0]], keep=False)
            return state
        state.variables, state.optimiser_state = variables, optimiser_state
        if done:
            state.last_value = value
        state.window = (float(window[0]), int(window[1]))
        met = bool(met)
        if met or state.stage_iterations >= limit:
            if state.stages[state.stage_index].long:
                state.final_stage_met_tolerance = met
            self._next_stage(state)
        elif self.options.precondition:
            self._rescale_if_needed(state)
        return state

    def _stage_limit(self, state: SolverState) -> int:
        # Relaxed stages before a branch's last are warm starts: a short budget is enough.
        limit = self.options.max_iterations
        long = state.stages[min(state.stage_index, len(state.stages) - 1)].long
        return limit if long else min(self.options.relax_iterations, limit)

    def _next_stage(self, state: SolverState) -> None:
        branch = state.stages[state.stage_index].branch
        state.stage_index += 1
        state.stage_iterations = 0
        state.window = (math.inf, 0)
        if state.stage_index >= len(state.stages):
            return
        stage = state.stages[state.stage_index]
        if stage.branch != branch:
            self._start_branch(state, stage)
            return
        data = _Data(state.data)
        data["eps"] = _f64(stage.eps)
        free, path = (np.array(x) for x in _free_and_path(state.variables, state.data))
        curves = path[1:]  # what each slot stands for (the end slot may hold positions)
        if stage.end == "fixed":
            # Land the relaxed end on the target polygon itself, keeping its order, so the
            # morph ends exactly on the target; then the end is fixed.
            positions, at_corner = _curves.arclength_in_order(
                free[-1], state.target_polygon, self.options.corner_angle
            )
            end = _curves.evaluate_at_arclength(state.target_polygon, positions)
            data["fixed_end"] = _f64(end)
            data["end_free"] = _f64(0.0)
            data["fidelity_weight"] = _f64(0.0)
            data["corner_mask"] = _f64(at_corner)
            data["corner_positions"] = _f64(positions)
            free[-1] = curves[-1] = end
        elif stage.end == "slide":
            # The end slot now holds arc-length positions along the target (first column).
            data["end_slide"] = _f64(1.0)
            positions = np.asarray(data["corner_positions"])
            free[-1] = np.stack([positions, np.zeros_like(positions)], axis=-1)
            state.data = data
            self._fit_slide(state, path)
            data = state.data
        state.data = data
        # The objective changed: old curvature pairs would mislead L-BFGS.
        self._reset_variables(state, free, curves)

    def _start_branch(self, state: SolverState, stage: _Stage, keep: bool = True) -> None:
        """Keep the finished branch's solution and restart from the initial path."""
        if keep:
            branch = state.stages[state.stage_index - 1].branch
            done = (branch, state.variables, state.data, state.final_stage_met_tolerance)
            state.finished.append(done)
        state.final_stage_met_tolerance = False
        state.data = _Data(state.initial_data, eps=_f64(stage.eps))
        curves = state.initial_path[1:]
        self._reset_variables(state, curves.copy(), curves)

    def _end_stiffening(
        self, path: np.ndarray, data: _Data, stage: _Stage | None = None
    ) -> np.ndarray | None:
        """``r_ω`` of :func:`_preconditioner` at ``path``, in the stages that model it.

        Those are the relaxed stages of the paper's problem, for BV² (``stage.stiffen``;
        without a stage: the solve's first stage). Without it the end fidelity
        puts the largest eigenvalue of the relaxed problem's Hessian, in the preconditioned
        variables, at ~2e5 times the median (those directions translate the end), and it
        converges slowly. With ``exact_ends=False`` the relaxed stages are the whole solve:
        for BV² the stiffening gives lower energies in fewer iterations on every pair
        measured, the articulated arm's at less than half (bench section "The relaxed
        problem"). For H² it helped on the arm but, from the constant start, ran circle →
        ellipse into a self-crossing path. In the short relaxed stages that warm-start the
        exact ends it is left out: a well-relaxed end drifts from the target where the
        kernel does not look (corners, fine detail), and the projection back lands in other
        basins, lower on some pairs and higher, or self-crossing, on others (method.md,
        "Relaxed stages"); ``second_start`` tries the paper's problem as a warm start and
        keeps the better path.
        """
        # Without a stage: the solve's first one (_branch holds the rule).
        stage = stage if stage is not None else _stages(self.options)[0]
        if not self.options.precondition or not stage.stiffen:
            return None
        return self._measure_end_stiffening(path, data)

    def _measure_end_stiffening(self, path: np.ndarray, data: _Data) -> np.ndarray:
        """The measured ``r_ω`` whatever the rule above says (the bench compares both)."""
        measure = _end_stiffness(self.options.metric, self.options.rule, self.options.fidelity)
        ratios = np.asarray(measure(_f64(path), data))
        # Finite and not negative (the fidelity is not convex everywhere).
        return np.clip(np.nan_to_num(ratios, nan=0.0, posinf=1e8), 0.0, 1e8)

    def _fit_slide(self, state: SolverState, path: np.ndarray) -> None:
        """The sliding end's preconditioner ``P`` (``positions = P y``), at ``path``.

        The energy's Hessian in the positions is a fourth-order difference along each
        stretch between pinned corners (or around the whole curve on a target without
        corners), stiff near the corners: its band ``B`` (:func:`_position_curvature`), as
        ``P = B^{-1/2}``, scales every collective mode of a stretch at once. For H² the band
        is the Hessian itself; the BV² norm is squared, so its Hessian has a rank-one part
        the colouring reads only in part (method.md, "The slide's preconditioner"). Above
        ``_DENSE_SLIDE_POINTS`` points only the band's diagonal is kept.
        """
        data = state.data
        if not self.options.precondition:
            return
        pinned = np.asarray(data["corner_mask"])
        dense = self.options.points <= _DENSE_SLIDE_POINTS
        positions = np.asarray(data["corner_positions"])
        tangents = _curves.tangents_at_arclength(state.target_polygon, positions)
        tangents = tangents * (1.0 - pinned)[:, None]  # pinned points do not move
        curvature = _position_curvature(self.options.metric, self.options.rule)
        products = curvature(_f64(path), _f64(tangents), data["weights"], data["eps"])
        products = np.asarray(products)
        if dense:
            scale = _inverse_square_root(_banded_hessian(products))
        else:
            # An n × n matrix would cost O(n²) memory and time per evaluation: keep the
            # band's diagonal alone (a Jacobi scale), read straight off the products.
            n = products.shape[1]
            diagonal = products[_colours(n), np.arange(n)]
            scale = np.maximum(diagonal, 1e-4 * np.median(np.abs(diagonal))) ** -0.5
        state.data = _Data(data, end_matrix=_f64(scale))

    def _reset_variables(self, state: SolverState, free: np.ndarray, curves: np.ndarray):
        """New preconditioned variables for ``free`` (scaled for ``curves``), fresh L-BFGS."""
        stage = state.stages[state.stage_index]
        relaxed = stage.end == "relaxed"
        stiffening = None
        if relaxed:
            path = np.concatenate([np.asarray(state.data["start"])[None], curves])
            stiffening = self._end_stiffening(path, state.data, stage)
        state.data = _Data(
            state.data, **_preconditioner(curves, self.options, not relaxed, stiffening)
        )
        state.variables = _f64(_precondition_inverse(free, state.data))
        state.optimiser_state = self._init(state.variables, state.data)
        state.window = (math.inf, 0)

    def _rescale_if_needed(self, state: SolverState) -> None:
        """Re-derive the preconditioner when the curves' sizes have drifted from its own.

        In-betweens can grow or shrink a lot during a stage (H² inflates them around
        corners); a preconditioner built for the old size makes the fine modes stiff or
        soft by the fourth power of the ratio. Changing variables drops L-BFGS's memory, so
        it is done only past a 25% drift.
        """
        free, path = (np.array(x) for x in _free_and_path(state.variables, state.data))
        curves = path[1:]
        drift = np.max(np.abs(np.log(_mean_edges(curves) / np.asarray(state.data["edge_scale"]))))
        if drift > math.log(1.25):
            self._reset_variables(state, free, curves)

    def cancel(self, state: SolverState) -> SolverState:
        """Mark the solve as cancelled; ``postprocess`` still returns the current path."""
        state.cancelled = True
        return state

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
        return Progress(state.iterations, state.last_value, fraction, state.stages[index].name)

    def postprocess(self, state: SolverState) -> GeodesicResult:
        """The result: the path in the caller's coordinates and its quality figures.

        With ``second_start``, of the branches' paths the one without self-crossings and of
        lowest energy (the current one counts only if it ended well, or is all there is).
        Called before :meth:`terminate` says the solve is over, the result is that of a
        solve cancelled there: status ``cancelled``, and with ``second_start`` in its second
        branch, the first branch's finished path.
        """
        opts = self.options
        branch = state.stages[min(state.stage_index, len(state.stages) - 1)].branch
        stopped_early = not self.terminate(state)
        ended_well = not state.finished or (
            state.failure is None and state.stage_index >= len(state.stages)
        )
        candidates = list(state.finished)
        if ended_well:
            met = state.final_stage_met_tolerance
            candidates.append((branch, state.variables, state.data, met))
        figures = [self._figures(state, variables, data) for _, variables, data, _ in candidates]
        ranks = [
            (not figure["finite"], bool(np.any(figure["crossings"])), figure["energy"])
            for figure in figures
        ]
        best = min(range(len(candidates)), key=ranks.__getitem__)
        chosen, (_, _, _, met) = figures[best], candidates[best]
        path, speeds, finite = chosen["path"], chosen["speeds"], chosen["finite"]
        status = "iteration_limit"
        if state.cancelled:
            message, status = "cancelled", "cancelled"
        elif stopped_early:
            # Between chunks a stage has either begun, or just ended (and the next not begun).
            if state.stage_iterations or state.stage_index == 0:
                where = f"in stage '{state.stages[state.stage_index].name}'"
            else:
                where = f"after stage '{state.stages[state.stage_index - 1].name}'"
            message = f"cancelled: taken {where}, after {state.iterations} iterations"
            status = "cancelled"
        elif state.failure is not None and not state.finished:
            message, status = state.failure, "failed"
        elif not finite:
            message, status = "the path contains non-finite values", "failed"
        elif not met:
            message = (
                f"stopped at max_iterations={opts.max_iterations} while the energy was still "
                f"falling by more than tolerance={opts.tolerance:g} per iteration; the path is "
                "usable, and a higher max_iterations brings it closer to the geodesic"
            )
        else:
            message, status = f"converged in {state.iterations} iterations", "converged"
        if opts.second_start and opts.exact_ends:
            starts = ("the default start", "the paper's relaxed problem")
            energies = ", ".join(
                f"{starts[candidate[0]]} {figure['energy']:.6g}"
                for candidate, figure in zip(candidates, figures, strict=True)
            )
            message += (
                f"; of the warm starts, {starts[candidates[best][0]]} gave the path kept "
                f"(energies: {energies})"
            )
            failures = state.branch_failures + ([state.failure] if state.failure else [])
            message += "".join(
                f"; a warm start failed: {failure}" for failure in failures if failure != message
            )
        cancelled = state.cancelled or stopped_early
        converged = finite and met and not cancelled and status != "failed"
        history = np.concatenate(state.history) if state.history else np.zeros(0)
        return GeodesicResult(
            path=path / state.scale + state.offset,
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
            min_edge_ratio=min(_curves.min_edge_ratio(curve) for curve in path),
            options=opts,
        )

    def _figures(self, state: SolverState, variables, data: _Data) -> dict:
        """A branch's path (normalised) and its figures, at the final ε."""
        opts = self.options
        path = np.asarray(_free_and_path(variables, data)[1])
        data = _Data(data, eps=_f64(state.stages[-1].eps))
        evaluate = _evaluator(opts.metric, opts.rule, opts.fidelity)
        speeds, fidelity = (np.asarray(x) for x in evaluate(_f64(path), data))
        return {
            "path": path,
            "speeds": speeds,
            "fidelity": float(fidelity),
            "energy": float(np.sum(speeds**2) / (opts.steps - 1)),
            "crossings": np.array([_curves.segment_crossings(curve) for curve in path]),
            "finite": bool(np.all(np.isfinite(path)) and np.all(np.isfinite(speeds))),
        }


def _stages(opts: SolverOptions, relax_to_final_eps: bool = False) -> tuple[_Stage, ...]:
    """The stages of a solve: relaxed (a continuation in ε for BV²), then the exact ends.

    With exact ends and a sliding end the relaxed stages are only a warm start (the slide
    re-finds the end's parametrisation): the continuation's last ε is reached in the
    exact-ends stages instead, whose iterations skip the O(n²) kernel and cost less than
    half as much; for the same time the cornered pairs end lower (``relax_to_final_eps=True``
    is the alternative, docs/benchmarks.md "Decisions"). Without the slide the end keeps
    the parametrisation the relaxed stages reach, so they run down to the last ε.

    With ``second_start`` a second branch follows: the paper's relaxed problem solved in
    full (as with ``exact_ends=False``), then the same exact-ends stages from there.
    """
    schedule = opts.eps_schedule()
    if not opts.exact_ends:
        return _branch(opts, schedule, paper=True, branch=0)
    relaxed = schedule
    if opts.slide_end and len(schedule) > 1 and not relax_to_final_eps:
        relaxed = schedule[:-1]
    stages = _branch(opts, relaxed, paper=False, branch=0)
    if opts.second_start:
        stages += _branch(opts, schedule, paper=True, branch=1)
    return stages


def _branch(opts: SolverOptions, relaxed_eps, paper: bool, branch: int) -> tuple[_Stage, ...]:
    """One warm start's stages. ``paper``: its relaxed stages solve the paper's problem.

    The paper's problem runs its last relaxed stage to ``max_iterations`` and, for BV²,
    models the end fidelity's stiffening in the preconditioner (``_end_stiffening``).
    """
    final = opts.eps_schedule()[-1]
    label = " (2nd start)" if branch else ""
    stiffen = paper and opts.metric == "bv2"
    stages = [
        _Stage(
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
            _Stage("exact ends" + label, final, "fixed", long=not opts.slide_end, branch=branch)
        )
        if opts.slide_end:
            # From a smooth interior (after the fixed stage), sliding converges; straight
            # after the projection the end's roughness stalls the line search.
            stages.append(_Stage("slide ends" + label, final, "slide", long=True, branch=branch))
    return tuple(stages)


def _energy(path: np.ndarray, data: _Data, opts: SolverOptions) -> float:
    """Discrete energy ``Δt Σ ‖v_i‖²`` of a normalised path."""
    speeds, _ = _evaluator(opts.metric, opts.rule, opts.fidelity)(_f64(path), data)
    return float(jnp.sum(speeds**2)) / (opts.steps - 1)


def _mean_edges(curves: np.ndarray) -> np.ndarray:
    """Mean edge length of each closed curve of ``shape=[k, n, 2]``."""
    return np.linalg.norm(np.roll(curves, -1, axis=1) - curves, axis=-1).mean(axis=1)


def _preconditioner(
    curves: np.ndarray, opts: SolverOptions, exact_ends: bool, end_stiffening=None
) -> _Data:
    """The linear change of variables of :func:`_precondition`, and its inverse.

    Along curve ``i`` (``curves[i]`` is the path's curve ``Γ_{i+2}``, the one held by the
    optimiser's slot ``i``), the energy of a Fourier mode ``ω`` of a velocity field on a
    polygon with uniform edge ``h_i`` scales like (``s = 4 sin²(ω/2)``, the symbol of ``Δ⁺``)

    - H²: ``λ0 + λ1 s/h² + λ2 s²/h⁴`` (exact for a straight, uniformly sampled curve);
    - BV²: ``(μ0 + μ1 √s/h + μ2 s/h²)²`` (the squared norm of a mode of the L¹-type norm).

    Each curve gets its own ``h_i``: an in-between that has grown to three times the size
    of the ends is 81 times softer in its finest H² modes, and one shared ``h`` left those
    modes so badly scaled that L-BFGS crept for a thousand iterations.

    In time, ``Δt Σ |Γ_{i+1} − Γ_i|²/Δt²`` couples neighbours by a second difference ``T``:
    with the start fixed and the end free (relaxed stages), or both fixed (exact ends; the
    end slot is then ignored by the objective, or holds positions, and is decoupled).

    In relaxed stages the end fidelity adds to the end curve's own block: by a factor
    ``1 + r_ω`` of it, ``end_stiffening[ω] = r_ω`` measured for the smoothest modes
    (:func:`_end_stiffness`; translations of the end are thousands of times stiffer than
    the energy alone says). The model per mode is then
    ``D^{1/2} (T + r_ω T_NN e eᵀ) D^{1/2}`` with ``D`` the curves' symbols, and the change
    of variables ``D^{-1/2} (T + r_ω T_NN e eᵀ)^{-1/2}``.
    """
    n, steps = opts.points, opts.steps
    h = _mean_edges(curves)[:, None]
    s = 4.0 * np.sin(np.pi * np.arange(n // 2 + 1) / n) ** 2
    w0, w1, w2 = opts.weights
    if opts.metric == "h2":
        symbol = w0 + w1 * s / h**2 + w2 * s**2 / h**4
    else:
        symbol = (w0 + w1 * np.sqrt(s) / h + w2 * s / h**2) ** 2
    # A metric without an order-0 term does not see translations; the end fidelity does.
    # Give such modes the scale of the softest non-constant one instead of infinity.
    floor = symbol[:, 1:2] if n > 2 else symbol.max(axis=1, keepdims=True)
    symbol = np.maximum(symbol, floor * 1e-2)
    symbol = symbol / symbol[:, :1]
    coupling = 2.0 * np.eye(steps - 1) - np.eye(steps - 1, k=1) - np.eye(steps - 1, k=-1)
    if exact_ends:
        coupling[-1, :] = coupling[:, -1] = 0.0
    coupling[-1, -1] = 1.0
    if not opts.precondition:
        # The plain problem (to measure what preconditioning buys): identity maps.
        symbol, coupling = np.ones_like(symbol), np.eye(steps - 1)
    # Modes 0 … _STIFF_MODES get a coupling each (stiffened in the relaxed problem), the
    # finer modes share the plain one.
    stiffening = np.zeros(_STIFF_MODES + 1)
    if end_stiffening is not None and opts.precondition and not exact_ends:
        stiffening[: len(end_stiffening)] = end_stiffening
    couplings = np.concatenate([coupling[None], np.repeat(coupling[None], len(stiffening), 0)])
    couplings[1:, -1, -1] *= 1.0 + stiffening
    values, vectors = np.linalg.eigh(couplings)
    scales = np.einsum("wik,wk,wjk->wij", vectors, values**-0.5, vectors)
    inverses = np.einsum("wik,wk,wjk->wij", vectors, values**0.5, vectors)
    return {
        "space_scale": _f64(symbol**-0.5),
        "space_scale_inverse": _f64(symbol**0.5),
        "time_scale": _f64(scales[0]),
        "time_scale_inverse": _f64(inverses[0]),
        "time_scale_low": _f64(scales[1:]),
        "time_scale_low_inverse": _f64(inverses[1:]),
        "edge_scale": _f64(h[:, 0]),
    }


def _precondition_inverse(free: np.ndarray, data: _Data) -> np.ndarray:
    """The optimiser's variables for given free curves (inverse of :func:`_precondition`)."""
    n = free.shape[-2]
    spectrum = np.fft.rfft(free, axis=-2) * np.asarray(data["space_scale_inverse"])[:, :, None]
    spectrum = _mix_in_time(
        spectrum,
        np.asarray(data["time_scale_low_inverse"]),
        np.asarray(data["time_scale_inverse"]),
        np,
    )
    variables = np.fft.irfft(spectrum, n=n, axis=-2)
    if float(data["end_slide"]) > 0:
        # The end slot holds positions, decoupled in time: its variables are its own.
        end_scale = np.asarray(data["end_matrix"])
        if end_scale.ndim == 2:
            positions = np.linalg.solve(end_scale, free[-1][:, 0])
        else:
            positions = free[-1][:, 0] / end_scale
        variables[-1] = np.stack([positions, np.zeros_like(positions)], axis=-1)
    return variables


# How many of the best-correlated start points `match="energy"` compares by path energy.
_CANDIDATE_SHIFTS = 64


def _match_ends(start: np.ndarray, target: np.ndarray, opts: SolverOptions):
    """The target rolled to the start point that corresponds to ``start[0]``, and the angle.

    The FFT cross-correlation (docs/method.md, "Initialisation") ranks every cyclic shift in ``O(n
    log n)``, but the best-correlated shift is not always a good correspondence: on the articulated
    arm at 10 × 256 it gives a linear path of 2.6 times the BV² energy of the cheapest one, and the
    solve then keeps the twist (docs/method.md, "Initialisation"). With ``match="energy"`` the
    best-ranked candidates are compared by the energy of their linear paths, in the solve's own
    metric, and the cheapest is kept.
    """
    count = _CANDIDATE_SHIFTS if opts.match == "energy" else 1
    shifts, angles = _curves.cyclic_shift_candidates(start, target, opts.align_rotation, count)
    if len(shifts) > 1:
        # rolled[k] is np.roll(target, -shifts[k], axis=0): every candidate in one stack.
        rolled = target[(np.arange(len(target))[None, :] + shifts[:, None]) % len(target)]
        paths = _initial_path(start, rolled, opts.steps, "linear", angles)
        eps = opts.eps if opts.metric == "bv2" else 0.0
        energies = np.asarray(
            _candidate_energies(opts.metric, opts.rule)(_f64(paths), _f64(opts.weights), _f64(eps))
        )
        best = int(np.argmin(np.where(np.isfinite(energies), energies, np.inf)))
        shifts, angles = shifts[best:], angles[best:]
    return np.roll(target, -int(shifts[0]), axis=0), float(angles[0])


@functools.cache
def _candidate_energies(metric: str, rule: str):
    def energies(paths, weights, eps):
        def one(path):
            return path_energy_jax(path, metric, weights, eps, rule)

        # A few paths at a time: memory stays small for long curves and many steps.
        return jax.lax.map(one, paths, batch_size=8)

    return _host_jit(energies)


def _initial_path(
    start: np.ndarray, target: np.ndarray, steps: int, init: str, angle: float | np.ndarray
) -> np.ndarray:
    """The starting guess (docs/method.md, "Initialisation"), ``shape=[..., steps, n, 2]``.

    ``"constant"``: every curve is the source. ``"linear"``: the natural bijection, a blend
    of the shapes about a moving centre; with a rotation ``angle`` the blend also turns, so a
    rotated copy is not squashed through its centre on the way. For ``"linear"``, ``target``
    may be a stack ``shape=[k, n, 2]`` with ``angle`` of ``shape=[k]``: one path each (the
    candidates of :func:`_match_ends`, the same numbers as one call per candidate).
    """
    times = np.linspace(0.0, 1.0, steps)[:, None, None]
    if init == "constant":
        return np.broadcast_to(start, (steps, *start.shape)).copy()
    angle = np.asarray(angle)
    start_centre = start.mean(axis=0)
    target_centre = target.mean(axis=-2, keepdims=True)[..., None, :, :]  # [..., 1, 1, 2]
    start_shape = start - start_centre
    target_shape = _curves.rotate(target - target_centre[..., 0, :, :], -angle[..., None])
    # From here on, arrays are [..., steps, n, 2]: a stacked target's axis comes first.
    blend = (1 - times) * start_shape + times * target_shape[..., None, :, :]
    turned = _curves.rotate(blend, angle[..., None, None] * times[..., 0])
    path = (1 - times) * start_centre + times * target_centre + turned
    path[..., 0, :, :], path[..., -1, :, :] = start, target
    return path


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
    """Geodesic between two closed planar curves under the BV² or H² metric.

    Args:
        source: ``shape=[m, 2]``, any ``m >= 3``, closed (last point not repeated), either
            orientation, any start point.
        target: ``shape=[k, 2]``, likewise; ``k`` need not equal ``m``.
        metric: ``"bv2"`` (Finsler; keeps corners sharp) or ``"h2"`` (Sobolev; smooths).
        steps: ``N``, curves in the path, both ends included.
        points: ``n``, vertices of each curve.
        weights: ``(μ0, μ1, μ2)`` / ``(λ0, λ1, λ2)``; default ``(1, 0, 1)`` as in the paper.
        eps: final BV² smoothing ε; default ``1e-3``.
        init: ``"linear"`` or ``"constant"``.
        exact_ends: land the end exactly on the target (docs/method.md, "Optimisation").
        progress: called between chunks as ``progress(Progress(...))``; a true return value
            stops the solve (the result then has ``cancelled=True``).
        **options: any other field of :class:`SolverOptions`.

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
            solver.cancel(state)
    return solver.postprocess(state)


def path_energy(
    path: object,
    metric: str = "bv2",
    weights: object = None,
    eps: float | None = None,
    rule: str = "midpoint",
    normalise: bool = True,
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
    """
    _enable_x64()
    settings = SolverOptions.create(metric=metric, weights=weights, eps=eps, rule=rule)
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
        _path_energy_jit(settings.metric, settings.rule)(
            jnp.asarray(array), jnp.asarray(settings.weights), eps_value
        )
    )


@functools.cache
def _path_energy_jit(metric: str, rule: str):
    return _host_jit(lambda path, weights, eps: path_energy_jax(path, metric, weights, eps, rule))


def enable_compilation_cache(directory: str) -> None:
    """Turn on JAX's persistent compilation cache in ``directory``.

    A later process (another Blender session, the next render-farm job) then loads the
    compiled solver instead of compiling it again. Caches every compilation, however short.
    """
    jax.config.update("jax_compilation_cache_dir", str(directory))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


__all__ = [
    "GeodesicSolver",
    "SolverState",
    "enable_compilation_cache",
    "geodesic",
    "path_energy",
]
