"""The robot's one parameter set: every dimension, mass, ratio and constant of the twin.

Figures from the thesis carry their section (see ../shared/spec/robot.md). Figures the thesis
does not give are marked ``CHOSEN`` with the reason beside them; calibration (issue 5) may
replace the physical unknowns, always here, never per experiment.

Frame convention (the chassis frame): origin on the floor below the robot's centre, x towards
drive-wheel assembly 1, z up. Angles are radians in code; ``_deg`` names mark degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, is_dataclass, replace
from typing import Any

from model.fitted import FITTED
from model.thesis import HEAD_GEAR_RATIO, SONAR_COUNT, SONAR_REACH_M, STEERING_GEAR_RATIO

ALUMINIUM_DENSITY_KG_M3 = 2700.0
STEEL_DENSITY_KG_M3 = 7850.0


class ParameterError(ValueError):
    """An impossible value in the parameter set; the message names the parameter."""


def _require(condition: bool, name: str, message: str) -> None:
    if not condition:
        raise ParameterError(f"{name}: {message}")


def _positive(obj: Any, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        _require(
            isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
            f"{type(obj).__name__}.{name}",
            f"must be a positive finite number, got {value!r}",
        )


@dataclass(frozen=True)
class ChassisParams:
    """Plates, pillars and the power board (§6.2, §6.3, Fig 6.1, 6.3)."""

    body_diameter_m: float = 0.40  # §6.2: circular, 40 cm design limit
    total_mass_kg: float = 5.0  # §6.3: the mass the drive was sized for
    # CHOSEN: plate radius leaves the 40 cm circle to the head's sonar housings and bumpers.
    lower_plate_radius_m: float = 0.17
    lower_plate_thickness_m: float = 0.003  # CHOSEN: 3 mm aluminium carries wheels and batteries
    # CHOSEN: wheel diameter (60 mm) plus the 90-degree gearbox above it.
    lower_plate_bottom_z_m: float = 0.085
    plate_gap_m: float = 0.036  # CHOSEN: room for the drive belts (lower) and steering belts (upper)
    upper_plate_radius_m: float = 0.165  # CHOSEN: its bevelled rim carries the head's guide wheels
    upper_plate_thickness_m: float = 0.002  # CHOSEN: 2 mm aluminium, lightly loaded
    pillar_radius_m: float = 0.006  # CHOSEN: 12 mm aluminium pillars
    pillar_pitch_radius_m: float = 0.15  # §6.3: above the batteries, round the periphery
    power_board_mass_kg: float = 0.08  # CHOSEN: Eurocard-size board with TO-220 transistors

    def validate(self) -> None:
        _positive(self, *(f.name for f in fields(self)))
        _require(
            self.lower_plate_radius_m < self.body_diameter_m / 2,
            "ChassisParams.lower_plate_radius_m",
            "the plate must lie inside the robot's circle",
        )
        _require(
            self.upper_plate_radius_m < self.body_diameter_m / 2,
            "ChassisParams.upper_plate_radius_m",
            "the plate must lie inside the robot's circle",
        )
        _require(
            self.pillar_pitch_radius_m + self.pillar_radius_m <= min(self.lower_plate_radius_m, self.upper_plate_radius_m),
            "ChassisParams.pillar_pitch_radius_m",
            "the pillars must stand on both plates",
        )

    @property
    def lower_plate_top_z_m(self) -> float:
        return self.lower_plate_bottom_z_m + self.lower_plate_thickness_m

    @property
    def upper_plate_bottom_z_m(self) -> float:
        return self.lower_plate_top_z_m + self.plate_gap_m

    @property
    def upper_plate_top_z_m(self) -> float:
        return self.upper_plate_bottom_z_m + self.upper_plate_thickness_m


@dataclass(frozen=True)
class BatteryParams:
    """Three 12 V sealed lead-acid cells beneath the pillars (§6.2, §6.3).

    CHOSEN: Yuasa NP1.2-12 (12 V, 1.2 Ah; data sheet: 97 x 47.5 x 54.5 mm case, 0.57 kg),
    the smallest common 12 V SLA cell that fits beneath the plate between the wheels.
    """

    model_name: str = "Yuasa NP1.2-12"
    count: int = 3  # §6.2
    mass_kg: float = 0.57
    length_m: float = 0.097  # along the tangent of the robot's circle
    width_m: float = 0.0475  # radial
    height_m: float = 0.0545
    pitch_radius_m: float = 0.14  # CHOSEN: as far out as the lower plate allows
    nominal_voltage_v: float = 12.0  # §6.4: the H-bridge runs from one 12 V supply

    def validate(self) -> None:
        _positive(self, "mass_kg", "length_m", "width_m", "height_m", "pitch_radius_m", "nominal_voltage_v")
        _require(self.count == 3, "BatteryParams.count", "the robot carries three batteries, one beneath each pillar")


@dataclass(frozen=True)
class WheelParams:
    """The three offset drive-wheel assemblies (§3.5.2, §6.3, Fig 6.4)."""

    radius_m: float = 0.03  # §6.3 (the 5 cm of Ch 3 was a preliminary simulator figure)
    width_m: float = 0.014  # CHOSEN: a small rubber-tyred wheel
    mass_kg: float = 0.06  # CHOSEN: aluminium hub and rubber tyre, lightened
    # CHOSEN: steering axes on a 13 cm circle: the contact circle (3 cm about each axis) and the
    # wheel's half-width stay 2.3 cm inside the 20 cm body radius, while the support triangle
    # is as wide as possible against toppling.
    triangle_radius_m: float = 0.13
    first_wheel_angle_deg: float = 0.0  # CHOSEN: wheel 1 on the chassis x axis
    steering_shaft_radius_m: float = 0.004  # CHOSEN: 8 mm steel inner shaft
    gearbox_mass_kg: float = 0.05  # CHOSEN: the 90-degree gearbox housing
    drive_shaft_mass_kg: float = 0.035  # CHOSEN: outer steel shaft and its drive pulley
    steering_pulley_mass_kg: float = 0.012  # CHOSEN
    # §6.3: wheel spin = drive-shaft angle + steering angle (planetary train, 1:1).
    planetary_drive_coefficient: float = 1.0
    planetary_steer_coefficient: float = 1.0

    def validate(self) -> None:
        _positive(self, "radius_m", "width_m", "mass_kg", "triangle_radius_m", "steering_shaft_radius_m",
                  "gearbox_mass_kg", "drive_shaft_mass_kg", "steering_pulley_mass_kg")
        _require(
            self.planetary_drive_coefficient != 0 and self.planetary_steer_coefficient != 0,
            "WheelParams.planetary_drive_coefficient",
            "the planetary coupling needs non-zero coefficients",
        )


@dataclass(frozen=True)
class DriveParams:
    """The DC drive motor and its belts (§6.3, Fig 6.6, §7.2, App A).

    The thesis gives the identified plant (T_M, K_MV), not the motor's constants; the motor
    constants are derived from them in :func:`drive_motor_constants`.
    """

    motor_pulley_teeth: int = 80  # §6.3
    shaft_pulley_teeth: int = 40  # §6.3: geared up 1:2 to the drive shafts
    rated_output_speed_rpm: float = 60.0  # §6.3
    rated_output_torque_nm: float = 0.300  # §6.3
    mechanical_time_constant_s: float = 0.15  # §7.2: T_M, time to 63% of full speed
    velocity_per_volt_m_per_v_s: float = 0.025  # §7.2: K_MV (about 30 cm/s at 12 V)
    supply_voltage_v: float = 12.0  # §6.4, eq 7.3
    # What the H-bridge does in the PWM's off-time (controllers/motors.py). robot.md: the PWM and
    # sign are ANDed into the two directions' drives, so in the off-time neither direction is on
    # and every transistor is open: "coast" (the motor carries current, and its back-EMF brakes
    # it, only while the bridge is on, plus the inductive tail through the diodes). "drive"
    # (terminals driven all the time, duty x V on average) is kept for comparison
    # (calibration/RESULTS.md: it gives the case-1 step half the robot's overshoot).
    bridge_off_state: str = "coast"
    # The armature's inductance: it decides, with the PWM period (controllers/hctl1100.py), how
    # long the current outlives each on-time when the bridge coasts (controllers/motors.py).
    # CHOSEN 0, the thesis's "electrical time constant negligible" (§7.2) taken literally (L/R
    # well below the 50 us PWM period): the one case-1 step cannot tell L from the friction
    # (calibration/RESULTS.md: 0.5-2 mH move the overshoot irregularly, 21-48%).
    armature_inductance_h: float = 0.0
    # CHOSEN: a small 12 V can motor (rotor about 1.2e-6 kg m^2, e.g. a 28 mm class) behind a
    # 100:1 integral gearbox: 60 rpm output then needs about 6000 rpm at the rotor.
    gearbox_ratio: float = 100.0
    rotor_inertia_kg_m2: float = 1.2e-6
    motor_mass_kg: float = 0.20  # CHOSEN: can motor and gearhead
    motor_length_m: float = 0.07
    motor_radius_m: float = 0.017
    motor_pitch_radius_m: float = 0.075  # CHOSEN: below the lower plate, inside the wheel triangle
    motor_angle_deg: float = 180.0
    output_pulley_mass_kg: float = 0.02  # CHOSEN: the 80-tooth pulley on the output shaft
    # Fitted by `twin calibrate` (calibration/targets.py) to T_M and K_MV measured on the whole
    # twin; None: derived from T_M and K_MV with an estimated inertia (model/drive_motor.py).
    # The transmission's non-linear effects the thesis names (§7.2): backlash between the motor
    # and the wheels (total play at the drive shafts; 0 makes the belts rigid constraints), the
    # stiffness of the belts and gears beyond it, and the gearbox's friction at the motor's output
    # shaft: a Stribeck curve from the breakaway (static) torque at rest down to the sliding
    # (Coulomb) level, F_c + (F_s - F_c) exp(-(w / w_s)^2) (controllers/motors.py). The sliding
    # level is fitted to the case-1 step's overshoot (§7.2a) with K and R, the breakaway ratio
    # F_s / F_c to its final value short of the command (calibration/targets.py).
    # CHOSEN: 1 degree of total play at the drive shafts (0.5 degree at the 100:1 gearhead's
    # output before the 2:1 belts, an ordinary spur gearhead's), the belts beyond it a linear
    # spring of 20 N m/rad; the case-1 step cannot resolve either (calibration/RESULTS.md).
    backlash_deg: float = 1.0
    transmission_stiffness_nm_per_rad: float = 20.0
    gearbox_friction_nm: float = FITTED["drive.gearbox_friction_nm"]  # the sliding level F_c; fitted (first guess 0)
    gearbox_breakaway_ratio: float = FITTED["drive.gearbox_breakaway_ratio"]  # F_s / F_c; fitted (first guess 1)
    # CHOSEN: the Stribeck speed w_s at the gearbox's output shaft, 0.1 rad/s (5 mm/s of the
    # robot): lubricated spur gears lose their static friction within a few per cent of their
    # rated speed (6.3 rad/s, §6.3); the case-1 step cannot tell w_s from the ratio.
    gearbox_stribeck_speed_rad_s: float = 0.1
    back_emf_v_s_per_rad: float | None = FITTED["drive.back_emf_v_s_per_rad"]  # fitted (derived without friction: 2.400)
    armature_resistance_ohm: float | None = FITTED["drive.armature_resistance_ohm"]  # fitted (derived: 28.49)

    def validate(self) -> None:
        _positive(self, "rated_output_speed_rpm", "rated_output_torque_nm", "mechanical_time_constant_s",
                  "velocity_per_volt_m_per_v_s", "supply_voltage_v", "gearbox_ratio", "rotor_inertia_kg_m2",
                  "motor_mass_kg", "motor_length_m", "motor_radius_m", "motor_pitch_radius_m",
                  "output_pulley_mass_kg")
        for name in ("armature_inductance_h", "gearbox_friction_nm", "backlash_deg"):
            value = getattr(self, name)
            _require(math.isfinite(value) and value >= 0.0, f"DriveParams.{name}", f"must be zero or positive, got {value!r}")
        _positive(self, "transmission_stiffness_nm_per_rad", "gearbox_stribeck_speed_rad_s")
        _require(math.isfinite(self.gearbox_breakaway_ratio) and self.gearbox_breakaway_ratio >= 1.0,
                 "DriveParams.gearbox_breakaway_ratio",
                 f"is the breakaway over the sliding friction, at least 1, got {self.gearbox_breakaway_ratio!r}")
        for name in ("back_emf_v_s_per_rad", "armature_resistance_ohm"):
            value = getattr(self, name)
            _require(value is None or (math.isfinite(value) and value > 0), f"DriveParams.{name}",
                     f"must be a positive number or None, got {value!r}")
        _require(self.bridge_off_state in ("drive", "coast"), "DriveParams.bridge_off_state",
                 f"is 'drive' or 'coast', got {self.bridge_off_state!r}")
        _require(self.motor_pulley_teeth > 0, "DriveParams.motor_pulley_teeth", "a gear ratio of zero is impossible")
        _require(self.shaft_pulley_teeth > 0, "DriveParams.shaft_pulley_teeth", "a gear ratio of zero is impossible")

    @property
    def gearbox_breakaway_nm(self) -> float:
        """The gearbox's static friction F_s (N m at its output shaft): what the motor must
        exceed to start it from rest."""
        return self.gearbox_breakaway_ratio * self.gearbox_friction_nm

    @property
    def belt_ratio(self) -> float:
        """Drive-shaft turns per motor output-shaft turn (80:40 = 2, §6.3)."""
        return self.motor_pulley_teeth / self.shaft_pulley_teeth


@dataclass(frozen=True)
class StepperParams:
    """The two identical 4-phase permanent-magnet steppers, steering and head (§6.3, §6.4.4).

    The electrical constants are not in the thesis. CHOSEN: a 12 V unipolar can-stack motor
    whose phase resistance gives 0.4 A at 12 V; the torque constant then follows from the
    holding torque with two phases on (155 mNm = sqrt(2) k_t I). One phase at a time gives
    155 / sqrt(2) = 110 mNm: the thesis's pull-out torque (0.71 of holding, §6.3), which is
    what the HCTL-1100's commutator delivers to a slow, high-friction load.
    """

    full_steps_per_rev: int = 48  # §6.3: 7.5-degree step
    holding_torque_nm: float = 0.155  # §6.3, two phases at rated current
    pull_out_torque_nm: float = 0.110  # §6.3: about 0.71 of holding torque
    rotor_inertia_kg_m2: float = 5.0e-6  # CHOSEN: PM stepper rotor with its pinion
    mass_kg: float = 0.12  # CHOSEN: 57 mm can-stack stepper with its gear
    radius_m: float = 0.0285
    height_m: float = 0.030
    supply_voltage_v: float = 12.0  # §6.4: the steppers run from the 12 V battery
    phase_resistance_ohm: float = 30.0  # CHOSEN: 0.4 A per phase at 12 V
    phase_inductance_h: float = 0.025  # CHOSEN: L/R = 0.83 ms, top speed reached in ~10 ms (§6.3)
    detent_torque_nm: float = 0.008  # CHOSEN: about 5% of holding torque, typical of PM steppers

    def validate(self) -> None:
        _positive(self, "holding_torque_nm", "pull_out_torque_nm", "rotor_inertia_kg_m2", "mass_kg", "radius_m",
                  "height_m", "supply_voltage_v", "phase_resistance_ohm", "phase_inductance_h")
        _require(self.full_steps_per_rev > 0 and self.full_steps_per_rev % 4 == 0, "StepperParams.full_steps_per_rev",
                 "a 4-phase stepper has a multiple of four full steps per revolution")
        _require(self.pull_out_torque_nm <= self.holding_torque_nm, "StepperParams.pull_out_torque_nm",
                 "pull-out torque cannot exceed holding torque")
        _require(0 <= self.detent_torque_nm < self.holding_torque_nm, "StepperParams.detent_torque_nm",
                 "detent torque must be non-negative and below the holding torque")

    @property
    def rated_current_a(self) -> float:
        return self.supply_voltage_v / self.phase_resistance_ohm

    @property
    def torque_constant_nm_per_a(self) -> float:
        """Per phase; two phases 90 electrical degrees apart add to sqrt(2) of one."""
        return self.holding_torque_nm / (math.sqrt(2.0) * self.rated_current_a)

    @property
    def pole_pairs(self) -> int:
        """Electrical cycles per revolution: four full steps each."""
        return self.full_steps_per_rev // 4


@dataclass(frozen=True)
class SteeringParams:
    """Steering stepper, gear and the elastic steering belt (§6.3, Fig 6.7, §6.4.4, §7.2)."""

    gear_ratio: float = STEERING_GEAR_RATIO  # §6.3: one full step (of 48) turns the wheels 1 degree
    encoder_counts_per_rev: int = 1440  # §6.3: 360 slots in quadrature, on the stepper shaft
    # CHOSEN: the stepper's output pulley sits on the belt loop's span from wheel 1 to wheel 3,
    # a quarter of the way from wheel 1: wheel 1 has the shortest belt back to the stepper.
    stepper_span_fraction: float = 0.25
    pulley_radius_m: float = 0.02  # CHOSEN: pitch radius of the steering pulleys (all equal)
    # CHOSEN: effective axial stiffness EA of a small (XL, 1/4 in) glass-corded timing belt,
    # about 10 kN per unit strain; span stiffness is EA / span length (§6.3: "each wheel has a
    # different length of belt back to the stepper"). With the 57 mNm steering torque of §6.3
    # this stretches the far spans by a few tenths of a degree, the size of the measured
    # misalignment; calibration (issue 5) refits it.
    belt_axial_stiffness_n: float = 10000.0
    belt_damping_ratio: float = 0.05  # CHOSEN: light internal damping of the belt rubber
    # §7.2: wheels 2 and 3 point 0.24 and 0.48 degrees from wheel 1 (as fitted; sign CHOSEN:
    # anticlockwise).
    misalignment_deg: tuple[float, float, float] = (0.0, 0.24, 0.48)
    # CHOSEN: the Coulomb friction of each steering shaft's bearings (the three drive shafts and
    # the odometry wheel's), all that turns against the frame once the tyres' spin resistance
    # sits at the floor (issue 24). A pair of small ball bearings (friction coefficient about
    # 0.002 at a bore radius of about 5 mm) under the wheel's 15 N and the belt's pull gives
    # a few tenths of a mN m; 1 mN m per shaft also covers the seals and the pulley's grease,
    # and is under 1% of the 57 mNm the stepper needs on tile (§6.3).
    shaft_bearing_friction_nm: float = 0.001

    @property
    def counts_per_wheel_degree(self) -> float:
        """The steering encoder's counts per degree of the wheels: 1440 x 7.5 / 360 = 30 (§6.3)."""
        return self.encoder_counts_per_rev * self.gear_ratio / 360.0

    def validate(self) -> None:
        _positive(self, "gear_ratio", "pulley_radius_m", "belt_axial_stiffness_n", "belt_damping_ratio")
        _require(0.0 <= self.shaft_bearing_friction_nm < 0.05, "SteeringParams.shaft_bearing_friction_nm",
                 "a bearing's friction from 0 to 50 mN m")
        _require(self.encoder_counts_per_rev > 0, "SteeringParams.encoder_counts_per_rev", "must be positive")
        _require(0.0 < self.stepper_span_fraction < 1.0, "SteeringParams.stepper_span_fraction",
                 "the stepper must sit between wheels 1 and 3 on the belt")
        _require(len(self.misalignment_deg) == 3, "SteeringParams.misalignment_deg", "one value per drive wheel")
        _require(all(abs(a) < 10.0 for a in self.misalignment_deg), "SteeringParams.misalignment_deg",
                 "a misalignment of 10 degrees or more is not a belt fitting error")


