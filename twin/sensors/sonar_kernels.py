"""Compiled inner loops of the sonar model (numba): the same equations as described in
:mod:`twin.sensors.sonar`, written as loops so a burst costs microseconds, not a millisecond of
numpy calls. Each kernel is tested against the physics through the sonar's own tests."""

from __future__ import annotations

import math

import numpy as np
from controllers.compiled import njit
from twin.mujoco_c import mj_multi_ray


@njit(cache=True)
def _interp(x: float, grid: np.ndarray, values: np.ndarray) -> float:
    if x <= grid[0]:
        return values[0]
    if x >= grid[-1]:
        return 0.0
    step = grid[1] - grid[0]
    i = int((x - grid[0]) / step)
    f = (x - grid[i]) / step
    return values[i] * (1.0 - f) + values[i + 1] * f


@njit(cache=True)
def _toward_receiver(px, py, pz, rx_pos, rx_axes, j, dir_grid, dir_values):
    """From a reflecting point to receiver ``j``: the unit vector, the distance and the
    receiver's directivity that way (0.0: the receiver cannot hear the point)."""
    ux, uy, uz = rx_pos[j, 0] - px, rx_pos[j, 1] - py, rx_pos[j, 2] - pz
    r_rx = math.sqrt(ux * ux + uy * uy + uz * uz)
    if r_rx < 1e-9:
        return 0.0, 0.0, 0.0, r_rx, 0.0
    ux, uy, uz = ux / r_rx, uy / r_rx, uz / r_rx
    c_rx = -(ux * rx_axes[j, 0] + uy * rx_axes[j, 1] + uz * rx_axes[j, 2])
    if c_rx > 1.0:
        c_rx = 1.0
    if c_rx <= 0.0:
        return ux, uy, uz, r_rx, 0.0
    theta_rx = math.acos(c_rx)
    if theta_rx >= 0.5 * math.pi:
        return ux, uy, uz, r_rx, 0.0
    return ux, uy, uz, r_rx, _interp(theta_rx, dir_grid, dir_values)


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
    return math.acos(c_miss) < accept


@njit(cache=True)
def burst_kernel(origin, dirs, dist, normals, roughness, tx_weight, solid, rx_pos, rx_axes, rx_index,
                 dir_grid, dir_values, wavelength, speed, albedo, reflectivity, transducer_radius, fan_step,
                 start_offset, fire_time, out_receiver, out_time, out_intensity, out_path):
    """Arrivals of one burst at the receivers (see SonarArray.burst); returns how many."""
    n_hits = dirs.shape[0]
    n_rx = rx_pos.shape[0]
    count = 0
    for h in range(n_hits):
        dx, dy, dz = dirs[h, 0], dirs[h, 1], dirs[h, 2]
        nx, ny, nz = normals[h, 0], normals[h, 1], normals[h, 2]
        r_in = dist[h]
        px = origin[0] + dx * (r_in - start_offset)
        py = origin[1] + dy * (r_in - start_offset)
        pz = origin[2] + dz * (r_in - start_offset)
        cos_in = -(dx * nx + dy * ny + dz * nz)
        if cos_in < 1e-6:
            cos_in = 1e-6
        rough = roughness[h] > wavelength / (8.0 * cos_in)
        if not rough:
            dn = dx * nx + dy * ny + dz * nz
            fx, fy, fz = dx - 2.0 * dn * nx, dy - 2.0 * dn * ny, dz - 2.0 * dn * nz
        for j in range(n_rx):
            ux, uy, uz, r_rx, d_rx = _toward_receiver(px, py, pz, rx_pos, rx_axes, j, dir_grid, dir_values)
            if d_rx <= 0.0:
                continue
            path = r_in + r_rx
            if rough:
                cos_out = ux * nx + uy * ny + uz * nz
                if cos_out <= 0.0:
                    continue
                r_eff = r_rx if r_rx > 0.01 else 0.01
                inten = tx_weight[h] * d_rx * albedo / math.pi * cos_out * solid[h] / (r_eff * r_eff)
            else:
                if not _mirror_reaches(ux, uy, uz, fx, fy, fz, r_rx, transducer_radius, 0.75 * fan_step):
                    continue
                inten = tx_weight[h] * d_rx * reflectivity / (path * path)
            out_receiver[count] = rx_index[j]
            out_time[count] = fire_time + path / speed
            out_intensity[count] = inten
            out_path[count] = path
            count += 1
    return count


