"""The host's driver for one HCTL-1100, in the thesis's terms (§6.4.3, §6.4.4, §7.2).

Experiments and behaviours use only this API (and the registers behind it): choose a lead
compensator case by name, move to a position, run a trapezoidal move with (acceleration,
maximum velocity) in register units, set a velocity; read position, velocity and status. Every
call is a sequence of register accesses, as the 29K made them.
"""

from __future__ import annotations

from dataclasses import dataclass


from model.checks import finite_number, whole_number
from model.params import DEFAULT_PARAMS
from controllers.hctl1100 import HCTL1100, ChipError, Flag, Reg, State, to_signed

# §7.2, controllers.md: the drive controller's three lead-compensator cases and the steering's.
COMPENSATOR_CASES: dict[str, tuple[int, int, int]] = {
    "1": (1, 0, 0),  # pure proportional, the smallest gain the chip allows
    "2": (82, 251, 88),  # lead: zero at s = -10, pole at s = -2000
    "3": (23, 251, 88),  # case 2's zero and pole, gain for critical damping
    "steering": (40, 0, 0),  # Position Control, below the oscillation threshold (§7.2)
}
SAMPLE_TIMER_2048_US = DEFAULT_PARAMS.controller.sample_timer  # 16 (255 + 1) / 2 MHz = 2.048 ms (§7.2)

# Commutator set-up for the steering stepper (§6.4.4, Fig 6.20): 1440 counts per revolution,
# 12 torque cycles, so 120 counts a cycle; each phase 15 counts alone, 15 overlapping.
STEPPER_RING_COUNTS = 120
STEPPER_X_COUNTS = 15
STEPPER_Y_COUNTS = 15
STATUS_REG_FOUR_PHASE_QUADRATURE = 0b0010  # status bit 1: 4 phases; bit 2 clear: quadrature counts


class UnknownCaseError(KeyError):
    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True)
class ChipStatus:
    """The status register, decoded."""

    raw: int
    profile_running: bool
    init_idle: bool
    stop_triggered: bool
    limit_triggered: bool


def _whole(name: str, value) -> int:
    """A register-unit argument: a whole number (the chip has no fractions), else ChipError."""
    if not whole_number(value):
        raise ChipError(f"{name} must be a whole number of register units, got {value!r}")
    return int(value)


def _bytes24(value: int) -> tuple[int, int, int]:
    value = _whole("a position", value)
    if not -(1 << 23) <= value < (1 << 23):
        raise ChipError(f"position {value} does not fit the chip's 24-bit two's complement")
    v = value & 0xFFFFFF
    return (v >> 16) & 0xFF, (v >> 8) & 0xFF, v & 0xFF


