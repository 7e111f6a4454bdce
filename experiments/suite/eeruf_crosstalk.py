"""§7.3b, Fig 7.8: EERUF crosstalk tests. Sensors 1 and 2 off the robot, pointing the same way,
0.5 m apart, at a sheet of card 2 m away (model/sonar_rig.py), fired at their wait times only:
a) both at the target; b) a card directs sensor 1's pulses onto sensor 2; c) the pulses kept
apart. Then on the robot, moving towards a wall: the rejection rate with and without the
velocity compensation, and against the period (250 ms as on the robot, 200 ms, shorter).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from experiments.context import ExperimentContext
from experiments.registry import SUITE
from model.params import DEFAULT_PARAMS
from model.sonar_rig import TESTS, crosstalk_rig
from twin.runtime import Twin, TwinConfig
from twin.scheduler import Scheduler
from twin.sensors.eeruf import EERUF, EERUFParams
from twin.sensors.sonar import SonarArray

ROBOT_PERIOD_S = 0.25  # §7.3: the robot's compromise
PERIODS_S = (0.25, 0.2, 0.15, 0.1)
SPEED_REG = 2  # integral velocity 2 counts/sample = 9.2 cm/s (the mapping runs used 8.5 cm/s, §8.3)


def run_rig(test: str, rounds: int, seed: int = 0, period_s: float = ROBOT_PERIOD_S, lags: bool = False) -> list:
    """EERUF sensing rounds of sensors 1 and 2 on the crosstalk rig (static: no physics steps)."""
    model = crosstalk_rig(test)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    sonar = SonarArray(model, seed=seed, site_names=("sonar_1", "sonar_2"))
    scheduler = Scheduler(DEFAULT_PARAMS.simulation.timestep_s)
    out = []
    eeruf = EERUF(scheduler, sonar, lambda: data, EERUFParams(period_s=period_s, lags=lags, sensors=(0, 1)),
                  lambda: (0.0, 0.0), lambda s: 0.0, out.append)
    eeruf.start(rounds)
    while eeruf.running or len(out) < rounds:
        scheduler.run_due()
        scheduler.advance()
        if scheduler.time_s > 10 + rounds * period_s:
            raise RuntimeError("the sensing run did not finish")
    return out


@dataclass
class RigSensor:
    """One sensor in one rig test: readings judged, the fraction EERUF rejected, the accepted mean."""

    readings: int
    rejected_fraction: float | None
    accepted_mean_m: float | None
    readings_m: list[float | None]


@dataclass
class MovingRejection:
    period_s: float
    speed_m_s: float
    rejection_uncompensated: float | None
    rejection_compensated: float | None


@dataclass
class PeriodRejection:
    period_s: float
    rejection_compensated: float | None


@dataclass
class EERUFCrosstalkResult:
    a: dict[str, RigSensor]
    b: dict[str, RigSensor]
    c: dict[str, RigSensor]
    moving: MovingRejection
    moving_by_period: list[PeriodRejection]


def rig_test(test: str, rounds: int, seed: int) -> dict[str, RigSensor]:
    out = run_rig(test, rounds, seed)
    result = {}
    for sensor in (0, 1):
        judged = [(r.ranges_m[sensor], r.valid[sensor]) for r in out[1:] if r.ranges_m[sensor] is not None]
        accepted = [x for x, ok in judged if ok]
        result[str(sensor + 1)] = RigSensor(
            len(judged), float(1 - np.mean([ok for _, ok in judged])) if judged else None,
            float(np.mean(accepted)) if accepted else None,
            [None if r.ranges_m[sensor] is None else float(r.ranges_m[sensor]) for r in out])
    return result


def moving_rejection(context: ExperimentContext, period_s: float, compensate: bool, seconds: float) -> float | None:
    config = TwinConfig(arena="rectangle", floor="tile", seed=context.seed, start_pose=(-0.6, 0.0, 0.0),
                        eeruf=EERUFParams(period_s=period_s, compensate_velocity=compensate))
    twin = Twin(context.configure(config), context.params)  # not recorded: the rig and the moving runs
    rounds = []
    twin.round_listeners.append(rounds.append)
    twin.drive.set_integral_velocity(SPEED_REG, acceleration_reg=32)
    twin.run_for(0.8)
    twin.eeruf.start(None)
    twin.run_for(seconds)
    judged = [v for r in rounds[2:] for v, x in zip(r.valid, r.ranges_m) if x is not None]
    return float(1 - np.mean(judged)) if judged else None


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.0f}%"


def section(r: EERUFCrosstalkResult) -> list[str]:
    rows = ["| test | sensor | readings | rejected | accepted mean |", "| --- | --- | --- | --- | --- |"]
    for test in TESTS:
        for sensor, v in getattr(r, test).items():
            mean = "-" if v.accepted_mean_m is None else f"{v.accepted_mean_m:.3f} m"
            rows.append(f"| {test} | {sensor} | {v.readings} | {_pct(v.rejected_fraction)} | {mean} |")
    mv = r.moving
    rows += ["", f"Moving at {mv.speed_m_s:.3f} m/s with a {mv.period_s:.2f} s period: "
             f"{_pct(mv.rejection_uncompensated)} rejected without velocity compensation, "
             f"{_pct(mv.rejection_compensated)} with it. By period (compensated): "
             + ", ".join(f"{p.period_s:.2f} s: {_pct(p.rejection_compensated)}" for p in r.moving_by_period)
             + ". The thesis found shorter periods raise rejections (late echoes reverberating round the room); the "
             "twin follows one bounce only, so it shows no such rise: a known gap.", "",
             "![eeruf](eeruf-crosstalk/eeruf_crosstalk.png)"]
    return rows


@SUITE.add("eeruf-crosstalk", chapter=7, place="7.3b", title="§7.3b EERUF crosstalk tests (Fig 7.8)",
           summary="§7.3b Fig 7.8: crosstalk tests a, b, c; rejection of a moving robot",
           full={"rounds": 20, "seconds": 6.0, "periods_s": PERIODS_S},
           quick={"rounds": 6, "seconds": 2.0, "periods_s": PERIODS_S[:2]}, report=section)
def run(context: ExperimentContext, rounds: int, seconds: float, periods_s: tuple[float, ...]) -> EERUFCrosstalkResult:
    import rerun as rr

    out = {test: rig_test(test, rounds, context.seed) for test in TESTS}
    rec = context.recording()
    if rec is not None:
        for test in TESTS:
            for sensor in ("1", "2"):
                for k, value in enumerate(out[test][sensor].readings_m):
                    rec.set_time("round", sequence=k)
                    if value is not None:
                        rec.log(f"/rig/{test}/sensor_{sensor}", rr.Scalars(value))
    moving = MovingRejection(ROBOT_PERIOD_S,
                             SPEED_REG / context.params.odometry.counts_per_m / context.params.controller.chip_period_s,
                             moving_rejection(context, ROBOT_PERIOD_S, False, seconds),
                             moving_rejection(context, ROBOT_PERIOD_S, True, seconds))
    by_period = [PeriodRejection(p, moving_rejection(context, p, True, seconds)) for p in periods_s]
    result = EERUFCrosstalkResult(**out, moving=moving, moving_by_period=by_period)
    _plot(context.out_dir / "eeruf_crosstalk.png", result)
    return result


def _plot(path, result) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
    for ax, test in zip(axes, TESTS):
        for sensor in ("1", "2"):
            values = [np.nan if v is None else v for v in getattr(result, test)[sensor].readings_m]
            ax.plot(values, "o-", label=f"sensor {sensor}")
        ax.set_title(f"test {test}")
        ax.set_xlabel("round")
    axes[0].set_ylabel("reading (m)")
    axes[0].legend(fontsize=8)
    fig.suptitle("EERUF crosstalk tests on the rig (compare Fig 7.8)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