@njit(cache=True)
def second_bounce(model_address, data_address, geomgroup, max_range, roughness_by_geom, origin, dirs, dist, normals,
                  roughness, tx_weight, solid, share, rx_pos, rx_axes, rx_index, dir_grid, dir_values, wavelength, speed,
                  albedo, reflectivity, transducer_radius, fan_step, start_offset, fire_time, scatter_dirs,
                  echo2_params, sec_buf, sec_geomid, out_receiver, out_time, out_intensity, out_path) -> int:
    """The echoes that reach the receivers after a second reflection (SonarArray's docstring):
    from each first hit the sound goes on, along the mirrored ray from a smooth surface, along
    ``scatter_dirs`` (a cosine-weighted pattern about the normal, z along it) from a rough one,
    each secondary ray carrying its share of the scattered power; where it meets a second surface
    the receivers hear it by the first bounce's rules. A rough hit scatters on only if its ray's
    ``share`` is positive, carrying that many rays' power (the fan's middle elevation stands for
    its three: the pattern hardly differs a few centimetres up or down, and it costs a third).
    ``echo2_params``: the weakest arrival kept (weaker ones cannot reach the threshold), the
    acceptance of a specular second surface for the pattern's rays (the half-angle of the cone
    each ray stands for), then each ray's share.
    Returns how many were written."""
    n_hits = dirs.shape[0]
    n_rx = rx_pos.shape[0]
    n_scatter = scatter_dirs.shape[0]
    floor = echo2_params[0]
    scatter_accept = echo2_params[1]
    vec = sec_buf[0:3 * n_scatter]
    sdist = sec_buf[3 * n_scatter:4 * n_scatter]
    snormal = sec_buf[4 * n_scatter:7 * n_scatter]
    o2 = sec_buf[7 * n_scatter:7 * n_scatter + 3]
    count = 0
    for h in range(n_hits):
        dx, dy, dz = dirs[h, 0], dirs[h, 1], dirs[h, 2]
        nx, ny, nz = normals[h, 0], normals[h, 1], normals[h, 2]
        r_in = dist[h]
        cos_in = -(dx * nx + dy * ny + dz * nz)
        if cos_in < 1e-6:
            continue
        rough = roughness[h] > wavelength / (8.0 * cos_in)
        power = tx_weight[h] * solid[h]
        if rough and share[h] <= 0.0:
            continue
        if rough:
            power *= share[h]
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
        mj_multi_ray(model_address, data_address, o2.ctypes.data, vec.ctypes.data, geomgroup.ctypes.data, 1, -1,
                     sec_geomid.ctypes.data, sdist.ctypes.data, snormal.ctypes.data, m, max_range)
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
                source = tx_weight[h] * reflectivity  # the image of the transducer
                source_distance = r_in
                accept_min = 0.75 * fan_step
            if not rough2:
                vn = vx * mx + vy * my + vz * mz
                fx, fy, fz = vx - 2.0 * vn * mx, vy - 2.0 * vn * my, vz - 2.0 * vn * mz
            for j in range(n_rx):
                ux, uy, uz, r_rx, d_rx = _toward_receiver(qx, qy, qz, rx_pos, rx_axes, j, dir_grid, dir_values)
                if d_rx <= 0.0:
                    continue
                if rough2:
                    cos_out = ux * mx + uy * my + uz * mz
                    if cos_out <= 0.0:
                        continue
                    r_eff = r_rx if r_rx > 0.01 else 0.01
                    inten = carried * d_rx * albedo / math.pi * cos_out / (r_eff * r_eff)
                else:
                    if not _mirror_reaches(ux, uy, uz, fx, fy, fz, r_rx, transducer_radius, accept_min):
                        continue
                    reach = source_distance + r2 + r_rx
                    inten = source * d_rx * reflectivity / (reach * reach)
                if inten < floor:
                    continue
                out_receiver[count] = rx_index[j]
                out_time[count] = fire_time + (r_in + r2 + r_rx) / speed
                out_intensity[count] = inten
                out_path[count] = r_in + r2 + r_rx
                count += 1
    return count


