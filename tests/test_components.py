"""A sensor is one class and one configuration entry (issue 28): examples/add_a_sensor.py's rate
gyro on the sonar head is added through ``TwinConfig.extra_components`` without editing ``Twin``,
samples at its interval within its noise, publishes on the bus and is in the Rerun recording
with no code of the recorder's own; adding it changes nothing else in a run."""

from __future__ import annotations

import functools
import re
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from twin.components import Assembly, Component
from twin.recording import Recorder
from twin.runtime import Twin, TwinConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
try:
    from add_a_sensor import NOISE_RAD_S, PERIOD_S, HeadRateGyro  # the example a user reads (examples/)
finally:
    sys.path.pop(0)

HEAD_STEPS = 40  # 30 degrees at the host's 100 steps/s
RUN_S = 0.8


def _gyro_twin(tmp_path=None):
    """A twin with the gyro (its one configuration entry), its head turned HEAD_STEPS steps while
    sensing runs; each sample with the time and the truth at it: the head's world angle and its
    rate from the physics."""
    gyro = functools.partial(HeadRateGyro, period_s=PERIOD_S, noise_rad_s=NOISE_RAD_S)
    twin = Twin(TwinConfig(arena="rectangle-circle", extra_components=(gyro,)))
    recorder = Recorder(twin, tmp_path / "recording.rrd", "gyro") if tmp_path is not None else None
    truth = twin.experimenter.truth
    chassis_z, head = int(truth.model.joint("root").dofadr[0]) + 5, int(truth.model.joint("head").dofadr[0])
    samples = []
    twin.experimenter.bus["head_gyro"].subscribe(lambda rate: samples.append(
        (twin.time_s, rate, truth.head_world_angle, truth.data.qvel[chassis_z] + truth.data.qvel[head])))
    ranges = _run(twin)
    if recorder is not None:
        recorder.close()
    return twin, np.array(samples), ranges


def _run(twin: Twin) -> list:
    """Sense, turn the head HEAD_STEPS steps and run RUN_S; the rounds' ranges."""
    rounds = []
    twin.hardware.sensing.rounds.subscribe(lambda r: rounds.append(r.ranges_m))
    twin.hardware.sensing.start(None)
    twin.robot.step_head(HEAD_STEPS)
    twin.run_for(RUN_S)
    return rounds


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("gyro")
    twin, samples, _ = _gyro_twin(path)
    reader = RrdReader(path / "recording.rrd")
    return twin, samples, reader.stream().to_chunks(), reader.stream(store=reader.blueprints()[0]).to_chunks()


def test_the_added_sensor_samples_at_its_interval(recorded):
    _, samples, _, _ = recorded
    times = samples[:, 0]
    assert len(times) == int(RUN_S / PERIOD_S) + 1
    np.testing.assert_allclose(times, PERIOD_S * np.arange(len(times)), atol=1e-12)


def test_the_added_sensor_reads_the_heads_turn_within_its_noise(recorded):
    _, samples, _, _ = recorded
    times, rate, angle, true_rate = samples.T
    turned = angle[-1] - angle[0]
    assert turned == pytest.approx(np.radians(HEAD_STEPS * 0.75), abs=0.02)  # the head did turn
    # the readings integrate to the head's turn (the noise's share: NOISE_RAD_S PERIOD_S sqrt(n), 1e-3 rad)
    assert np.sum(0.5 * (rate[1:] + rate[:-1]) * np.diff(times)) == pytest.approx(turned, abs=4e-3)
    error = rate - true_rate
    assert np.std(error) == pytest.approx(NOISE_RAD_S, rel=0.25)
    assert abs(np.mean(error)) < 4 * NOISE_RAD_S / np.sqrt(len(error))


def test_the_added_sensor_is_in_the_recording_without_a_line_of_the_recorders(recorded):
    _, samples, chunks, _ = recorded
    rows = []
    for chunk in chunks:
        if chunk.entity_path == "/signals/head_gyro/rate_rad_s" and not chunk.is_static:
            batch = chunk.to_record_batch()
            rows += zip(batch.column("sim_time").cast(pa.int64()).to_pylist(), batch.column("Scalars:scalars").to_pylist())
    rows.sort()
    assert len(rows) == len(samples)
    np.testing.assert_allclose([t / 1e9 for t, _ in rows], samples[:, 0], atol=1e-9)
    np.testing.assert_array_equal([v[0] for _, v in rows], samples[:, 1])


def test_the_recording_opens_with_a_view_of_the_added_sensor(recorded):
    *_, blueprint = recorded
    origins = [origin for chunk in blueprint if "ViewBlueprint:space_origin" in chunk.to_record_batch().schema.names
               for origin in chunk.to_record_batch().column("ViewBlueprint:space_origin").to_pylist()]
    assert ["/signals/head_gyro"] in origins and ["/signals/drive"] in origins


def test_adding_the_sensor_changes_nothing_else():
    with_gyro, _, gyro_ranges = _gyro_twin()
    twin = Twin(TwinConfig(arena="rectangle-circle"))
    ranges = _run(twin)
    np.testing.assert_array_equal(with_gyro.experimenter.truth.data.qpos, twin.experimenter.truth.data.qpos)
    assert len(ranges) >= 2 and gyro_ranges == ranges


def test_the_same_seed_gives_the_same_noise():
    _, first, _ = _gyro_twin()
    _, again, _ = _gyro_twin()
    np.testing.assert_array_equal(first[:, 1], again[:, 1])


class _Nameless(Component):
    pass


class _Greedy(Component):
    name = "greedy"

    def bind(self, assembly: Assembly) -> None:
        assembly.every(self, "poll", 0.01, lambda t: None)  # not in its `schedules`


@pytest.mark.parametrize("extra, message", [
    ((lambda: object(),), "must give a twin.components.Component"),
    ((_Nameless,), "has no name"),
    ((HeadRateGyro, HeadRateGyro), "already has a component called 'head_gyro'"),
    ((_Greedy,), "schedules 'poll' but declares only ()"),
])
def test_a_wrong_component_is_refused_in_one_line(extra, message):
    with pytest.raises((TypeError, ValueError), match=re.escape(message)):
        Twin(TwinConfig(extra_components=extra))


def test_extra_components_must_be_a_tuple_of_factories():
    with pytest.raises(ValueError, match="extra_components must be a tuple"):
        TwinConfig(extra_components=[HeadRateGyro])
    with pytest.raises(ValueError, match="extra_components must be a tuple"):
        TwinConfig(extra_components=(HeadRateGyro(),))


def test_a_periodic_sensor_that_says_not_what_it_samples_cannot_be_made():
    """`sample` is the one hook a PeriodicSensor must have: without it the class is refused as it
    is made, not at its first sample in the middle of a run."""
    from twin.components import PeriodicSensor
    from twin.events import Topic

    class Mute(PeriodicSensor):
        pass

    with pytest.raises(TypeError, match="abstract method 'sample'|abstract methods? .*sample"):
        Mute("mute", Topic("mute", ("x",), "nothing"), 0.01)
