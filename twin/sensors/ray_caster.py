"""The sonar's rays against the arena's static geometry, cast analytically in compiled code.

The sonar's rays see only the geoms of the group it casts against (group 0, the arena's: the
robot's geoms are all in other groups), and every one of those lies on the world body: the floor
plane, the wall boxes, the round objects and the floor's bumps (cylinders; model/arenas.py). So
their poses are fixed, and one record of them (:data:`RAY_GEOM`, one row per geom, made once per
model by :func:`arena_geometry`) is all a burst needs: :func:`cast_rays` intersects each ray with
each row by the same formulas as MuJoCo's ``mj_multiRay`` (engine_ray.c: ``ray_plane``,
``ray_box``, ``ray_cylinder``, their bounding spheres, its cut-off test, as MuJoCo 4.1 makes
it) and returns the same
(geom id, distance, normal), without the per-call set-up of ``mj_multiRay`` (its spherical
bounding angles of every geom, its stack) that costs more than the intersections themselves.
What does not depend on the ray (the origin in each geom's frame, its bounding-sphere test where
the origin is inside the sphere, how near the geom comes) is worked out once per cast; a face
the ray points away from is skipped before its division, and a geom no nearer than the ray's
best hit so far is not tested: the same numbers, bit for bit.
``tests/test_ray_caster.py`` compares the caster with ``mj_multiRay`` on every arena and with the
plain formulas to the bit."""

from __future__ import annotations

import math

import mujoco
import numpy as np
from controllers.compiled import njit

MJ_MINVAL = 1e-15  # MuJoCo's mjMINVAL (mjtnum.h), the smallest value its ray functions divide by
PLANE, CYLINDER, BOX = int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(
    mujoco.mjtGeom.mjGEOM_BOX)
CAST_TYPES = {PLANE: "plane", CYLINDER: "cylinder", BOX: "box"}
WORK_SIZE = 9  # cast_rays_into's working space: the ray, its direction in a geom's frame, a normal
# A geom is passed over for a ray whose best hit so far is nearer than any of its points, by
# these margins (relative and in metres): far beyond the rounding of the distances compared.
NEAREST_MARGIN = 1e-9
NEAREST_MARGIN_M = 1e-9

# One geom the rays can hit: its id in the model, MuJoCo type, world position and orientation
# (geom_xpos, geom_xmat, row-major), size (geom_size) and bounding radius (geom_rbound).
RAY_GEOM = np.dtype([("geom", np.int64), ("type", np.int64), ("pos", np.float64, 3), ("mat", np.float64, 9),
                     ("size", np.float64, 3), ("rbound", np.float64)])