@njit(cache=True)
def envelope(tau: float, pulses: int, frequency: float, q_cycles: float) -> float:
    if tau < 0.0:
        return 0.0
    burst = pulses / frequency
    if tau <= burst:
        return 1.0 - math.exp(-tau * frequency / q_cycles)
    rise = 1.0 - math.exp(-burst * frequency / q_cycles)
    return rise * math.exp(-(tau - burst) * frequency / q_cycles)


@njit(cache=True)
def detect_kernel(times, intensity, init_time, blanking, max_time, dt, pulses, frequency, q_cycles, threshold,
                  gain_start, gain_end, gain_reference):
    """First threshold crossing of the summed envelope times the gain (times sorted); returns
    (time, index of the strongest arrival heard by then) or (-1.0, -1)."""
    n = times.shape[0]
    if n == 0:
        return -1.0, -1
    span = (pulses + 4.0 * q_cycles) / frequency
    start = init_time + blanking
    end = init_time + max_time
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
                e = envelope(t - times[i], pulses, frequency, q_cycles)
                env2 += intensity[i] * e * e
            g = t - init_time
            if g < gain_start:
                g = gain_start
            if g > gain_end:
                g = gain_end
            level = math.sqrt(env2) * g / gain_reference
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
def cast_fan(model_address, data_address, site_xpos, site_xmat, site, directions, start_offset, geomgroup,
             body_exclude, max_range, origin, vec, geomid, dist, normal) -> None:
    """Cast a transducer's fan of rays (``directions`` in the sensor frame, z out of the face)
    from just outside its face against the arena with ``mj_multiRay``: fills ``origin``, the
    world directions ``vec`` (n x 3, flattened) and the hits (geom id or -1, distance, normal)."""
    rot = site_xmat[site]
    for r in range(3):
        origin[r] = site_xpos[site, r] + rot[3 * r + 2] * start_offset
    n = directions.shape[0]
    for i in range(n):
        for r in range(3):
            vec[3 * i + r] = directions[i, 0] * rot[3 * r] + directions[i, 1] * rot[3 * r + 1] + \
                directions[i, 2] * rot[3 * r + 2]
    mj_multi_ray(model_address, data_address, origin.ctypes.data, vec.ctypes.data, geomgroup.ctypes.data, 1,
                 body_exclude, geomid.ctypes.data, dist.ctypes.data, normal.ctypes.data, n, max_range)


@njit(cache=True)
def gather_hits(geomid, dist, normal, vec, start_offset, roughness_by_geom, tx_weight, solid, share, hit_dirs, hit_dist,
                hit_normals, hit_roughness, hit_weight, hit_solid, hit_share) -> int:
    """The rays that hit something, packed to the front of the ``hit_*`` arrays (``share``: each
    ray's share of the second reflection off a rough surface); returns how many."""
    count = 0
    for i in range(geomid.shape[0]):
        g = geomid[i]
        if g < 0:
            continue
        for r in range(3):
            hit_dirs[count, r] = vec[3 * i + r]
            hit_normals[count, r] = normal[3 * i + r]
        hit_dist[count] = dist[i] + start_offset
        hit_roughness[count] = roughness_by_geom[g]
        hit_weight[count] = tx_weight[i]
        hit_solid[count] = solid[i]
        hit_share[count] = share[i]
        count += 1
    return count


@njit(cache=True)
def forget_before(receiver, time_s, intensity, transmitter, path_m, size, horizon_s) -> int:
    """Drop the stored arrivals heard at or before ``horizon_s`` (they can no longer be
    detected), keeping the others in their order; returns the new size."""
    kept = 0
    for i in range(size):
        if time_s[i] > horizon_s:
            receiver[kept], time_s[kept], intensity[kept] = receiver[i], time_s[i], intensity[i]
            transmitter[kept], path_m[kept] = transmitter[i], path_m[i]
            kept += 1
    return kept


