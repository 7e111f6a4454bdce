"""An emulated HP HCTL-1100 general purpose motion control IC (spec controllers.md, §6.4.3-4, §7.2).

The twin's two chips are objects of :class:`HCTL1100`. Each is driven at its register
interface (``write``/``read`` by register number, as the 29K host did over its bus) and is
clocked by :meth:`HCTL1100.sample` once per sample period with the encoder count it sees. It
computes in the chip's integer arithmetic, so that the thesis's register values (K, A, B,
velocities, accelerations) mean on the twin what they meant on the robot.

Behaviour the data sheet leaves open, and what this emulator does (each is tested):

* Filter rounding: ``MC_n = trunc((256 K X_n - K A X_{n-1} - 4 B MC_{n-1}) / 1024)``, the
  data sheet's difference equation of D(z) = (K/4)(z - A/256)/(z + B/256) evaluated exactly
  and truncated toward zero once. The filter's memory holds the *clipped* 8-bit motor command
  (the only one the chip keeps, in R08H), which also stops the pole winding up in saturation.
* Position error: the 24-bit difference command - actual, sign-extended (wrap-aware).
* PWM port (R09H): duty = |MC| / 100, saturating at 100% for |MC| >= 100 (the thesis's
  K_a = 24 V / 200 counts implies it); the sign pin carries the sign.
* Acceleration registers (R27H:R26H): 8.8 fixed point, counts per sample squared: the
  thesis's "acceleration 1" is the least significant bit, 1/256 count/sample^2 =
  0.0881 m/s^2 on the drive (10575 counts/m, 2.048 ms): reaching velocity 7 takes 3.7 s
  and 0.59 m, so the thesis's 1.5 m run reaches it, as §7.2 says. (Were "1" the integer bit,
  the robot would have to accelerate at 23 m/s^2.)
* Profile generator (trapezoidal, integral velocity): velocity and position are accumulated
  in 1/256 counts each sample, ``v += a`` (capped), ``p += v``; the trapezoid starts braking
  when the distance left is no more than the distance its acceleration ramp covered (a
  symmetric profile), so a triangle turns at half way; the last sample snaps the command to
  the final position, clears F0 and holds it in Position Control.
* Writing the profile's command registers (R0CH-R0EH, R26H-R2BH) while F0 is set is refused
  with :class:`ChipError` (the data sheet: "no new command data should be sent").
* LIMIT (pin low) sends the chip to Init/Idle: motor command zero, filter cleared; STOP brings
  Integral Velocity mode to zero velocity at the programmed acceleration.
* Flag register R00H: writing ``0000 1fff`` sets flag ``fff``, ``0000 0fff`` clears it.

One source of truth: a chip's whole state is one record (:attr:`HCTL1100.record`, a numpy
structured scalar of ``int64`` fields named by :data:`FIELDS`). The sample period's work is the
compiled :func:`sample_chip`, which the twin's compiled inner loop (twin/inner_loop.py) calls on
that record and :meth:`HCTL1100.sample` calls from Python (the unit tests): the same code either
way.
The register interface (``write``/``read``, the pins) is Python over the same array; the host
calls it at its own, much lower, rate.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from model.checks import whole_number
from model.params import DEFAULT_PARAMS
from controllers.compiled import new_record, njit, record_property

CLOCK_HZ = DEFAULT_PARAMS.controller.clock_hz  # the robot's 2 MHz clock (§7.2: 2.048 ms at T = 255)
ALIGN_SAMPLES = 2048  # data sheet: each alignment phase held for 2048 sample periods
PWM_FULL_SCALE = 100  # data sheet / eq 7.3: 100% duty at |MC| = 100
# ASSUMED (the data sheet's PWM frequency was not found in the stored copies): one clock per duty
# count, so a PWM cycle of PWM_FULL_SCALE clocks, 50 us (20 kHz) at the robot's 2 MHz.
PWM_PERIOD_S = PWM_FULL_SCALE / CLOCK_HZ
MASK24 = 0xFFFFFF


class Reg(IntEnum):
    """Register numbers of the HCTL-1100 (data sheet 5965-5893E)."""

    FLAGS = 0x00
    PROGRAM_COUNTER = 0x05
    STATUS = 0x07
    MOTOR_COMMAND = 0x08
    PWM = 0x09
    COMMAND_POSITION_MSB = 0x0C
    COMMAND_POSITION_MID = 0x0D
    COMMAND_POSITION_LSB = 0x0E
    SAMPLE_TIMER = 0x0F
    ACTUAL_POSITION_MSB = 0x12
    ACTUAL_POSITION_MID = 0x13
    ACTUAL_POSITION_LSB = 0x14
    PRESET_POSITION_MSB = 0x15
    PRESET_POSITION_MID = 0x16
    PRESET_POSITION_LSB = 0x17
    COMMUTATOR_RING = 0x18
    COMMUTATOR_VELOCITY_TIMER = 0x19
    COMMUTATOR_X = 0x1A
    COMMUTATOR_Y = 0x1B
    COMMUTATOR_OFFSET = 0x1C
    COMMUTATOR_MAX_ADVANCE = 0x1F
    FILTER_ZERO_A = 0x20
    FILTER_POLE_B = 0x21
    FILTER_GAIN_K = 0x22
    COMMAND_VELOCITY_LSB = 0x23
    COMMAND_VELOCITY_MSB = 0x24
    ACCELERATION_LSB = 0x26
    ACCELERATION_MSB = 0x27
    MAXIMUM_VELOCITY = 0x28
    FINAL_POSITION_LSB = 0x29
    FINAL_POSITION_MID = 0x2A
    FINAL_POSITION_MSB = 0x2B
    ACTUAL_VELOCITY_LSB = 0x34
    ACTUAL_VELOCITY_MSB = 0x35
    INTEGRAL_COMMAND_VELOCITY = 0x3C


class Flag(IntEnum):
    """Flags of R00H (data sheet)."""

    TRAPEZOIDAL = 0  # F0
    INIT_IDLE = 1  # F1 (set by the chip)
    UNIPOLAR = 2  # F2
    PROPORTIONAL_VELOCITY = 3  # F3
    HOLD_COMMUTATOR = 4  # F4
    INTEGRAL_VELOCITY = 5  # F5


class State(IntEnum):
    """Program-counter states (R05H writes: 00H reset, 01H Init/Idle, 02H Align, 03H control)."""

    RESET = 0x00
    INIT_IDLE = 0x01
    ALIGN = 0x02
    CONTROL = 0x03


class Mode(IntEnum):
    POSITION = 0
    PROPORTIONAL_VELOCITY = 1
    INTEGRAL_VELOCITY = 2
    TRAPEZOIDAL = 3


STATUS_PROFILE = 1 << 4
STATUS_INIT_IDLE = 1 << 5
STATUS_STOP_CLEAR = 1 << 6  # 0 = STOP triggered
STATUS_LIMIT_CLEAR = 1 << 7  # 0 = LIMIT triggered

_READ_ONLY = {Reg.ACTUAL_POSITION_MSB, Reg.ACTUAL_POSITION_LSB, Reg.ACTUAL_VELOCITY_LSB,
              Reg.ACTUAL_VELOCITY_MSB, Reg.PWM}
_PROFILE_DATA = {Reg.COMMAND_POSITION_MSB, Reg.COMMAND_POSITION_MID, Reg.COMMAND_POSITION_LSB,
                 Reg.ACCELERATION_LSB, Reg.ACCELERATION_MSB, Reg.MAXIMUM_VELOCITY, Reg.FINAL_POSITION_LSB,
                 Reg.FINAL_POSITION_MID, Reg.FINAL_POSITION_MSB}
_KNOWN = {int(r) for r in Reg}

# Half-step commutation of a 4-phase motor: the phases (bit 0 = A) powered in each of the
# eight states of a torque cycle (controllers.md: X counts alone, Y counts overlapping).
HALF_STEP_PHASES = (0b0001, 0b0011, 0b0010, 0b0110, 0b0100, 0b1100, 0b1000, 0b1001)
ALIGN_FIRST_PHASES = 0b0001  # phase A
ALIGN_LAST_PHASES = 0b1000  # the last phase, D


# The chip's state, one int64 each: the fields of its record (CHIP_RECORD), read by name by the
# compiled code and by HCTL1100's attributes of the same names.
FIELDS = (
    "flags", "state", "status_low", "limit_asserted", "stop_asserted", "a", "b", "k", "timer", "pending_timer",
    "counter", "last_counter", "latched_actual", "command", "preset", "motor_command", "x_prev", "mc_prev",
    "velocity_cmd_reg", "actual_velocity", "accel_reg", "max_velocity", "final", "integral_velocity_cmd",
    "profile_v", "profile_p", "ring", "comm_x", "comm_y", "comm_offset", "comm_velocity_timer",
    "comm_max_advance", "ring_origin", "align_count", "phases", "mode",
)
CHIP_RECORD = np.dtype([(name, np.int64) for name in FIELDS])

# Plain-int copies of the enums' values, for the compiled code.
_F_TRAPEZOIDAL = 1 << Flag.TRAPEZOIDAL
_F_INIT_IDLE = 1 << Flag.INIT_IDLE
_S_INIT_IDLE, _S_ALIGN, _S_CONTROL = int(State.INIT_IDLE), int(State.ALIGN), int(State.CONTROL)
_M_POSITION, _M_INTEGRAL, _M_TRAPEZOIDAL = int(Mode.POSITION), int(Mode.INTEGRAL_VELOCITY), int(Mode.TRAPEZOIDAL)
_HALF_STEP = np.array(HALF_STEP_PHASES, dtype=np.int64)
_ALIGN_LAST_STATE = HALF_STEP_PHASES.index(ALIGN_LAST_PHASES)  # the last phase's state in the cycle


class ChipError(ValueError):
    """A register access the chip does not allow; the message names the register or value."""


@njit(cache=True)
def to_signed(value: int, bits: int) -> int:
    """The low ``bits`` bits of ``value`` read as a two's complement number."""
    value &= (1 << bits) - 1
    return value - (1 << bits) if value >> (bits - 1) else value