def arena_geometry(model: mujoco.MjModel, geomgroup: np.ndarray) -> np.ndarray:
    """The geoms ``mj_multiRay`` would test for ``geomgroup`` (static geoms included, visible
    ones only, as its ``ray_eliminate``), in id order, as :data:`RAY_GEOM` rows.

    Raises ValueError where one of them moves (it is not on the world body) or is of a type the
    caster does not cast against (not a plane, box or cylinder): the caster would miss it."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    rows = []
    for g in range(model.ngeom):
        group = min(len(geomgroup) - 1, max(0, int(model.geom_group[g])))
        material = int(model.geom_matid[g])
        alpha = model.mat_rgba[material, 3] if material >= 0 else model.geom_rgba[g, 3]
        if not geomgroup[group] or alpha == 0:
            continue
        name = model.geom(g).name or f"geom {g}"
        if model.geom_bodyid[g] != 0:
            raise ValueError(f"the sonar's rays see {name!r}, which is not on the world body: its caster "
                             "casts against static geometry only (put the robot's geoms outside group 0)")
        if int(model.geom_type[g]) not in CAST_TYPES:
            raise ValueError(f"the sonar's rays see {name!r}, a {mujoco.mjtGeom(model.geom_type[g]).name}: its "
                             f"caster casts against {', '.join(CAST_TYPES.values())} geoms only")
        rows.append((g, int(model.geom_type[g]), data.geom_xpos[g], data.geom_xmat[g], model.geom_size[g],
                     model.geom_rbound[g]))
    return np.array(rows, dtype=RAY_GEOM)


@njit(cache=True)
def _ray_quad(a: float, b: float, c: float) -> float:
    """The smallest non-negative root of a x^2 + 2 b x + c = 0, or -1 (MuJoCo's ray_quad)."""
    det = b * b - a * c
    if det < 0.0 or a < MJ_MINVAL:
        return -1.0
    det = math.sqrt(det)
    x0 = (-b - det) / a
    if x0 >= 0.0:
        return x0
    x1 = (-b + det) / a
    if x1 >= 0.0:
        return x1
    return -1.0


@njit(cache=True)
def _misses_sphere(cast, vec) -> bool:
    """Whether the ray misses a geom's bounding sphere (the box's and cylinder's first test,
    MuJoCo's ray_quad on it), ``cast`` the geom's row of :func:`_cast_setup`. An origin inside
    the sphere (c, its squared distance less the squared radius, < 0) never misses: the larger
    root, (-b + sqrt(b^2 - a c)) / a, is then non-negative, since sqrt(fl(b^2)) is |b| in IEEE
    arithmetic and subtracting a c < 0 only raises it."""
    c = cast[6]
    if c < 0.0:
        return False
    d0, d1, d2 = -cast[3], -cast[4], -cast[5]
    a = vec[0] * vec[0] + vec[1] * vec[1] + vec[2] * vec[2]
    b = vec[0] * d0 + vec[1] * d1 + vec[2] * d2
    return _ray_quad(a, b, c) < 0.0


@njit(cache=True)
def _local_vec(row, vec, lvec) -> None:
    """The ray's direction in the geom's frame (MuJoCo's ray_map; its origin there is per cast,
    :func:`_cast_setup`)."""
    mat = row.mat
    for k in range(3):
        lvec[k] = mat[k] * vec[0] + mat[3 + k] * vec[1] + mat[6 + k] * vec[2]


@njit(cache=True)
def _local_normal_to_world(row, n0: float, n1: float, n2: float, normal) -> None:
    mat = row.mat
    for k in range(3):
        normal[k] = mat[3 * k] * n0 + mat[3 * k + 1] * n1 + mat[3 * k + 2] * n2


@njit(cache=True, inline="always")
def _ahead(numerator: float, direction: float) -> bool:
    """Whether ``numerator / direction`` (``direction`` not 0) is not negative, without the
    division: a quotient of two non-zero numbers has their signs' product (an underflow to 0
    needs a numerator under 1e-300: such a one is divided)."""
    if abs(numerator) < 1e-300:
        return True
    return (numerator > 0.0) == (direction > 0.0)


@njit(cache=True)
def _ray_plane(row, cast, lvec, normal) -> float:
    """Distance to the plane's front face within its rectangle (size <= 0: unbounded), or -1
    (the ray in the plane's frame: its origin ``cast[0:3]``, :func:`_cast_setup`, and ``lvec``)."""
    lpnt0, lpnt1, lpnt2 = cast[0], cast[1], cast[2]
    if lvec[2] > -MJ_MINVAL:
        return -1.0
    x = -lpnt2 / lvec[2]
    if x < 0.0:
        return -1.0
    size = row.size
    p0, p1 = lpnt0 + x * lvec[0], lpnt1 + x * lvec[1]
    if (size[0] <= 0.0 or abs(p0) <= size[0]) and (size[1] <= 0.0 or abs(p1) <= size[1]):
        normal[0], normal[1], normal[2] = row.mat[2], row.mat[5], row.mat[8]
        return x
    return -1.0


@njit(cache=True)
def _ray_box(row, lpnt, lvec, normal) -> float:
    """Distance to the nearest face of the box the ray (in its frame: ``lpnt``, the first
    three of its :func:`_cast_setup` row, and ``lvec``) meets at a non-negative distance, or -1.
    A face the ray points away from is skipped before its division."""
    size = row.size
    x = -1.0
    face_axis, face_side = -1, 0
    for i in range(3):
        if abs(lvec[i]) <= MJ_MINVAL:
            continue
        j, k = (1, 2) if i == 0 else ((0, 2) if i == 1 else (0, 1))
        for side in (-1, 1):
            numerator = side * size[i] - lpnt[i]
            if not _ahead(numerator, lvec[i]):
                continue
            sol = numerator / lvec[i]
            if sol < 0.0:
                continue
            if abs(lpnt[j] + sol * lvec[j]) <= size[j] and abs(lpnt[k] + sol * lvec[k]) <= size[k]:
                if x < 0.0 or sol < x:
                    x, face_axis, face_side = sol, i, side
    if x >= 0.0:
        side = float(face_side)
        _local_normal_to_world(row, side if face_axis == 0 else 0.0, side if face_axis == 1 else 0.0,
                               side if face_axis == 2 else 0.0, normal)
    return x


@njit(cache=True)
def _ray_cylinder(row, lpnt, lvec, normal) -> float:
    """Distance to the cylinder (its flat ends and its round side), or -1 (the ray in its frame,
    as :func:`_ray_box`)."""
    size = row.size
    x = -1.0
    kind = 0  # -1 the bottom, 1 the top, 0 the round side
    if abs(lvec[2]) > MJ_MINVAL:
        for side in (-1, 1):
            numerator = side * size[1] - lpnt[2]
            if not _ahead(numerator, lvec[2]):
                continue
            sol = numerator / lvec[2]
            if sol >= 0.0:
                p0, p1 = lpnt[0] + sol * lvec[0], lpnt[1] + sol * lvec[1]
                if p0 * p0 + p1 * p1 <= size[0] * size[0] and (x < 0.0 or sol < x):
                    x, kind = sol, side
    a = lvec[0] * lvec[0] + lvec[1] * lvec[1]
    b = lvec[0] * lpnt[0] + lvec[1] * lpnt[1]
    c = lpnt[0] * lpnt[0] + lpnt[1] * lpnt[1] - size[0] * size[0]
    sol = _ray_quad(a, b, c)
    if sol >= 0.0 and abs(lpnt[2] + sol * lvec[2]) <= size[1] and (x < 0.0 or sol < x):
        x, kind = sol, 0
    if x >= 0.0:
        if kind == 0:
            n0, n1 = lpnt[0] + lvec[0] * x, lpnt[1] + lvec[1] * x
            norm = math.sqrt(n0 * n0 + n1 * n1)
            if norm < MJ_MINVAL:
                n0, n1 = 1.0, 0.0
            else:
                n0, n1 = n0 * (1.0 / norm), n1 * (1.0 / norm)
            _local_normal_to_world(row, n0, n1, 0.0, normal)
        else:
            _local_normal_to_world(row, 0.0, 0.0, float(kind), normal)
    return x


@njit(cache=True)
def _cast_setup(geoms, pnt, cutoff: float, near, per_geom) -> None:
    """What a cast from ``pnt`` needs of each geom, whatever the ray: whether it is tested at all
    (``near``: a plane always is, another geom unless its bounding sphere lies wholly beyond
    ``cutoff``), and in ``per_geom`` (a row of 8 per geom) the origin in its frame (3), the
    vector from the origin to its centre (3), the squared distance to its centre less its
    bounding sphere's squared radius, and the square of a distance from the origin that no point
    of the geom is nearer than, less a margin (:data:`NEAREST_MARGIN`): to the box itself, to a
    cylinder's bounding sphere; 0 for a plane."""
    for g in range(geoms.shape[0]):
        row = geoms[g]
        w = per_geom[g]
        d0, d1, d2 = row.pos[0] - pnt[0], row.pos[1] - pnt[1], row.pos[2] - pnt[2]
        near[g] = row.type == PLANE or math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) <= cutoff + row.rbound
        mat = row.mat
        e0, e1, e2 = pnt[0] - row.pos[0], pnt[1] - row.pos[1], pnt[2] - row.pos[2]
        for k in range(3):
            w[k] = mat[k] * e0 + mat[3 + k] * e1 + mat[6 + k] * e2
        w[3], w[4], w[5] = d0, d1, d2
        size = row.size
        if row.type == BOX:
            radius_sqr = size[0] * size[0] + size[1] * size[1] + size[2] * size[2]
        else:
            radius_sqr = size[0] * size[0] + size[1] * size[1]
        w[6] = e0 * e0 + e1 * e1 + e2 * e2 - radius_sqr
        if row.type == BOX:
            o0, o1, o2 = max(abs(w[0]) - size[0], 0.0), max(abs(w[1]) - size[1], 0.0), max(abs(w[2]) - size[2], 0.0)
            nearest_sqr = o0 * o0 + o1 * o1 + o2 * o2
        elif row.type == PLANE:
            nearest_sqr = 0.0
        else:
            beyond = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2) - row.rbound
            nearest_sqr = beyond * beyond if beyond > 0.0 else 0.0
        w[7] = nearest_sqr * (1.0 - NEAREST_MARGIN)


