"""Odometric correction from the map (§8.2, Fig 8.1, spec algorithms.md).

At each firing of the sensors, against the nearest node: the robot's displacement from the node
sensed by the ranges (a least-squares fit of range changes along the sensors' directions, with
the terms that disagree beyond a threshold dropped, as in the network error) is compared with
the displacement the odometry believes; the difference S_e is the positional error, and K_xy of
it is added to the estimate. The magnetometer's field direction against the node's stored one
gives the angular error, K_theta of which is added to the base angle (the head is then turned to
cancel it). Corrections are towards the node's data as first recorded (``Node.recorded_m``,
``Node.recorded_field``: the readings taken at the node's own place), not towards the data the
map adapts by epsilon from samples taken elsewhere in its cell: "corrections are made towards
the node's data as first recorded: an error made when a node was created is frozen into the map"
(spec algorithms.md, §8.2; adapting node data on revisits is one of the thesis's next steps, not
done here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navigation.behaviours import SENSOR_ANGLES
from navigation.topomap import Node

OUTLIER_M = 0.15  # CHOSEN: a range change this far from the fit is a discontinuity, not motion
# CHOSEN: each term is judged against the fit of the others (its deleted residual, |r| / (1 - h)
# with h its leverage), not against a fit it is part of: where only one other sensor covers an
# axis, least squares splits one bad term's disagreement between the two (a 21 cm disagreement
# seen round the circle became two 11 cm residuals, under OUTLIER_M, and both stayed), so the test
# the spec asks for, "drop any sensor term above a threshold" (the network error, §5.3), never
# fired. A term that alone fixes a direction (h = 1) has no other to be judged by and is kept;
# two terms that are each other's only check (a pair of opposing sensors with nothing else on
# their axis) miss by the same amount, and as the ranges cannot tell which is wrong both go.
LEVERAGE_ALONE = 1.0 - 1e-9
NO_ECHO_M = 10.0  # a reading at the sonar's reach (10.5 m, §7.3) is "no echo", not a range
MIN_TERMS = 3  # CHOSEN: fewer agreeing sensors than this give no estimate (two fit any offset exactly)


@dataclass
class Pose:
    x_m: float
    y_m: float
    theta_rad: float = 0.0  # the base's angle relative to the start


def sensed_displacement(node_ranges: list[float | None], ranges: list[float | None], heading_rad: float = 0.0,
                        outlier_m: float = OUTLIER_M) -> np.ndarray | None:
    """The robot's offset from the node (x, y) that best explains the range changes:
    r_now,k = r_node,k - d . u_k, least squares over the sensors with a range both now and at
    the node, dropping the worst term while the fit of the other terms misses it by more than
    ``outlier_m`` (a sensor that now sees another surface; LEVERAGE_ALONE); None when fewer than
    MIN_TERMS agree."""
    rows, rhs = [], []
    for k, (rn, r) in enumerate(zip(node_ranges, ranges)):
        if r is None or rn is None or r >= NO_ECHO_M or rn >= NO_ECHO_M:
            continue
        a = heading_rad + SENSOR_ANGLES[k]
        rows.append([math.cos(a), math.sin(a)])
        rhs.append(rn - r)
    a, b = np.array(rows).reshape(-1, 2), np.array(rhs)
    while len(b) >= MIN_TERMS:
        d, *_ = np.linalg.lstsq(a, b, rcond=None)
        leverage = np.einsum("ij,jk,ik->i", a, np.linalg.pinv(a.T @ a), a)
        alone = leverage >= LEVERAGE_ALONE
        residual = np.where(alone, 0.0, np.abs(a @ d - b) / np.where(alone, 1.0, 1.0 - leverage))
        if residual.max() <= outlier_m:
            return d
        worst = np.isclose(residual, residual.max())
        a, b = a[~worst], b[~worst]
    return None


def field_angle(field: list[float] | None) -> float | None:
    return None if field is None else math.atan2(field[1], field[0])


def correct(pose: Pose, node: Node, ranges: list[float | None], field_now: list[float] | None = None,
            k_xy: float = 0.5, k_theta: float = 0.5, sensor_heading_rad: float | None = None) -> tuple[Pose, np.ndarray]:
    """One correction step; returns the new pose and the error estimate (e_x, e_y, e_theta).

    The node's data are its first record (module doc). ``field_now`` is the field in the chassis
    frame, the node's in the odometric frame (as stored when it was recorded);
    ``sensor_heading_rad`` is sensor 0's direction in the odometric frame (the chassis's angle
    plus the head's; default the chassis's, the head at zero)."""
    error = np.zeros(3)
    heading = pose.theta_rad if sensor_heading_rad is None else sensor_heading_rad
    d = sensed_displacement(node.recorded_m, ranges, heading)
    if d is not None:
        believed = np.array([pose.x_m - node.x_m, pose.y_m - node.y_m])
        error[:2] = d - believed
    stored, now = field_angle(node.recorded_field), field_angle(field_now)
    if stored is not None and now is not None:
        # the field seen from the base turns opposite to the base's own turn
        error[2] = (stored - now + math.pi) % (2 * math.pi) - math.pi - pose.theta_rad
        error[2] = (error[2] + math.pi) % (2 * math.pi) - math.pi
    new = Pose(pose.x_m + k_xy * error[0], pose.y_m + k_xy * error[1], pose.theta_rad + k_theta * error[2])
    return new, error
