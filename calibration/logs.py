"""A user's own robot logs: the CSV format, its reader (a malformed log is one line naming the
file, the line and the field), the twin's replay of a log, and the fit of the drive's unknowns
to a folder of them (`twin calibrate --from-logs DIR`).

One file per run (``*.csv``), UTF-8::

    # protocol: position-step        (or open-loop)
    # floor: tile                    (a floor of model/arenas.py: tile, carpet, ...)
    # case: 1                        (position-step only: the drive filter's case, 1, 2 or 3)
    time_s,command,drive_counts,steer_counts,supply_v
    0.000,0,0,0,12.02
    0.010,1058,0,0,12.01
    ...

``time_s`` from the run's start, increasing, at most MAX_SAMPLE_GAP_S apart; ``command``: the
drive's commanded position in encoder counts from the start (position-step, the HCTL-1100 in
Position Control, §7.2a) or its motor command, -128..127 of full PWM (open-loop, the chip's motor
command port, §7.2); ``drive_counts`` and ``steer_counts``: the drive's and the steering's
encoder counts from the start; ``supply_v``: the supply voltage. The twin replays each run with
its header's floor and case and the run's mean supply voltage, and the fit compares the drive's
counts (the steering's are read and checked; these protocols do not turn the wheels, so they
do not determine the floor's spin coefficient, which keeps its committed value).

What logs determine (tests/test_logs.py): two open-loop runs, at full and at part PWM, give F_c,
K and R back within intervals of well under 1%; the breakaway ratio shows only in a run's first
counts, and the fit says it is not determined rather than draw an interval the residual's jumps
would make up. A position-step run is read and fitted like the others, but where the loop comes
to rest jumps with the unknowns, so it makes the least squares rugged: record open-loop runs.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from calibration.identify import Fit, least_squares, with_values
from calibration.targets import DRIVE_UNKNOWNS
from controllers.hctl1100 import Reg
from model.arenas import FLOOR_TYPES
from model.params import RobotParams
from twin.runtime import Twin, TwinConfig

COLUMNS = ("time_s", "command", "drive_counts", "steer_counts", "supply_v")
PROTOCOLS = ("position-step", "open-loop")
CASES = ("1", "2", "3")
SETTLE_S = 0.2  # the twin at rest before a run's first sample (as the step experiment does)
MAX_SAMPLE_GAP_S = 0.1
MOTOR_COMMAND_ZERO = 0x80  # the chip's motor command port: 0x80 + command, 0x80 = no drive
# The counts are whole, so the residual is a staircase in the unknowns: difference steps of 3%
# (calibration/identify.py) span many stairs on the way; a refinement with finer steps, more
# iterations and a finer stop than the scalar targets' reaches the noise floor the intervals are
# drawn at.
LOG_RELATIVE_STEP = 0.03
LOG_ITERATIONS = 20
LOG_XTOL = 1e-6


class LogError(ValueError):
    """A malformed log: ``FILE:LINE: field: why``, one line."""


@dataclass(frozen=True)
class RobotLog:
    """One recorded run."""

    path: Path
    protocol: str
    floor: str
    case: str
    time_s: np.ndarray
    command: np.ndarray
    drive_counts: np.ndarray
    steer_counts: np.ndarray
    supply_v: np.ndarray


def _number(path: Path, line: int, field: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise LogError(f"{path}:{line}: {field}: not a number: {text!r}") from None
    if not math.isfinite(value):
        raise LogError(f"{path}:{line}: {field}: not a finite number: {text!r}")
    return value


def read_log(path: Path) -> RobotLog:
    """Read and check one log (module docstring); LogError names the file, the line and the field."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as error:
        raise LogError(f"{path}:0: file: cannot read it: {error}") from None
    header: dict[str, tuple[int, str]] = {}
    k = 0
    while k < len(lines) and lines[k].lstrip().startswith("#"):
        key, sep, value = lines[k].lstrip()[1:].partition(":")
        if sep:
            header[key.strip().lower()] = (k + 1, value.strip())
        k += 1
    for key in ("protocol", "floor"):
        if key not in header:
            raise LogError(f"{path}:1: {key}: missing: the header needs a '# {key}: ...' line")
    line, protocol = header["protocol"]
    if protocol not in PROTOCOLS:
        raise LogError(f"{path}:{line}: protocol: {protocol!r} is not one of {', '.join(PROTOCOLS)}")
    line, floor = header["floor"]
    if floor not in FLOOR_TYPES:
        raise LogError(f"{path}:{line}: floor: {floor!r} is not one of {', '.join(FLOOR_TYPES)}")
    line, case = header.get("case", (1, "1" if protocol == "position-step" else ""))
    if protocol == "position-step" and case not in CASES:
        raise LogError(f"{path}:{line}: case: {case!r} is not one of {', '.join(CASES)}")
    if k >= len(lines) or tuple(c.strip() for c in lines[k].split(",")) != COLUMNS:
        raise LogError(f"{path}:{k + 1}: columns: the column line must be {','.join(COLUMNS)}")
    rows = []
    for number, row in enumerate(csv.reader(lines[k + 1:]), start=k + 2):
        if not row or not "".join(row).strip():
            continue
        if len(row) != len(COLUMNS):
            raise LogError(f"{path}:{number}: columns: {len(row)} fields, the format has {len(COLUMNS)}")
        values = [_number(path, number, field, text.strip()) for field, text in zip(COLUMNS, row)]
        if rows and not 0 < values[0] - rows[-1][1][0] <= MAX_SAMPLE_GAP_S:
            raise LogError(f"{path}:{number}: time_s: {values[0]:g} does not follow {rows[-1][1][0]:g} "
                           f"by more than 0 and at most {MAX_SAMPLE_GAP_S:g} s")
        if protocol == "open-loop" and not -128 <= values[1] <= 127:
            raise LogError(f"{path}:{number}: command: {values[1]:g} is outside the motor command's -128..127")
        if not 0 < values[4] < 40:
            raise LogError(f"{path}:{number}: supply_v: {values[4]:g} V is not a supply voltage")
        rows.append((number, values))
    if len(rows) < 10:
        raise LogError(f"{path}:{k + 2}: rows: {len(rows)} samples, a run needs at least 10")
    data = np.array([values for _, values in rows])
    return RobotLog(path, protocol, floor, case, *(data[:, j] for j in range(len(COLUMNS))))


