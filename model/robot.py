"""The robot's bodies, joints, belts, motors and sensors, derived from the parameter set.

How the mechanism is modelled (robot.md, §6.3):

* Each drive-wheel assembly is a steering body (``steer_i``, hinge about z) carrying the wheel
  (``wheel_i``, hinge about the wheel's axle) offset from the steering axis by the wheel
  radius, and a coaxial drive shaft (``drive_shaft_i``, hinge about z, child of the chassis).
  The planetary train is the exact relation ``wheel = drive + steer``: a fixed tendon held at
  zero length by an equality constraint. The offset side is chosen so that with the drive
  shaft still, steering rolls the wheel round its contact circle without scrubbing.
* The drive belts are rigid ratios: every drive shaft turns ``80/40 = 2`` times the motor's
  output shaft (``drive_motor``), which carries the gearbox's reflected rotor inertia.
* The steering belt is a closed loop of elastic spans: stepper pulley -> wheel 1 -> wheel 2 ->
  wheel 3 -> stepper pulley, each span a fixed tendon whose stiffness is the belt's axial
  stiffness over the span's length; the odometry wheel hangs off wheel 1 by its own span.
  The measured misalignment is the spans' rest lengths. The stepper's pulley turns 1/7.5 of the
  rotor (``steer_motor``).
* The odometry wheel is steered (``odometry_steer``), not offset, slides vertically on a
  preloaded spring with pin-in-slot limits (``odometry_slide``) and rolls on ``odometry_wheel``,
  whose angle is the encoder.
* The head turns on ``head`` (315 degrees, hard limits) driven by its stepper rotor
  (``head_motor``, on the head) through a rigid 10:1 belt.
* Wheels touch the floor through spheres of their radius (a crowned tyre's single contact
  point, so the contact circle of the offset is exactly one wheel radius); the tyres and the
  thin odometry wheel are drawn as cylinders.
"""

from __future__ import annotations

import math

from model.description import (
    Body,
    FixedTendon,
    Geom,
    Joint,
    JointCoupling,
    Motor,
    RobotDescription,
    Sensor,
    Site,
    TendonConstraint,
)
from model.drive_motor import drive_motor_constants
from model.geometry import Z_TO_Y, yaw_quat, z_to_horizontal_quat
from model.params import ALUMINIUM_DENSITY_KG_M3, STEEL_DENSITY_KG_M3, ParameterError, RobotParams

ACTUATOR_LIMIT_FACTOR = 2.0
ALUMINIUM = (0.78, 0.79, 0.81, 1.0)
DARK = (0.15, 0.15, 0.17, 1.0)
BATTERY = (0.12, 0.12, 0.12, 1.0)
RUBBER = (0.05, 0.05, 0.05, 1.0)
BOARD = (0.1, 0.45, 0.2, 1.0)
BRASS = (0.75, 0.6, 0.3, 1.0)
SONAR = (0.55, 0.55, 0.5, 1.0)
BELT = (0.25, 0.2, 0.15, 1.0)

def _disk_mass(radius: float, thickness: float, density: float) -> float:
    return math.pi * radius**2 * thickness * density


def _rod_mass(radius: float, length: float, density: float) -> float:
    return math.pi * radius**2 * length * density


def _segment(name: str, a: tuple[float, float], b: tuple[float, float], z: float, width: float,
             thickness: float) -> Geom:
    """A thin box from a to b at height z (a belt span, drawn only)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dx, dy)
    return Geom(name, "box", (length / 2, thickness / 2, width / 2), ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, z),
                quat=yaw_quat(math.atan2(dy, dx)), rgba=BELT)


def span_lengths(params: RobotParams) -> dict[str, float]:
    """Lengths (m) of the steering belt's spans: stepper-1, 1-2, 2-3, 3-stepper, and 1-odometry."""
    w = params.wheel_axis_positions()
    s = params.stepper_position()
    d = lambda a, b: math.hypot(a[0] - b[0], a[1] - b[1])  # noqa: E731
    return {
        "stepper_1": d(s, w[0]),
        "1_2": d(w[0], w[1]),
        "2_3": d(w[1], w[2]),
        "3_stepper": d(w[2], s),
        "1_odometry": d(w[0], (0.0, 0.0)),
    }


