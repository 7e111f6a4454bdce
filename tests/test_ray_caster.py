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
