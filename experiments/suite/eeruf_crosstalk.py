"""§7.3b, Fig 7.8: EERUF crosstalk tests. Sensors 1 and 2 off the robot, pointing the same way,
0.5 m apart, at a sheet of card 2 m away (model/sonar_rig.py), fired at their wait times only:
a) both at the target; b) a card directs sensor 1's pulses onto sensor 2; c) the pulses kept
apart. Then on the robot in the cardboard rectangle: the rejection rate standing still (the
baseline) and driving towards a wall at four speeds, with and without the velocity compensation;
against the distance measured (the readings binned by range); and against the period (250 ms as
on the robot, 200 ms, shorter), moving in the cardboard room and standing in it and in the same
room painted (smooth walls: a reverberant room, where the echoes that come back after a second
reflection, from the corners, reach sensors that are listening for their own).
"""

from __future__ import annotations

from dataclasses import dataclass

import dataclasses

import mujoco
import numpy as np

from experiments.context import ExperimentContext
from experiments.figures import Comparison, pct
from experiments.registry import SUITE
from model.arenas import ARENAS, PAINTED, rectangle_walls
from model.params import DEFAULT_PARAMS
from model.scene import load_scene
from model.sonar_rig import TESTS, crosstalk_rig
from twin.runtime import Twin, TwinConfig, floor_of
from twin.scheduler import Scheduler
from twin.sensors.eeruf import EERUF, EERUFParams
from twin.sensors.sonar import SonarArray

ROBOT_PERIOD_S = 0.25  # §7.3: the robot's compromise
PERIODS_S = (0.25, 0.2, 0.15, 0.1)
SPEED_REG = 2  # integral velocity 2 counts/sample = 9.2 cm/s (the mapping runs used 8.5 cm/s, §8.3)
SPEED_REGS = (0, 1, 2, 3, 4)  # standing (the baseline), then 4.6, 9.2, 13.8, 18.5 cm/s
RANGE_BINS_M = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0)  # the readings by the distance they measured
STANDING_POSE = (-0.3, 0.2, 0.3)  # CHOSEN: off centre, turned so that no wall faces a sensor square on
STANDING_PERIODS = 40  # sensing periods per standing run
ROOMS = ("cardboard", "painted")


def run_rig(test: str, rounds: int, seed: int = 0, period_s: float = ROBOT_PERIOD_S, lags: bool = False) -> list:
    """EERUF sensing rounds of sensors 1 and 2 on the crosstalk rig (static: no physics steps),
    fired by the twin's own compiled firing path (EERUF.fire_due, the inner loop's ``fire_due``)
    at each step before the step's events, as the twin's loop fires them."""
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
        eeruf.fire_due((scheduler.steps + 0.5) * scheduler.timestep_s)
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
class SpeedRejection:
    speed_m_s: float
    rejection_uncompensated: float | None
    rejection_compensated: float | None


@dataclass
class RangeRejection:
    """The compensated run at SPEED_REG: readings between two ranges and the fraction rejected."""

    from_m: float
    to_m: float
    readings: int
    rejection: float | None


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
    by_speed: dict[str, SpeedRejection]  # by the velocity register (counts per sample; "0": standing)
    by_range: list[RangeRejection]
    standing_by_period: dict[str, dict[str, float | None]]  # room -> period (ms) -> rejection, standing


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


def moving_rejection(context: ExperimentContext, period_s: float, compensate: bool, seconds: float,
                     speed_reg: int = SPEED_REG) -> float | None:
    return fraction_rejected(moving_readings(context, period_s, compensate, seconds, speed_reg))


def moving_readings(context: ExperimentContext, period_s: float, compensate: bool, seconds: float,
                    speed_reg: int = SPEED_REG) -> list[tuple[float, bool]]:
    """Every reading judged (its range, whether EERUF accepted it) while the robot drives towards
    the rectangle's wall at ``speed_reg`` counts per sample (0: standing)."""
    config = TwinConfig(arena="rectangle", floor="tile", start_pose=(-0.6, 0.0, 0.0),
                        eeruf=EERUFParams(period_s=period_s, compensate_velocity=compensate))
    twin = Twin(context.configure(config), context.params)  # not recorded: the rig and the moving runs
    rounds = []
    twin.hardware.sensing.rounds.subscribe(rounds.append)
    if speed_reg:
        twin.hardware.drive.set_integral_velocity(speed_reg, acceleration_reg=32)
    twin.run_for(0.8)
    twin.hardware.sensing.start(None)
    twin.run_for(seconds)
    return judged_readings(rounds)