def span_stiffness(params: RobotParams, length_m: float) -> float:
    """Torsional stiffness (N m/rad at the pulleys) of one belt span: EA rho^2 / L (§6.3)."""
    rho = params.steering.pulley_radius_m
    return params.steering.belt_axial_stiffness_n * rho * rho / length_m


def _chassis(p: RobotParams) -> Body:
    c, b, dr = p.chassis, p.battery, p.drive
    geoms: list[Geom] = []
    lower_mass = _disk_mass(c.lower_plate_radius_m, c.lower_plate_thickness_m, ALUMINIUM_DENSITY_KG_M3)
    upper_mass = _disk_mass(c.upper_plate_radius_m, c.upper_plate_thickness_m, ALUMINIUM_DENSITY_KG_M3)
    geoms.append(Geom("lower_plate", "cylinder", (c.lower_plate_radius_m, c.lower_plate_thickness_m / 2),
                      (0.0, 0.0, c.lower_plate_bottom_z_m + c.lower_plate_thickness_m / 2), lower_mass, "both",
                      rgba=ALUMINIUM))
    geoms.append(Geom("upper_plate", "cylinder", (c.upper_plate_radius_m, c.upper_plate_thickness_m / 2),
                      (0.0, 0.0, c.upper_plate_bottom_z_m + c.upper_plate_thickness_m / 2), upper_mass, "both",
                      rgba=ALUMINIUM))
    pillar_length = c.plate_gap_m
    for k, angle in enumerate(p.battery_angles(), start=1):
        x, y = math.cos(angle), math.sin(angle)
        geoms.append(Geom(f"pillar_{k}", "cylinder", (c.pillar_radius_m, pillar_length / 2),
                          (c.pillar_pitch_radius_m * x, c.pillar_pitch_radius_m * y,
                           c.lower_plate_top_z_m + pillar_length / 2),
                          _rod_mass(c.pillar_radius_m, pillar_length, ALUMINIUM_DENSITY_KG_M3), "visual",
                          rgba=ALUMINIUM))
        geoms.append(Geom(f"battery_{k}", "box", (b.length_m / 2, b.width_m / 2, b.height_m / 2),
                          (b.pitch_radius_m * x, b.pitch_radius_m * y, c.lower_plate_bottom_z_m - b.height_m / 2),
                          b.mass_kg, "both", quat=yaw_quat(angle + math.pi / 2), rgba=BATTERY))
    ma = math.radians(dr.motor_angle_deg)
    mx, my = dr.motor_pitch_radius_m * math.cos(ma), dr.motor_pitch_radius_m * math.sin(ma)
    geoms.append(Geom("drive_motor_can", "cylinder", (dr.motor_radius_m, dr.motor_length_m / 2),
                      (mx, my, c.lower_plate_bottom_z_m - dr.motor_length_m / 2), dr.motor_mass_kg, "both",
                      rgba=DARK))
    sx, sy = p.stepper_position()
    sm = p.stepper
    # The stepper hangs below the lower plate (low mass), its shaft up through it to the belt.
    geoms.append(Geom("steer_stepper_can", "cylinder", (sm.radius_m, sm.height_m / 2),
                      (sx, sy, c.lower_plate_bottom_z_m - sm.height_m / 2), sm.mass_kg, "visual", rgba=DARK))
    geoms.append(Geom("power_board", "box", (0.08, 0.05, 0.004), (0.0, 0.0, c.upper_plate_bottom_z_m - 0.006),
                      c.power_board_mass_kg, "visual", rgba=BOARD))
    # Belts, drawn only: drive belts at the lower level, steering belts at the upper level.
    w = p.wheel_axis_positions()
    drive_z = c.lower_plate_top_z_m + 0.008
    steer_z = c.upper_plate_bottom_z_m - 0.014
    for k in range(3):
        geoms.append(_segment(f"drive_belt_{k + 1}", w[k], w[(k + 1) % 3], drive_z, 0.006, 0.001))
    geoms.append(_segment("motor_belt", (mx, my), w[1], drive_z + 0.008, 0.006, 0.001))
    loop = [(sx, sy), w[0], w[1], w[2], (sx, sy)]
    for k in range(4):
        geoms.append(_segment(f"steering_belt_{k + 1}", loop[k], loop[k + 1], steer_z, 0.006, 0.001))
    geoms.append(_segment("odometry_belt", w[0], (0.0, 0.0), steer_z - 0.008, 0.006, 0.001))
    return Body("chassis", (0.0, 0.0, 0.0), Joint("root", "free"), geoms)


