"""Compiled kernels of the sonar model (numba): the same equations as described in
:mod:`twin.sensors.sonar`, written as loops so a burst costs microseconds, not a millisecond of
numpy calls; Python (:class:`twin.sensors.sonar.SonarArray`, EERUF) calls these same kernels.

What they read, by name:

* :data:`SONAR_RECORD`, the sonar's parameters (a :class:`SonarArray` is its view);
* :class:`FanTables`, the fan's fixed tables (ray directions, weights, the directivity, the
  second reflection's pattern, each geom's roughness, the transducers' sites);
* :class:`BurstScratch`, a burst's working space;
* :class:`StoreArrays`, the arrival store (the echoes still travelling);
* the arena's geometry (:data:`twin.sensors.ray_caster.RAY_GEOM` rows), which the rays are cast
  against by :func:`twin.sensors.ray_caster.cast_rays_into`;
* :data:`DETECTOR_RECORD`, a range timer's constants in one mode;
* the firing queue (:data:`FIRING_RECORD` and its rows, :data:`FIRING_ROW`, :data:`FIRED_ROW`);
* :class:`twin.mujoco_c.MjViews`, the model and data (the transducers' sites).

Each kernel is tested against the physics through the sonar's own tests."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from controllers.compiled import njit
from model.thesis import SONAR_COUNT
from twin.sensors.ray_caster import WORK_SIZE, cast_rays_into

SENSOR_SPACING_RAD = 2.0 * math.pi / SONAR_COUNT  # the transducers' spacing round the head
# A bound on a second-reflection arrival's intensity is raised by this before it is compared with
# the floor, so that the directivity table's interpolation (at most 1, give or take rounding)
# can never make an arrival the bound rejected pass the floor (second_echoes).
_BOUND_MARGIN = 1.0 + 1e-9

# The sonar's parameters as the kernels read them (SonarArray's record; names as SonarParams's,
# the angles in radians, and what SonarArray derives: the weakest second-reflection arrival kept,
# the acceptance of a pattern ray at a specular second surface).
SONAR_RECORD = np.dtype([
    ("start_offset_m", np.float64), ("max_range_m", np.float64),
    ("wavelength_m", np.float64), ("speed_of_sound_m_s", np.float64), ("diffuse_albedo", np.float64),
    ("specular_reflectivity", np.float64), ("transducer_radius_m", np.float64), ("fan_step_rad", np.float64),
    ("second_bounce_floor_intensity", np.float64), ("scatter_acceptance_rad", np.float64),
    ("max_time_s", np.float64),
])

# A range timer's constants in one mode (SonarArray makes one per mode): when the receiver opens
# after INIT, how long it listens, the range timer's tick, the burst's pulses, the transducer's
# frequency and ring-up, the detection threshold, the gain ramp (start, end, the time at which it
# is 1), the calibration delay, the speed of sound and the timer's clock.
DETECTOR_RECORD = np.dtype([
    ("listen_from_s", np.float64), ("max_time_s", np.float64), ("tick_s", np.float64), ("pulses", np.int64),
    ("frequency_hz", np.float64), ("q_cycles", np.float64), ("threshold", np.float64),
    ("gain_start_s", np.float64), ("gain_end_s", np.float64), ("gain_reference_s", np.float64),
])


class FanTables(NamedTuple):
    """The fan's fixed tables: per ray (sensor frame, z out of the face) its direction, the
    transmitter's directivity that way, its solid angle and its share of a rough surface's
    second reflection; the directivity's table (angle, intensity); the second reflection's
    cosine-weighted pattern (z the normal); each geom's roughness; the transducers' sites."""

    directions: np.ndarray
    tx_weight: np.ndarray
    solid_angle: np.ndarray
    scatter_share: np.ndarray
    directivity_theta: np.ndarray
    directivity_intensity: np.ndarray
    scatter_dirs: np.ndarray
    roughness_by_geom: np.ndarray
    site_ids: np.ndarray


class BurstScratch(NamedTuple):
    """A burst's working space: the fan's origin, its rays' world directions (flattened) and
    hits (normal, distance, geom); the hits packed (direction, normal, distance, roughness,
    weight, solid angle, share); the second reflection's origin, rays and hits; the receivers'
    positions and axes; the caster's working space (ray_caster.cast_rays_into: WORK_SIZE numbers,
    a flag and a row of 8 per arena geom)."""

    origin: np.ndarray
    vec: np.ndarray
    normal: np.ndarray
    dist: np.ndarray
    geomid: np.ndarray
    hit_dirs: np.ndarray
    hit_normals: np.ndarray
    hit_dist: np.ndarray
    hit_roughness: np.ndarray
    hit_weight: np.ndarray
    hit_solid: np.ndarray
    hit_share: np.ndarray
    second_origin: np.ndarray
    second_vec: np.ndarray
    second_dist: np.ndarray
    second_normal: np.ndarray
    second_geomid: np.ndarray
    rx_pos: np.ndarray
    rx_axes: np.ndarray
    cast_work: np.ndarray
    cast_near: np.ndarray
    cast_geoms: np.ndarray

    @classmethod
    def for_fan(cls, rays: int, scatter_rays: int, transducers: int, geoms: int) -> "BurstScratch":
        """Room for a fan of ``rays``, ``scatter_rays`` per rough hit, ``transducers`` and an
        arena of ``geoms`` rows."""
        m = max(1, scatter_rays)
        z = np.zeros
        return cls(z(3), z(3 * rays), z(3 * rays), z(rays), z(rays, dtype=np.int32), z((rays, 3)), z((rays, 3)),
                   z(rays), z(rays), z(rays), z(rays), z(rays), z(3), z(3 * m), z(m), z(3 * m),
                   z(m, dtype=np.int32), z((transducers, 3)), z((transducers, 3)), z(WORK_SIZE),
                   np.zeros(geoms, dtype=np.bool_), z((geoms, 8)))


class StoreArrays(NamedTuple):
    """The arrival store's arrays (twin.sensors.sonar.ArrivalStore): receiver, time (s),
    intensity, transmitter and path (m) of each arrival, and ``size[0]``, how many are held."""

    receiver: np.ndarray
    time_s: np.ndarray
    intensity: np.ndarray
    transmitter: np.ndarray
    path_m: np.ndarray
    size: np.ndarray


class Sonar(NamedTuple):
    """What a burst needs: the sonar's record (as its one-element array, read ``[0]``: see
    controllers.compiled.record_array), its tables, its scratch space and the arena's geometry
    the rays are cast against (:data:`twin.sensors.ray_caster.RAY_GEOM` rows)."""

    params: np.ndarray
    tables: FanTables
    scratch: BurstScratch
    arena: np.ndarray


# The firing queue's record: the queue's head and tail, the rows logged, and the host's pose
# estimate the log notes at a firing (the twin's loop copies it in from the host's odometry as
# each of its runs starts; a rig without the loop leaves it at 0).
FIRING_RECORD = np.dtype([("head", np.int64), ("tail", np.int64), ("logged", np.int64), ("x_m", np.float64),
                          ("y_m", np.float64), ("theta_rad", np.float64), ("head_angle_rad", np.float64)])
FIRING_ROW = np.dtype([("time_s", np.float64), ("sensor", np.int64), ("round", np.int64)])  # a firing queued
FIRED_ROW = np.dtype([("time_s", np.float64), ("sensor", np.int64), ("round", np.int64), ("x_m", np.float64),
                      ("y_m", np.float64), ("axis_rad", np.float64)])  # a firing made, with the host's pose


class Firing(NamedTuple):
    """EERUF's firing queue as the compiled loop reads it: its record (as its one-element
    array, read ``[0]``), the firings queued
    (:data:`FIRING_ROW`, in time order), those made (:data:`FIRED_ROW`) and each sensor's recent
    and scheduled firing times (sensors x 3), which say who listens."""

    state: np.ndarray
    queue: np.ndarray
    log: np.ndarray
    fire_times: np.ndarray


@njit(cache=True)
def _interp(x: float, grid: np.ndarray, values: np.ndarray) -> float:
    """``values`` at ``x`` on ``grid`` (evenly spaced from 0: each point but the last is its
    index times the step, as np.linspace makes it, which SonarArray checks), linearly; 0.0 from
    the grid's end on. The grid's points are worked out, not read: one table fewer in cache."""
    if x <= grid[0]:
        return values[0]
    if x >= grid[-1]:
        return 0.0
    step = grid[1] - grid[0]
    i = int((x - grid[0]) / step)
    f = (x - i * step) / step
    return values[i] * (1.0 - f) + values[i + 1] * f


@njit(cache=True)
def _toward(px, py, pz, j, rx_pos, rx_axes):
    """From a reflecting point to receiver ``j`` (its position and axis): the unit vector, the
    distance and the cosine of the angle off the receiver's axis (0.0 or less: the receiver
    cannot hear the point). Called per hit and receiver: it takes arrays, not the sonar's
    tuples, so the call stays cheap."""
    ux, uy, uz = rx_pos[j, 0] - px, rx_pos[j, 1] - py, rx_pos[j, 2] - pz
    r_rx = math.sqrt(ux * ux + uy * uy + uz * uz)
    if r_rx < 1e-9:
        return 0.0, 0.0, 0.0, r_rx, 0.0
    ux, uy, uz = ux / r_rx, uy / r_rx, uz / r_rx
    c_rx = -(ux * rx_axes[j, 0] + uy * rx_axes[j, 1] + uz * rx_axes[j, 2])
    if c_rx > 1.0:
        c_rx = 1.0
    return ux, uy, uz, r_rx, c_rx


@njit(cache=True, inline="always")
def _plainly_behind(px, py, pz, j, rx_pos, rx_axes) -> bool:
    """Whether the point lies plainly behind receiver ``j``'s face (its cosine off the axis
    below -1e-12, far beyond the rounding of :func:`_toward`'s, which would then say 0.0 or
    less): the same answer as :func:`_toward`'s cosine, worked out without its square root and
    divisions, so that it can reject first."""
    ux, uy, uz = rx_pos[j, 0] - px, rx_pos[j, 1] - py, rx_pos[j, 2] - pz
    along = ux * rx_axes[j, 0] + uy * rx_axes[j, 1] + uz * rx_axes[j, 2]
    return along > 0.0 and along * along > 1e-24 * (ux * ux + uy * uy + uz * uz)


@njit(cache=True)
def _directivity(c_rx: float, dir_grid, dir_values) -> float:
    """The receiver's directivity (intensity, 1 on its axis) at the cosine ``c_rx`` off its
    axis (:func:`_toward`); 0.0 at or beyond 90 degrees."""
    if c_rx <= 0.0:
        return 0.0
    theta_rx = math.acos(c_rx)
    if theta_rx >= 0.5 * math.pi:
        return 0.0
    return _interp(theta_rx, dir_grid, dir_values)


@njit(cache=True)
def _mirror_reaches(ux, uy, uz, fx, fy, fz, r_rx, transducer_radius, accept_min) -> bool:
    """Whether the mirrored ray (fx, fy, fz) points at the receiver, seen along (ux, uy, uz) at
    ``r_rx``, within its aperture or ``accept_min`` (the rays' spacing)."""
    c_miss = ux * fx + uy * fy + uz * fz
    if c_miss > 1.0:
        c_miss = 1.0
    accept = transducer_radius / r_rx
    if accept < accept_min:
        accept = accept_min
    # cos(a) >= 1 - a^2 / 2, so a cosine below that (with a margin far above acos's rounding)
    # is an angle beyond the acceptance: the same answer as the arc cosine, without it
    if c_miss < 1.0 - 0.5 * accept * accept - 1e-9:
        return False
    return math.acos(c_miss) < accept


@njit(cache=True, inline="always")
def _store_arrival(store, at, receiver, time_s, intensity, path_m) -> None:
    store.receiver[at], store.time_s[at], store.intensity[at], store.path_m[at] = receiver, time_s, intensity, path_m


@njit(cache=True)
def rough_echo(weight: float, d_rx: float, cos_out: float, solid: float, r_rx: float, albedo: float) -> float:
    """The intensity a receiver hears from a ray's patch of a rough (Lambertian) surface: the
    transmitter's directivity ``weight`` that way, the receiver's ``d_rx``, the patch's albedo and
    solid angle, the cosine towards the receiver, over the square of its distance (at least 1 cm)."""
    r_eff = r_rx if r_rx > 0.01 else 0.01
    return weight * d_rx * albedo / math.pi * cos_out * solid / (r_eff * r_eff)


@njit(cache=True)
def square_wall_echo(sonar, range_m: float, intensity) -> None:
    """Each ray's intensity back at its own transducer from a rough wall square on at
    ``range_m`` (the calibration echo, SonarArray.reference_echo), by :func:`rough_echo`."""
    t = sonar.tables
    for i in range(t.directions.shape[0]):
        cos_axis = t.directions[i, 2]
        intensity[i] = rough_echo(t.tx_weight[i], t.tx_weight[i], cos_axis, t.solid_angle[i], range_m / cos_axis,
                                  sonar.params[0].diffuse_albedo)


@njit(cache=True)
def first_echoes(sonar, hits: int, receivers, fire_time: float, store, start: int) -> int:
    """The arrivals at ``receivers`` of the burst's first reflections (the ``hits`` packed in
    ``sonar.scratch``; see SonarArray.burst), written into the store from ``start``; returns how
    many."""
    p, s, t = sonar.params[0], sonar.scratch, sonar.tables
    origin, start_offset, wavelength = s.origin, p.start_offset_m, p.wavelength_m
    albedo, reflectivity, speed = p.diffuse_albedo, p.specular_reflectivity, p.speed_of_sound_m_s
    transducer_radius, accept_min = p.transducer_radius_m, 0.75 * p.fan_step_rad
    rx_pos, rx_axes, dir_grid, dir_values = s.rx_pos, s.rx_axes, t.directivity_theta, t.directivity_intensity
    n_rx = receivers.shape[0]
    count = 0
    for h in range(hits):
        dx, dy, dz = s.hit_dirs[h, 0], s.hit_dirs[h, 1], s.hit_dirs[h, 2]
        nx, ny, nz = s.hit_normals[h, 0], s.hit_normals[h, 1], s.hit_normals[h, 2]
        r_in = s.hit_dist[h]
        px = origin[0] + dx * (r_in - start_offset)
        py = origin[1] + dy * (r_in - start_offset)
        pz = origin[2] + dz * (r_in - start_offset)
        cos_in = -(dx * nx + dy * ny + dz * nz)
        if cos_in < 1e-6:
            cos_in = 1e-6
        rough = s.hit_roughness[h] > wavelength / (8.0 * cos_in)
        if not rough:
            dn = dx * nx + dy * ny + dz * nz
            fx, fy, fz = dx - 2.0 * dn * nx, dy - 2.0 * dn * ny, dz - 2.0 * dn * nz
        for j in range(n_rx):
            if _plainly_behind(px, py, pz, j, rx_pos, rx_axes):
                continue
            ux, uy, uz, r_rx, c_rx = _toward(px, py, pz, j, rx_pos, rx_axes)
            if c_rx <= 0.0:
                continue
            path = r_in + r_rx
            if rough:
                cos_out = ux * nx + uy * ny + uz * nz
                if cos_out <= 0.0:
                    continue
                d_rx = _directivity(c_rx, dir_grid, dir_values)
                if d_rx <= 0.0:
                    continue
                inten = rough_echo(s.hit_weight[h], d_rx, cos_out, s.hit_solid[h], r_rx, albedo)
            else:
                if not _mirror_reaches(ux, uy, uz, fx, fy, fz, r_rx, transducer_radius, accept_min):
                    continue
                d_rx = _directivity(c_rx, dir_grid, dir_values)
                if d_rx <= 0.0:
                    continue
                inten = s.hit_weight[h] * d_rx * reflectivity / (path * path)
            _store_arrival(store, start + count, receivers[j], fire_time + path / speed, inten, path)
            count += 1
    return count


@njit(cache=True)
def second_echoes(sonar, hits: int, receivers, fire_time: float, store, start: int) -> int:
    """The echoes that reach the receivers after a second reflection (SonarArray's docstring):
    from each first hit the sound goes on, along the mirrored ray from a smooth surface, along
    ``tables.scatter_dirs`` (a cosine-weighted pattern about the normal, z along it) from a rough
    one, each secondary ray carrying its share of the scattered power; where it meets a second
    surface the receivers hear it by the first bounce's rules. A rough hit scatters on only if
    its ray's share is positive, carrying that many rays' power (the fan's middle elevation
    stands for its three: the pattern hardly differs a few centimetres up or down, and it costs
    a third). Arrivals weaker than ``params.second_bounce_floor_intensity`` are dropped (they
    cannot reach the threshold); a specular second surface accepts a pattern ray within
    ``params.scatter_acceptance_rad`` (the half-angle of the cone each ray stands for).
    Written into the store from ``start``; returns how many."""
    p, s, t = sonar.params[0], sonar.scratch, sonar.tables
    scatter_dirs, roughness_by_geom = t.scatter_dirs, t.roughness_by_geom
    origin, start_offset, wavelength = s.origin, p.start_offset_m, p.wavelength_m
    albedo, reflectivity, speed = p.diffuse_albedo, p.specular_reflectivity, p.speed_of_sound_m_s
    transducer_radius, smooth_accept = p.transducer_radius_m, 0.75 * p.fan_step_rad
    rx_pos, rx_axes, dir_grid, dir_values = s.rx_pos, s.rx_axes, t.directivity_theta, t.directivity_intensity
    n_rx = receivers.shape[0]
    n_scatter = scatter_dirs.shape[0]
    floor = p.second_bounce_floor_intensity
    scatter_accept = p.scatter_acceptance_rad
    vec, sdist, snormal, o2, sec_geomid = s.second_vec, s.second_dist, s.second_normal, s.second_origin, s.second_geomid
    count = 0
    for h in range(hits):
        dx, dy, dz = s.hit_dirs[h, 0], s.hit_dirs[h, 1], s.hit_dirs[h, 2]
        nx, ny, nz = s.hit_normals[h, 0], s.hit_normals[h, 1], s.hit_normals[h, 2]
        r_in = s.hit_dist[h]
        cos_in = -(dx * nx + dy * ny + dz * nz)
        if cos_in < 1e-6:
            continue
        rough = s.hit_roughness[h] > wavelength / (8.0 * cos_in)
        power = s.hit_weight[h] * s.hit_solid[h]
        share = s.hit_share[h]
        if rough and share <= 0.0:
            continue
        if rough:
            power *= share
            # a tangent frame about the normal: t1 horizontal where it can be
            tx, ty, tz = -ny, nx, 0.0
            tn = math.sqrt(tx * tx + ty * ty)
            if tn < 1e-6:
                tx, ty, tz, tn = 1.0, 0.0, 0.0, 1.0
            tx, ty, tz = tx / tn, ty / tn, tz / tn
            bx, by, bz = ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx
            m = n_scatter
            for i in range(m):
                a, b, c = scatter_dirs[i, 0], scatter_dirs[i, 1], scatter_dirs[i, 2]
                vec[3 * i] = a * tx + b * bx + c * nx
                vec[3 * i + 1] = a * ty + b * by + c * ny
                vec[3 * i + 2] = a * tz + b * bz + c * nz
        else:
            m = 1
            dn = dx * nx + dy * ny + dz * nz
            vec[0], vec[1], vec[2] = dx - 2.0 * dn * nx, dy - 2.0 * dn * ny, dz - 2.0 * dn * nz
        px = origin[0] + dx * (r_in - start_offset) + 1e-4 * nx
        py = origin[1] + dy * (r_in - start_offset) + 1e-4 * ny
        pz = origin[2] + dz * (r_in - start_offset) + 1e-4 * nz
        o2[0], o2[1], o2[2] = px, py, pz
        cast_rays_into(sonar.arena, o2, vec, m, p.max_range_m, sec_geomid, sdist, snormal, s.cast_work, s.cast_near,
                       s.cast_geoms)
        for i in range(m):
            g = sec_geomid[i]
            if g < 0:
                continue
            vx, vy, vz = vec[3 * i], vec[3 * i + 1], vec[3 * i + 2]
            r2 = sdist[i]
            mx, my, mz = snormal[3 * i], snormal[3 * i + 1], snormal[3 * i + 2]
            cos_in2 = -(vx * mx + vy * my + vz * mz)
            if cos_in2 < 1e-6:
                continue
            rough2 = roughness_by_geom[g] > wavelength / (8.0 * cos_in2)
            qx, qy, qz = px + vx * r2, py + vy * r2, pz + vz * r2
            if rough:
                carried = power * albedo / n_scatter  # the ray's share of the scattered power
                source = power * albedo * scatter_dirs[i, 2] / math.pi  # the patch's intensity (per sr) that way
                source_distance = 0.0
                accept_min = scatter_accept
            else:
                carried = power * reflectivity
                source = s.hit_weight[h] * reflectivity  # the image of the transducer
                source_distance = r_in
                accept_min = smooth_accept
            if not rough2:
                vn = vx * mx + vy * my + vz * mz
                fx, fy, fz = vx - 2.0 * vn * mx, vy - 2.0 * vn * my, vz - 2.0 * vn * mz
            for j in range(n_rx):
                if _plainly_behind(qx, qy, qz, j, rx_pos, rx_axes):
                    continue
                ux, uy, uz, r_rx, c_rx = _toward(qx, qy, qz, j, rx_pos, rx_axes)
                if c_rx <= 0.0:
                    continue
                # Each arrival's intensity is the bound below times the receiver's directivity
                # (at most 1), which rounding cannot raise above the bound: an arrival whose bound
                # (with a margin) is under the floor would be dropped below, so its directivity
                # (an arc cosine) and the mirror test need not be worked out.
                if rough2:
                    cos_out = ux * mx + uy * my + uz * mz
                    if cos_out <= 0.0:
                        continue
                    r_eff = r_rx if r_rx > 0.01 else 0.01
                    if carried * albedo / math.pi * cos_out / (r_eff * r_eff) * _BOUND_MARGIN < floor:
                        continue
                    d_rx = _directivity(c_rx, dir_grid, dir_values)
                    if d_rx <= 0.0:
                        continue
                    inten = carried * d_rx * albedo / math.pi * cos_out / (r_eff * r_eff)
                else:
                    reach = source_distance + r2 + r_rx
                    if source * reflectivity / (reach * reach) * _BOUND_MARGIN < floor:
                        continue
                    if not _mirror_reaches(ux, uy, uz, fx, fy, fz, r_rx, transducer_radius, accept_min):
                        continue
                    d_rx = _directivity(c_rx, dir_grid, dir_values)
                    if d_rx <= 0.0:
                        continue
                    inten = source * d_rx * reflectivity / (reach * reach)
                if inten < floor:
                    continue
                _store_arrival(store, start + count, receivers[j], fire_time + (r_in + r2 + r_rx) / speed, inten,
                               r_in + r2 + r_rx)
                count += 1
    return count


@njit(cache=True)
def envelope(tau: float, detector) -> float:
    """Amplitude envelope (0..1 of a continuous tone) a time ``tau`` after an echo's leading
    edge: the transducer's ring-up (Q cycles) for the burst's pulses, its decay after."""
    if tau < 0.0:
        return 0.0
    frequency, q_cycles = detector.frequency_hz, detector.q_cycles
    burst = detector.pulses / frequency
    if tau <= burst:
        return 1.0 - math.exp(-tau * frequency / q_cycles)
    rise = 1.0 - math.exp(-burst * frequency / q_cycles)
    return rise * math.exp(-(tau - burst) * frequency / q_cycles)


@njit(cache=True)
def receiver_level(env2: float, since_init_s: float, detector) -> float:
    """The receiver's output for a summed squared envelope ``env2`` at ``since_init_s`` after
    INIT: the amplitude times the gain, which rises in proportion to time from the module's
    internal blanking to the ramp's end (1 at the calibration range)."""
    g = since_init_s
    if g < detector.gain_start_s:
        g = detector.gain_start_s
    if g > detector.gain_end_s:
        g = detector.gain_end_s
    return math.sqrt(env2) * g / detector.gain_reference_s


@njit(cache=True)
def peak_level(times, intensity, detector) -> float:
    """The highest receiver level of a set of arrivals (INIT at time 0) over one ring-up and
    decay from the first, on the range timer's ticks: what the threshold is set from."""
    n = times.shape[0]
    first = times[0]
    for i in range(n):
        if times[i] < first:
            first = times[i]
    span = (detector.pulses + 4.0 * detector.q_cycles) / detector.frequency_hz
    ticks = int(math.ceil(((first + span) - first) / detector.tick_s))
    best = 0.0
    for k in range(ticks):
        t = first + k * detector.tick_s
        env2 = 0.0
        for i in range(n):
            e = envelope(t - times[i], detector)
            env2 += intensity[i] * e * e
        level = receiver_level(env2, t, detector)
        if level > best:
            best = level
    return best


@njit(cache=True)
def _window_bound(times, intensity, k: int, first_tick: float, stop: float, span: float, init_time: float,
                  detector) -> float:
    """A level no tick of :func:`detect_kernel`'s window (from ``first_tick``, its arrival
    ``k``, to before ``stop``) can reach: every arrival a tick there sums (those begun by
    ``stop``, from the first still ringing at ``first_tick``) with its squared envelope (0 to 1)
    taken as 1, at the window's highest gain (at ``stop``). Each term is then no smaller, they
    come in the same order, and rounding, the square root and the gain are monotone, so the
    bound holds to the last bit: a window under it cannot cross the threshold."""
    lo = k
    while lo > 0 and times[lo - 1] > first_tick - span:
        lo -= 1
    env2 = 0.0
    for i in range(lo, times.shape[0]):
        if times[i] > stop:
            break
        env2 += intensity[i]
    return receiver_level(env2, stop - init_time, detector)


@njit(cache=True)
def detect_kernel(times, intensity, init_time, detector):
    """First threshold crossing of the summed envelope times the gain (times sorted) after the
    receiver opens; returns (time, index of the strongest arrival heard by then) or (-1.0, -1).
    A window whose :func:`_window_bound` is under the threshold is passed over without its sums."""
    n = times.shape[0]
    if n == 0:
        return -1.0, -1
    dt, threshold = detector.tick_s, detector.threshold
    span = (detector.pulses + 4.0 * detector.q_cycles) / detector.frequency_hz
    start = init_time + detector.listen_from_s
    end = init_time + detector.max_time_s
    k = 0
    while k < n and times[k] < start - span:
        k += 1
    previous_t = -1.0
    previous_level = 0.0
    while k < n:
        t = times[k] if times[k] > start else start
        if t > end:
            break
        stop = t + span
        if stop > end:
            stop = end
        previous_t = -1.0
        if _window_bound(times, intensity, k, t, stop, span, init_time, detector) < threshold:
            t = stop  # no tick of this window can cross: its sums are not worked out
        while t < stop:
            env2 = 0.0
            i = k
            # arrivals that began up to one span earlier may still ring
            lo = k
            while lo > 0 and times[lo - 1] > t - span:
                lo -= 1
            for i in range(lo, n):
                if times[i] > t:
                    break
                e = envelope(t - times[i], detector)
                env2 += intensity[i] * e * e
            level = receiver_level(env2, t - init_time, detector)
            if level >= threshold:
                crossing = t
                if previous_t >= 0.0 and level > previous_level:
                    crossing = previous_t + dt * (threshold - previous_level) / (level - previous_level)
                strongest = lo
                for i in range(lo, n):
                    if times[i] > crossing:
                        break
                    if intensity[i] > intensity[strongest]:
                        strongest = i
                return crossing, strongest
            previous_t = t
            previous_level = level
            t += dt
        # nothing crossed in this window: move on to the next arrival after it
        while k < n and times[k] <= stop:
            k += 1
    return -1.0, -1


@njit(cache=True)
def cast_fan(mj, sonar, site: int) -> None:
    """Cast a transducer's fan of rays (``tables.directions`` in the sensor frame, z out of the
    face) from just outside its face against the arena (:func:`cast_rays_into`): fills the scratch's
    ``origin``, the world directions ``vec`` (n x 3, flattened) and the hits (geom id or -1,
    distance, normal)."""
    p, s, directions = sonar.params[0], sonar.scratch, sonar.tables.directions
    rot = mj.site_xmat[site]
    for r in range(3):
        s.origin[r] = mj.site_xpos[site, r] + rot[3 * r + 2] * p.start_offset_m
    n = directions.shape[0]
    for i in range(n):
        for r in range(3):
            s.vec[3 * i + r] = directions[i, 0] * rot[3 * r] + directions[i, 1] * rot[3 * r + 1] + \
                directions[i, 2] * rot[3 * r + 2]
    cast_rays_into(sonar.arena, s.origin, s.vec, n, p.max_range_m, s.geomid, s.dist, s.normal, s.cast_work,
                   s.cast_near, s.cast_geoms)


@njit(cache=True)
def gather_hits(sonar) -> int:
    """The rays that hit something, packed to the front of the scratch's ``hit_*`` arrays
    (``hit_share``: each ray's share of the second reflection off a rough surface); returns how
    many."""
    p, s, t = sonar.params[0], sonar.scratch, sonar.tables
    count = 0
    for i in range(s.geomid.shape[0]):
        g = s.geomid[i]
        if g < 0:
            continue
        for r in range(3):
            s.hit_dirs[count, r] = s.vec[3 * i + r]
            s.hit_normals[count, r] = s.normal[3 * i + r]
        s.hit_dist[count] = s.dist[i] + p.start_offset_m
        s.hit_roughness[count] = t.roughness_by_geom[g]
        s.hit_weight[count] = t.tx_weight[i]
        s.hit_solid[count] = t.solid_angle[i]
        s.hit_share[count] = t.scatter_share[i]
        count += 1
    return count


@njit(cache=True)
def forget_before(store, horizon_s: float) -> None:
    """Drop the stored arrivals heard at or before ``horizon_s`` (they can no longer be
    detected), keeping the others in their order."""
    kept = 0
    for i in range(store.size[0]):
        if store.time_s[i] > horizon_s:
            store.receiver[kept], store.time_s[kept] = store.receiver[i], store.time_s[i]
            store.intensity[kept], store.transmitter[kept] = store.intensity[i], store.transmitter[i]
            store.path_m[kept] = store.path_m[i]
            kept += 1
    store.size[0] = kept


@njit(cache=True)
def _detect_among(store, candidates, count: int, init_time: float, detector):
    """:func:`detect_kernel` over the first ``count`` of ``candidates`` (indices into the store,
    in its order, all at the timer's receiver) that it can hear, stably sorted by time: none
    before the receiver opens less one ring (it skips those) nor after its timer runs out (it
    stops there). Returns (time, the transmitter whose sound dominated) or (-1.0, -1)."""
    span = (detector.pulses + 4.0 * detector.q_cycles) / detector.frequency_hz
    earliest = (init_time + detector.listen_from_s) - span  # as detect_kernel's start - span
    latest = init_time + detector.max_time_s  # as detect_kernel's end
    mine = 0
    for c in range(count):
        if earliest <= store.time_s[candidates[c]] <= latest:
            mine += 1
    times, power, source = np.empty(mine), np.empty(mine), np.empty(mine, dtype=np.int64)
    k = 0
    for c in range(count):
        i = candidates[c]
        if earliest <= store.time_s[i] <= latest:
            times[k], power[k], source[k] = store.time_s[i], store.intensity[i], store.transmitter[i]
            k += 1
    order = np.argsort(times, kind="mergesort")
    t, index = detect_kernel(times[order], power[order], init_time, detector)
    if index < 0:
        return -1.0, -1
    return t, source[order][index]


@njit(cache=True)
def detect_at(store, sensor: int, init_time: float, detector):
    """:func:`detect_kernel` over the stored arrivals at receiver ``sensor`` (stably sorted by
    time, those it can hear: :func:`_detect_among`); returns (time, the transmitter whose sound
    dominated) or (-1.0, -1)."""
    size = store.size[0]
    candidates = np.empty(size, dtype=np.int64)
    count = 0
    for i in range(size):
        if store.receiver[i] == sensor:
            candidates[count] = i
            count += 1
    return _detect_among(store, candidates, count, init_time, detector)


@njit(cache=True)
def detect_windows(store, sensors, init_times, detector, times_out, sources_out) -> None:
    """:func:`detect_at` for several range timers in one call (a round's, as EERUF reads them):
    timer ``k`` of ``sensors[k]`` from ``init_times[k]``; its crossing time and source (or -1.0,
    -1) into ``times_out[k]``, ``sources_out[k]``. The store is gone through once, its arrivals
    grouped by receiver in its order (a counting sort), so that each timer looks only at its
    own receiver's."""
    size = store.size[0]
    receivers = 0
    for k in range(sensors.shape[0]):
        if sensors[k] + 1 > receivers:
            receivers = sensors[k] + 1
    first = np.zeros(receivers + 1, dtype=np.int64)  # where each receiver's arrivals begin
    for i in range(size):
        r = store.receiver[i]
        if r < receivers:
            first[r + 1] += 1
    for r in range(receivers):
        first[r + 1] += first[r]
    grouped = np.empty(first[receivers], dtype=np.int64)
    filled = first[:receivers].copy()
    for i in range(size):
        r = store.receiver[i]
        if r < receivers:
            grouped[filled[r]] = i
            filled[r] += 1
    for k in range(sensors.shape[0]):
        r = sensors[k]
        t, source = _detect_among(store, grouped[first[r]:], first[r + 1] - first[r], init_times[k], detector)
        times_out[k], sources_out[k] = t, source


@njit(cache=True)
def burst_into_store(mj, sonar, transmitter: int, receivers, fire_time: float, store) -> int:
    """One burst of ``transmitter`` heard at ``receivers`` (indices into ``tables.site_ids``),
    its arrivals appended to the store (which has room): :func:`cast_fan`, :func:`gather_hits`,
    :func:`first_echoes` and (unless the pattern is empty) :func:`second_echoes` in one call.
    Returns how many arrivals were appended."""
    site_ids, s = sonar.tables.site_ids, sonar.scratch
    cast_fan(mj, sonar, site_ids[transmitter])
    hits = gather_hits(sonar)
    if hits == 0:
        return 0
    for j in range(receivers.shape[0]):
        site = site_ids[receivers[j]]
        for r in range(3):
            s.rx_pos[j, r] = mj.site_xpos[site, r]
            s.rx_axes[j, r] = mj.site_xmat[site, 3 * r + 2]
    start = store.size[0]
    count = first_echoes(sonar, hits, receivers, fire_time, store, start)
    if sonar.tables.scatter_dirs.shape[0] > 0:
        count += second_echoes(sonar, hits, receivers, fire_time, store, start + count)
    store.transmitter[start:start + count] = transmitter
    store.size[0] = start + count
    return count


@njit(cache=True)
def sensor_axis_angle(base_angle_rad: float, head_angle_rad: float, sensor: int) -> float:
    """A sensor's direction in the odometric frame: the chassis's estimated angle, the head's
    angle, and the sensor's place on the head (SONAR_COUNT evenly round it)."""
    return base_angle_rad + head_angle_rad + sensor * SENSOR_SPACING_RAD


@njit(cache=True)
def listening(fire_times, t: float, max_time_s: float):
    """The receivers a burst at ``t`` can reach while they listen: those whose range timer runs
    at some time during the burst's echoes (a firing in ``fire_times`` within ``max_time_s``)."""
    n_sensors = fire_times.shape[0]
    heard = np.zeros(n_sensors, dtype=np.bool_)
    count = 0
    for s in range(n_sensors):
        for j in range(fire_times.shape[1]):
            if abs(fire_times[s, j] - t) < max_time_s:
                heard[s] = True
                count += 1
                break
    receivers = np.empty(count, dtype=np.int64)
    k = 0
    for s in range(n_sensors):
        if heard[s]:
            receivers[k] = s
            k += 1
    return receivers


@njit(cache=True)
def queue_round(firing, start_s: float, offsets, sensors, order, round_index: int) -> None:
    """Queue a round's firings (the queue has room for them after those still queued, which
    move to its front): sensor ``sensors[j]`` at ``start_s + offsets[j]``, queued in the order
    ``order`` (by time); each sensor's table of firing times (``firing.fire_times``, which says
    who listens) shifted to take its new one."""
    q = firing.state[0]
    table = firing.fire_times
    last = table.shape[1] - 1
    for j in range(sensors.shape[0]):
        sensor = sensors[j]
        for c in range(last):
            table[sensor, c] = table[sensor, c + 1]
        table[sensor, last] = start_s + offsets[j]
    live = q.tail - q.head
    queue = firing.queue
    for i in range(live):
        moved, kept = queue[i], queue[q.head + i]
        moved.time_s, moved.sensor, moved.round = kept.time_s, kept.sensor, kept.round
    for j in range(order.shape[0]):
        row = queue[live + j]
        row.time_s, row.sensor, row.round = start_s + offsets[order[j]], sensors[order[j]], round_index
    q.head, q.tail = 0, live + order.shape[0]


@njit(cache=True)
def fire_due(horizon_s: float, firing, mj, sonar, store) -> int:
    """Fire every queued burst due by ``horizon_s``, in order: each heard by the sensors
    :func:`listening` then, its arrivals appended to the store, and a row (time, sensor, round,
    the host's x, y and the sensor's axis) appended to the firing log. Returns how many fired."""
    fired = 0
    q = firing.state[0]
    while q.head < q.tail and firing.queue[q.head].time_s <= horizon_s:
        row = firing.queue[q.head]
        t, sensor = row.time_s, row.sensor
        burst_into_store(mj, sonar, sensor, listening(firing.fire_times, t, sonar.params[0].max_time_s), t, store)
        out = firing.log[q.logged]
        out.time_s, out.sensor, out.round = t, sensor, row.round
        out.x_m, out.y_m = q.x_m, q.y_m
        out.axis_rad = sensor_axis_angle(q.theta_rad, q.head_angle_rad, sensor)
        q.logged += 1
        q.head += 1
        fired += 1
    return fired