def room(surface: str):
    """The §8 rectangle, its walls as lined (cardboard) or painted, the robot at STANDING_POSE."""
    base = ARENAS["rectangle"]
    walls = base.walls if surface == "cardboard" else rectangle_walls(surface=PAINTED)
    return dataclasses.replace(base, name=f"rectangle-{surface}", walls=walls, start_pose=STANDING_POSE)


def standing_rejection(context: ExperimentContext, surface: str, period_s: float) -> float | None:
    """The fraction of readings EERUF rejects, the robot standing in ``room(surface)``."""
    config = context.configure(TwinConfig(arena="rectangle", floor="tile",
                                          eeruf=EERUFParams(period_s=period_s)))
    twin = Twin(config, context.params, scene=load_scene(room(surface), floor_of(config), context.params))
    rounds = []
    twin.hardware.sensing.rounds.subscribe(rounds.append)
    twin.hardware.sensing.start(None)
    twin.run_for(STANDING_PERIODS * period_s)
    return fraction_rejected(judged_readings(rounds))


def judged_readings(rounds: list) -> list[tuple[float, bool]]:
    """Every reading of the rounds EERUF judged (the first two only fill its history): its range
    and whether it was accepted."""
    return [(float(x), bool(v)) for r in rounds[2:] for v, x in zip(r.valid, r.ranges_m) if x is not None]


def fraction_rejected(judged: list[tuple[float, bool]]) -> float | None:
    return float(1 - np.mean([ok for _, ok in judged])) if judged else None


def by_range(judged: list[tuple[float, bool]]) -> list[RangeRejection]:
    out = []
    for lo, hi in zip(RANGE_BINS_M[:-1], RANGE_BINS_M[1:]):
        inside = [(x, ok) for x, ok in judged if lo <= x < hi]
        out.append(RangeRejection(lo, hi, len(inside), fraction_rejected(inside)))
    return out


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
             + ".", "", "Standing, by period (the sound followed through a second reflection):", "",
             "| room | " + " | ".join(f"{int(ms)} ms" for ms in next(iter(r.standing_by_period.values())))
             + " |", "| --- |" + " --- |" * len(next(iter(r.standing_by_period.values())))]
    rows += [f"| {name} | " + " | ".join(_pct(v) for v in periods.values()) + " |"
             for name, periods in r.standing_by_period.items()]
    rows += ["", "The thesis found shorter periods raise rejections (late echoes reverberating round the room). In the "
             "twin the sound goes on after its first reflection and is heard after a second: in the painted room the "
             "corners return it, and a shorter period puts those late echoes inside other sensors' listening; in the "
             "cardboard room a wall scatters diffusely, so the twice-scattered echo is far below the threshold even at "
             "the receiver's highest gain, and no period raises the rejections: the twin's lined room is quieter than "
             "the thesis's was. Third and later reflections are not followed.", "",
             "| speed | rejected without compensation | with it |", "| --- | --- | --- |"]
    rows += [f"| {100 * v.speed_m_s:.1f} cm/s{' (standing: the baseline)' if v.speed_m_s == 0 else ''} | "
             f"{_pct(v.rejection_uncompensated)} | {_pct(v.rejection_compensated)} |" for v in r.by_speed.values()]
    rows += ["", f"By the distance measured (compensated, {100 * mv.speed_m_s:.1f} cm/s):", "",
             "| range read | readings | rejected |", "| --- | --- | --- |"]
    rows += [f"| {b.from_m:g} to {b.to_m:g} m | {b.readings} | {_pct(b.rejection)} |" for b in r.by_range]
    rows += ["", "The thesis: rejection grows with the robot's speed (compensation cuts it substantially, though it "
             "stays a little above the stationary rate) and with the distance measured (the rising gain picks up "
             "residual echoes bouncing round the room); the twin's rows above are its predictions.", "",
             "![eeruf](eeruf-crosstalk/eeruf_crosstalk.png)"]
    return rows


