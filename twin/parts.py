"""The robot's built-in parts, in the order a twin builds them (``TwinConfig.components``
starts with BUILT_IN; twin/components.py has the protocol).

The two HCTL-1100s and the host's driver API over each (initialised as the host does: the drive
chip in the configuration's case, the steering chip aligned or at home), the DC motor and its
H-bridge, the two steppers and the head's driver (energised), the encoders, the tyres' contact
patches, the bumpers, the magnetometer and the sonar (each with its noise seed: the first and
second of ``Assembly.noise_seeds``), the host's odometry and its software, and EERUF, which publishes the
sensing rounds (after the host has had each) and the readings. Their per-step work runs in the
compiled loop over their records (twin/inner_loop.py): the twin hands the loop the records of
the parts its named tuples' fields name (``inner_loop.Drives``, ``inner_loop.Sensors``: a part
here is called as the loop's field).
"""

from __future__ import annotations

import functools
import math

from controllers.head_stepper import HeadStepperDriver
from controllers.hctl1100 import HCTL1100
from controllers.host_api import MotionController
from controllers.motors import DCMotor, HBridge
from controllers.stepper import StepperMotor
from twin.components import Assembly, ComponentFactory, Part
from twin.events import READINGS, ROUNDS
from twin.host import Host, OdometryEstimate
from twin.sensors.bumpers import Bumpers
from twin.sensors.eeruf import EERUF
from twin.sensors.encoders import Encoders
from twin.sensors.magnetometer import Magnetometer
from twin.sensors.sonar import SonarArray
from twin.tyre_patch import TyrePatches


def _drive(a: Assembly) -> MotionController:
    drive = MotionController(a["drive_chip"])
    drive.initialise(a.config.drive_case, a.params.controller.sample_timer)
    return drive


def _steering(a: Assembly) -> MotionController:
    steering = MotionController(a["steer_chip"])
    steering.initialise_stepper(align=a.config.align_steering, sample_timer=a.params.controller.sample_timer)
    return steering


def _head_driver(a: Assembly) -> HeadStepperDriver:
    driver = HeadStepperDriver()
    driver.energise()
    return driver


def _magnetometer(a: Assembly) -> Magnetometer:
    arena = a.scene.arena
    north = math.radians(arena.magnetic_north_deg)
    return Magnetometer((arena.field_oe * math.cos(north), arena.field_oe * math.sin(north)), a.config.magnetometer,
                        seed=int(a.noise_seeds[0]))


def _host(a: Assembly) -> Host:
    return Host(a.params, a["drive"], a["steering"], a["head_driver"], a["bumpers"], odometry=a["odometry"],
                keep_rounds=a.config.keep_rounds)


def _eeruf(a: Assembly) -> EERUF:
    host, rounds = a["host"], a.bus[ROUNDS]

    def on_round(sensing_round) -> None:
        host.on_round(sensing_round)
        rounds.publish(sensing_round)

    data = a.data
    return EERUF(a.scheduler, a["sonar"], lambda: data, a.config.eeruf, host.velocity, host.sensor_axis_angle,
                 on_round, a.bus[READINGS].publish, note_poses=True)


def _part(name: str, build, publishes=(), schedules=()) -> ComponentFactory:
    return functools.partial(Part, name, build, publishes, schedules)


BUILT_IN: tuple[ComponentFactory, ...] = (
    _part("drive_chip", lambda a: HCTL1100("drive")),
    _part("steer_chip", lambda a: HCTL1100("steering")),
    _part("drive", _drive),
    _part("steering", _steering),
    _part("dc_motor", lambda a: DCMotor.from_params(a.params)),
    _part("bridge", lambda a: HBridge.from_params(a.params)),
    _part("steer_stepper", lambda a: StepperMotor(a.params.stepper)),
    _part("head_stepper", lambda a: StepperMotor(a.params.stepper)),
    _part("head_driver", _head_driver),
    _part("encoders", lambda a: Encoders(a.model, a.params)),
    _part("tyre_patches", lambda a: TyrePatches(a.model, a.data, a.params, a.scene.floor)),
    _part("bumpers", lambda a: Bumpers(a.model)),
    _part("magnetometer", _magnetometer),
    _part("sonar", lambda a: SonarArray(a.model, a.config.sonar, seed=int(a.noise_seeds[1]))),
    _part("odometry", lambda a: OdometryEstimate()),
    _part("host", _host),
    _part("eeruf", _eeruf, publishes=(ROUNDS, READINGS), schedules=("period", "round")),
)