def sample_period_s(timer_register: int, clock_hz: float = CLOCK_HZ) -> float:
    """Sample period of sample-timer value T: 16 (T + 1) / f_clk (data sheet)."""
    return 16 * (timer_register + 1) / clock_hz


class HCTL1100:
    """One HCTL-1100 chip. Clock it with :meth:`sample`; talk to it with :meth:`write`/:meth:`read`.

    Each name of :data:`FIELDS` is an ``int`` attribute backed by the same field of
    :attr:`record` (:data:`CHIP_RECORD`), which the compiled code reads.
    """

    __slots__ = ("name", "record", "_staged_command", "_staged_preset", "_staged_final")

    def __init__(self, name: str = "hctl1100"):
        self.name = name
        self.record = new_record(CHIP_RECORD)
        self.reset()

    # ----------------------------------------------------------------- register interface

    def reset(self) -> None:
        """Hardware/software reset: registers to their reset values, then Init/Idle."""
        for field in FIELDS:
            self.record[field] = 0
        self.a, self.b, self.k = 0xE5, 0, 0x40  # data sheet reset values of the filter
        self.timer = self.pending_timer = 0x40
        self._staged_command = [0, 0, 0]
        self._staged_preset = [0, 0, 0]
        self._staged_final = [0, 0, 0]
        self.mode = Mode.POSITION
        self._enter_init_idle()

    def _enter_init_idle(self) -> None:
        _enter_init_idle(self.record)

    def _reset_profile(self) -> None:
        self.profile_v = 0
        self.profile_p = self.command << 8

    def write(self, register: int, value: int) -> None:
        """Write one 8-bit register, as the host does; refuses what the chip does not allow."""
        if not whole_number(register) or register not in _KNOWN:
            raise ChipError(f"{self.name}: no register {_register_name(register)}")
        if not whole_number(value):
            raise ChipError(f"{self.name}: R{register:02X}H takes an integer byte (0..255), got {value!r}")
        value = int(value)
        if not 0 <= value <= 0xFF:
            raise ChipError(f"{self.name}: R{register:02X}H takes a byte (0..255), got {value}")
        reg = Reg(register)
        if reg in _READ_ONLY and reg != Reg.ACTUAL_POSITION_MID:
            raise ChipError(f"{self.name}: {reg.name} (R{register:02X}H) is read-only")
        if reg in _PROFILE_DATA and self.flags & (1 << Flag.TRAPEZOIDAL):
            raise ChipError(f"{self.name}: {reg.name} (R{register:02X}H) refused while a trapezoidal profile runs (F0)")
        if reg == Reg.FLAGS:
            self._write_flag(value)
        elif reg == Reg.PROGRAM_COUNTER:
            self._write_program_counter(value)
        elif reg == Reg.STATUS:
            self.status_low = value & 0x0F
        elif reg == Reg.MOTOR_COMMAND:
            if self.state != State.INIT_IDLE:
                raise ChipError(f"{self.name}: MOTOR_COMMAND (R08H) may be written only in Init/Idle")
            self.motor_command = to_signed(value - 0x80, 8)
        elif reg in (Reg.COMMAND_POSITION_MSB, Reg.COMMAND_POSITION_MID, Reg.COMMAND_POSITION_LSB):
            self._staged_command[reg - Reg.COMMAND_POSITION_MSB] = value
            if reg == Reg.COMMAND_POSITION_LSB:  # writing the LSB latches all 24 bits
                msb, mid, lsb = self._staged_command
                self.command = to_signed((msb << 16) | (mid << 8) | lsb, 24)
                self._reset_profile()
        elif reg == Reg.SAMPLE_TIMER:
            self.pending_timer = value  # takes effect at the end of the current period
        elif reg == Reg.ACTUAL_POSITION_MID:
            self.counter = 0  # writing R13H clears the actual position
            self.last_counter = 0
        elif reg in (Reg.PRESET_POSITION_MSB, Reg.PRESET_POSITION_MID, Reg.PRESET_POSITION_LSB):
            if self.state != State.INIT_IDLE:
                raise ChipError(f"{self.name}: the actual position may be preset only in Init/Idle")
            self._staged_preset[reg - Reg.PRESET_POSITION_MSB] = value
            if reg == Reg.PRESET_POSITION_LSB:
                msb, mid, lsb = self._staged_preset
                self.counter = (msb << 16) | (mid << 8) | lsb
                self.last_counter = self.counter
        elif reg == Reg.COMMUTATOR_RING:
            self.ring = value
        elif reg == Reg.COMMUTATOR_VELOCITY_TIMER:
            self.comm_velocity_timer = value
        elif reg == Reg.COMMUTATOR_X:
            self.comm_x = value
        elif reg == Reg.COMMUTATOR_Y:
            self.comm_y = value
        elif reg == Reg.COMMUTATOR_OFFSET:
            self.comm_offset = to_signed(value, 8)
        elif reg == Reg.COMMUTATOR_MAX_ADVANCE:
            self.comm_max_advance = value
        elif reg == Reg.FILTER_ZERO_A:
            self.a = value
        elif reg == Reg.FILTER_POLE_B:
            self.b = value
        elif reg == Reg.FILTER_GAIN_K:
            self.k = value
        elif reg == Reg.COMMAND_VELOCITY_LSB:
            self.velocity_cmd_reg = to_signed((self.velocity_cmd_reg & 0xFF00) | value, 16)
        elif reg == Reg.COMMAND_VELOCITY_MSB:
            self.velocity_cmd_reg = to_signed((value << 8) | (self.velocity_cmd_reg & 0xFF), 16)
        elif reg == Reg.ACCELERATION_LSB:
            self.accel_reg = (self.accel_reg & 0xFF00) | value
        elif reg == Reg.ACCELERATION_MSB:
            if value & 0x80:
                raise ChipError(f"{self.name}: ACCELERATION_MSB (R27H) takes 0..127 (a positive 8.8 value), got {value}")
            self.accel_reg = (value << 8) | (self.accel_reg & 0xFF)
        elif reg == Reg.MAXIMUM_VELOCITY:
            if value > 0x7F:
                raise ChipError(f"{self.name}: MAXIMUM_VELOCITY (R28H) is 7-bit (0..127), got {value}")
            self.max_velocity = value
        elif reg in (Reg.FINAL_POSITION_LSB, Reg.FINAL_POSITION_MID, Reg.FINAL_POSITION_MSB):
            self._staged_final[Reg.FINAL_POSITION_MSB - reg] = value
            msb, mid, lsb = self._staged_final
            self.final = to_signed((msb << 16) | (mid << 8) | lsb, 24)
        elif reg == Reg.INTEGRAL_COMMAND_VELOCITY:
            self.integral_velocity_cmd = to_signed(value, 8)

    def read(self, register: int) -> int:
        """Read one 8-bit register (R14H first latches the 24-bit actual position)."""
        reader = _READERS.get(register) if whole_number(register) else None
        if reader is None:
            if not whole_number(register) or register not in _KNOWN:
                raise ChipError(f"{self.name}: no register {_register_name(register)}")
            reg = Reg(register)
            raise ChipError(f"{self.name}: {reg.name} (R{register:02X}H) is write-only")
        return reader(self)

    def _write_flag(self, value: int) -> None:
        if value & 0xF0:
            raise ChipError(f"{self.name}: FLAGS (R00H) takes 0000 sfff (s = set), got {value:#04x}")
        flag, setting = value & 0x07, bool(value & 0x08)
        if flag > Flag.INTEGRAL_VELOCITY:
            raise ChipError(f"{self.name}: there is no flag F{flag}")
        if flag == Flag.INIT_IDLE:
            raise ChipError(f"{self.name}: F1 (Init/Idle) is set by the chip only")
        modes = (1 << Flag.TRAPEZOIDAL) | (1 << Flag.PROPORTIONAL_VELOCITY) | (1 << Flag.INTEGRAL_VELOCITY)
        if setting and (1 << flag) & modes and self.flags & modes & ~(1 << flag):
            raise ChipError(f"{self.name}: only one of F0, F3, F5 may be set at a time; clear the other first")
        if setting and flag == Flag.TRAPEZOIDAL:
            if self.state != State.CONTROL or self.mode != Mode.POSITION:
                raise ChipError(f"{self.name}: a trapezoidal move starts from Position Control (set F0 in control mode)")
            if self.accel_reg == 0 or self.max_velocity == 0:
                raise ChipError(f"{self.name}: set a non-zero acceleration (R26H-R27H) and maximum velocity (R28H) first")
            self._reset_profile()
        if setting:
            self.flags |= 1 << flag
        else:
            self.flags &= ~(1 << flag)
        if flag == Flag.INTEGRAL_VELOCITY and setting:
            self._reset_profile()
        self._update_mode()

    def _update_mode(self) -> None:
        if self.flags & (1 << Flag.TRAPEZOIDAL):
            self.mode = Mode.TRAPEZOIDAL
        elif self.flags & (1 << Flag.PROPORTIONAL_VELOCITY):
            self.mode = Mode.PROPORTIONAL_VELOCITY
        elif self.flags & (1 << Flag.INTEGRAL_VELOCITY):
            self.mode = Mode.INTEGRAL_VELOCITY
        else:
            self.mode = Mode.POSITION

    def _write_program_counter(self, value: int) -> None:
        if value == State.RESET:
            self.reset()
        elif value == State.INIT_IDLE:
            self._enter_init_idle()
        elif value in (State.ALIGN, State.CONTROL):
            if self.state != State.INIT_IDLE:
                raise ChipError(f"{self.name}: PROGRAM_COUNTER (R05H) = {value:02X}H is allowed only from Init/Idle")
            if self.limit_asserted:
                raise ChipError(f"{self.name}: LIMIT is asserted; the chip stays in Init/Idle")
            self.flags &= ~(1 << Flag.INIT_IDLE)
            self.state = State(value)
            self.x_prev = self.mc_prev = 0
            self.align_count = 0
            self._reset_profile()
        else:
            raise ChipError(f"{self.name}: PROGRAM_COUNTER (R05H) takes 00H-03H, got {value:02X}H")

    # ------------------------------------------------------------------------ pins

    def set_limit(self, asserted: bool) -> None:
        """The LIMIT pin (active low on the chip): asserting it sends the chip to Init/Idle."""
        self.limit_asserted = bool(asserted)
        if asserted and self.state != State.INIT_IDLE:
            self._enter_init_idle()

    def set_stop(self, asserted: bool) -> None:
        """The STOP pin: in Integral Velocity mode the velocity is brought to zero."""
        self.stop_asserted = bool(asserted)

    # ---------------------------------------------------------------------- status

    @property
    def status(self) -> int:
        s = self.status_low
        if self.flags & (1 << Flag.TRAPEZOIDAL):
            s |= STATUS_PROFILE
        if self.state == State.INIT_IDLE:
            s |= STATUS_INIT_IDLE
        if not self.stop_asserted:
            s |= STATUS_STOP_CLEAR
        if not self.limit_asserted:
            s |= STATUS_LIMIT_CLEAR
        return s

    @property
    def period_s(self) -> float:
        return sample_period_s(self.timer)

    @property
    def actual_position(self) -> int:
        """The 24-bit actual position as a signed number (what R12H-R14H hold)."""
        return to_signed(self.counter, 24)

    @property
    def pwm_duty(self) -> float:
        """Signed PWM duty in [-1, 1] (PWM port magnitude with the sign pin)."""
        return float(pwm_duty(self.record))

    # ---------------------------------------------------------------------- sample

    def sample(self, encoder_count: int) -> int:
        """Run one sample period with the encoder's running quadrature count; return the motor
        command (-128..127). The chip decodes the count into its 24-bit wrapping counter."""
        if not whole_number(encoder_count):
            raise ChipError(f"{self.name}: the encoder count is an integer, got {encoder_count!r}")
        return int(sample_chip(self.record, int(encoder_count) & MASK24))