@njit(cache=True)
def detect_at(receiver, time_s, intensity, transmitter, size, sensor, init_time, blanking, max_time, dt, pulses,
              frequency, q_cycles, threshold, gain_start, gain_end, gain_reference):
    """:func:`detect_kernel` over the stored arrivals at receiver ``sensor`` (stably sorted by
    time); returns (time, the transmitter whose sound dominated) or (-1.0, -1)."""
    mine = 0
    for i in range(size):
        if receiver[i] == sensor:
            mine += 1
    times, power, source = np.empty(mine), np.empty(mine), np.empty(mine, dtype=np.int64)
    k = 0
    for i in range(size):
        if receiver[i] == sensor:
            times[k], power[k], source[k] = time_s[i], intensity[i], transmitter[i]
            k += 1
    order = np.argsort(times, kind="mergesort")
    t, index = detect_kernel(times[order], power[order], init_time, blanking, max_time, dt, pulses, frequency,
                             q_cycles, threshold, gain_start, gain_end, gain_reference)
    if index < 0:
        return -1.0, -1
    return t, source[order][index]


@njit(cache=True)
def burst_into_store(model_address, data_address, site_xpos, site_xmat, site_ids, transmitter, receivers,
                     directions, start_offset, geomgroup, body_exclude, max_range, roughness_by_geom, tx_weight,
                     solid, dir_grid, dir_values, wavelength, speed, albedo, reflectivity, transducer_radius,
                     fan_step, scatter_dirs, echo2_params, fire_time, scratch_vec, scratch_normal, scratch_dist,
                     scratch_geomid, hit_dirs, hit_normals, hit_scalars, origin, sec_buf, sec_geomid, store_receiver,
                     store_time, store_intensity, store_transmitter, store_path, start) -> int:
    """One burst of ``transmitter`` heard at ``receivers`` (indices into ``site_ids``), its
    arrivals written into the store's arrays from ``start``: :func:`cast_fan`, :func:`gather_hits`,
    :func:`burst_kernel` and (unless ``scatter_dirs`` is empty) :func:`second_bounce` in one call.
    Returns how many arrivals were written."""
    cast_fan(model_address, data_address, site_xpos, site_xmat, site_ids[transmitter], directions, start_offset,
             geomgroup, body_exclude, max_range, origin, scratch_vec, scratch_geomid, scratch_dist, scratch_normal)
    hits = gather_hits(scratch_geomid, scratch_dist, scratch_normal, scratch_vec, start_offset, roughness_by_geom,
                       tx_weight, solid, echo2_params[2:], hit_dirs, hit_scalars[0], hit_normals, hit_scalars[1],
                       hit_scalars[2], hit_scalars[3], hit_scalars[4])
    if hits == 0:
        return 0
    n_rx = receivers.shape[0]
    rx_pos, rx_axes = np.empty((n_rx, 3)), np.empty((n_rx, 3))
    for j in range(n_rx):
        site = site_ids[receivers[j]]
        for r in range(3):
            rx_pos[j, r] = site_xpos[site, r]
            rx_axes[j, r] = site_xmat[site, 3 * r + 2]
    count = burst_kernel(origin, hit_dirs[:hits], hit_scalars[0, :hits], hit_normals[:hits], hit_scalars[1, :hits],
                         hit_scalars[2, :hits], hit_scalars[3, :hits], rx_pos, rx_axes, receivers, dir_grid,
                         dir_values, wavelength, speed, albedo, reflectivity, transducer_radius, fan_step, start_offset,
                         fire_time, store_receiver[start:], store_time[start:], store_intensity[start:],
                         store_path[start:])
    if scatter_dirs.shape[0] > 0:
        at = start + count
        count += second_bounce(model_address, data_address, geomgroup, max_range, roughness_by_geom, origin,
                               hit_dirs[:hits], hit_scalars[0, :hits], hit_normals[:hits], hit_scalars[1, :hits],
                               hit_scalars[2, :hits], hit_scalars[3, :hits], hit_scalars[4, :hits], rx_pos, rx_axes,
                               receivers, dir_grid,
                               dir_values, wavelength, speed, albedo, reflectivity, transducer_radius, fan_step,
                               start_offset, fire_time, scatter_dirs, echo2_params, sec_buf, sec_geomid,
                               store_receiver[at:], store_time[at:], store_intensity[at:], store_path[at:])
    store_transmitter[start:start + count] = transmitter
    return count


