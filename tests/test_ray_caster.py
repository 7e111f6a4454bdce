"""The sonar's compiled caster against MuJoCo's mj_multiRay: the same hits on every arena."""

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from model.arenas import ARENAS, Bump
from model.geometry import yaw_quat
from model.scene import load_scene
from twin.sensors.ray_caster import BOX, CYLINDER, PLANE, arena_geometry, cast_rays
from twin.sensors.sonar import SonarArray
from twin.sensors.sonar_kernels import cast_fan

POSES = 30  # robot poses per arena, each firing all eight fans
TOLERANCE_M = 1e-9


def multi_ray(model, data, sonar, origin, vec, bodyexclude):
    """What today's mj_multiRay path returns for the rays: geom ids, distances, normals."""
    n = len(vec) // 3
    geomid, dist, normal = np.zeros(n, np.int32), np.zeros(n), np.zeros(3 * n)
    mujoco.mj_multiRay(model, data, origin, vec, sonar.geomgroup, 1, bodyexclude, geomid, dist, normal, n,
                       sonar.params.max_range_m)
    return geomid, dist, normal


def caster(sonar, origin, vec):
    n = len(vec) // 3
    geomid, dist, normal = np.zeros(n, np.int32), np.zeros(n), np.zeros(3 * n)
    cast_rays(sonar.arena, origin, vec, n, sonar.params.max_range_m, geomid, dist, normal)
    return geomid, dist, normal


def second_rays(sonar, origin, vec, geomid, dist, normal):
    """Every ray a second reflection could cast from the first hits (as second_echoes builds
    them, from 0.1 mm off the surface): the mirrored ray and the scattering pattern about the normal."""
    pattern = sonar.tables.scatter_dirs
    for i in np.flatnonzero(geomid >= 0):
        d, n = vec[3 * i:3 * i + 3], normal[3 * i:3 * i + 3]
        point = origin + d * dist[i] + 1e-4 * n
        t1 = np.array([-n[1], n[0], 0.0])
        t1 = t1 / np.linalg.norm(t1) if np.linalg.norm(t1) > 1e-6 else np.array([1.0, 0.0, 0.0])
        frame = np.stack([t1, np.cross(n, t1), n], axis=1)
        rays = np.vstack([d - 2.0 * (d @ n) * n, pattern @ frame.T])
        yield point, rays.ravel()


@pytest.mark.parametrize("arena", list(ARENAS))
def test_caster_finds_what_mj_multiray_finds_for_every_fan_and_second_reflection(arena):
    scene = load_scene(arena)
    model, data = scene.model, scene.make_data()
    sonar = SonarArray(model)
    views, s = sonar.views(data), sonar.kernel.scratch
    head_body = int(model.site_bodyid[sonar.site_ids[0]])
    root = model.joint("root").qposadr[0]
    half_x, half_y = (e / 2 for e in scene.arena.extent_m)
    rng = np.random.default_rng(7)
    hit_types = {PLANE: 0, BOX: 0, CYLINDER: 0}
    types = dict(zip(sonar.arena["geom"], sonar.arena["type"]))
    first = second = 0
    for _ in range(POSES):
        data.qpos[root:root + 2] = rng.uniform(-half_x, half_x), rng.uniform(-half_y, half_y)
        data.qpos[root + 3:root + 7] = yaw_quat(rng.uniform(-math.pi, math.pi))
        mujoco.mj_kinematics(model, data)
        for site in sonar.site_ids:
            cast_fan(views, sonar.kernel, site)
            want = multi_ray(model, data, sonar, s.origin, s.vec, head_body)
            for got, expected in zip((s.geomid, s.dist, s.normal), want):
                np.testing.assert_allclose(got, expected, rtol=0, atol=TOLERANCE_M)
            first += len(s.geomid)
            for g in s.geomid[s.geomid >= 0]:
                hit_types[types[g]] += 1
            for point, rays in second_rays(sonar, s.origin.copy(), s.vec, s.geomid, s.dist, s.normal):
                got, want = caster(sonar, point, rays), multi_ray(model, data, sonar, point, rays, -1)
                assert np.array_equal(got[0], want[0]), "a second-reflection ray found another surface"
                np.testing.assert_allclose(got[1], want[1], rtol=0, atol=TOLERANCE_M)
                np.testing.assert_allclose(got[2], want[2], rtol=0, atol=TOLERANCE_M)
                second += len(got[0])
                for g in got[0][got[0] >= 0]:
                    hit_types[types[g]] += 1
    assert first == POSES * 8 * len(sonar.tables.directions) and second > first
    assert hit_types[PLANE] > 0
    assert hit_types[BOX] > 0 or not scene.arena.walls
    assert hit_types[CYLINDER] > 0 or not scene.arena.cylinders