for _name in FIELDS:
    if _name not in ("state", "mode"):
        setattr(HCTL1100, _name, record_property(_name, int, f"the chip's {_name.replace('_', ' ')} (its record's)"))
HCTL1100.state = property(lambda self: State(int(self.record["state"])),
                          lambda self, value: self.record.__setitem__("state", int(value)),
                          doc="the program counter's state (a State)")
HCTL1100.mode = property(lambda self: Mode(int(self.record["mode"])),
                         lambda self, value: self.record.__setitem__("mode", int(value)),
                         doc="the control mode (a Mode)")


def _latch_actual(chip: HCTL1100) -> int:
    chip.latched_actual = chip.counter
    return chip.latched_actual & 0xFF


# What each readable register returns (a table: the host reads at every encoder interrupt).
_READERS = {
    Reg.FLAGS: lambda c: c.flags & 0x3F,
    Reg.PROGRAM_COUNTER: lambda c: int(c.state),
    Reg.STATUS: lambda c: c.status,
    Reg.MOTOR_COMMAND: lambda c: (c.motor_command + 0x80) & 0xFF,
    Reg.PWM: lambda c: min(abs(c.motor_command), PWM_FULL_SCALE),
    Reg.ACTUAL_POSITION_LSB: _latch_actual,
    Reg.ACTUAL_POSITION_MID: lambda c: (c.latched_actual >> 8) & 0xFF,
    Reg.ACTUAL_POSITION_MSB: lambda c: (c.latched_actual >> 16) & 0xFF,
    Reg.COMMAND_POSITION_MSB: lambda c: ((c.command & MASK24) >> 16) & 0xFF,
    Reg.COMMAND_POSITION_MID: lambda c: ((c.command & MASK24) >> 8) & 0xFF,
    Reg.COMMAND_POSITION_LSB: lambda c: (c.command & MASK24) & 0xFF,
    Reg.FINAL_POSITION_LSB: lambda c: (c.final & MASK24) & 0xFF,
    Reg.FINAL_POSITION_MID: lambda c: ((c.final & MASK24) >> 8) & 0xFF,
    Reg.FINAL_POSITION_MSB: lambda c: ((c.final & MASK24) >> 16) & 0xFF,
    Reg.SAMPLE_TIMER: lambda c: c.pending_timer,
    Reg.FILTER_ZERO_A: lambda c: c.a,
    Reg.FILTER_POLE_B: lambda c: c.b,
    Reg.FILTER_GAIN_K: lambda c: c.k,
    Reg.COMMAND_VELOCITY_LSB: lambda c: c.velocity_cmd_reg & 0xFF,
    Reg.COMMAND_VELOCITY_MSB: lambda c: (c.velocity_cmd_reg >> 8) & 0xFF,
    Reg.ACTUAL_VELOCITY_LSB: lambda c: c.actual_velocity & 0xFF,
    Reg.ACTUAL_VELOCITY_MSB: lambda c: (c.actual_velocity >> 8) & 0xFF,
    Reg.ACCELERATION_LSB: lambda c: c.accel_reg & 0xFF,
    Reg.ACCELERATION_MSB: lambda c: c.accel_reg >> 8,
    Reg.MAXIMUM_VELOCITY: lambda c: c.max_velocity,
    Reg.INTEGRAL_COMMAND_VELOCITY: lambda c: c.integral_velocity_cmd & 0xFF,
    Reg.COMMUTATOR_RING: lambda c: c.ring,
    Reg.COMMUTATOR_VELOCITY_TIMER: lambda c: c.comm_velocity_timer,
    Reg.COMMUTATOR_X: lambda c: c.comm_x,
    Reg.COMMUTATOR_Y: lambda c: c.comm_y,
    Reg.COMMUTATOR_OFFSET: lambda c: c.comm_offset & 0xFF,
    Reg.COMMUTATOR_MAX_ADVANCE: lambda c: c.comm_max_advance,
}
_READERS = {int(register): reader for register, reader in _READERS.items()}