def _drive_motor_rotor(p: RobotParams) -> Body:
    c, dr = p.chassis, p.drive
    ma = math.radians(dr.motor_angle_deg)
    pos = (dr.motor_pitch_radius_m * math.cos(ma), dr.motor_pitch_radius_m * math.sin(ma),
           c.lower_plate_top_z_m + 0.016)
    constants = drive_motor_constants(p)
    pulley = Geom("drive_motor_pulley", "cylinder", (0.026, 0.004), (0.0, 0.0, 0.0), dr.output_pulley_mass_kg,
                  "visual", rgba=ALUMINIUM)
    # MuJoCo's friction constraint holds the static level; the inner loop relieves it, once the
    # shaft slides, down the Stribeck curve (controllers/motors.gearbox_friction_relief)
    joint = Joint("drive_motor", "hinge", (0.0, 0.0, 1.0), armature=constants.reflected_rotor_inertia_kg_m2,
                  frictionloss=dr.gearbox_breakaway_nm)
    return Body("drive_motor_shaft", pos, joint, [pulley])


def _steer_motor_rotor(p: RobotParams) -> Body:
    sx, sy = p.stepper_position()
    st = p.steering
    z = p.chassis.upper_plate_bottom_z_m - 0.014
    pulley = Geom("steer_motor_pulley", "cylinder", (st.pulley_radius_m, 0.004), (0.0, 0.0, 0.0), 0.01, "visual",
                  rgba=ALUMINIUM)
    joint = Joint("steer_motor", "hinge", (0.0, 0.0, 1.0), armature=p.stepper.rotor_inertia_kg_m2)
    return Body("steer_motor_rotor", (sx, sy, z), joint, [pulley])


