"""The host's behaviour hook on the robot (§6.5, §8.3): each sensing round, the sensor vector
kept up (the last valid readings), the bumpers as collisions, the magnetometer read, and the
behaviour's demand sent to the chips (the wheels' direction on the steering chip, the speed on
the drive chip's integral velocity mode)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

from navigation.behaviours import DriveDemand
from navigation.onboard.sensing import FieldReader, LastValidRanges

MAX_SPEED_M_S = 0.085  # §8.3's maximum velocity (EERUF rejects more while moving); §8.2 and §8.4 give none
TURN_LIMIT_RAD = math.radians(30)  # CHOSEN: the drive waits while the wheels turn further than this
ACCELERATION_REG = 16  # CHOSEN: the drive chip's acceleration register in integral velocity mode
BACK_OFF_ROUNDS = 4  # CHOSEN: rounds driven away from the bumper hit before making for the goal again


def steer_and_drive(robot, direction_rad: float, velocity_reg: int, turn_limit_rad: float = TURN_LIMIT_RAD) -> None:
    """A behaviour's demand through the chips: the wheels turned to ``direction_rad`` the
    shorter way (steering chip, position mode); the drive at ``velocity_reg`` (integral velocity
    mode) once the wheels are within ``turn_limit_rad`` of it, stopped while they turn (CHOSEN:
    driving on while the wheels swing round curves the path). ``direction_rad`` is in the
    odometric frame: the chassis's estimated angle is taken off for the wheels' angle on it."""
    current = robot.wheel_angle()
    turn = (direction_rad - robot.odometry.theta_rad - current + math.pi) % (2 * math.pi) - math.pi
    robot.steering.move_to(round(math.degrees(current + turn) * robot.constants.counts_per_wheel_degree))
    robot.drive.set_integral_velocity(velocity_reg if abs(turn) < turn_limit_rad else 0,
                                      acceleration_reg=ACCELERATION_REG)


def away_from_bumper(sv) -> float:
    """The direction (odometric frame) straight away from the lowest-numbered bumper pressed
    (bumper k sits with sensor k on the head)."""
    bit = (sv.collision_bits & -sv.collision_bits).bit_length() - 1
    return sv.sensor_heading_rad + bit * 2 * math.pi / len(sv.ranges_m) + math.pi


class ChipBehaviour(ABC):
    """The behaviour hook shared by the mapping and the visiting runs: each sensor's last valid
    reading, the bumpers as collisions (cleared at once), the magnetometer read each round, the
    demand through the chips at up to ``max_speed_m_s``. ``robot`` is the robot's interface
    (twin/robot.py); ``robot.install(behaviour)`` runs it."""

    def __init__(self, robot, max_speed_m_s: float = MAX_SPEED_M_S):
        self.robot = robot
        constants = robot.constants
        self.ranges = LastValidRanges(constants.sonar_count, constants.sonar_reach_m)
        self.field = FieldReader(robot)
        self.velocity_reg = max(1, constants.velocity_register(max_speed_m_s))
        self.collisions = 0

    @abstractmethod
    def demand(self, sv, ranges: list[float], collided: bool) -> DriveDemand:
        """This round's demand (odometric frame) from the sensor vector and whether a bumper was hit."""

    def __call__(self, sv) -> None:
        robot = self.robot
        self.field.request(sv.head_angle_rad)
        ranges = self.ranges.update(sv.ranges_m, sv.valid, sv.x_m, sv.y_m, sv.sensor_heading_rad)
        if ranges is None:
            return
        collided = bool(sv.collision_bits)
        if collided:
            robot.clear_collision()
            self.collisions += 1
        d = self.demand(sv, ranges, collided)
        direction = d.direction_rad if d.power > 0 else robot.wheel_angle() + robot.odometry.theta_rad
        steer_and_drive(robot, direction, round(self.velocity_reg * min(1.0, d.power)))
