# SPDX-License-Identifier: GPL-3.0-or-later
"""Plane geometry between Blender's 3D world and the solver's 2D curves (numpy, no ``bpy``).

The solver works on ``(m, 2)`` arrays. Both shapes of a morph (every spline of each) must
lie in one plane; this module finds it (the local XY plane of a 2D curve, else the best-fit
plane of all points), checks that both really lie in it, and maps points between world
space and the plane's coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import MorphError

# Blender stores coordinates and matrices as float32 (about 1e-7 relative), so a point
# farther than 100 times that from the plane really leaves it rather than being rounding.
PLANAR_RTOL = 1e-5

# Below this, relative to the size of both curves together, a curve has no extent to morph.
ZERO_SIZE_RTOL = 1e-6
ZERO_SIZE_ATOL = 1e-9


@dataclass(frozen=True)
class Shape:
    """The splines of one curve or text object, read from Blender, in world space.

    Attributes:
        name: the object's name, for messages.
        splines: one ``shape=[m_i, 3]`` float64 array of world coordinates per spline, in
            the object's order: a closed one's last point not repeated, an open one from its
            first point to its last.
        is_2d: the curve data is 2D (``dimensions == '2D'``): its points lie in its local XY.
        matrix_world: ``shape=[4, 4]`` float64, the object's world matrix.
        material_indices: each spline's material slot index, for the bake.
        smooth: each spline's smooth shading flag, for the bake.
        labels: what reports call each spline: a text's letter, else the spline's number.
        cyclic: each spline's ``use_cyclic_u``: closed (``True``) or open; empty means every
            spline is closed.
    """

    name: str
    splines: tuple[np.ndarray, ...]
    is_2d: bool
    matrix_world: np.ndarray
    material_indices: tuple[int, ...] = ()
    smooth: tuple[bool, ...] = ()
    labels: tuple[str, ...] = ()
    cyclic: tuple[bool, ...] = ()

    def is_closed(self, index: int) -> bool:
        """Whether spline ``index`` is closed (cyclic)."""
        return not self.cyclic or self.cyclic[index]

    @property
    def closed_flags(self) -> tuple[bool, ...]:
        """Every spline's :meth:`is_closed`, in order."""
        return tuple(self.is_closed(index) for index in range(len(self.splines)))

    @property
    def points(self) -> np.ndarray:
        """Every spline's points together, ``shape=[sum m_i, 3]``: for sizes and planes."""
        return np.concatenate(self.splines) if len(self.splines) > 1 else self.splines[0]

    def spline_label(self, index: int) -> str:
        """How messages name one spline: the object alone when it has only that one."""
        if len(self.splines) == 1:
            return f"'{self.name}'"
        return f"'{self.name}' (spline {index} of {len(self.splines)})"