def _drive_wheel_assembly(p: RobotParams, k: int, x: float, y: float) -> tuple[Body, Body]:
    """Drive shaft ``drive_shaft_k`` and steering body ``steer_k`` with its wheel ``wheel_k``."""
    c, w = p.chassis, p.wheel
    r = w.radius_m
    drive_z = c.lower_plate_top_z_m + 0.008
    drive_shaft = Body(
        f"drive_shaft_{k}", (x, y, drive_z), Joint(f"drive_shaft_{k}", "hinge", (0.0, 0.0, 1.0)),
        [Geom(f"drive_pulley_{k}", "cylinder", (0.013, 0.004), (0.0, 0.0, 0.0), w.drive_shaft_mass_kg, "visual",
              rgba=ALUMINIUM)],
    )
    # The steering body's origin is on the steering axis at the wheel centre's height.
    top = c.upper_plate_top_z_m - r
    shaft_len = top - (c.lower_plate_bottom_z_m - r)
    housing_bottom = -0.014  # the gearbox housing hangs from the plate down round the axle
    housing_top = c.lower_plate_bottom_z_m - r
    housing_half = (housing_top - housing_bottom) / 2
    steer_geoms = [
        Geom(f"steering_shaft_{k}", "cylinder", (w.steering_shaft_radius_m, shaft_len / 2),
             (0.0, 0.0, housing_top + shaft_len / 2),
             _rod_mass(w.steering_shaft_radius_m, shaft_len, STEEL_DENSITY_KG_M3), "visual", rgba=(0.6, 0.6, 0.6, 1)),
        Geom(f"gearbox_{k}", "box", (0.014, 0.014, housing_half), (0.0, 0.0, housing_bottom + housing_half),
             w.gearbox_mass_kg, "visual", rgba=DARK),
        Geom(f"axle_{k}", "cylinder", (0.003, r / 2), (0.0, -r / 2, 0.0), 0.004, "visual", quat=Z_TO_Y,
             rgba=(0.6, 0.6, 0.6, 1)),
        Geom(f"steering_pulley_{k}", "cylinder", (p.steering.pulley_radius_m, 0.004),
             (0.0, 0.0, c.upper_plate_bottom_z_m - 0.014 - r), w.steering_pulley_mass_kg, "visual", rgba=ALUMINIUM),
    ]
    wheel = Body(
        f"wheel_{k}", (0.0, -r, 0.0), Joint(f"wheel_{k}", "hinge", (0.0, 1.0, 0.0)),
        [
            Geom(f"tyre_{k}", "cylinder", (r, w.width_m / 2), (0.0, 0.0, 0.0), w.mass_kg, "visual", quat=Z_TO_Y,
                 rgba=RUBBER),
            Geom(f"wheel_contact_{k}", "sphere", (r,), (0.0, 0.0, 0.0), 0.0, "collision", collision_class="wheel"),
        ],
    )
    steer = Body(f"steer_{k}", (x, y, r), Joint(f"steer_{k}", "hinge", (0.0, 0.0, 1.0)), steer_geoms, [], [wheel])
    return drive_shaft, steer


def _odometry_assembly(p: RobotParams) -> Body:
    o, c = p.odometry, p.chassis
    r = o.rolling_radius_m
    top = c.upper_plate_top_z_m - r
    bottom = c.lower_plate_bottom_z_m - r
    shaft = Geom("odometry_shaft", "cylinder", (0.008, (top - bottom) / 2), (0.0, 0.0, (top + bottom) / 2),
                 o.shaft_mass_kg, "visual", rgba=ALUMINIUM)
    housing = Geom("odometry_housing", "box", (0.012, 0.012, 0.012), (0.0, 0.0, bottom - 0.012), 0.0, "visual",
                   rgba=DARK)
    fork = Geom("odometry_fork", "box", (0.004, 0.006, r * 0.6), (0.0, 0.0, r * 0.6), o.carriage_mass_kg, "visual",
                rgba=DARK)
    wheel = Body(
        "odometry_wheel", (0.0, 0.0, 0.0), Joint("odometry_wheel", "hinge", (0.0, 1.0, 0.0)),
        [
            Geom("odometry_disk", "cylinder", (r, o.width_m / 2), (0.0, 0.0, 0.0), o.wheel_mass_kg, "visual",
                 quat=Z_TO_Y, rgba=ALUMINIUM),
            Geom("odometry_contact", "sphere", (r,), (0.0, 0.0, 0.0), 0.0, "collision", collision_class="wheel"),
        ],
        # The touch site encloses the whole wheel: the wheel turns, and it touches only the floor.
        [Site("odometry_contact", (0.0, 0.0, 0.0), "sphere", (r + 0.005,), rgba=(0.9, 0.2, 0.2, 0.2))],
    )
    k_spring = o.spring_stiffness_n_per_m
    slide = Joint("odometry_slide", "slide", (0.0, 0.0, 1.0), (-o.travel_down_m, o.travel_up_m),
                  damping=o.spring_damping_n_s_per_m, stiffness=k_spring, springref=-o.spring_preload_n / k_spring)
    carriage = Body("odometry_carriage", (0.0, 0.0, 0.0), slide, [fork], [], [wheel])
    return Body("odometry_steer", (0.0, 0.0, r), Joint("odometry_steer", "hinge", (0.0, 0.0, 1.0)),
                [shaft, housing], [], [carriage])


def head_height_m(p: RobotParams) -> float:
    """Height of the head disk's lower face above the floor."""
    return p.chassis.upper_plate_top_z_m + p.head.guide_gap_m


