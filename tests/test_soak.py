"""Soak (issue 18, slow): one simulated hour of the twin with the sonar firing and the host
running its interrupts and rounds while the robot drives back and forth; its resident memory
stays flat, within 5% of what it was after the first simulated minute.

    bash scripts/test.sh -m slow tests/test_soak.py
"""

import os

import pytest

from twin.runtime import Twin, TwinConfig

SIMULATED_S = 3600.0
MINUTE_S = 60.0
GROWTH_ALLOWED = 0.05


def resident_bytes() -> int:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="reads /proc (Linux)")
def test_an_hour_of_the_twin_keeps_its_memory_flat():
    twin = Twin(TwinConfig(arena="rectangle", drive_case="3", start_pose=(-0.5, 0.0, 0.0)))
    twin.hardware.sensing.start(None)
    counts = round(0.8 * twin.params.odometry.counts_per_m)
    samples = []
    leg = 0
    while twin.time_s < SIMULATED_S:
        if not twin.hardware.drive.read_status().profile_running:
            leg += 1
            target = counts if leg % 2 else 0  # back and forth along x, 0.8 m
            twin.hardware.drive.trapezoidal_move(target, 4, 5)
        twin.run_for(MINUTE_S / 6)
        if twin.time_s >= MINUTE_S * (len(samples) + 1):
            samples.append(resident_bytes())
    assert twin.hardware.sensing.rounds_done > 0.9 * SIMULATED_S / twin.config.eeruf.period_s
    assert twin.robot.odometry.distance_m > 100.0
    first = samples[0]
    assert max(samples[1:]) <= (1 + GROWTH_ALLOWED) * first, [round(s / 2**20, 1) for s in samples]
