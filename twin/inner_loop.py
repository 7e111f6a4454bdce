"""The twin's compiled inner loop: everything that runs every physics step or every chip sample,
and MuJoCo's own step, in one compiled function (issue 12).

Per physics step of ``dt``: at every ``CHIP_SAMPLE_STEPS``-th step the two HCTL-1100s sample
their encoders (the chips' own compiled :func:`controllers.hctl1100.sample_chip`), the host's
encoder-interrupt condition and the bumpers' microswitches are tested; then the H-bridge and DC
motor (with the gearbox's Stribeck relief), the steering stepper and the head stepper give their
torques (the compiled kernels of ``controllers/``), and ``mj_step`` advances the physics, called
straight from compiled code.
MuJoCo's warning counters are checked after every step. The host's encoder interrupt (every 8
pulses, twin/host.py) runs here too, compiled.

Python is entered only when something is due there: an event of the scheduler (a sonar
round, a behaviour, the magnetometer's window, logging), a newly pressed bumper, a MuJoCo
warning, or the end of the requested steps. The loop returns
the reason, and the caller (:class:`twin.runtime.Twin`) handles it and calls again.

The sonar's bursts are made here too, at the times EERUF queued them (the fan of rays cast with
``mj_multiRay`` and the echoes at every listening receiver, compiled); EERUF reads the range
timers when each round closes (twin/sensors/eeruf.py).

Order within a step (the twin's one rule): the chips sample first, then the host's encoder
interrupt and collision handling, then the sonar bursts due, then the scheduler's events due at that
step, then the motors and the physics.

Why numba and not a C extension: the project already compiles its sonar and stepper kernels
with numba; the chips' register arithmetic stays Python-readable and is the same source for the
unit tests and the loop; ``mj_step`` is reached through libmujoco's exported symbol (LLVM
resolves it by name, so the compiled loop is cached like any other) with the addresses of the
bindings' ``MjModel``/``MjData``; no compiler or build step is needed on the user's machine.
Numba is set for the generic x86-64 target (controllers/compiled.py), so results do not depend
on the processor.
"""

from __future__ import annotations


from controllers.compiled import njit
from controllers.hctl1100 import I_COMMAND, I_COUNTER, I_MOTOR_COMMAND, I_PHASES, MASK24, pwm_duty, sample_chip, to_signed
from controllers.motors import dc_motor_torque, gearbox_friction_relief
from controllers.stepper import phase_torque
from twin.host import O_LAST_POSITION, odometry_interrupt
from twin.mujoco_c import mj_step
from twin.sensors.bumpers import poll_bumpers
from twin.sensors.encoders import encoder_counts
from twin.sensors.sonar_kernels import Q_HEAD, Q_TAIL, fire_due

# Why the loop returned.
DONE, HOST, EVENTS, WARNING = 0, 1, 2, 3

# The run-state array (int64), shared with the caller.
(RS_STEP, RS_SAMPLED, RS_STOP_STEP, RS_EVENT_STEP, RS_HEAD_PHASES, RS_NEW_BUMPS, RS_TRACE_ROW, RS_SIGNAL_EVERY,
 RS_SIGNAL_COUNT, RS_SIGNAL_ROWS, RS_SIZE) = range(11)

# A row of the chip-signal log (for recorders): the step, then each chip's command, counter and
# motor command, drive chip first.
SIGNAL_COLUMNS = 7

# Float parameters.
(FP_DT, FP_DC_K, FP_DC_R, FP_DC_L, FP_SUPPLY_V, FP_PWM_PERIOD, FP_ST_K, FP_ST_N, FP_ST_R, FP_ST_DECAY, FP_ST_DETENT,
 FP_ST_SUPPLY_V, FP_BUMP_THRESHOLD, FP_ODOMETRY_CPR, FP_STEERING_CPR, FP_COUNTS_PER_M, FP_WHEEL_RAD_PER_COUNT,
 FP_GB_BREAKAWAY, FP_GB_SLIDING, FP_GB_STRIBECK, FP_SIZE) = range(21)

# Integer parameters; the bumpers' sensor addresses follow IP_BUMPER_ADR.
(IP_Q_ODOMETRY, IP_Q_STEER, IP_V_STEER, IP_Q_HEAD, IP_V_HEAD, IP_V_DRIVE, IP_A_DRIVE, IP_A_STEER, IP_A_HEAD,
 IP_COASTS, IP_INTERRUPT_COUNTS, IP_SAMPLE_STEPS, IP_BUMPERS, IP_BUMPER_ADR) = range(14)

NEVER = 1 << 62  # a step no run reaches