@dataclass(frozen=True)
class Plane:
    """An oriented plane with an orthonormal frame: ``origin + x u + y v``, normal ``u × v``."""

    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray

    @property
    def normal(self) -> np.ndarray:
        return np.cross(self.u, self.v)

    def to_plane(self, points: np.ndarray) -> np.ndarray:
        """World points ``shape=[..., 3]`` to plane coordinates ``shape=[..., 2]``."""
        offset = np.asarray(points, dtype=np.float64) - self.origin
        return np.stack([offset @ self.u, offset @ self.v], axis=-1)

    def from_plane(self, coordinates: np.ndarray) -> np.ndarray:
        """Plane coordinates ``shape=[..., 2]`` to world points ``shape=[..., 3]``."""
        coordinates = np.asarray(coordinates, dtype=np.float64)
        return self.origin + coordinates[..., :1] * self.u + coordinates[..., 1:] * self.v

    def distances(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance of each world point ``shape=[m, 3]`` to the plane."""
        return np.abs((np.asarray(points, dtype=np.float64) - self.origin) @ self.normal)


def transform_points(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply an affine ``shape=[4, 4]`` matrix to points ``shape=[..., 3]`` (float64)."""
    points = np.asarray(points, dtype=np.float64)
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def diameter(points: np.ndarray) -> float:
    """Diagonal of the axis-aligned bounding box: a cheap size that is never below the true one."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) == 0:
        return 0.0
    return float(np.linalg.norm(np.ptp(points, axis=0)))


def signed_area(curve: np.ndarray) -> float:
    """Shoelace area of a closed polygon ``shape=[m, 2]`` (positive counter-clockwise)."""
    x, y = curve[:, 0], curve[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _unit(vector: np.ndarray) -> np.ndarray | None:
    length = float(np.linalg.norm(vector))
    return vector / length if length > 1e-12 else None


def _frame(origin: np.ndarray, normal: np.ndarray, x_hint: np.ndarray) -> Plane:
    """A right-handed frame of the plane through ``origin`` with ``normal``.

    ``u`` follows ``x_hint`` projected onto the plane (the object's local X, so the solver
    sees the curve the way the user drew it); any in-plane axis when that degenerates.
    """
    n = _unit(normal)
    assert n is not None
    for hint in (x_hint, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        u = _unit(hint - (hint @ n) * n)
        if u is not None:
            break
    return Plane(origin=np.asarray(origin, dtype=np.float64), u=u, v=np.cross(n, u))


def local_xy_plane(matrix_world: np.ndarray) -> Plane | None:
    """The world-space image of an object's local XY plane; ``None`` if the matrix is singular."""
    x_axis, y_axis = matrix_world[:3, 0], matrix_world[:3, 1]
    normal = _unit(np.cross(x_axis, y_axis))
    if normal is None:
        return None
    return _frame(matrix_world[:3, 3], normal, x_axis)


def fit_plane(points: np.ndarray, reference: np.ndarray) -> Plane | None:
    """Least-squares plane of ``shape=[m, 3]`` points; ``None`` if they are (nearly) collinear.

    The normal is oriented like ``reference[:3, 2]`` (the source's local Z) and ``u`` like its
    local X, so the result does not flip between runs.
    """
    centre = points.mean(axis=0)
    _, singular_values, axes = np.linalg.svd(points - centre, full_matrices=False)
    if singular_values[1] <= 1e-9 * max(singular_values[0], 1e-300):
        return None
    normal = axes[2]
    z_hint = reference[:3, 2]
    if normal @ z_hint < 0 or (abs(normal @ z_hint) < 1e-9 and normal @ [0, 0, 1] < 0):
        normal = -normal
    return _frame(centre, normal, reference[:3, 0])


def shared_plane(source: Shape, target: Shape) -> Plane:
    """The one plane both shapes lie in, every spline of each.

    A 2D curve's local XY plane when either curve is 2D (the source's first), since that is
    where Blender keeps its points; otherwise the best-fit plane of all points.

    Raises:
        MorphError: zero size, a curve that is not planar, or curves in different planes.
    """
    both = np.concatenate([source.points, target.points])
    size = diameter(both)
    for shape in (source, target):
        if np.linalg.matrix_rank(shape.matrix_world[:3, :3], tol=1e-12) < 3:
            raise MorphError(
                f"'{shape.name}' has zero size: its object scale is 0 on some axis; "
                "give it a non-zero scale"
            )
        if diameter(shape.points) <= max(ZERO_SIZE_RTOL * size, ZERO_SIZE_ATOL):
            raise MorphError(
                f"'{shape.name}' has zero size: all its points coincide; move its points apart"
            )

    plane: Plane | None = None
    for shape in (source, target):
        if shape.is_2d:
            plane = local_xy_plane(shape.matrix_world)
            break
    if plane is None:
        plane = fit_plane(both, source.matrix_world)
        if plane is None:
            raise MorphError(
                f"'{source.name}' and '{target.name}' lie on one straight line, so they span "
                "no plane; give them some area"
            )

    tolerance = PLANAR_RTOL * size
    deviations = {
        shape.name: float(plane.distances(shape.points).max()) for shape in (source, target)
    }
    for shape in (source, target):
        own_plane = local_xy_plane(shape.matrix_world) if shape.is_2d else None
        if own_plane is None:
            own_plane = fit_plane(shape.points, shape.matrix_world)
        own_deviation = (
            float(own_plane.distances(shape.points).max()) if own_plane is not None else 0.0
        )
        if own_deviation > tolerance:
            where = "its local XY plane" if shape.is_2d else "their best-fit plane"
            raise MorphError(
                f"'{shape.name}' is not planar (its points leave {where} by "
                f"{own_deviation:.3g}); flatten it, e.g. scale it to 0 along its normal"
            )
    worst = max(deviations, key=deviations.get)
    if deviations[worst] > tolerance:
        raise MorphError(
            f"'{source.name}' and '{target.name}' lie in different planes ('{worst}' is "
            f"{deviations[worst]:.3g} away from the shared plane); move or rotate one into "
            "the other's plane"
        )

    for shape in (source, target):
        for index, spline in enumerate(shape.splines):
            if not shape.is_closed(index):
                # An open stroke bounds no area; it needs only a length.
                if diameter(spline) <= max(ZERO_SIZE_RTOL * size, ZERO_SIZE_ATOL):
                    raise MorphError(
                        f"{shape.spline_label(index)} is an open spline whose points all "
                        "coincide; an open curve needs at least 2 distinct points"
                    )
                continue
            area = abs(signed_area(plane.to_plane(spline)))
            if area <= (ZERO_SIZE_RTOL * size) ** 2:
                raise MorphError(
                    f"{shape.spline_label(index)} has zero area: its points lie on one line; "
                    "give it some width"
                )
    return plane


def smooth_handles(points: np.ndarray, closed: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Catmull-Rom handles of a polygon ``shape=[n, 3]``: ``(left, right)``.

    The Bezier curve through the points with these handles is C¹ and passes through every
    point, so the baked shape keys stay exactly on the geodesic's vertices. An open polygon
    (``closed=False``) takes the one-sided difference at its two ends, where it has only one
    neighbour.
    """
    if not closed:
        padded = np.concatenate([points[:1], points, points[-1:]])
        tangent = (padded[2:] - padded[:-2]) / 6.0
        # At an end the difference spans one edge, not two: the same handle length.
        tangent[[0, -1]] *= 2.0
        return points - tangent, points + tangent
    tangent = (np.roll(points, -1, axis=0) - np.roll(points, 1, axis=0)) / 6.0
    return points - tangent, points + tangent