def _head(p: RobotParams) -> Body:
    h = p.head
    t = h.disk_thickness_m
    geoms = [Geom("head_disk", "cylinder", (h.disk_radius_m, t / 2), (0.0, 0.0, t / 2),
                  _disk_mass(h.disk_radius_m, t, ALUMINIUM_DENSITY_KG_M3), "both", rgba=ALUMINIUM)]
    sites: list[Site] = []
    rim = p.chassis.body_diameter_m / 2
    housing_r = rim - h.bumper_thickness_m - h.sonar_housing_depth_m / 2
    housing_z = t + h.bumper_height_m + h.sonar_housing_height_m / 2
    for k in range(3):
        a = 2 * math.pi * k / 3 + math.pi / 6
        geoms.append(Geom(f"guide_post_{k + 1}", "cylinder", (0.006, h.guide_gap_m / 2),
                          (0.158 * math.cos(a), 0.158 * math.sin(a), -h.guide_gap_m / 2), h.guide_post_mass_kg, "visual",
                          rgba=DARK))
    for k in range(h.sonar_count):
        a = 2 * math.pi * k / h.sonar_count
        ca, sa = math.cos(a), math.sin(a)
        n = k + 1
        geoms.append(Geom(f"sonar_housing_{n}", "box",
                          (h.sonar_housing_depth_m / 2, h.sonar_housing_width_m / 2, h.sonar_housing_height_m / 2),
                          (housing_r * ca, housing_r * sa, housing_z), h.sonar_housing_mass_kg, "both",
                          quat=yaw_quat(a), rgba=SONAR))
        face_r = p.sonar_face_radius_m()
        sites.append(Site(f"sonar_{n}", (face_r * ca, face_r * sa, housing_z), "cylinder", (0.019, 0.001),
                          z_to_horizontal_quat(a), rgba=(0.2, 0.2, 0.2, 1.0)))
        bumper_r = rim - h.bumper_thickness_m / 2
        bumper_z = t + h.bumper_height_m / 2
        geoms.append(Geom(f"bumper_{n}", "box", (h.bumper_thickness_m / 2, h.bumper_width_m / 2, h.bumper_height_m / 2),
                          (bumper_r * ca, bumper_r * sa, bumper_z), h.bumper_mass_kg, "both", quat=yaw_quat(a),
                          rgba=(0.8, 0.35, 0.1, 1.0), collision_class="bumper"))
        margin = 0.004
        sites.append(Site(f"bumper_{n}", (bumper_r * ca, bumper_r * sa, bumper_z), "box",
                          (h.bumper_thickness_m / 2 + margin, h.bumper_width_m / 2 + margin,
                           h.bumper_height_m / 2 + margin), yaw_quat(a), rgba=(1.0, 0.5, 0.0, 0.3)))
    geoms.append(Geom("control_board", "box", (0.08, 0.05, 0.006), (0.0, 0.0, t + 0.012), h.control_board_mass_kg,
                      "visual", rgba=BOARD))
    stepper_pos = (-0.11 * math.cos(math.pi / 8), -0.11 * math.sin(math.pi / 8))
    geoms.append(Geom("head_stepper_can", "cylinder", (p.stepper.radius_m, 0.0125),
                      (stepper_pos[0], stepper_pos[1], t + 0.0125), p.stepper.mass_kg, "visual", rgba=DARK))
    post_len = h.bridge_height_m
    post_mass = _rod_mass(h.bridge_post_radius_m, post_len, ALUMINIUM_DENSITY_KG_M3)
    for k, y in enumerate((-h.bridge_span_m / 2, h.bridge_span_m / 2), start=1):
        geoms.append(Geom(f"bridge_post_{k}", "cylinder", (h.bridge_post_radius_m, post_len / 2),
                          (0.0, y, t + post_len / 2), post_mass, "visual", rgba=ALUMINIUM))
    span_t = 0.0015
    geoms.append(Geom("bridge", "box", (0.01, h.bridge_span_m / 2 + 0.004, span_t / 2),
                      (0.0, 0.0, t + post_len + span_t / 2),
                      0.02 * (h.bridge_span_m + 0.008) * span_t * ALUMINIUM_DENSITY_KG_M3, "visual", rgba=ALUMINIUM))
    mag_z = t + post_len + span_t + 0.01
    geoms.append(Geom("magnetometer_block", "box", (0.012, 0.012, 0.01), (0.0, 0.0, mag_z), h.magnetometer_mass_kg,
                      "visual", rgba=(0.9, 0.9, 0.85, 1.0)))
    sites.append(Site("magnetometer", (0.0, 0.0, mag_z), "box", (0.006, 0.006, 0.006)))
    sites.append(Site("head_limit_flag", (0.158 * math.cos(math.pi / 6), 0.158 * math.sin(math.pi / 6),
                                          -h.guide_gap_m / 2)))
    rotor = Body(
        "head_motor_rotor", (stepper_pos[0], stepper_pos[1], t + 0.03),
        Joint("head_motor", "hinge", (0.0, 0.0, 1.0), armature=p.stepper.rotor_inertia_kg_m2),
        [Geom("head_motor_pulley", "cylinder", (0.006, 0.003), (0.0, 0.0, 0.0), 0.005, "visual", rgba=ALUMINIUM)],
    )
    half_range = math.radians(h.range_deg) / 2
    joint = Joint("head", "hinge", (0.0, 0.0, 1.0), (-half_range, half_range), damping=0.002)
    return Body("head", (0.0, 0.0, head_height_m(p)), joint, geoms, sites, [rotor])


