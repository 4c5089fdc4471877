# SPDX-License-Identifier: GPL-3.0-or-later
"""The solver's JIT layer: float64 inputs of fixed dtype, and ``jax.jit`` kept on disk.

Promises: :func:`f64` makes arrays that never trigger a second compilation by their dtype;
:class:`PersistentJit` is ``jax.jit`` whose traced program is saved beside JAX's persistent
compilation cache and loaded by a later process, keyed by everything its trace depends on
(:func:`export_key`), and never costs a solve when the disk copy fails; :func:`host_jit` is
the same for the functions run a few times per solve; :func:`enable_compilation_cache`
turns the cache on; :func:`compile_ahead` compiles a program on a background thread while
the solve goes on, and :func:`await_ahead` waits for it where the solve needs it
(docs/method.md, "Compilation").
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import functools
import hashlib
import os
import re
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path

import jax
import jax.export
import jax.numpy as jnp
import jaxlib.version
import numpy as np
import optax


def enable_x64() -> None:
    """Turn on float64 in JAX: the solver's tolerances assume it. Called at the entry of a
    solve, never at import, so importing the package changes nothing in the host's JAX."""
    if not jax.config.read("jax_enable_x64"):
        jax.config.update("jax_enable_x64", True)


def f64(value: object) -> jax.Array:
    """A float64 array with a fixed ("strong") dtype.

    ``jnp.asarray(0.5)`` is weakly typed while ``jnp.asarray(np.float64(0.5))`` is not, and
    jit compiles separately for each: every array the jitted runners see goes through here
    (or is a NumPy float64, strongly typed too: the per-chunk scalars of ``step``), so a solve
    compiles each runner once.
    """
    return jnp.asarray(np.asarray(value, dtype=np.float64))


def enable_compilation_cache(directory: str) -> None:
    """Turn on JAX's persistent compilation cache in ``directory``.

    A later process (another Blender session, the next render-farm job) then loads the
    compiled solver instead of compiling it again. Caches every compilation, however short.
    """
    jax.config.update("jax_compilation_cache_dir", str(directory))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


class PersistentJit:
    """``jax.jit(function)`` that keeps its traced program on disk beside JAX's cache.

    JAX's persistent compilation cache keys compiled code by the lowered program, so a fresh process
    still traces and lowers every function to look it up, most of it the iteration loop
    (docs/method.md, "Compilation"). While a cache directory is set
    (:func:`enable_compilation_cache`, or JAX's own option), each program is exported once with
    ``jax.export`` (its lowered StableHLO, serialised) into ``curve_morph/`` in that directory,
    under a key of everything the trace depends on (:func:`export_key`). A later process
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
        await_ahead(self, args)
        directory = jax.config.jax_compilation_cache_dir
        if not directory or self._config is None or _source_digest() is None:
            return self._jitted(*args)
        leaves, tree = jax.tree.flatten(args)
        config = (self._code, self._config, self._options)
        key = export_key(self._name, config, tree, leaves)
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


def export_key(name: str, config: tuple, tree, leaves) -> str:
    """What a traced program depends on, hashed (see :class:`PersistentJit`): the name,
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


def host_jit(function):
    """``jax.jit`` for functions run a few times per solve (set-up, stage changes, figures).

    XLA's CPU fusion emitters make faster code that takes about twice as long to compile;
    these functions run a handful of times, so the older emitters' shorter compilation is
    the better trade (docs/benchmarks.md, first call). The iteration loop keeps the
    default. The option is XLA's, checked with the pinned jaxlib. Kept on disk with the
    compilation cache, as the loop is (:class:`PersistentJit`).
    """
    return PersistentJit(function, compiler_options={"xla_cpu_use_fusion_emitters": False})


# Two workers: the plain loop and, when the initial path crosses, the self-avoiding one
# compile side by side, where one worker would queue the larger behind the smaller and the
# programs after it (docs/benchmarks.md, "First call", rows "one worker"). Read when the first
# program is sent (a benchmark may set it before). The threads are not daemons, so a process
# that ends while they compile waits for them instead of tearing XLA down under them.
AHEAD_WORKERS = 2
_AHEAD: concurrent.futures.ThreadPoolExecutor | None = None
# The programs on their way, by signature; a finished one leaves at the next look.
_ahead: dict[tuple, concurrent.futures.Future] = {}
_ahead_lock = threading.Lock()
_on_worker = threading.local()


def _signature(function, args) -> tuple:
    """What picks ``function``'s compiled program for ``args``: their structure and types."""
    leaves, tree = jax.tree.flatten(args)
    return (id(function), tree, tuple(str(jax.typeof(leaf)) for leaf in leaves))


def compile_ahead(function, args) -> None:
    """Call the jitted ``function(*args)`` on a background thread, so that its program is
    compiled (or loaded from the cache) by the time the solve calls it with arguments of
    the same shapes and types. ``args`` are placeholders of those shapes: what the call
    returns is dropped, so it should do next to no work (an iteration budget of 0).

    Nothing changes in what the solve computes: the solve's own call finds the same
    program in JAX's cache that it would have compiled itself. A :class:`PersistentJit`
    called while its program is on its way waits for it (:func:`await_ahead`) rather than
    compile it a second time beside it; one whose compilation fails is compiled by the
    solve's own call as before.
    """
    key = _signature(function, args)
    with _ahead_lock:
        if key in _ahead:
            return
        _ahead[key] = _executor().submit(_call_and_drop, function, args)


def _executor() -> concurrent.futures.ThreadPoolExecutor:
    """The workers, started with the first program sent (under ``_ahead_lock``)."""
    global _AHEAD
    if _AHEAD is None:
        _AHEAD = concurrent.futures.ThreadPoolExecutor(
            max_workers=AHEAD_WORKERS, thread_name_prefix="curve-morph-jit"
        )
    return _AHEAD


def _call_and_drop(function, args) -> None:
    _on_worker.active = True
    jax.block_until_ready(function(*args))


def drain_ahead() -> None:
    """Wait until every program sent ahead so far is compiled (or has failed)."""
    with _ahead_lock:
        pending = list(_ahead.values())
    concurrent.futures.wait(pending)


def await_ahead(function, args) -> None:
    """Wait until a program :func:`compile_ahead` is compiling for these arguments' shapes
    is ready (at once when there is none on its way)."""
    if not _ahead or getattr(_on_worker, "active", False):
        return
    with _ahead_lock:
        for key in [key for key, future in _ahead.items() if future.done()]:
            del _ahead[key]
        future = _ahead.get(_signature(function, args)) if _ahead else None
    if future is not None:
        # Its failure is the caller's call's to meet: that call compiles it again.
        concurrent.futures.wait([future])