COMPARISONS = (
    Comparison("7.3b crosstalk tests a, b, c", "crosstalk rejected",
               lambda g: "sensor 2 rejected " + ", ".join(f"{k}: {pct(g(f'{k}.2.rejected_fraction'))}" for k in "abc")),
    Comparison("7.3b moving, without / with compensation", "compensation cuts rejections; a little above standing",
               lambda g: "standing " + pct(g("by_speed.0.rejection_compensated")) + "; "
                         + ", ".join(f"{100 * g(f'by_speed.{reg}.speed_m_s'):.0f} cm/s "
                                     f"{pct(g(f'by_speed.{reg}.rejection_uncompensated'))} / "
                                     f"{pct(g(f'by_speed.{reg}.rejection_compensated'))}" for reg in "1234")),
    Comparison("7.3b standing, 250 ms / 100 ms period", "shorter periods raise rejections (late echoes round the room)",
               lambda g: "lined room " + " / ".join(pct(g(f"standing_by_period.cardboard.{ms}")) for ms in ("250", "100"))
                         + ", painted room " + " / ".join(pct(g(f"standing_by_period.painted.{ms}")) for ms in ("250", "100"))
                         + ": second reflections off diffuse cardboard are too weak to be heard (**differs**)"),
)


@SUITE.add("eeruf-crosstalk", chapter=7, place="7.3b", title="§7.3b EERUF crosstalk tests (Fig 7.8)",
           summary="§7.3b Fig 7.8: crosstalk tests a, b, c; rejection of a moving robot",
           full={"rounds": 20, "seconds": 6.0, "periods_s": PERIODS_S, "speed_regs": SPEED_REGS},
           quick={"rounds": 6, "seconds": 2.0, "periods_s": (0.25, 0.1), "speed_regs": (0, 2)}, report=section,
           comparisons=COMPARISONS)
def run(context: ExperimentContext, rounds: int, seconds: float, periods_s: tuple[float, ...],
        speed_regs: tuple[int, ...]) -> EERUFCrosstalkResult:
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
    def speed_of(reg: int) -> float:
        return reg / context.params.odometry.counts_per_m / context.params.controller.chip_period_s

    runs = {(reg, compensate): moving_readings(context, ROBOT_PERIOD_S, compensate, seconds, reg)
            for reg in speed_regs for compensate in (False, True)}
    if (SPEED_REG, True) not in runs:
        runs.update({(SPEED_REG, c): moving_readings(context, ROBOT_PERIOD_S, c, seconds) for c in (False, True)})
    moving = MovingRejection(ROBOT_PERIOD_S, speed_of(SPEED_REG), fraction_rejected(runs[(SPEED_REG, False)]),
                             fraction_rejected(runs[(SPEED_REG, True)]))
    speeds = {str(reg): SpeedRejection(speed_of(reg), fraction_rejected(runs[(reg, False)]),
                                       fraction_rejected(runs[(reg, True)])) for reg in sorted(speed_regs)}
    by_period = [PeriodRejection(p, moving_rejection(context, p, True, seconds)) for p in periods_s]
    standing = {surface: {f"{round(1000 * p)}": standing_rejection(context, surface, p) for p in periods_s}
                for surface in ROOMS}
    result = EERUFCrosstalkResult(**out, moving=moving, moving_by_period=by_period, by_speed=speeds,
                                  by_range=by_range(runs[(SPEED_REG, True)]), standing_by_period=standing)
    _plot(context.out_dir / "eeruf_crosstalk.png", result)
    return result


def _plot(path, result) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(17, 3.8))
    for ax, test in zip(axes, TESTS):
        for sensor in ("1", "2"):
            values = [np.nan if v is None else v for v in getattr(result, test)[sensor].readings_m]
            ax.plot(values, "o-", label=f"sensor {sensor}")
        ax.set_title(f"rig test {test}")
        ax.set_xlabel("round")
    axes[0].set_ylabel("reading (m)")
    axes[0].legend(fontsize=8)
    speeds = [100 * v.speed_m_s for v in result.by_speed.values()]
    for key, label in (("rejection_uncompensated", "without compensation"), ("rejection_compensated", "with it")):
        values = [np.nan if getattr(v, key) is None else 100 * getattr(v, key) for v in result.by_speed.values()]
        axes[3].plot(speeds, values, "o-", label=label)
    axes[3].set_xlabel("robot speed (cm/s)")
    axes[3].set_ylabel("readings rejected (%)")
    axes[3].set_title("on the robot, by speed")
    axes[3].legend(fontsize=8)
    fig.suptitle("EERUF crosstalk tests (compare Fig 7.8) and rejection on the moving robot (§7.3b)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