# ------------------------------------------------------------- the compiled sample period

@njit(cache=True)
def _enter_init_idle(s) -> None:
    s.state = _S_INIT_IDLE
    s.flags = (s.flags | _F_INIT_IDLE) & ~_F_TRAPEZOIDAL
    s.motor_command = 0
    s.x_prev = 0
    s.mc_prev = 0
    s.phases = 0
    s.align_count = 0
    s.profile_v = 0
    s.profile_p = s.command << 8


@njit(cache=True)
def pwm_duty(s) -> float:
    """Signed PWM duty in [-1, 1] of the chip whose record is ``s``."""
    mc = s.motor_command
    if mc >= PWM_FULL_SCALE:
        return 1.0
    if mc <= -PWM_FULL_SCALE:
        return -1.0
    return mc / PWM_FULL_SCALE


@njit(cache=True)
def sample_chip(s, count24: int) -> int:
    """One sample period of the chip whose record is ``s``, the encoder's running
    quadrature count ``count24`` already reduced to the chip's 24-bit counter; returns the motor
    command (-128..127)."""
    delta = to_signed(count24 - s.last_counter, 24)
    s.last_counter = count24
    s.counter = count24
    s.actual_velocity = delta
    s.timer = s.pending_timer
    state = s.state
    if state == _S_CONTROL:
        mode = s.mode
        if mode == _M_POSITION:
            mc = _position_filter(s, s.command - to_signed(count24, 24))
        elif mode == _M_TRAPEZOIDAL:
            _trapezoidal_step(s)
            mc = _position_filter(s, s.command - to_signed(count24, 24))
        elif mode == _M_INTEGRAL:
            _integral_velocity_step(s)
            mc = _position_filter(s, s.command - to_signed(count24, 24))
        else:
            # MC = (K/4) (command velocity - actual velocity), command in 12.4 fixed point.
            mc = _clip8(_trunc_div(s.k * (s.velocity_cmd_reg - 16 * delta), 64))
        s.motor_command = mc
        if s.ring:
            s.phases = _commutate(s, mc)
    elif state == _S_ALIGN:
        s.align_count += 1
        s.motor_command = PWM_FULL_SCALE
        s.phases = ALIGN_FIRST_PHASES if s.align_count <= ALIGN_SAMPLES else ALIGN_LAST_PHASES
        if s.align_count >= 2 * ALIGN_SAMPLES:
            # The rotor rests in the last phase's detent: that is the start of its state in
            # the commutation cycle; then closed-loop commutation in Position Control.
            s.ring_origin = count24 - _ALIGN_LAST_STATE * _half_state(s.ring)
            s.command = to_signed(count24, 24)
            s.state = _S_CONTROL
            s.x_prev = 0
            s.mc_prev = 0
            s.profile_v = 0
            s.profile_p = s.command << 8
    return s.motor_command


