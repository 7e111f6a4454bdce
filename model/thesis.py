"""The thesis's published figures, each once, with its section (spec: experiments.md, sensors.md).

What Robinson measured or predicted: calibration reads the targets from here, the reports set
the twin's figures beside them, the tests compare against them, and the robot's own software
takes its calibration of the magnetometer from here (the coefficients the thesis fitted on the
robot, eq 7.8-7.11). Nothing here is the model's choice: the model's parameters are in
model/params.py.
"""

from __future__ import annotations

from types import MappingProxyType

SONAR_COUNT = 8  # §6.3: eight Polaroid transducers round the head
SONAR_REACH_M = 10.5  # §7.3: both modes reached 10.5 m on good reflectors
STEERING_GEAR_RATIO = 7.5  # §6.3: the steering stepper geared down 7.5:1 (one full step of 48 turns the wheels 1 degree)
HEAD_GEAR_RATIO = 10.0  # §6.3: the head's stepper, identical to the steering one, through a 10:1 belt

# §7.2: the drive plant identified on the robot
DRIVE_SPEED_AT_12_V_M_S = 0.30  # about 30 cm/s (K_MV = 0.025 m/(V s))
DRIVE_TIME_CONSTANT_S = 0.15  # T_M
# §6.3: the steering stepper's torque on office floor tile, at the motor
STEERING_TORQUE_ON_TILE_NM = 0.057

# §7.2a, Fig 7.2: the case-1 0.1 m step as measured on the robot; the rise is to the first
# crossing of the final value (0-100%); the robot came to rest short of the command.
STEP_CASE_1 = MappingProxyType({"overshoot_pct": 24.0, "rise_time_0_100_s": 0.48, "peak_time_s": 0.64,
                                "peak_minus_rise_s": 0.16, "step_m": 0.1})
# §7.2 (controllers.md): the linear design model's printed predictions for the three cases
DESIGN_PREDICTIONS = MappingProxyType({
    "1": {"poles": [(-3.33, 6.46), (-3.33, -6.46)], "damping": 0.46, "natural_frequency_rad_s": 7.27,
          "overshoot_pct": 19.6, "settling_time_s": 0.90, "rise_time_s": 0.166, "peak_time_s": 0.486, "K_c": 0.25},
    "2": {"poles": [(-6.49, 4.59), (-6.49, -4.59)], "damping": 0.816, "natural_frequency_rad_s": 7.95,
          "settling_time_s": 0.46, "overshoot_pct": 1.18, "K_c": 0.2979},
    "3": {"poles": [(-3.927, 0.0), (-4.512, 0.0)], "rise_time_s": 0.81, "K_c": 0.0836},
})

# §7.3, Fig 7.6: the sonar's minimum ranges and its worst close-in error in the short mode
SONAR_MIN_RANGE_LONG_M = 0.40  # about 40 cm
SONAR_MIN_RANGE_SHORT_M = 0.10  # 10 cm...
SONAR_MIN_RANGE_SHORT_BEST_M = 0.07  # ...7 cm at best
SONAR_SHORT_ERROR_AT_10_CM_M = -0.0155  # at most -1.55 cm

# §7.4, Fig 7.9-7.11: the fluxgate sensors' counts in the 40 ms window (T0 at zero field, Tmax
# at +0.5 Oe, Tmin at -0.5 Oe), the robot's fitted linearisation (eq 7.8-7.11, misprints
# corrected, sensors.md), the field the calibration assigns to the extremes, the angle error
MAGNETOMETER_COUNTS = MappingProxyType({"A": MappingProxyType({"T0": 2654, "Tmax": 3073, "Tmin": 2340}),
                                        "B": MappingProxyType({"T0": 2715, "Tmax": 3150, "Tmin": 2394})})
MAGNETOMETER_COEFFICIENTS = MappingProxyType({"A": (0.05367, 4.6798, -3.8345), "B": (0.05360, 4.6829, -3.9801)})
EARTH_FIELD_OE = 0.5
MAGNETOMETER_ANGLE_ERROR_DEG = 2.0  # +/-2 degrees after calibration

# §6.3: figures of the robot as built, for the model's summary beside them
BODY_MASS_KG = 5.0
WHEEL_RADIUS_M = 0.03
ODOMETRY_COUNTS_PER_M = 10575.0


def linearised_field_oe(counts: float, sensor: str, coefficients: tuple[float, float, float] | None = None) -> float:
    """The field along a fluxgate sensor's axis (Oe) from its counts by the robot's own law,
    H = c0 + c1 (T/T0 - 1) + c2 ((T - Tmin)/T0)^2 (§7.4, eq 7.8), with the thesis's counts and
    (unless others are given) its coefficients."""
    c0, c1, c2 = MAGNETOMETER_COEFFICIENTS[sensor] if coefficients is None else coefficients
    t0, tmin = MAGNETOMETER_COUNTS[sensor]["T0"], MAGNETOMETER_COUNTS[sensor]["Tmin"]
    return c0 + c1 * (counts / t0 - 1.0) + c2 * ((counts - tmin) / t0) ** 2
