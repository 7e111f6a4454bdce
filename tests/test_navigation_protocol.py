"""The experimenter's rule for the Chapter 8 navigation runs (experiments/visits.py)."""

from types import SimpleNamespace

from experiments.visits import STALL_S, run_navigation


class _Clock:
    """A twin that only keeps time: run_until steps a second at a time."""

    def __init__(self, robot=None, visit_every_s: float | None = None):
        self.time_s, self.robot, self.every = 0.0, robot, visit_every_s

    def run_until(self, done, limit_s: float) -> bool:
        while self.time_s < limit_s:
            self.time_s += 1.0
            if self.every and self.time_s % self.every == 0:
                self.robot.visits.append(SimpleNamespace(time_s=self.time_s))
            if done():
                return True
        return False


def _robot(collisions: int = 0):
    return SimpleNamespace(visits=[], done=False, collisions=collisions)


def test_a_robot_that_makes_no_visit_is_stopped_after_the_stall_time():
    robot = _robot()
    twin = _Clock(robot)
    assert run_navigation(twin, robot, correcting=True, limit_s=3600.0) == "stalled"
    assert STALL_S < twin.time_s <= STALL_S + 1


def test_a_robot_that_keeps_visiting_runs_to_the_time_limit_and_a_bump_ends_an_uncorrected_run():
    robot = _robot()
    assert run_navigation(_Clock(robot, visit_every_s=10.0), robot, correcting=True, limit_s=1000.0) == "time limit"
    bumped = _robot(collisions=1)
    assert run_navigation(_Clock(bumped), bumped, correcting=False, limit_s=1000.0) == "collision"
    assert run_navigation(_Clock(bumped), bumped, correcting=True, limit_s=1000.0) == "stalled"  # bumps go on