@njit(cache=True)
def _position_filter(s, error: int) -> int:
    error = to_signed(error, 24)
    k = s.k
    mc = _clip8(_trunc_div(256 * k * error - k * s.a * s.x_prev - 4 * s.b * s.mc_prev, 1024))
    s.x_prev = error
    s.mc_prev = mc
    return mc


@njit(cache=True)
def _trapezoidal_step(s) -> None:
    """One sample of the profile generator (module docstring): the largest of accelerate,
    hold, decelerate that still lets the profile stop within the distance left."""
    target = s.final << 8
    p = s.profile_p
    remaining = target - p
    direction = 1 if remaining >= 0 else -1
    remaining = abs(remaining)
    a, v = s.accel_reg, s.profile_v
    choice = max(v - a, 0)
    faster = min(v + a, s.max_velocity << 8)
    if faster > choice and faster + _braking_distance(faster, a) <= remaining:
        choice = faster
    elif v > choice and v + _braking_distance(v, a) <= remaining:
        choice = v
    if choice == 0:  # the last fraction of a count: finish at the smallest speed
        choice = min(a, remaining)
    step = min(choice, remaining)
    p += direction * step
    s.profile_v = choice
    s.profile_p = p
    if p == target:
        s.command = s.final
        s.flags &= ~_F_TRAPEZOIDAL
        s.mode = _M_POSITION
        s.profile_v = 0
        s.profile_p = s.command << 8
    else:
        s.command = _round_shift8(p)


