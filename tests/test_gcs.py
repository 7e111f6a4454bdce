"""The growing cell structure's steps on toy inputs, and the correlation measures on sequences
whose correlation is known."""

import numpy as np
import pytest

from navigation.gcs import (
    GCS, GCSParams, MemoryBank, ShiftRegister, autocovariance, biased_autocorrelation, correlation_coefficient,
    link_length_spread,
)


def triangle():
    return GCS.start([np.array([0.0, 0.0]), np.array([1.0, 0.0]), np.array([0.0, 1.0])], GCSParams(lam=10))


def test_adaptation_moves_the_winner_by_epsilon_b_and_neighbours_by_epsilon_n():
    g = triangle()
    g.present(np.array([0.2, 0.0]))  # winner: node 0
    assert g.vectors[0] == pytest.approx([0.06 * 0.2, 0.0])
    assert g.vectors[1] == pytest.approx([1.0 + 0.002 * (0.2 - 1.0), 0.0])
    assert g.tau[0] == pytest.approx(1.0 * 0.95)  # incremented, then decayed with the rest


def test_insertion_splits_the_longest_edge_of_the_busiest_node_and_keeps_triangles():
    g = triangle()
    for _ in range(9):
        g.present(np.array([0.05, 0.02]))  # node 0 wins every time
    before_nodes, before_tau = len(g.nodes()), sum(g.tau)
    far = max(g.neighbours(0), key=lambda j: np.linalg.norm(g.vectors[0] - g.vectors[j]))
    expected = 0.5 * (g.vectors[0] + g.vectors[far])
    r = g.insert()
    assert len(g.nodes()) == before_nodes + 1
    assert g.vectors[r] == pytest.approx(expected)  # the mean of q and its most distant neighbour
    assert set(g.neighbours(r)) == {0, 1, 2}  # q, f and the third node of their triangle
    assert (min(0, far), max(0, far)) not in g.edges
    assert len(g.triangles) == 2 and g.tau[r] > 0
    assert sum(g.tau) == pytest.approx(before_tau)  # counters redistributed, not made
    g.check()


def test_deletion_removes_a_node_that_receives_no_signal():
    g = GCS.start([np.array([0.0, 0.0]), np.array([1.0, 0.0]), np.array([0.0, 1.0])],
                  GCSParams(lam=50, deletion_fraction=0.05))
    rng = np.random.default_rng(0)
    for _ in range(2000):
        g.present(rng.uniform(0, 1, 2) * np.array([1.0, 0.3]))  # a thin strip: little signal up at y = 1
    assert 5 < len(g.nodes()) < len(g.vectors)  # grown, and some cells deleted
    g.check()
    assert all(g.vectors[i][1] < 0.9 for i in g.nodes())  # the cell up at (0, 1) has been drawn in or deleted


def test_correlation_measures_on_known_sequences():
    rng = np.random.default_rng(1)
    white = rng.normal(size=20000)
    assert abs(correlation_coefficient(white, 1)) < 0.03
    ar = np.zeros(20000)
    for t in range(1, len(ar)):
        ar[t] = 0.9 * ar[t - 1] + rng.normal()
    assert correlation_coefficient(ar, 1) == pytest.approx(0.9, abs=0.02)
    assert correlation_coefficient(ar, 5) == pytest.approx(0.9 ** 5, abs=0.05)
    const = np.full(100, 2.0)
    assert biased_autocorrelation(const, 10) == pytest.approx(4.0 * 90 / 100)  # biased: divided by N
    assert autocovariance(const, 3) == pytest.approx(0.0)


def test_remedies_break_the_sequential_correlation():
    rng = np.random.default_rng(2)
    walk = np.cumsum(rng.normal(size=5000) * 0.01)  # a slowly wandering signal: strongly correlated
    bank = MemoryBank(400, seed=3)
    presented = np.array([bank(np.array([v]))[0] for v in walk])
    raw_diff = np.std(np.diff(walk))
    bank_diff = np.std(np.diff(presented[500:]))
    assert bank_diff > 5 * raw_diff  # consecutive presentations now jump about the recent past
    reg = ShiftRegister(10, seed=4)
    shifted = np.array([reg(np.array([v]))[0] for v in walk])
    assert np.std(np.diff(shifted)) > raw_diff
    with pytest.raises(ValueError):
        MemoryBank(0)


def test_link_length_spread_measures_distortion():
    g = triangle()
    regular = link_length_spread(g)
    g.vectors[2] = np.array([0.0, 5.0])
    assert link_length_spread(g) > regular


def test_ch4_experiment_shows_the_robots_samples_correlated_and_the_memory_bank_helping(tmp_path):
    from experiments.runner import run_experiment

    m = run_experiment("ch4-gcs", tmp_path, quick=True, rerun=False, progress=False)
    robot, random_ = m.correlation["robot"], m.correlation["random"]
    for axis in ("x", "y", "d"):
        assert robot[axis].correlation_coefficient_lag1 > 0.9  # a moving robot's samples follow each other
        assert abs(random_[axis].correlation_coefficient_lag1) < 0.1
    d = m.distortion
    assert set(d) == {"random", "robot", "robot_shift_2", "robot_shift_10", "robot_memory_400"}
    assert d["robot_memory_400"]["500"].crossing_fraction <= d["robot"]["500"].crossing_fraction
    assert (tmp_path / "gcs.png").stat().st_size > 10_000