class MotionController:
    """Host-side driver of one chip."""

    def __init__(self, chip: HCTL1100):
        self.chip = chip

    # set-up

    def initialise(self, case: str, sample_timer: int = SAMPLE_TIMER_2048_US) -> None:
        """Reset, set the sample period and the compensator case, then enter Position Control."""
        chip = self.chip
        chip.write(Reg.PROGRAM_COUNTER, State.RESET)
        chip.write(Reg.SAMPLE_TIMER, sample_timer)
        self.set_case(case)
        chip.write(Reg.PROGRAM_COUNTER, State.CONTROL)

    def initialise_stepper(self, case: str = "steering", offset: int = 0, align: bool = True,
                           sample_timer: int = SAMPLE_TIMER_2048_US) -> None:
        """Set up the commutator for the 4-phase stepper and align it (or enter control directly)."""
        chip = self.chip
        chip.write(Reg.PROGRAM_COUNTER, State.RESET)
        chip.write(Reg.SAMPLE_TIMER, sample_timer)
        chip.write(Reg.STATUS, STATUS_REG_FOUR_PHASE_QUADRATURE)
        chip.write(Reg.COMMUTATOR_RING, STEPPER_RING_COUNTS)
        chip.write(Reg.COMMUTATOR_X, STEPPER_X_COUNTS)
        chip.write(Reg.COMMUTATOR_Y, STEPPER_Y_COUNTS)
        chip.write(Reg.COMMUTATOR_OFFSET, offset & 0xFF)
        chip.write(Reg.COMMUTATOR_VELOCITY_TIMER, 0)
        chip.write(Reg.COMMUTATOR_MAX_ADVANCE, 0)
        self.set_case(case)
        chip.write(Reg.PROGRAM_COUNTER, State.ALIGN if align else State.CONTROL)

    def set_case(self, case: str) -> None:
        """Load the filter registers of a compensator case: "1", "2", "3" or "steering"."""
        try:
            k, a, b = COMPENSATOR_CASES[case]
        except KeyError:
            raise UnknownCaseError(f"unknown compensator case {case!r}; known cases: "
                                   f"{', '.join(COMPENSATOR_CASES)}") from None
        self.set_filter(k, a, b)

    def set_filter(self, k: int, a: int, b: int) -> None:
        self.chip.write(Reg.FILTER_GAIN_K, k)
        self.chip.write(Reg.FILTER_ZERO_A, a)
        self.chip.write(Reg.FILTER_POLE_B, b)

    # commands

    def move_to(self, position_counts: int) -> None:
        """Position Control: a step to an absolute position (writing R0EH latches it)."""
        msb, mid, lsb = _bytes24(position_counts)
        self.chip.write(Reg.COMMAND_POSITION_MSB, msb)
        self.chip.write(Reg.COMMAND_POSITION_MID, mid)
        self.chip.write(Reg.COMMAND_POSITION_LSB, lsb)

    def trapezoidal_move(self, final_counts: int, acceleration_reg: int, max_velocity_reg: int) -> None:
        """Trapezoidal Profile from the present command position to ``final_counts``.

        ``acceleration_reg`` is the 16-bit 8.8 register value (1 = 1/256 count per sample^2, the
        thesis's "acceleration 1"); ``max_velocity_reg`` counts per sample (0..127).
        """
        chip = self.chip
        final_counts = _whole("final_counts", final_counts)
        acceleration_reg = _whole("acceleration_reg", acceleration_reg)
        max_velocity_reg = _whole("max_velocity_reg", max_velocity_reg)
        if not 0 < acceleration_reg <= 0x7FFF:
            raise ChipError(f"acceleration register value must be 1..32767, got {acceleration_reg}")
        if not 0 < max_velocity_reg <= 0x7F:
            raise ChipError(f"maximum velocity register value must be 1..127, got {max_velocity_reg}")
        self.leave_velocity_modes()
        chip.write(Reg.ACCELERATION_LSB, acceleration_reg & 0xFF)
        chip.write(Reg.ACCELERATION_MSB, acceleration_reg >> 8)
        chip.write(Reg.MAXIMUM_VELOCITY, max_velocity_reg)
        msb, mid, lsb = _bytes24(final_counts)
        chip.write(Reg.FINAL_POSITION_MSB, msb)
        chip.write(Reg.FINAL_POSITION_MID, mid)
        chip.write(Reg.FINAL_POSITION_LSB, lsb)
        chip.write(Reg.FLAGS, 0x08 | Flag.TRAPEZOIDAL)

    def set_proportional_velocity(self, counts_per_sample: float) -> None:
        """Proportional Velocity Control at a velocity in counts/sample (12.4 fixed point)."""
        if not finite_number(counts_per_sample):
            raise ChipError(f"command velocity must be a finite number of counts/sample, got {counts_per_sample!r}")
        value = round(counts_per_sample * 16)
        if not -(1 << 15) <= value < (1 << 15):
            raise ChipError(f"command velocity {counts_per_sample} counts/sample exceeds the 12.4 register")
        self._clear_mode_flags(keep=Flag.PROPORTIONAL_VELOCITY)
        v = value & 0xFFFF
        self.chip.write(Reg.COMMAND_VELOCITY_MSB, v >> 8)
        self.chip.write(Reg.COMMAND_VELOCITY_LSB, v & 0xFF)
        self.chip.write(Reg.FLAGS, 0x08 | Flag.PROPORTIONAL_VELOCITY)

    def set_integral_velocity(self, counts_per_sample: int, acceleration_reg: int) -> None:
        """Integral Velocity Control: ramp to an 8-bit velocity at an 8.8 acceleration."""
        counts_per_sample = _whole("counts_per_sample", counts_per_sample)
        acceleration_reg = _whole("acceleration_reg", acceleration_reg)
        if not -128 <= counts_per_sample <= 127:
            raise ChipError(f"integral command velocity is 8-bit (-128..127), got {counts_per_sample}")
        if not 0 < acceleration_reg <= 0x7FFF:
            raise ChipError(f"acceleration register value must be 1..32767, got {acceleration_reg}")
        chip = self.chip
        chip.write(Reg.ACCELERATION_LSB, acceleration_reg & 0xFF)
        chip.write(Reg.ACCELERATION_MSB, acceleration_reg >> 8)
        chip.write(Reg.INTEGRAL_COMMAND_VELOCITY, counts_per_sample & 0xFF)
        if not chip.flags & (1 << Flag.INTEGRAL_VELOCITY):
            self._clear_mode_flags(keep=Flag.INTEGRAL_VELOCITY)
            chip.write(Reg.FLAGS, 0x08 | Flag.INTEGRAL_VELOCITY)

    def leave_velocity_modes(self) -> None:
        """Back to Position Control holding the present command position."""
        self._clear_mode_flags(keep=None)

    def _clear_mode_flags(self, keep: Flag | None) -> None:
        for flag in (Flag.PROPORTIONAL_VELOCITY, Flag.INTEGRAL_VELOCITY):
            if flag != keep and self.chip.flags & (1 << flag):
                self.chip.write(Reg.FLAGS, int(flag))
                if flag == Flag.PROPORTIONAL_VELOCITY:
                    self.move_to(self.read_position())

    def idle(self) -> None:
        """Init/Idle: motor command zero."""
        self.chip.write(Reg.PROGRAM_COUNTER, State.INIT_IDLE)

    # reads

    def read_position(self) -> int:
        """Actual position in counts: R14H (latches), R13H, R12H."""
        chip = self.chip
        lsb = chip.read(Reg.ACTUAL_POSITION_LSB)
        mid = chip.read(Reg.ACTUAL_POSITION_MID)
        msb = chip.read(Reg.ACTUAL_POSITION_MSB)
        return to_signed((msb << 16) | (mid << 8) | lsb, 24)

    def read_command_position(self) -> int:
        chip = self.chip
        msb = chip.read(Reg.COMMAND_POSITION_MSB)
        mid = chip.read(Reg.COMMAND_POSITION_MID)
        lsb = chip.read(Reg.COMMAND_POSITION_LSB)
        return to_signed((msb << 16) | (mid << 8) | lsb, 24)

    def read_velocity(self) -> int:
        """Actual velocity in counts/sample (R35H:R34H)."""
        return to_signed((self.chip.read(Reg.ACTUAL_VELOCITY_MSB) << 8) | self.chip.read(Reg.ACTUAL_VELOCITY_LSB), 16)

    def read_status(self) -> ChipStatus:
        raw = self.chip.read(Reg.STATUS)
        return ChipStatus(raw, bool(raw & 0x10), bool(raw & 0x20), not raw & 0x40, not raw & 0x80)