def read_logs(folder: Path) -> list[RobotLog]:
    """Every ``*.csv`` of ``folder``, in name order (LogError if there is none)."""
    if not folder.is_dir():
        raise LogError(f"{folder}:0: folder: not a folder of logs")
    paths = sorted(folder.glob("*.csv"))
    if not paths:
        raise LogError(f"{folder}:0: folder: no *.csv logs in it")
    return [read_log(p) for p in paths]


def replay(params: RobotParams, protocol: str, floor: str, case: str, time_s: np.ndarray, command: np.ndarray,
           supply_v: float) -> tuple[np.ndarray, np.ndarray]:
    """The twin (its chips in the loop) driven by a log's commands, at the log's times: its drive
    and steering encoder counts from the start, as the chips read them."""
    params = params.with_changes(drive={"supply_voltage_v": float(supply_v)})
    twin = Twin(TwinConfig(floor=floor, drive_case=case or "2"), params)
    twin.run_for(SETTLE_S)
    drive0, steer0 = twin.hardware.drive_chip.actual_position, twin.hardware.steer_chip.actual_position
    if protocol == "open-loop":
        twin.hardware.drive.idle()
    times, drive, steer = [], [], []
    t0 = twin.time_s

    def record(t: float) -> None:
        times.append(t - t0)
        drive.append(twin.hardware.drive_chip.actual_position - drive0)
        steer.append(twin.hardware.steer_chip.actual_position - steer0)

    twin.experimenter.every(twin.chip_period_s, record, "logs.replay", phase_s=twin.time_s)
    changes = np.nonzero(np.diff(command, prepend=np.nan))[0]
    for j, i in enumerate(changes):
        value = int(round(command[i]))
        if protocol == "open-loop":
            twin.hardware.drive_chip.write(Reg.MOTOR_COMMAND, (MOTOR_COMMAND_ZERO + value) & 0xFF)
        else:
            twin.hardware.drive.move_to(drive0 + value)
        until = time_s[changes[j + 1]] if j + 1 < len(changes) else time_s[-1] + twin.chip_period_s
        twin.run_for(max(0.0, until - (twin.time_s - t0)))
    at = np.clip(np.searchsorted(np.asarray(times), time_s, side="right") - 1, 0, len(times) - 1)
    return np.asarray(drive, float)[at], np.asarray(steer, float)[at]


def log_residuals(logs: list[RobotLog], params: RobotParams, values: dict[str, float]) -> np.ndarray:
    """The twin's drive counts less the logs', every sample of every run."""
    trial = with_values(params, values)
    return np.concatenate([replay(trial, log.protocol, log.floor, log.case, log.time_s, log.command,
                                  float(np.mean(log.supply_v)))[0] - log.drive_counts for log in logs])


def fit_logs(logs: list[RobotLog], params: RobotParams, start: dict[str, float] | None = None) -> Fit:
    """The drive's unknowns (DRIVE_UNKNOWNS) fitted to the logs on `mujoco.sysid` (central
    differences of LOG_RELATIVE_STEP), the intervals from ``calculate_intervals`` (the noise
    estimated from the residuals: many samples, four unknowns); an unknown the residual is not
    smooth in gets none (identify.least_squares)."""
    return least_squares(DRIVE_UNKNOWNS, partial(log_residuals, logs, params), ("drive counts",), start,
                         max_iterations=LOG_ITERATIONS, noise="estimated", relative_step=LOG_RELATIVE_STEP,
                         smoothness_check=True, xtol=LOG_XTOL, central=True)


def write_log(path: Path, protocol: str, floor: str, case: str, time_s: np.ndarray, command: np.ndarray,
              drive_counts: np.ndarray, steer_counts: np.ndarray, supply_v: np.ndarray) -> None:
    """Write a log in the format above (the twin's own logs for tests and examples)."""
    lines = [f"# protocol: {protocol}", f"# floor: {floor}"] + ([f"# case: {case}"] if case else [])
    lines.append(",".join(COLUMNS))
    for row in zip(time_s, command, drive_counts, steer_counts, supply_v):
        lines.append(f"{row[0]:.4f},{int(row[1])},{int(row[2])},{int(row[3])},{row[4]:.3f}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def record_log(path: Path, params: RobotParams, protocol: str, floor: str, case: str, time_s: np.ndarray,
               command: np.ndarray, supply_v: float, noise_counts: float, rng: np.random.Generator) -> None:
    """A log made by the twin at ``params``: its counts plus Gaussian noise of ``noise_counts``
    (rounded to whole counts), the supply with 0.02 V of noise."""
    drive, steer = replay(params, protocol, floor, case, time_s, command, supply_v)
    noisy = np.round(drive + rng.normal(0.0, noise_counts, len(drive)))
    write_log(path, protocol, floor, case, time_s, command, noisy, steer,
              supply_v + rng.normal(0.0, 0.02, len(time_s)))