@njit(cache=True)
def _integral_velocity_step(s) -> None:
    target = 0 if s.stop_asserted else s.integral_velocity_cmd << 8
    v = s.profile_v
    if v < target:
        v = min(v + s.accel_reg, target)
    elif v > target:
        v = max(v - s.accel_reg, target)
    s.profile_v = v
    s.profile_p += v
    s.command = to_signed(_round_shift8(s.profile_p), 24)


@njit(cache=True)
def _half_state(ring: int) -> int:
    """Counts per commutation state: an eighth of the ring."""
    return ring // 8 if ring >= 8 else 1


@njit(cache=True)
def _commutate(s, mc: int) -> int:
    """Phases to power for motor command ``mc``: the state two half-steps (90 electrical
    degrees) ahead of the rotor in the direction of the command's sign."""
    if mc == 0:
        return 0
    ring = s.ring
    e = (to_signed(s.counter - s.ring_origin, 24) + s.comm_offset) % ring
    rotor_state = (e // _half_state(ring)) % 8
    lead = 2 if mc > 0 else -2
    return _HALF_STEP[(rotor_state + lead) % 8]


@njit(cache=True)
def _braking_distance(v: int, a: int) -> int:
    """Distance (1/256 counts) covered while slowing from v by a each sample: (v-a) + (v-2a) + ..."""
    if a <= 0:
        return 0
    m = v // a
    return m * v - a * m * (m + 1) // 2


@njit(cache=True)
def _trunc_div(numerator: int, denominator: int) -> int:
    q = abs(numerator) // denominator
    return q if numerator >= 0 else -q


@njit(cache=True)
def _clip8(value: int) -> int:
    if value > 127:
        return 127
    if value < -128:
        return -128
    return value


@njit(cache=True)
def _round_shift8(value: int) -> int:
    """Integer part of a 1/256 fixed-point position, truncated toward zero."""
    return value >> 8 if value >= 0 else -((-value) >> 8)


def _register_name(register) -> str:
    return f"R{register:02X}H" if whole_number(register) and register >= 0 else repr(register)