def test_caster_matches_mj_multiray_on_bumps_and_from_inside_geoms():
    """Random rays from anywhere in a room with floor bumps (inside walls and objects too), and
    from far outside it (MuJoCo's cut-off: geoms out of the sonar's range are not tested)."""
    arena = ARENAS["objects"]
    bumped = replace(arena, bumps=(Bump("bump_1", (0.5, -0.5), 0.01, 1.0, 30.0),
                                   Bump("bump_2", (-0.5, 1.0), 0.015, 0.6, 100.0)))
    scene = load_scene(bumped)
    model, data = scene.model, scene.make_data()
    sonar = SonarArray(model)
    assert CYLINDER in sonar.arena["type"] and len(sonar.arena) == model.ngeom - (model.geom_group != 0).sum()
    rng = np.random.default_rng(3)
    for k in range(300):
        if k < 200:
            origin = np.array([rng.uniform(-3.1, 3.1), rng.uniform(-2.6, 2.6), rng.uniform(0.001, 0.6)])
            rays = rng.normal(size=(60, 3))
        else:  # from 8 to 25 m out, towards the room: walls beyond the cut-off are not tested
            bearing = rng.uniform(-math.pi, math.pi)
            origin = rng.uniform(8.0, 25.0) * np.array([math.cos(bearing), math.sin(bearing), 0.0])
            origin[2] = 0.2
            rays = -origin + rng.normal(scale=1.5, size=(60, 3))
        rays = (rays / np.linalg.norm(rays, axis=1)[:, None]).ravel()
        got, want = caster(sonar, origin, rays), multi_ray(model, data, sonar, origin, rays, -1)
        assert np.array_equal(got[0], want[0])
        np.testing.assert_allclose(got[1], want[1], rtol=0, atol=TOLERANCE_M)
        np.testing.assert_allclose(got[2], want[2], rtol=0, atol=TOLERANCE_M)


def test_geometry_the_caster_cannot_follow_is_refused():
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    body = spec.worldbody.add_body(name="cart")
    body.add_freejoint()
    body.add_geom(name="crate", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.1])
    with pytest.raises(ValueError, match="'crate', which is not on the world body"):
        arena_geometry(spec.compile(), np.array([1, 0, 0, 0, 0, 0], np.uint8))
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0])
    with pytest.raises(ValueError, match="'ball', a mjGEOM_SPHERE"):
        arena_geometry(spec.compile(), np.array([1, 0, 0, 0, 0, 0], np.uint8))


