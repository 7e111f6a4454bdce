"""A summary of a compiled scene: what `twin model info` prints."""

from __future__ import annotations

from typing import Any

import mujoco

from model.drive_motor import drive_motor_constants
from model.scene import Scene, spin_friction_torque_nm


def _names(model: mujoco.MjModel, kind: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, kind, i) or f"<unnamed {i}>" for i in range(count)]


def scene_summary(scene: Scene) -> dict[str, Any]:
    """Names, counts and headline physical figures of the scene's robot."""
    m, p = scene.model, scene.params
    data = scene.make_data()
    chassis = m.body("chassis").id
    robot_bodies = [m.body(i).name for i in range(m.nbody) if m.body_rootid[i] == chassis]
    motor = drive_motor_constants(p)
    return {
        "model": "durham_synchro_robot",
        "mujoco_version": mujoco.__version__,
        "arena": scene.arena.name,
        "floor": scene.floor.name,
        "total_mass_kg": float(sum(m.body_mass[m.body(b).id] for b in robot_bodies)),
        "com_height_m": float(data.subtree_com[chassis][2]),
        "lower_plate_top_m": p.chassis.lower_plate_top_z_m,
        "timestep_s": float(m.opt.timestep),
        "bodies": robot_bodies,
        "joints": _names(m, mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
        "actuators": _names(m, mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu),
        "sensors": _names(m, mujoco.mjtObj.mjOBJ_SENSOR, m.nsensor),
        "tendons": _names(m, mujoco.mjtObj.mjOBJ_TENDON, m.ntendon),
        "equalities": _names(m, mujoco.mjtObj.mjOBJ_EQUALITY, m.neq),
        "actuator_limits_nm": {m.actuator(i).name: float(m.actuator_ctrlrange[i][1]) for i in range(m.nu)},
        "drive_motor": {
            "back_emf_v_s_per_rad": motor.back_emf_v_s_per_rad,
            "armature_resistance_ohm": motor.armature_resistance_ohm,
            "stall_torque_nm": motor.stall_torque_nm,
            "no_load_robot_speed_m_s": motor.no_load_robot_speed_m_s,
            "top_robot_speed_m_s": motor.top_robot_speed_m_s,
            "gearbox_friction_nm": p.drive.gearbox_friction_nm,
            "bridge_off_state": p.drive.bridge_off_state,
        },
        "steering_spin_friction_nm": spin_friction_torque_nm(p, scene.floor),
        "spin_resistance": p.simulation.spin_resistance,
        "steering_belt_stiffness_nm_per_rad": {
            m.tendon(i).name: float(m.tendon_stiffness[i]) for i in range(m.ntendon) if m.tendon_stiffness[i] > 0
        },
    }


def format_summary(summary: dict[str, Any]) -> str:
    """The human table of :func:`scene_summary`."""
    rows = [
        ("model", f"{summary['model']} (MuJoCo {summary['mujoco_version']})"),
        ("scene", f"arena {summary['arena']}, floor {summary['floor']}"),
        ("total mass", f"{summary['total_mass_kg']:.3f} kg"),
        ("centre of mass height", f"{summary['com_height_m'] * 1000:.1f} mm "
                                  f"(lower plate top {summary['lower_plate_top_m'] * 1000:.1f} mm)"),
        ("timestep", f"{summary['timestep_s'] * 1000:.3f} ms"),
        ("drive motor", f"K = {summary['drive_motor']['back_emf_v_s_per_rad']:.3f} V s/rad, "
                        f"R = {summary['drive_motor']['armature_resistance_ohm']:.2f} ohm, "
                        f"stall {summary['drive_motor']['stall_torque_nm']:.3f} N m, "
                        f"gearbox friction {summary['drive_motor']['gearbox_friction_nm']:.3f} N m, "
                        f"{summary['drive_motor']['top_robot_speed_m_s']:.3f} m/s at 12 V "
                        f"({summary['drive_motor']['no_load_robot_speed_m_s']:.3f} without the friction), "
                        f"bridge {summary['drive_motor']['bridge_off_state']} in the PWM's off-time"),
        ("steering spin friction", f"{summary['steering_spin_friction_nm'] * 1000:.1f} mN m per wheel at its static load, "
                                   f"at the {summary['spin_resistance']}"),
    ]
    for key in ("bodies", "joints", "actuators", "sensors", "tendons", "equalities"):
        rows.append((f"{key} ({len(summary[key])})", ", ".join(summary[key])))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)