@dataclass(frozen=True)
class OdometryParams:
    """The sprung central odometry wheel and its encoder (§6.3, Fig 6.5, §6.4.3)."""

    encoder_counts_per_rev: int = 2000  # §6.3: 500 slots in quadrature
    counts_per_m: float = 10575.0  # §6.3: the calibrated E
    nominal_radius_m: float = 0.03  # §6.3: thin aluminium wheel
    width_m: float = 0.003  # CHOSEN
    wheel_mass_kg: float = 0.02  # CHOSEN: 3 mm aluminium disk and its bearings
    carriage_mass_kg: float = 0.015  # CHOSEN: the sliding fork
    shaft_mass_kg: float = 0.045  # CHOSEN: hollow shaft, housing and pulley
    # CHOSEN: a light compression spring: 4 N preload (enough traction for an unpowered wheel,
    # small beside the 49 N weight) and 600 N/m, so a few millimetres of floor unevenness
    # change the load by about 2 N.
    spring_stiffness_n_per_m: float = 600.0
    spring_preload_n: float = 4.0
    spring_damping_n_s_per_m: float = 3.0
    travel_up_m: float = 0.008  # CHOSEN: pin-in-slot travel, wheel pushed up
    travel_down_m: float = 0.004  # CHOSEN: wheel hanging down

    def validate(self) -> None:
        _positive(self, "counts_per_m", "nominal_radius_m", "width_m", "wheel_mass_kg", "carriage_mass_kg",
                  "shaft_mass_kg", "spring_stiffness_n_per_m", "spring_preload_n", "spring_damping_n_s_per_m",
                  "travel_up_m", "travel_down_m")
        _require(self.encoder_counts_per_rev > 0, "OdometryParams.encoder_counts_per_rev", "must be positive")
        _require(abs(self.rolling_radius_m / self.nominal_radius_m - 1.0) < 0.05, "OdometryParams.counts_per_m",
                 "implies a wheel radius far from the nominal 3 cm")

    @property
    def rolling_radius_m(self) -> float:
        """The radius that makes the encoder read the calibrated E: 2000 / (2 pi E) = 30.10 mm."""
        return self.encoder_counts_per_rev / (2.0 * math.pi * self.counts_per_m)