@njit(cache=True)
def sensor_axis_angle(base_angle_rad: float, head_angle_rad: float, sensor: int) -> float:
    """A sensor's direction in the odometric frame: the chassis's estimated angle, the head's
    angle, and the sensor's place on the head (eight at 45 degrees)."""
    return base_angle_rad + head_angle_rad + sensor * math.pi / 4


# The firing queue's state (int64) and the host's estimate the loop reads at a firing (float).
Q_HEAD, Q_TAIL, Q_LOGGED, Q_SIZE = range(4)
H_X, H_Y, H_THETA, H_HEAD, H_SIZE = range(5)


@njit(cache=True)
def fire_due(horizon_s, queue, qstate, log, host, fire_table, max_time, model_address, data_address, site_xpos,
             site_xmat, site_ids, directions, start_offset, geomgroup, body_exclude, max_range, roughness_by_geom,
             tx_weight, solid, dir_grid, dir_values, wavelength, speed, albedo, reflectivity, transducer_radius,
             fan_step, scatter_dirs, echo2_params, scratch_vec, scratch_normal, scratch_dist, scratch_geomid, hit_dirs,
             hit_normals, hit_scalars, origin, sec_buf, sec_geomid, store_receiver, store_time, store_intensity,
             store_transmitter, store_path, store_size) -> int:
    """Fire every queued burst (rows of time, sensor, round) due by ``horizon_s``, in order: each
    heard by the sensors listening then (those with a firing in ``fire_table`` within
    ``max_time`` of it), its arrivals appended to the store, and a row (time, sensor, round, the
    host's x, y and the sensor's axis) appended to ``log``. Returns how many fired."""
    fired = 0
    n_sensors = fire_table.shape[0]
    while qstate[Q_HEAD] < qstate[Q_TAIL] and queue[qstate[Q_HEAD], 0] <= horizon_s:
        row = qstate[Q_HEAD]
        t, sensor = queue[row, 0], int(queue[row, 1])
        listening = 0
        for s in range(n_sensors):
            for j in range(fire_table.shape[1]):
                if abs(fire_table[s, j] - t) < max_time:
                    listening += 1
                    break
        receivers = np.empty(listening, dtype=np.int64)
        k = 0
        for s in range(n_sensors):
            for j in range(fire_table.shape[1]):
                if abs(fire_table[s, j] - t) < max_time:
                    receivers[k] = s
                    k += 1
                    break
        start = store_size[0]
        store_size[0] += burst_into_store(
            model_address, data_address, site_xpos, site_xmat, site_ids, sensor, receivers, directions, start_offset,
            geomgroup, body_exclude, max_range, roughness_by_geom, tx_weight, solid, dir_grid, dir_values, wavelength,
            speed, albedo, reflectivity, transducer_radius, fan_step, scatter_dirs, echo2_params, t, scratch_vec,
            scratch_normal, scratch_dist, scratch_geomid, hit_dirs, hit_normals, hit_scalars, origin, sec_buf,
            sec_geomid, store_receiver, store_time, store_intensity, store_transmitter, store_path, start)
        out = qstate[Q_LOGGED]
        log[out, 0], log[out, 1], log[out, 2] = t, sensor, queue[row, 2]
        log[out, 3], log[out, 4] = host[H_X], host[H_Y]
        log[out, 5] = sensor_axis_angle(host[H_THETA], host[H_HEAD], sensor)
        qstate[Q_LOGGED] = out + 1
        qstate[Q_HEAD] = row + 1
        fired += 1
    return fired