@njit(cache=True)
def cast_rays(geoms, pnt, vec, n: int, cutoff: float, geomid, dist, normal) -> None:
    """Cast ``n`` rays from ``pnt`` along ``vec`` (n x 3, flattened) against the :data:`RAY_GEOM`
    rows ``geoms``, as ``mj_multiRay`` does: for each ray the nearest geom hit at a non-negative
    distance (in units of the ray's length), its id in ``geomid`` (-1: none), the distance in
    ``dist`` (-1: none) and the surface's normal in ``normal`` (n x 3, flattened; 0 where none).
    A geom whose bounding sphere lies wholly beyond ``cutoff`` is not tested, a plane always is
    (MuJoCo 4.1's cut-off: a hit beyond ``cutoff`` on a geom that is tested is returned).
    :func:`cast_rays_into` with its working space made here."""
    cast_rays_into(geoms, pnt, vec, n, cutoff, geomid, dist, normal, np.empty(WORK_SIZE),
                   np.empty(geoms.shape[0], dtype=np.bool_), np.empty((geoms.shape[0], 8)))


@njit(cache=True)
def cast_rays_into(geoms, pnt, vec, n: int, cutoff: float, geomid, dist, normal, work, near, per_geom) -> None:
    """:func:`cast_rays` in the caller's working space: ``work`` (:data:`WORK_SIZE` numbers),
    ``near`` (a flag per row of ``geoms``) and ``per_geom`` (8 numbers per row: what the cast
    needs of each geom whatever the ray, :func:`_cast_setup`), so that a burst's many casts
    allocate nothing and work out once per cast what does not depend on the ray."""
    m = geoms.shape[0]
    _cast_setup(geoms, pnt, cutoff, near, per_geom)
    ray, lvec, found = work[0:3], work[3:6], work[6:9]
    for i in range(n):
        ray[0], ray[1], ray[2] = vec[3 * i], vec[3 * i + 1], vec[3 * i + 2]
        best, hit = -1.0, -1
        normal[3 * i], normal[3 * i + 1], normal[3 * i + 2] = 0.0, 0.0, 0.0
        length_sqr = ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]
        if length_sqr >= MJ_MINVAL:
            length = math.sqrt(length_sqr)
            for g in range(m):
                if not near[g]:
                    continue
                row = geoms[g]
                cast = per_geom[g]
                # a geom none of whose points is as near as the best hit so far cannot replace it
                # (only a nearer hit does): its test is skipped
                if best >= 0.0:
                    reach = best * length * (1.0 + NEAREST_MARGIN) + NEAREST_MARGIN_M
                    if cast[7] > reach * reach:
                        continue
                if row.type != PLANE and _misses_sphere(cast, ray):
                    continue
                _local_vec(row, ray, lvec)
                if row.type == PLANE:
                    x = _ray_plane(row, cast, lvec, found)
                elif row.type == BOX:
                    x = _ray_box(row, cast, lvec, found)
                else:
                    x = _ray_cylinder(row, cast, lvec, found)
                if x >= 0.0 and (x < best or best < 0.0):
                    best, hit = x, row.geom
                    normal[3 * i], normal[3 * i + 1], normal[3 * i + 2] = found[0], found[1], found[2]
        geomid[i], dist[i] = hit, best