def _wiring_residual(p: RobotParams, bodies_mass: float) -> Geom:
    """Wiring, fasteners, bearings and belts: the mass the itemised parts leave of the 5 kg,
    spread under the lower plate, where the harness runs between batteries, motors and boards."""
    residual = p.chassis.total_mass_kg - bodies_mass
    if residual < 0:
        raise ParameterError(
            f"ChassisParams.total_mass_kg: the itemised parts weigh {bodies_mass:.3f} kg, more than the "
            f"{p.chassis.total_mass_kg:.3f} kg total (§6.3)"
        )
    c = p.chassis
    return Geom("wiring_and_fixings", "cylinder", (c.lower_plate_radius_m * 0.8, 0.01),
                (0.0, 0.0, c.lower_plate_bottom_z_m - 0.015), residual, "inertia")


def describe_robot(p: RobotParams) -> RobotDescription:
    """The full description of the robot for the parameter set ``p``."""
    chassis = _chassis(p)
    chassis.children.append(_drive_motor_rotor(p))
    chassis.children.append(_steer_motor_rotor(p))
    for k, (x, y) in enumerate(p.wheel_axis_positions(), start=1):
        drive_shaft, steer = _drive_wheel_assembly(p, k, x, y)
        chassis.children.extend([drive_shaft, steer])
    chassis.children.append(_odometry_assembly(p))
    chassis.children.append(_head(p))
    chassis.geoms.append(_wiring_residual(p, sum(b.mass_properties.mass for b in chassis.walk())))

    tendons: list[FixedTendon] = []
    constraints: list[TendonConstraint] = []
    for k in range(1, 4):
        tendons.append(FixedTendon(f"planetary_{k}", ((f"wheel_{k}", 1.0),
                                                      (f"drive_shaft_{k}", -p.wheel.planetary_drive_coefficient),
                                                      (f"steer_{k}", -p.wheel.planetary_steer_coefficient))))
        constraints.append(TendonConstraint(f"planetary_{k}", f"planetary_{k}"))

    st = p.steering
    mis = [math.radians(a) for a in st.misalignment_deg]
    lengths = span_lengths(p)
    pulley_per_rotor = 1.0 / st.gear_ratio
    bodies = {b.name: b for b in chassis.walk()}

    def damping(stiffness: float, body_name: str) -> float:
        mp = bodies[body_name].mass_properties
        inertia_z = mp.inertia_matrix[2, 2] + mp.mass * (mp.com[0] ** 2 + mp.com[1] ** 2)
        return 2.0 * st.belt_damping_ratio * math.sqrt(stiffness * inertia_z)

    spans = [
        ("steering_belt_stepper_1", (("steer_1", 1.0), ("steer_motor", -pulley_per_rotor)), lengths["stepper_1"],
         mis[0], "steer_1"),
        ("steering_belt_1_2", (("steer_2", 1.0), ("steer_1", -1.0)), lengths["1_2"], mis[1] - mis[0], "steer_2"),
        ("steering_belt_2_3", (("steer_3", 1.0), ("steer_2", -1.0)), lengths["2_3"], mis[2] - mis[1], "steer_3"),
        ("steering_belt_3_stepper", (("steer_motor", pulley_per_rotor), ("steer_3", -1.0)), lengths["3_stepper"],
         -mis[2], "steer_3"),
    ]
    for name, coefs, length, rest, body in spans:
        k_span = span_stiffness(p, length)
        tendons.append(FixedTendon(name, coefs, k_span, damping(k_span, body), rest))

    if p.drive.backlash_deg > 0:
        # backlash: each drive shaft follows the motor through an elastic coupling with a dead
        # zone (no damping: nothing touches across the gap)
        k_t = p.drive.transmission_stiffness_nm_per_rad
        for k in range(1, 4):
            tendons.append(FixedTendon(f"drive_belt_{k}", ((f"drive_shaft_{k}", 1.0), ("drive_motor", -p.drive.belt_ratio)),
                                       k_t, 0.0, 0.0, math.radians(p.drive.backlash_deg) / 2))
        couplings = []
    else:
        couplings = [JointCoupling(f"drive_belt_{k}", f"drive_shaft_{k}", "drive_motor", p.drive.belt_ratio)
                     for k in range(1, 4)]
    # The odometry wheel's belt carries only the small spin friction of the thin, lightly loaded
    # wheel, so it is modelled rigid (an elastic span on the shaft's tiny inertia would need a
    # timestep ten times smaller for no visible stretch).
    couplings.append(JointCoupling("odometry_belt", "odometry_steer", "steer_1", 1.0))
    couplings.append(JointCoupling("head_belt", "head_motor", "head", p.head.gear_ratio))

    constants = drive_motor_constants(p)
    # The motor models (controllers/) compute the real torques; these limits only bound them, at
    # twice the stall or holding torque (a braking motor's current can exceed its stall current).
    motors = [
        Motor("drive_motor", "drive_motor", ACTUATOR_LIMIT_FACTOR * constants.stall_torque_nm),
        Motor("steer_motor", "steer_motor", ACTUATOR_LIMIT_FACTOR * p.stepper.holding_torque_nm),
        Motor("head_motor", "head_motor", ACTUATOR_LIMIT_FACTOR * p.stepper.holding_torque_nm),
    ]
    sensors = [
        Sensor("odometry_encoder", "jointpos", "odometry_wheel"),
        Sensor("steer_encoder", "jointpos", "steer_motor"),
        Sensor("drive_motor_angle", "jointpos", "drive_motor"),
        Sensor("drive_motor_speed", "jointvel", "drive_motor"),
        Sensor("steer_motor_speed", "jointvel", "steer_motor"),
        Sensor("head_angle", "jointpos", "head"),
        Sensor("odometry_contact", "touch", "odometry_contact"),
        *[Sensor(f"bumper_{n}", "touch", f"bumper_{n}") for n in range(1, p.head.sonar_count + 1)],
        Sensor("magnetometer", "magnetometer", "magnetometer"),
    ]
    home = {f"steer_{k}": mis[k - 1] for k in range(1, 4)}
    home.update({f"wheel_{k}": mis[k - 1] for k in range(1, 4)})
    home["odometry_steer"] = mis[0]
    return RobotDescription(chassis, tendons, couplings, constraints, motors, sensors, home)
