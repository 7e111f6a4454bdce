"""The angular correction's error in its parts (§8.2, §7.4; issue 25, item 1): why K_theta does
not bring the estimate's heading nearer the truth on a map the robot made itself.

A corrected visit's magnetometer error (the heading it implied less the true heading; scored in
experiments/visits.py) is split into:

- the node's record: minus the chassis's yaw (from the start's) when the node was recorded,
  which the field it stored holds as it held the odometry's estimate then (spec algorithms.md,
  §8.2: "an error made when a node was created is frozen into the map"). The experimenter reads
  it, node by node, as the median magnetometer error of the node's visits without correction,
  where the head never turns (so no stepper part) and the estimate stays at the odometry's;
- the head stepper's part: turning the head to cancel the estimated angle (§8.2) puts the
  stepper in another electrical state than the one the nodes were recorded in, and its magnets
  turn the field the sensors see by up to twice their share of it (§7.4's four-step undulation,
  twin/sensors/magnetometer.py);
- the residual: what neither explains (the lab's field over a few centimetres of position
  error, the counts' quantisation, the sensors' nonlinearity).

Where the chassis's yaw follows the route (the curvature of §7.2d depends on the wheels'
direction, so what one leg turns the frame the legs the other way turn back, and the yaw at a
node comes out about the same on every round), the magnetometer says truly that the robot points
as it did when the node was made, and the record and the stepper part are all a correction can
add to the estimate's heading: the method's own error (§8.2, §7.4), not a fault of the twin's.
"""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from dataclasses import dataclass


@dataclass
class HeadingParts:
    """The magnetometer's heading error over a run's corrected visits, root mean square of each
    part (degrees), over the ``visits`` that sensed the angle at a node also so visited without
    correction."""

    visits: int
    rms_error_deg: float  # the magnetometer's heading error against the truth
    rms_record_deg: float  # the node's record: minus the chassis's yaw when it was recorded
    rms_stepper_deg: float  # the head stepper's state, other than the records'
    rms_residual_deg: float  # the error less the record and the stepper parts


def record_parts(uncorrected: list[dict]) -> dict[int, float]:
    """Each node's record part (degrees): the median magnetometer error of its visits without
    correction that sensed the angle (module docstring). A visit whose head stepper stood in
    another state than the records' is refused, since its error then holds a stepper part too."""
    by_node: dict[int, list[float]] = defaultdict(list)
    for r in (r for r in uncorrected if r["heading_sensed"]):
        if r["stepper_part_deg"] != 0.0:
            raise ValueError(f"visit {r['visit']} without correction read the magnetometer with the head at "
                             f"{r['head_steps']} steps: its error is not the node's record alone")
        by_node[int(r["node"])].append(r["magnetometer_error_deg"])
    return {node: statistics.median(errors) for node, errors in by_node.items()}


def parts_per_visit(uncorrected: list[dict], corrected: list[dict]) -> list[dict]:
    """The corrected visits that sensed the angle at a node with a record part: visit, node,
    head steps, the magnetometer's error and its record, stepper and residual parts (degrees)."""
    record = record_parts(uncorrected)
    out = []
    for r in corrected:
        node = int(r["node"])
        if not r["heading_sensed"] or node not in record:
            continue
        error, stepper = r["magnetometer_error_deg"], r["stepper_part_deg"]
        out.append({"visit": r["visit"], "node": node, "head_steps": r["head_steps"], "error_deg": error,
                    "record_deg": record[node], "stepper_deg": stepper,
                    "residual_deg": error - record[node] - stepper})
    return out


def _rms(values: list[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values))


def heading_parts(uncorrected: list[dict], corrected: list[dict]) -> HeadingParts | None:
    """The parts' root mean squares over a run's corrected visits.

    Parameters
    ----------
    uncorrected, corrected : list of dict
        The visits' rows without and with correction, as experiments/visits.py's
        ``truth_scorer`` writes them.

    Returns
    -------
    HeadingParts or None
        None where no corrected visit sensed the angle at a node also so visited without
        correction.
    """
    rows = parts_per_visit(uncorrected, corrected)
    if not rows:
        return None
    return HeadingParts(len(rows), *(_rms([r[key] for r in rows])
                                     for key in ("error_deg", "record_deg", "stepper_deg", "residual_deg")))


def heading_words(parts: HeadingParts) -> str:
    """One sentence for the report."""
    return (f"The magnetometer's heading error over {parts.visits} corrected visits, {parts.rms_error_deg:.2f} degrees "
            f"rms, is the nodes' records ({parts.rms_record_deg:.2f} rms, the chassis's yaw when each was made, frozen "
            f"into its stored field) and the head stepper's state ({parts.rms_stepper_deg:.2f} rms, the head turned to cancel the "
            f"estimate) to a residual of {parts.rms_residual_deg:.2f} degrees rms (experiments/heading.py).")


def heading_clause(g) -> str:
    """The parts as a clause of a navigation row's words (``g``: experiments/figures.py's
    FigureReader); empty where the figures have none (no corrected visit sensed the angle at a
    node also so visited without correction, or a summary older than the parts)."""
    if not g.has("heading.rms_error_deg"):
        return ""
    return (f"; with K = 0.5 the magnetometer's heading error, {g('heading.rms_error_deg'):.2f} degrees rms, is the "
            f"nodes' records ({g('heading.rms_record_deg'):.2f} rms) and the head stepper's state "
            f"({g('heading.rms_stepper_deg'):.2f} rms) to a residual of {g('heading.rms_residual_deg'):.2f}")


def plot_heading_parts(path, uncorrected: list[dict], corrected: list[dict], title: str) -> bool:
    """Per corrected visit: the magnetometer's error against the truth beside its record and
    stepper parts, and the head's step. False (nothing drawn) where no visit has a record part."""
    rows = parts_per_visit(uncorrected, corrected)
    if not rows:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    v = [r["visit"] for r in rows]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, height_ratios=(3, 1))
    top.plot(v, [r["error_deg"] for r in rows], "o-", ms=3, label="magnetometer's heading error (true)")
    top.plot(v, [r["record_deg"] for r in rows], "s--", ms=3, label="the node's record (minus the yaw at its making)")
    top.plot(v, [r["record_deg"] + r["stepper_deg"] for r in rows], "^:", ms=3,
             label="record + head stepper's state")
    top.set_ylabel("degrees")
    top.grid(alpha=0.3)
    top.legend(fontsize=7)
    bottom.step(v, [r["head_steps"] for r in rows], where="mid")
    bottom.set_ylabel("head steps")
    bottom.set_xlabel("visit")
    bottom.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True