@njit(cache=True)
def advance(model_address, data_address, qpos, qvel, ctrl, sensordata, warnings, drive, steer, dc_state,
            steer_currents, head_currents, fp, ip, bumper_state, odometry, rs, trace_ctrl, trace_qpos, signal_log,
            fire_queue, fire_state, fire_log, fire_host, fire_table, max_time, sonar_model, sonar_data, site_xpos,
            site_xmat, site_ids, directions, start_offset, geomgroup, body_exclude, max_range, roughness_by_geom,
            tx_weight, solid, dir_grid, dir_values, wavelength, speed, albedo, reflectivity, transducer_radius,
            fan_step, scatter_dirs, echo2_params, scratch_vec, scratch_normal, scratch_dist, scratch_geomid, hit_dirs,
            hit_normals, hit_scalars, origin, sec_buf, sec_geomid, store_receiver, store_time, store_intensity,
            store_transmitter, store_path, store_size) -> int:
    """Run physics steps from ``rs[RS_STEP]`` until one needs Python (module docstring); return
    the reason (DONE, HOST, EVENTS, WARNING). ``rs`` carries the step and the handshake (HOST:
    a bump, or a full ``signal_log``, the chips' registers every few samples); ``odometry`` is
    the host's (twin/host.py), which the encoder interrupt updates here; the
    ``fire_*`` arrays are EERUF's firing queue, and the sonar's the rest (sonar_kernels.fire_due)."""
    step = rs[RS_STEP]
    dt = fp[FP_DT]
    sample_steps = ip[IP_SAMPLE_STEPS]
    reason = DONE
    while True:
        if step >= rs[RS_STOP_STEP]:
            reason = DONE
            break
        if step % sample_steps == 0 and rs[RS_SAMPLED] == 0:
            rs[RS_SAMPLED] = 1
            sample_chip(steer, encoder_counts(qpos[ip[IP_Q_STEER]], fp[FP_STEERING_CPR]) & MASK24)
            sample_chip(drive, encoder_counts(qpos[ip[IP_Q_ODOMETRY]], fp[FP_ODOMETRY_CPR]) & MASK24)
            log_full = False
            if rs[RS_SIGNAL_EVERY] > 0:
                rs[RS_SIGNAL_COUNT] += 1
                if rs[RS_SIGNAL_COUNT] >= rs[RS_SIGNAL_EVERY]:
                    rs[RS_SIGNAL_COUNT] = 0
                    row = rs[RS_SIGNAL_ROWS]
                    signal_log[row, 0] = step
                    signal_log[row, 1], signal_log[row, 2] = drive[I_COMMAND], drive[I_COUNTER]
                    signal_log[row, 3], signal_log[row, 4] = drive[I_MOTOR_COMMAND], steer[I_COMMAND]
                    signal_log[row, 5], signal_log[row, 6] = steer[I_COUNTER], steer[I_MOTOR_COMMAND]
                    rs[RS_SIGNAL_ROWS] = row + 1
                    log_full = row + 1 >= signal_log.shape[0]
            if abs(to_signed(drive[I_COUNTER], 24) - odometry[O_LAST_POSITION]) >= ip[IP_INTERRUPT_COUNTS]:
                odometry_interrupt(odometry, drive, steer, step * dt, fp[FP_COUNTS_PER_M], fp[FP_WHEEL_RAD_PER_COUNT])
            rs[RS_NEW_BUMPS] = poll_bumpers(sensordata, ip[IP_BUMPER_ADR:IP_BUMPER_ADR + ip[IP_BUMPERS]],
                                            fp[FP_BUMP_THRESHOLD], bumper_state)
            if rs[RS_NEW_BUMPS] or log_full:
                reason = HOST
                break
        if fire_state[Q_HEAD] < fire_state[Q_TAIL]:
            fire_due((step + 0.5) * dt, fire_queue, fire_state, fire_log, fire_host, fire_table, max_time,
                     sonar_model, sonar_data, site_xpos, site_xmat, site_ids, directions, start_offset, geomgroup,
                     body_exclude, max_range, roughness_by_geom, tx_weight, solid, dir_grid, dir_values, wavelength,
                     speed, albedo, reflectivity, transducer_radius, fan_step, scatter_dirs, echo2_params, scratch_vec,
                     scratch_normal, scratch_dist, scratch_geomid, hit_dirs, hit_normals, hit_scalars, origin, sec_buf,
                     sec_geomid, store_receiver, store_time, store_intensity, store_transmitter, store_path,
                     store_size)
        if step >= rs[RS_EVENT_STEP]:
            reason = EVENTS
            break
        drive_speed = qvel[ip[IP_V_DRIVE]]
        ctrl[ip[IP_A_DRIVE]] = (dc_motor_torque(dc_state, pwm_duty(drive), drive_speed, dt, fp[FP_DC_K], fp[FP_DC_R],
                                                fp[FP_DC_L], fp[FP_SUPPLY_V], ip[IP_COASTS] != 0, fp[FP_PWM_PERIOD])
                                + gearbox_friction_relief(drive_speed, fp[FP_GB_BREAKAWAY], fp[FP_GB_SLIDING],
                                                          fp[FP_GB_STRIBECK]))
        steer_volts = fp[FP_ST_SUPPLY_V] * min(1.0, abs(pwm_duty(steer)))
        ctrl[ip[IP_A_STEER]] = phase_torque(steer_currents, steer[I_PHASES], steer_volts, qpos[ip[IP_Q_STEER]],
                                            qvel[ip[IP_V_STEER]], fp[FP_ST_K], fp[FP_ST_N], fp[FP_ST_R],
                                            fp[FP_ST_DECAY], fp[FP_ST_DETENT])
        ctrl[ip[IP_A_HEAD]] = phase_torque(head_currents, rs[RS_HEAD_PHASES], fp[FP_ST_SUPPLY_V], qpos[ip[IP_Q_HEAD]],
                                           qvel[ip[IP_V_HEAD]], fp[FP_ST_K], fp[FP_ST_N], fp[FP_ST_R],
                                           fp[FP_ST_DECAY], fp[FP_ST_DETENT])
        mj_step(model_address, data_address)
        step += 1
        rs[RS_SAMPLED] = 0
        row = rs[RS_TRACE_ROW]
        if row < trace_ctrl.shape[0]:
            trace_ctrl[row, :] = ctrl
            trace_qpos[row, :] = qpos
            rs[RS_TRACE_ROW] = row + 1
        warned = False
        for i in range(warnings.shape[0]):
            if warnings[i] != 0:
                warned = True
        if warned:
            reason = WARNING
            break
    rs[RS_STEP] = step
    return reason
