"""Derivation of the DC drive motor's constants from the identified plant (§7.2, App A).

The thesis identified the drive as G(s) = K_MV / (s (T_M s + 1)) with T_M = 0.15 s and
K_MV = 0.025 m/(V s), electrical time constant negligible, but gives no motor constants. For
a permanent-magnet DC motor with negligible inductance, seen at its gearbox output,

    J_eff dw/dt = (K/R) (V - K w)       =>   w_ss / V = 1 / K,   T_M = J_eff R / K^2,

and the robot moves at v = r_wheel * belt_ratio * w (drive shaft = 2 x motor output, wheel
spin = drive shaft when not steering, §6.3). Hence

    K = r_wheel * belt_ratio / K_MV                 (back-EMF = torque constant, SI)
    R = T_M K^2 / J_eff,

where J_eff is everything the motor accelerates, reflected to its output shaft: the rotor
through the gearbox (N^2 J_rotor), the robot's 5 kg in translation ((r belt)^2 m), and the
wheels' spin inertia (belt^2 sum I_wheel). With the chosen rotor and gearbox this gives a
resistance and a stall torque of a plausible small 12 V geared motor; `twin calibrate` refits
K and R on the whole twin (calibration/targets.py) and stores them in DriveParams.
"""

from __future__ import annotations

from dataclasses import dataclass

from model.params import RobotParams


@dataclass(frozen=True)
class DriveMotorConstants:
    """The drive motor seen at its gearbox output shaft (SI units)."""

    back_emf_v_s_per_rad: float
    torque_constant_nm_per_a: float
    armature_resistance_ohm: float
    reflected_rotor_inertia_kg_m2: float
    effective_inertia_kg_m2: float
    stall_torque_nm: float
    no_load_speed_rad_s: float
    no_load_robot_speed_m_s: float
    top_robot_speed_m_s: float  # at 12 V against the gearbox's friction: K (V - K w) / R = friction


def wheel_spin_inertia_kg_m2(params: RobotParams) -> float:
    """A drive wheel's inertia about its axle (uniform disk of the wheel's mass)."""
    return 0.5 * params.wheel.mass_kg * params.wheel.radius_m**2


def drive_motor_constants(params: RobotParams) -> DriveMotorConstants:
    """Motor constants that reproduce T_M and K_MV on this robot (see the module docstring)."""
    drive, wheel = params.drive, params.wheel
    belt = drive.belt_ratio
    k = wheel.radius_m * belt / drive.velocity_per_volt_m_per_v_s
    rotor = drive.gearbox_ratio**2 * drive.rotor_inertia_kg_m2
    translation = params.chassis.total_mass_kg * (wheel.radius_m * belt) ** 2
    wheels = 3 * belt**2 * wheel_spin_inertia_kg_m2(params)
    j_eff = rotor + translation + wheels
    r = drive.mechanical_time_constant_s * k * k / j_eff
    if drive.back_emf_v_s_per_rad is not None:  # fitted on the whole twin (calibration/targets.py)
        k = drive.back_emf_v_s_per_rad
    if drive.armature_resistance_ohm is not None:
        r = drive.armature_resistance_ohm
    v = drive.supply_voltage_v
    return DriveMotorConstants(
        back_emf_v_s_per_rad=k,
        torque_constant_nm_per_a=k,
        armature_resistance_ohm=r,
        reflected_rotor_inertia_kg_m2=rotor,
        effective_inertia_kg_m2=j_eff,
        stall_torque_nm=k * v / r,
        no_load_speed_rad_s=v / k,
        no_load_robot_speed_m_s=v / k * wheel.radius_m * belt,
        top_robot_speed_m_s=(v - drive.gearbox_friction_nm * r / k) / k * wheel.radius_m * belt,
    )