@dataclass(frozen=True)
class HeadParams:
    """The rotating sensor head (§6.3, Fig 6.8-6.10, §6.4.9, §7.4)."""

    range_deg: float = 315.0  # §6.3
    gear_ratio: float = HEAD_GEAR_RATIO  # §6.3: 10:1 belt from a stepper identical to the steering one
    disk_radius_m: float = 0.17  # CHOSEN: the sonar housings sit on its rim
    disk_thickness_m: float = 0.0012  # CHOSEN: 1.2 mm aluminium sheet, kept light to keep the mass low
    guide_gap_m: float = 0.006  # CHOSEN: guide-wheel posts between the upper plate and the head
    guide_post_mass_kg: float = 0.012
    sonar_count: int = SONAR_COUNT  # §6.3
    sonar_reach_m: float = SONAR_REACH_M  # §7.3: the range timer's reach, the reading with no echo
    sonar_housing_mass_kg: float = 0.020  # CHOSEN: Polaroid 600-series transducer (8.5 g), housing, 6500 board
    sonar_housing_depth_m: float = 0.03
    sonar_housing_width_m: float = 0.045
    sonar_housing_height_m: float = 0.045
    bumper_mass_kg: float = 0.008
    bumper_thickness_m: float = 0.006
    bumper_width_m: float = 0.08
    bumper_height_m: float = 0.02
    control_board_mass_kg: float = 0.10  # CHOSEN: the SA-29200 board
    bridge_height_m: float = 0.18  # CHOSEN: magnetometer "far from the electronics" (§6.3)
    bridge_post_radius_m: float = 0.0025
    bridge_span_m: float = 0.20
    magnetometer_mass_kg: float = 0.01

    def validate(self) -> None:
        _positive(self, "range_deg", "gear_ratio", "disk_radius_m", "disk_thickness_m", "guide_gap_m", "sonar_housing_mass_kg", "bumper_mass_kg",
                  "control_board_mass_kg", "bridge_height_m", "magnetometer_mass_kg")
        _require(self.range_deg < 360.0, "HeadParams.range_deg", "the head's range is less than a full turn")
        _require(self.sonar_count == 8, "HeadParams.sonar_count", f"the head carries {SONAR_COUNT} sonars (§6.3)")


