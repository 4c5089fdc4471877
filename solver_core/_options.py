# SPDX-License-Identifier: GPL-3.0-or-later
"""Every choice of the solver in one frozen dataclass, validated once.

The defaults are documented in ``docs/method.md`` with the reasons and the tests or
benchmarks behind them. All lengths are in the normalised units of ``docs/method.md``,
"Objects and normalisation" (the union of both curves has diameter 1).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

from ._errors import InputError

METRICS = ("bv2", "h2")
INITS = ("linear", "constant")
METHODS = ("lbfgs", "gd")
RULES = ("midpoint", "left")
FIDELITIES = ("currents", "varifold")
MATCHES = ("energy", "correlation")
STIFFENINGS = ("auto", "on", "off")

# The weights each metric gets by default: the order-0 and order-2 terms balance at features a
# tenth of the shapes' size (docs/method.md, "Weights"). The order-0 term of BV² grows as the
# square of a curve's size and its order-2 term not at all, so their ratio crosses 1 at a length
# ℓ = sqrt(μ2 / μ0); H²'s squared terms grow as the cube and the inverse of the size,
# ℓ = (λ2 / λ0)^(1/4). ℓ = 0.1 of the normalised size (the ends' union has diameter 1).
DEFAULT_WEIGHTS = {"bv2": (100.0, 0.0, 1.0), "h2": (10000.0, 0.0, 1.0)}
# The paper's problem (§4.6): its weights for both metrics, no term against crossings, and the
# travel between the curves' places measured by the metric (with exact ends, as every option
# set here; ``exact_ends=False`` relaxes the end as the paper does), one slide at the last ε
# with the end's own change of variables.
PAPER_PROBLEM = {
    "weights": (1.0, 0.0, 1.0),
    "self_avoid": False,
    "align_translation": False,
    "slide_continuation": False,
    "balance_slide": False,
}


@dataclass(frozen=True)
class SolverOptions:
    """Options of :func:`solver_core.geodesic`; every field has a documented default.

    Attributes:
        metric: ``"bv2"`` (Finsler, keeps corners) or ``"h2"`` (Sobolev, smooths).
        steps: ``N``, curves in the path, both ends included.
        points: ``n``, vertices of every curve.
        weights: ``(μ0, μ1, μ2)`` or ``(λ0, λ1, λ2)``; by default the metric's
            :data:`DEFAULT_WEIGHTS`, ``(100, 0, 1)`` for BV² and ``(10⁴, 0, 1)`` for H², which
            keep the in-betweens about the size of the ends (the paper's ``(1, 0, 1)`` lets them
            swell: :data:`PAPER_PROBLEM`).
        eps: final BV² smoothing ``ε`` (ignored by H²).
        eps_start: first ``ε`` of the continuation; each stage divides by 10 down to
            ``eps``. Equal to ``eps`` for a single stage.
        init: ``"linear"`` (natural bijection after aligning start point and winding) or
            ``"constant"`` (the paper's trivial start, every curve the source).
        align_translation: solve the morph of the two curves moved onto one centre (their
            areas' centroids), then move each in-between along the straight line between the
            centres at constant speed: the metric measures the change of shape alone, so two
            curves far apart keep their size on the way (the metrics' order-0 term would
            shrink them to travel more cheaply). ``False`` measures the travel too, with every
            point where it is (a joint stays in place; the paper's problem).
        align_rotation: match the curves up to a rotation when choosing the bijection, and
            let the initial path rotate.
        match: how the start point of the target is chosen: ``"energy"`` (the FFT
            cross-correlation's best candidates compared by the energy of their linear paths)
            or ``"correlation"`` (the best-correlated shift alone; docs/method.md,
            "Initialisation").
        exact_ends: after the relaxed solve, put the end exactly on the target and
            re-minimise the energy with both ends fixed. ``False`` solves the paper's own
            problem (the relaxed one) to ``max_iterations``; for BV² its preconditioner
            then also models the end fidelity's stiffness (docs/method.md).
        slide_end: in the exact-ends stage, let the end's points slide along the target
            (the end stays exactly on it; its parametrisation is optimised, corners stay
            pinned). ``False`` keeps the projected end fixed (docs/method.md,
            "Optimisation").
        slide_continuation: BV² with the sliding end: slide first at ten times the last ε,
            with at most half of ``max_iterations``, then at the last ε with the rest. The
            smoothed norm's soft directions are a hundred times stiffer at 10 ε, so that slide
            gets most of the way in far fewer iterations (docs/method.md, "Optimisation").
            ``False`` slides at the last ε alone, as the paper's problem does.
        balance_slide: scale the sliding end's variables so that their block of the
            Hessian has the interior curves' mean curvature (measured when the slide
            starts). Without it the end's positions are thousands of times softer than the
            interior at the size-keeping weights, and L-BFGS creeps along them
            (docs/method.md, "The slide balance"). ``False`` for comparison only, and in
            the paper's problem.
        second_start: with ``exact_ends``, also solve from a second warm start, the paper's
            own (relaxed) problem solved to ``max_iterations``, and keep whichever of the
            two exact-ends paths has the lower energy (one that does not cross itself before
            one that does). Three to eight times the time; on the articulated arm at 10 × 256
            it finds the arm turning about its elbow at 0.58 times the energy
            (docs/method.md).
            Ignored without ``exact_ends`` (the paper's problem is then the whole solve).
        method: ``"lbfgs"`` (Optax L-BFGS, default) or ``"gd"`` (the paper's gradient
            descent, with a backtracking line search).
        max_iterations: iteration limit of the last stage (the one whose convergence
            ``converged`` reports), and with ``second_start`` of the paper's problem too.
        relax_iterations: iteration limit of each earlier stage (warm starts).
        tolerance: stop a stage once ten iterations together have lowered the objective
            by less than ten times this, relative to its value (a self-avoiding stage: a
            hundred iterations, by less than a hundred times this).
        rule: ``"midpoint"`` (symmetric) or ``"left"`` (the paper's) base curve of each step.
        kernel_sigma: coarse Gaussian width ``σ`` of the end-fidelity kernel.
        kernel_delta: fine Gaussian width ``δ``.
        fidelity_weight: weight of the end-fidelity term, relative to the ratio of the
            linear path's energy to the kernel distance between the two curves (so it is
            scale-free: see ``docs/method.md``).
        fidelity: ``"currents"`` (oriented) or ``"varifold"`` (orientation-free).
        corner_angle: turning angle in degrees above which an input vertex is a corner kept
            by resampling and by the final projection.
        chunk: iterations run between two calls of the progress callback.
        lbfgs_memory: number of L-BFGS correction pairs.
        precondition: optimise in the preconditioned variables of ``docs/method.md``;
            ``False`` optimises the curves' coordinates directly (for comparison only).
        end_stiffening: in the relaxed stages of the paper's problem (``exact_ends=False``,
            or ``second_start``'s), model the end fidelity's stiffening of the end curve in
            the preconditioner: ``"auto"`` for BV² only (docs/method.md, "Relaxed stages"),
            ``"on"`` for either metric, ``"off"`` never (for comparison only).
        self_avoid: with ``exact_ends``, when the geodesic's curves or the blends between
            them cross themselves, solve again from a path that does not cross, with a
            barrier that keeps it so, and keep that morph (docs/method.md,
            "Self-avoidance"). ``False`` is the paper's problem, crossings and all.
        clearance: the barrier acts on points of a curve closer than this many mean edge
            lengths (of the two ends) that are not neighbours along it.
        barrier_weight: the barrier's weight, relative to the energy of the path it starts
            from.
        closed: ``True`` (default) for closed curves; ``False`` morphs two open polylines
            (strokes): the open forms of the metrics and the end fidelity, both endpoints
            kept by resampling, the direction matched end to end instead of a start point,
            and the first and last points ending exactly on the target's (docs/method.md,
            "Open curves").
        relax_to_final_eps: with ``exact_ends`` and ``slide_end``, run the relaxed BV²
            continuation down to ``eps`` before the exact ends; ``False`` reaches the last ε
            in the exact-ends stages, whose iterations skip the kernel (docs/method.md;
            for comparison only).
        compile_ahead: compile the iteration loops on a background thread while the
            set-up and the first stages run, so that a first solve waits less for them
            (docs/method.md, "Compilation"); the same programs, so the same result.
            ``False`` compiles each where the solve first needs it (for comparison, or in a
            process that must start no thread).
    """

    metric: str = "bv2"
    steps: int = 10
    points: int = 256
    weights: tuple[float, float, float] | None = None
    eps: float = 1e-2
    eps_start: float = 1e-2
    init: str = "linear"
    align_translation: bool = True
    align_rotation: bool = False
    match: str = "energy"
    exact_ends: bool = True
    slide_end: bool = True
    slide_continuation: bool = True
    balance_slide: bool = True
    second_start: bool = False
    method: str = "lbfgs"
    max_iterations: int = 2000
    relax_iterations: int = 100
    tolerance: float = 1e-6
    rule: str = "midpoint"
    kernel_sigma: float = 0.25
    kernel_delta: float = 0.05
    fidelity_weight: float = 1000.0
    fidelity: str = "currents"
    corner_angle: float = 35.0
    chunk: int = 25
    lbfgs_memory: int = 30
    precondition: bool = True
    end_stiffening: str = "auto"
    relax_to_final_eps: bool = False
    self_avoid: bool = True
    clearance: float = 1.0
    barrier_weight: float = 1e-3
    closed: bool = True
    compile_ahead: bool = True

    @classmethod
    def defaults(cls, metric: str = "bv2") -> SolverOptions:
        """The default options for a metric."""
        return cls.create(metric=metric)

    @classmethod
    def create(cls, **values: object) -> SolverOptions:
        """Build validated options; unknown names and bad values raise :class:`InputError`.

        ``None`` values mean "the default".
        """
        known = {field.name for field in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise InputError(
                f"unknown option(s) {', '.join(map(repr, unknown))}; valid options are "
                f"{', '.join(sorted(known))}"
            )
        given = {name: value for name, value in values.items() if value is not None}
        options = cls(**given)  # type: ignore[arg-type]
        options._validate()
        return options

    def replace(self, **values: object) -> SolverOptions:
        """A validated copy with some fields changed.

        Changing the metric of options that have its default weights gives the new metric's
        default weights (the two metrics' weights are on different scales).
        """
        current = dataclasses.asdict(self)
        metric = values.get("metric", self.metric)
        if metric != self.metric and "weights" not in values:
            if self.weights == DEFAULT_WEIGHTS.get(self.metric):
                current["weights"] = None
        return SolverOptions.create(**{**current, **values})

    def eps_schedule(self) -> tuple[float, ...]:
        """The ε of each relaxed stage: one stage for H², a continuation for BV²."""
        if self.metric == "h2":
            return (0.0,)
        schedule = [self.eps_start]
        while schedule[-1] > self.eps * (1 + 1e-9):
            schedule.append(max(schedule[-1] / 10.0, self.eps))
        return tuple(schedule)

    def _validate(self) -> None:
        _choice("metric", self.metric, METRICS)
        _choice("init", self.init, INITS)
        _choice("method", self.method, METHODS)
        _choice("rule", self.rule, RULES)
        _choice("fidelity", self.fidelity, FIDELITIES)
        _choice("match", self.match, MATCHES)
        _choice("end_stiffening", self.end_stiffening, STIFFENINGS)
        _integer("steps", self.steps, 2, "a path needs at least its two end curves")
        _integer("points", self.points, 8, "fewer points cannot represent a shape")
        _integer("max_iterations", self.max_iterations, 1, "")
        _integer("relax_iterations", self.relax_iterations, 1, "")
        _integer("chunk", self.chunk, 1, "")
        _integer("lbfgs_memory", self.lbfgs_memory, 1, "")
        for name in (
            "steps",
            "points",
            "max_iterations",
            "relax_iterations",
            "chunk",
            "lbfgs_memory",
        ):
            # Plain ints, so options hash the same whatever integer type came in.
            object.__setattr__(self, name, int(getattr(self, name)))
        try:
            given = DEFAULT_WEIGHTS[self.metric] if self.weights is None else self.weights
            weights = tuple(float(w) for w in given)  # type: ignore[union-attr]
        except TypeError:
            raise InputError(f"weights must be three numbers, got {self.weights!r}") from None
        if len(weights) != 3 or not all(math.isfinite(w) and w >= 0 for w in weights):
            raise InputError(f"weights must be three finite numbers >= 0, got {self.weights!r}")
        if sum(weights) == 0:
            raise InputError("weights are all zero: the metric would measure nothing")
        object.__setattr__(self, "weights", weights)
        if self.metric == "bv2":
            _positive("eps", self.eps)
            _positive("eps_start", self.eps_start)
            if self.eps_start < self.eps:
                raise InputError(
                    f"eps_start ({self.eps_start}) must be >= eps ({self.eps}): the "
                    "continuation goes from smooth to sharp"
                )
        else:
            _non_negative("eps", self.eps)
        _positive("tolerance", self.tolerance)
        _positive("kernel_sigma", self.kernel_sigma)
        _positive("kernel_delta", self.kernel_delta)
        _non_negative("fidelity_weight", self.fidelity_weight)
        _positive("clearance", self.clearance)
        _positive("barrier_weight", self.barrier_weight)
        if not 0 < float(self.corner_angle) < 180:
            raise InputError(f"corner_angle must be in (0, 180) degrees, got {self.corner_angle}")
        for name in (
            "closed",
            "align_translation",
            "align_rotation",
            "exact_ends",
            "slide_end",
            "slide_continuation",
            "balance_slide",
            "second_start",
            "precondition",
            "relax_to_final_eps",
            "self_avoid",
            "compile_ahead",
        ):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"{name} must be True or False, got {getattr(self, name)!r}")


def _choice(name: str, value: object, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise InputError(f"unknown {name} {value!r}; choose one of {', '.join(allowed)}")


def _integer(name: str, value: object, minimum: int, why: str) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        reason = f" ({why})" if why else ""
        raise InputError(f"{name} must be an integer >= {minimum}{reason}, got {value!r}")


def _is_real(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _positive(name: str, value: object) -> None:
    if not _is_real(value) or not math.isfinite(value) or value <= 0:
        raise InputError(f"{name} must be a finite number > 0, got {value!r}")


def _non_negative(name: str, value: object) -> None:
    if not _is_real(value) or not math.isfinite(value) or value < 0:
        raise InputError(f"{name} must be a finite number >= 0, got {value!r}")
