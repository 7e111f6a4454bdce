"""The frame's heading change per steering change (experiments/suite/steering_drift.py, issue 24
item 4): with the tyres' spin resistance at their contact patches a steering move on the carpet
turns the frame back against the steering, by hundredths of a degree (the tyres' grip holds it);
with it on the steering shafts, inside the robot, by next to nothing."""

from experiments.registry import SUITE
from experiments.runner import run_experiment


def test_steering_on_the_carpet_turns_the_frame_back_a_little_where_the_shafts_cannot(tmp_path):
    """Quick run, 60 degrees and back, case 2 (measured: -0.056 and +0.063 degrees with the
    patches, 0.001 degrees per degree steered; on the shafts at most 0.002 degrees a move)."""
    r = run_experiment("steering-drift", tmp_path, quick=True, rerun=False, progress=False)
    patch, shafts = r.series["carpet, case 2"], r.series["carpet, case 2, shafts"]
    assert (patch.spin_resistance, shafts.spin_resistance) == ("patch", "shafts")
    for m in patch.moves + shafts.moves:
        assert m.settled and abs(abs(m.turned_deg) - 60.0) < 0.5
    assert all(m.heading_change_deg * m.command_deg < 0 for m in patch.moves)  # the reaction turns the frame back
    assert 0.02 < min(abs(m.heading_change_deg) for m in patch.moves) and patch.max_abs_heading_change_deg < 0.3
    assert patch.heading_per_steering_deg_per_deg > 10 * shafts.heading_per_steering_deg_per_deg
    assert shafts.max_abs_heading_change_deg < 0.01
    assert (tmp_path / "steering_drift.png").stat().st_size > 10_000
    text = "\n".join(SUITE["steering-drift"].section(r))
    assert "steering-drift/steering_drift.png" in text and "On the carpet (case 2)" in text
