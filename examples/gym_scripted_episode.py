"""One episode of the Gymnasium environment under a scripted policy (a slow lawn-mower sweep of
the rectangle for the exploring task), recorded to Rerun: the robot, its sonar and the chips'
signals from the twin, with the reward and the coverage beside them.

    python examples/gym_scripted_episode.py [--out episode.rrd] [--seconds 30]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import gymnasium
import numpy as np
import rerun as rr

import envs.gym  # noqa: F401  (registers SynchroDrive/*)
from twin.recording import Recorder

LEG_S = 6.0  # CHOSEN: each leg of the sweep, before the wheels turn a quarter


def scripted(time_s: float, observation: dict) -> np.ndarray:
    """Legs along +x and -x with quarter turns between: back off after a bump."""
    if observation["bumpers"].any():
        return np.array([-0.1, 0.0, 0.0], dtype=np.float32)
    leg = int(time_s // LEG_S)
    direction = (0.0, math.pi / 2, math.pi, math.pi / 2)[leg % 4]
    return np.array([0.12, direction, 0.0], dtype=np.float32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="episode.rrd")
    parser.add_argument("--seconds", type=float, default=30.0)
    args = parser.parse_args()
    env = gymnasium.make("SynchroDrive/Explore-v0", render_mode="rgb_array")
    observation, info = env.reset(seed=0)
    recorder = Recorder(env.unwrapped.twin, Path(args.out), recording_id="gym-scripted-episode")
    total = 0.0
    try:
        while info["time_s"] < args.seconds:
            observation, reward, terminated, truncated, info = env.step(scripted(info["time_s"], observation))
            total += reward
            recorder.rec.set_time("sim_time", duration=info["time_s"])
            recorder.rec.log("/episode/return", rr.Scalars(total))
            if terminated or truncated:
                break
        frame = env.render()
    finally:
        recorder.close()
        env.close()
    print(f"{info['time_s']:.1f} s simulated, return {total:.3f}, {frame.shape[1]}x{frame.shape[0]} frame; "
          f"recording {args.out}")


if __name__ == "__main__":
    main()