@dataclass(frozen=True)
class ControllerParams:
    """The HCTL-1100s' clock and sample timer (§7.2): every chip samples every
    16 (timer + 1) / clock = 2.048 ms; the one source of the chips' period."""

    clock_hz: int = 2_000_000  # §7.2: the robot's 2 MHz clock
    sample_timer: int = 255  # §7.2: 2.048 ms

    @property
    def chip_period_s(self) -> float:
        return 16 * (self.sample_timer + 1) / self.clock_hz

    def validate(self) -> None:
        _positive(self, "clock_hz")
        _require(isinstance(self.sample_timer, int) and 0x0F <= self.sample_timer <= 0xFF,
                 "ControllerParams.sample_timer", "the chip's sample timer register takes 15..255")


SPIN_RESISTANCE_PLACES = ("shafts", "contact", "patch")
PATCH_LOADS = ("contact", "static")


@dataclass(frozen=True)
class SimulationParams:
    """Numerical settings of the physics (feasibility study, issue 2)."""

    timestep_s: float = 0.001024  # two physics steps per 2.048 ms HCTL-1100 sample (§7.2)
    # Equality constraints (planetary train, drive belt, head belt) as stiff as MuJoCo allows
    # stably: a time constant of two timesteps.
    coupling_timeconst_steps: float = 2.0
    # Wheel-floor contact: deliberately stiff (time constant of two steps), so the wheels sink
    # only 0.02-0.04 mm and the rolling radius stays that of the offset (the turn on the spot
    # then registers no odometry, §6.3). MuJoCo's default impedance (0.9-0.95): a harder one
    # (0.99) made the light sprung odometry wheel chatter off the floor.
    wheel_contact_solref_timeconst_steps: float = 2.0
    wheel_contact_solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    # Where the tyres' spin (scrub) resistance acts (issue 24's feasibility study,
    # benchmarks/spin_contact_study.py, the model card): "patch" (the model), a bristle
    # (LuGre-type) contact-patch spin model in the compiled loop (twin/tyre_patch.py), from each
    # tyre's normal force, its torque on the wheel body and its reaction on the floor: it sticks
    # without chatter and no tyre leaves the floor; "contact", MuJoCo's torsional friction at
    # each tyre-floor contact (its convex model lifts the tyres while they spin); "shafts", the
    # earlier model's Coulomb friction on the steering shafts at the static wheel load, inside
    # the robot (kept as the comparison of the drift budget).
    spin_resistance: str = "patch"
    # The "patch" model's torsional compliance: the patch's twist (rad) at which it slides
    # (CHOSEN: 0.02 rad, a tread's shear of about 0.1 mm at the edge of a patch about 5 mm in
    # radius), and the damping ratio of the stuck patch on its steering assembly (CHOSEN: 0.5,
    # rubber's hysteresis; enough to stop the stuck patch ringing, below the step's bound).
    patch_spin_compliance_rad: float = 0.02
    patch_spin_damping_ratio: float = 0.5
    # The rolling distance over which a patch's twist decays as the tyre rolls (the tread that
    # leaves the patch takes its twist with it: tyre models' relaxation length, about the patch's
    # length). CHOSEN: 10 mm, twice the patch radius of the compliance's estimate above.
    patch_relaxation_length_m: float = 0.01
    # The load each "patch" tyre's spin resistance follows: "contact" (the model), that tyre's
    # normal force from its contact at every step; "static", its share of the weight at rest
    # (model/scene.static_wheel_load_n; the odometry spring's preload for the odometry wheel)
    # while it touches the floor, so that load transfer cannot move the torque (the drift
    # budget's "no load following", experiments/suite/drift_budget.py).
    patch_load: str = "contact"
    # MuJoCo's ratio of frictional to normal constraint impedance (elliptic cones only; higher makes
    # friction stiffer) and its no-slip post-iterations (default 0). MuJoCo's soft friction
    # yields a creep, a slip speed in proportion to the tangential force, however far below
    # mu N: at its default 1 the tyres creep sideways under the reaction of the stepper's torque
    # and of the patches' held twist, and the frame turns by that creep (after a 180-degree
    # turn on the spot, 1.07 degrees on tile and 1.44 on carpet at 4.5 s, still turning while
    # the twin stands: 1.19 and 1.72 at 9 s). A tyre on a hard floor does not creep below its
    # sliding friction. CHOSEN: 100 (MuJoCo Menagerie's quadrupeds' value, "to limit slipping"):
    # the frame turns 0.019 degrees on tile, 0.115 on carpet (0.003 and 0.09 at 1000, so the rest
    # is no longer the creep). It is the dearest part of a moving robot's step: the Newton solver's
    # work doubles (9.3 against 4.4 us a step driving and steering; the step 1.30 times that at 1,
    # 1.19 times that at 10: benchmarks/step_cost.py --leads, issue 26).
    contact_impratio: float = 100.0
    noslip_iterations: int = 0

    def validate(self) -> None:
        _positive(self, "timestep_s", "coupling_timeconst_steps", "wheel_contact_solref_timeconst_steps",
                  "contact_impratio", "patch_spin_compliance_rad", "patch_relaxation_length_m")
        ratio = self.patch_spin_damping_ratio
        _require(isinstance(ratio, (int, float)) and 0.0 <= ratio <= 2.0, "SimulationParams.patch_spin_damping_ratio",
                 "a number from 0 to 2")
        _require(self.spin_resistance in SPIN_RESISTANCE_PLACES, "SimulationParams.spin_resistance",
                 f"one of {', '.join(SPIN_RESISTANCE_PLACES)}")
        _require(self.patch_load in PATCH_LOADS, "SimulationParams.patch_load", f"one of {', '.join(PATCH_LOADS)}")
        _require(isinstance(self.noslip_iterations, int) and 0 <= self.noslip_iterations <= 100,
                 "SimulationParams.noslip_iterations", "a whole number from 0 to 100")
        _require(self.coupling_timeconst_steps >= 2.0, "SimulationParams.coupling_timeconst_steps",
                 "MuJoCo needs a constraint time constant of at least two timesteps")


