"""The model beside the thesis: one table, worded once, for the report and the README (issue 28).

The twin's column comes from the model's summary (model/summary.py's ``scene_summary``, the
``model`` block of summary.json) and the parameter set; the thesis's from model/thesis.py.
"""

from __future__ import annotations

from experiments.figures import markdown_table
from model import thesis
from model.params import RobotParams

MODEL_HEADER = ("figure", "thesis", "twin")


def model_rows(model: dict, params: RobotParams) -> list[tuple[str, str, str]]:
    """The rows: mass, wheel and triangle, odometry encoder, top speed, gears, centre of mass."""
    motor = model["drive_motor"]
    return [
        ("body mass", f"{thesis.BODY_MASS_KG:g} kg (§6.3)", f"{model['total_mass_kg']:.3f} kg"),
        ("wheel radius, triangle", f"{100 * thesis.WHEEL_RADIUS_M:g} cm; triangle not given",
         f"{100 * params.wheel.radius_m:g} cm; {100 * params.wheel.triangle_radius_m:g} cm (chosen)"),
        ("odometry encoder", f"E = {thesis.ODOMETRY_COUNTS_PER_M:.0f} counts/m (§6.3)",
         f"{params.odometry.counts_per_m:.0f} counts/m"),
        ("top speed at 12 V", f"about {100 * thesis.DRIVE_SPEED_AT_12_V_M_S:.0f} cm/s (§7.2)",
         f"{100 * motor['top_robot_speed_m_s']:.1f} cm/s against the gearbox friction "
         f"({100 * motor['no_load_robot_speed_m_s']:.1f} without it)"),
        ("steering gear, head gear", f"{thesis.STEERING_GEAR_RATIO:g}:1, {thesis.HEAD_GEAR_RATIO:g}:1 (§6.3)",
         f"{params.steering.gear_ratio:g}:1, {params.head.gear_ratio:g}:1"),
        ("centre of gravity", "low, batteries beneath the lower plate (§6.2)",
         f"{1000 * model['com_height_m']:.1f} mm up, the lower plate's top at {1000 * model['lower_plate_top_m']:.1f} mm"),
    ]


def model_table(model: dict, params: RobotParams) -> list[str]:
    """The table's Markdown lines."""
    return markdown_table(MODEL_HEADER, model_rows(model, params))
