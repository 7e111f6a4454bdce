"""Drive a 0.6 m square in the rectangle with the Python API, in SI units, and compare what the
robot believes (its odometry) with the ground truth at each corner.

    python examples/drive_a_square.py [--side 0.6] [--record square.rrd]
"""

from __future__ import annotations

import argparse
import math

from twin.api import SynchroDrive


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--side", type=float, default=0.6, help="side of the square (m)")
    parser.add_argument("--record", default=None, help="write a Rerun recording (.rrd) here")
    args = parser.parse_args()
    with SynchroDrive(arena="rectangle", seed=0, start_pose=(-0.4, -0.4, 0.0), record=args.record) as robot:
        start = robot.truth().xy_m
        for corner in range(4):
            robot.steer(corner * math.pi / 2)  # synchro-drive: the wheels turn, the chassis does not
            speed, _ = robot.drive(args.side, speed_m_s=0.2)
            robot.run(0.3)
            s, t = robot.sensors(), robot.truth()
            x, y = t.xy_m[0] - start[0], t.xy_m[1] - start[1]
            print(f"corner {corner + 1}: odometry ({s.odometry_m[0]:+.3f}, {s.odometry_m[1]:+.3f}) m, "
                  f"truth ({x:+.3f}, {y:+.3f}) m, profile speed {speed:.3f} m/s, t = {robot.time_s:.1f} s")
        field = robot.read_magnetometer()
        print(f"sonar (m): {', '.join('-' if r != r else f'{r:.2f}' for r in robot.sensors().ranges_m)}; "
              f"field along the head's axes {field[0]:+.3f}, {field[1]:+.3f} Oe")


if __name__ == "__main__":
    main()