@dataclass(frozen=True)
class RobotParams:
    """The whole robot. Build variants with :func:`dataclasses.replace` / :meth:`with_changes`."""

    chassis: ChassisParams = field(default_factory=ChassisParams)
    battery: BatteryParams = field(default_factory=BatteryParams)
    wheel: WheelParams = field(default_factory=WheelParams)
    drive: DriveParams = field(default_factory=DriveParams)
    stepper: StepperParams = field(default_factory=StepperParams)
    steering: SteeringParams = field(default_factory=SteeringParams)
    odometry: OdometryParams = field(default_factory=OdometryParams)
    head: HeadParams = field(default_factory=HeadParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)

    def __post_init__(self) -> None:
        for f in fields(self):
            getattr(self, f.name).validate()
        radius = self.chassis.body_diameter_m / 2
        outer = self.wheel.triangle_radius_m + self.wheel.radius_m + self.wheel.width_m / 2
        _require(outer < radius, "WheelParams.triangle_radius_m",
                 f"the wheel's contact circle reaches {outer:.3f} m, outside the chassis radius {radius:.3f} m")
        _require(self.wheel.triangle_radius_m > self.wheel.radius_m + self.odometry.nominal_radius_m,
                 "WheelParams.triangle_radius_m", "the drive wheels would hit the central odometry wheel")
        _require(self.wheel.radius_m * 2 < self.chassis.lower_plate_bottom_z_m, "ChassisParams.lower_plate_bottom_z_m",
                 "the lower plate must clear the wheels")
        _require(self.battery.height_m < self.chassis.lower_plate_bottom_z_m, "BatteryParams.height_m",
                 "the batteries hang below the lower plate and must clear the floor")
        _require(self.battery.pitch_radius_m + self.battery.width_m / 2 <= self.chassis.lower_plate_radius_m,
                 "BatteryParams.pitch_radius_m", "the batteries must sit under the lower plate")
        _require(self.drive.motor_length_m < self.chassis.lower_plate_bottom_z_m, "DriveParams.motor_length_m",
                 "the drive motor hangs below the lower plate and must clear the floor")

    def head_degrees_per_step(self) -> float:
        """0.75 degrees of head per full step (§6.3)."""
        return 360.0 / self.stepper.full_steps_per_rev / self.head.gear_ratio

    def sonar_face_radius_m(self) -> float:
        """How far each transducer's face stands from the head's axis (m): the housings sit
        inside the bumpers on the 40 cm rim, so a range is measured from about 19.4 cm out."""
        h = self.head
        return self.chassis.body_diameter_m / 2 - h.bumper_thickness_m

    def with_changes(self, **groups: dict[str, Any]) -> "RobotParams":
        """A copy with some fields changed, e.g. ``with_changes(wheel={"radius_m": 0.031})``."""
        changes = {}
        for group, values in groups.items():
            if not hasattr(self, group):
                raise ParameterError(f"RobotParams has no parameter group {group!r}")
            current = getattr(self, group)
            unknown = set(values) - {f.name for f in fields(current)}
            if unknown:
                raise ParameterError(f"{type(current).__name__} has no parameter(s) {sorted(unknown)}")
            changes[group] = replace(current, **values)
        return replace(self, **changes)

    # Geometry derived from the parameters, used by the builder, the URDF and the tests.

    def wheel_axis_angles(self) -> tuple[float, float, float]:
        """Angles (rad) of the three steering axes about the robot's centre, 120 degrees apart."""
        first = math.radians(self.wheel.first_wheel_angle_deg)
        return tuple(first + k * 2 * math.pi / 3 for k in range(3))

    def wheel_axis_positions(self) -> tuple[tuple[float, float], ...]:
        r = self.wheel.triangle_radius_m
        return tuple((r * math.cos(a), r * math.sin(a)) for a in self.wheel_axis_angles())

    def battery_angles(self) -> tuple[float, float, float]:
        """Batteries (and pillars) midway between the wheels (§6.2)."""
        return tuple(a + math.pi / 3 for a in self.wheel_axis_angles())

    def stepper_position(self) -> tuple[float, float]:
        """The steering stepper's pulley: on the belt span from wheel 1 towards wheel 3."""
        (x1, y1), _, (x3, y3) = self.wheel_axis_positions()
        f = self.steering.stepper_span_fraction
        return (x1 + f * (x3 - x1), y1 + f * (y3 - y1))


def as_dict(obj: Any) -> Any:
    """Plain nested dict of a parameter set (for JSON and the model card)."""
    if is_dataclass(obj):
        return {f.name: as_dict(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, tuple):
        return [as_dict(v) for v in obj]
    return obj


DEFAULT_PARAMS = RobotParams()
