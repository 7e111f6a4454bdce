"""The twin's compiled inner loop: everything that runs every physics step or every chip sample,
and MuJoCo's own step, in one compiled function (issue 12).

Per physics step of ``dt``: at every ``CHIP_SAMPLE_STEPS``-th step the two HCTL-1100s sample
their encoders (the chips' own compiled :func:`controllers.hctl1100.sample_chip`), the host's
encoder-interrupt condition and the bumpers' microswitches are tested; then the H-bridge and DC
motor, the steering stepper and the head stepper give their torques (the compiled kernels of
``controllers/``), and ``mj_step`` advances the physics, called straight from compiled code.
MuJoCo's warning counters are checked after every step.

Python is entered only when something is due there: an event of the scheduler (a sonar burst,
a range timer, a behaviour, the magnetometer's window, logging), the host's encoder interrupt,
a newly pressed bumper, a MuJoCo warning, or the end of the requested steps. The loop returns
the reason, and the caller (:class:`twin.runtime.Twin`) handles it and calls again.

Order within a step (the twin's one rule): the chips sample first, then the host's interrupt
and collision handling, then the scheduler's events due at that step, then the motors and the
physics.

Why numba and not a C extension: the project already compiles its sonar and stepper kernels
with numba; the chips' register arithmetic stays Python-readable and is the same source for the
unit tests and the loop; ``mj_step`` is reached through libmujoco's exported symbol (LLVM
resolves it by name, so the compiled loop is cached like any other) with the addresses of the
bindings' ``MjModel``/``MjData``; no compiler or build step is needed on the user's machine.
Numba is set for the generic x86-64 target (controllers/compiled.py), so results do not depend
on the processor.
"""

from __future__ import annotations

import math

from controllers.compiled import njit
from controllers.hctl1100 import I_COUNTER, I_PHASES, MASK24, pwm_duty, sample_chip, to_signed
from controllers.motors import dc_motor_torque
from controllers.stepper import phase_torque
from twin.mujoco_c import mj_step

# Why the loop returned.
DONE, HOST, EVENTS, WARNING = 0, 1, 2, 3

# The run-state array (int64), shared with the caller.
(RS_STEP, RS_SAMPLED, RS_STOP_STEP, RS_EVENT_STEP, RS_LAST_ODOMETRY, RS_HEAD_PHASES, RS_INTERRUPT, RS_NEW_BUMPS,
 RS_TRACE_ROW, RS_SIZE) = range(10)

# Float parameters.
(FP_DT, FP_DC_K, FP_DC_R, FP_DC_L, FP_SUPPLY_V, FP_PWM_PERIOD, FP_ST_K, FP_ST_N, FP_ST_R, FP_ST_DECAY, FP_ST_DETENT,
 FP_ST_SUPPLY_V, FP_BUMP_THRESHOLD, FP_ODOMETRY_CPR, FP_STEERING_CPR, FP_SIZE) = range(16)

# Integer parameters; the bumpers' sensor addresses follow IP_BUMPER_ADR.
(IP_Q_ODOMETRY, IP_Q_STEER, IP_V_STEER, IP_Q_HEAD, IP_V_HEAD, IP_V_DRIVE, IP_A_DRIVE, IP_A_STEER, IP_A_HEAD,
 IP_COASTS, IP_INTERRUPT_COUNTS, IP_SAMPLE_STEPS, IP_BUMPERS, IP_BUMPER_ADR) = range(14)

NEVER = 1 << 62  # a step no run reaches


@njit(cache=True)
def encoder_counts(angle_rad: float, counts_per_rad: float) -> int:
    """A quadrature encoder's running count at a shaft angle (the counts below it)."""
    return int(math.floor(angle_rad * counts_per_rad))


@njit(cache=True)
def poll_bumpers(sensordata, fp, ip, bumper_state) -> int:
    """Latch the microswitches whose touch force exceeds the threshold into the collision
    register ``bumper_state[0]``; return the bits newly set (they raise the interrupt)."""
    pressed = 0
    threshold = fp[FP_BUMP_THRESHOLD]
    for b in range(ip[IP_BUMPERS]):
        if sensordata[ip[IP_BUMPER_ADR + b]] > threshold:
            pressed |= 1 << b
    new = pressed & ~bumper_state[0]
    bumper_state[0] |= pressed
    return new


@njit(cache=True)
def advance(model_address, data_address, qpos, qvel, ctrl, sensordata, warnings, drive, steer, dc_state,
            steer_currents, head_currents, fp, ip, bumper_state, rs, trace_ctrl, trace_qpos) -> int:
    """Run physics steps from ``rs[RS_STEP]`` until one needs Python (module docstring); return
    the reason (DONE, HOST, EVENTS, WARNING). ``rs`` carries the step and the handshake."""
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
            moved = abs(to_signed(drive[I_COUNTER], 24) - rs[RS_LAST_ODOMETRY])
            rs[RS_INTERRUPT] = 1 if moved >= ip[IP_INTERRUPT_COUNTS] else 0
            rs[RS_NEW_BUMPS] = poll_bumpers(sensordata, fp, ip, bumper_state)
            if rs[RS_INTERRUPT] or rs[RS_NEW_BUMPS]:
                reason = HOST
                break
        if step >= rs[RS_EVENT_STEP]:
            reason = EVENTS
            break
        ctrl[ip[IP_A_DRIVE]] = dc_motor_torque(dc_state, pwm_duty(drive), qvel[ip[IP_V_DRIVE]], dt, fp[FP_DC_K],
                                               fp[FP_DC_R], fp[FP_DC_L], fp[FP_SUPPLY_V], ip[IP_COASTS] != 0,
                                               fp[FP_PWM_PERIOD])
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