def _reference_cast(geoms, pnt, vec, cutoff):
    """The caster's formulas as MuJoCo writes them, plainly, in Python (the same IEEE doubles):
    each ray taken to each geom's frame, every box and cylinder behind its bounding-sphere test,
    every face divided. What the compiled caster works out once per cast or skips must not
    change a bit of it."""
    def quad(a, b, c):
        det = b * b - a * c
        if det < 0.0 or a < 1e-15:
            return -1.0
        det = math.sqrt(det)
        if (-b - det) / a >= 0.0:
            return (-b - det) / a
        return (-b + det) / a if (-b + det) / a >= 0.0 else -1.0

    n = len(vec) // 3
    geomid, dist, normal = np.full(n, -1), np.full(n, -1.0), np.zeros(3 * n)
    near = [row["type"] == PLANE or math.sqrt(sum((row["pos"][k] - pnt[k]) ** 2 for k in range(3)))
            <= cutoff + row["rbound"] for row in geoms]
    for i in range(n):
        ray = [float(v) for v in vec[3 * i:3 * i + 3]]
        if ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2] < 1e-15:
            continue
        best = -1.0
        for g, row in enumerate(geoms):
            if not near[g]:
                continue
            mat, pos, size = [float(v) for v in row["mat"]], row["pos"], [float(v) for v in row["size"]]
            d = [float(pnt[k]) - float(pos[k]) for k in range(3)]
            if row["type"] != PLANE:
                radius_sqr = size[0] * size[0] + size[1] * size[1] + (size[2] * size[2] if row["type"] == BOX else 0.0)
                b = ray[0] * d[0] + ray[1] * d[1] + ray[2] * d[2]
                if quad(ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2], b,
                        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - radius_sqr) < 0.0:
                    continue
            lp = [mat[k] * d[0] + mat[3 + k] * d[1] + mat[6 + k] * d[2] for k in range(3)]
            lv = [mat[k] * ray[0] + mat[3 + k] * ray[1] + mat[6 + k] * ray[2] for k in range(3)]
            x, local = -1.0, None
            if row["type"] == PLANE:
                if lv[2] <= -1e-15 and -lp[2] / lv[2] >= 0.0:
                    x = -lp[2] / lv[2]
                    if not ((size[0] <= 0.0 or abs(lp[0] + x * lv[0]) <= size[0])
                            and (size[1] <= 0.0 or abs(lp[1] + x * lv[1]) <= size[1])):
                        x = -1.0
                world = (mat[2], mat[5], mat[8])
            elif row["type"] == BOX:
                for a in range(3):
                    if abs(lv[a]) <= 1e-15:
                        continue
                    j, k = [(1, 2), (0, 2), (0, 1)][a]
                    for side in (-1, 1):
                        sol = (side * size[a] - lp[a]) / lv[a]
                        if sol >= 0.0 and abs(lp[j] + sol * lv[j]) <= size[j] and \
                                abs(lp[k] + sol * lv[k]) <= size[k] and (x < 0.0 or sol < x):
                            x, local = sol, [float(side) if m == a else 0.0 for m in range(3)]
            else:
                if abs(lv[2]) > 1e-15:
                    for side in (-1, 1):
                        sol = (side * size[1] - lp[2]) / lv[2]
                        if sol >= 0.0:
                            p0, p1 = lp[0] + sol * lv[0], lp[1] + sol * lv[1]
                            if p0 * p0 + p1 * p1 <= size[0] * size[0] and (x < 0.0 or sol < x):
                                x, local = sol, [0.0, 0.0, float(side)]
                sol = quad(lv[0] * lv[0] + lv[1] * lv[1], lv[0] * lp[0] + lv[1] * lp[1],
                           lp[0] * lp[0] + lp[1] * lp[1] - size[0] * size[0])
                if sol >= 0.0 and abs(lp[2] + sol * lv[2]) <= size[1] and (x < 0.0 or sol < x):
                    n0, n1 = lp[0] + lv[0] * sol, lp[1] + lv[1] * sol
                    norm = math.sqrt(n0 * n0 + n1 * n1)
                    x, local = sol, [n0 * (1.0 / norm), n1 * (1.0 / norm), 0.0] if norm >= 1e-15 else [1.0, 0.0, 0.0]
            if row["type"] != PLANE and x >= 0.0:
                world = tuple(mat[3 * k] * local[0] + mat[3 * k + 1] * local[1] + mat[3 * k + 2] * local[2]
                              for k in range(3))
            if x >= 0.0 and (x < best or best < 0.0):
                best, geomid[i], normal[3 * i:3 * i + 3] = x, row["geom"], world
        dist[i] = best
    return geomid, dist, normal


def test_the_caster_is_the_plain_formulas_to_the_bit():
    """What the caster works out once per cast (each geom's frame, its bounding-sphere test
    where the origin is inside the sphere) and what it skips (faces the ray points away from,
    before their division; geoms no nearer than the ray's best hit so far) leave every hit as
    the plain formulas make it, bit for bit: rays from
    inside and outside the room, the walls and objects, from on a wall's face and along it."""
    arena = ARENAS["objects"]
    bumped = replace(arena, bumps=(Bump("bump_1", (0.5, -0.5), 0.01, 1.0, 30.0),))
    scene = load_scene(bumped)
    sonar = SonarArray(scene.model)
    geoms = sonar.arena
    rng = np.random.default_rng(11)
    origins = [np.array([rng.uniform(-3.1, 3.1), rng.uniform(-2.6, 2.6), rng.uniform(0.001, 0.6)]) for _ in range(60)]
    walls = geoms[geoms["type"] == BOX]
    for row in walls[:4]:  # on a face of the wall, exactly (its local x at +size)
        mat = row["mat"].reshape(3, 3)
        origins.append(row["pos"] + mat @ np.array([row["size"][0], 0.3 * row["size"][1], 0.0]))
    origins.append(np.array([12.0, 0.0, 0.2]))  # beyond the cut-off of the far walls
    types = dict(zip(geoms["geom"], geoms["type"]))
    hit_types = set()
    hits = 0
    for origin in origins:
        rays = rng.normal(size=(40, 3))
        rays[:4, 2] = 0.0  # level rays, and rays along the walls' axes
        rays[4:8] = np.eye(3)[[0, 1, 0, 1]] * np.array([[1], [1], [-1], [-1]])
        rays = (rays / np.linalg.norm(rays, axis=1)[:, None]).ravel()
        got = caster(sonar, origin, rays)
        want = _reference_cast(geoms, origin, rays, sonar.params.max_range_m)
        for a, b in zip(got, want):
            assert np.array_equal(a, b), origin
        hits += int((got[0] >= 0).sum())
        hit_types |= {types[g] for g in got[0][got[0] >= 0]}
    assert hits > 1000 and hit_types == {PLANE, BOX, CYLINDER}
