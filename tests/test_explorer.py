"""Exploration, the switch to navigation and stuck handling, on the 2-D simulator."""

from navigation.explorer import Explorer
from navigation.topomap import Node, TopoMap
from simulator2d.environment import GridEnvironment
from simulator2d.simulator import Demand, Simulator2D

import numpy as np


def room(size_cells=32, cell=0.125, block=True):
    grid = np.zeros((size_cells, size_cells), dtype=bool)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = True
    if block:
        grid[13:19, 13:19] = True
    return GridEnvironment(grid, cell_m=cell, robot_radius_m=0.2)


def run(sim: Simulator2D, explorer: Explorer, rounds: int, power: float = 0.25):
    reading = sim.sense()
    for _ in range(rounds):
        demand = explorer.step(reading.time_s, reading.x_m, reading.y_m, reading.ranges_m, power=power)
        reading = sim.act(Demand(demand.direction_rad, demand.power))
    return reading


def test_exploration_grows_the_map_then_navigation_visits_least_visited_nodes():
    sim = Simulator2D(room(), (0.8, 0.8), seed=1)
    explorer = Explorer(TopoMap(delta_m=0.5), coverage_to_navigate=0.6, seed=2)
    run(sim, explorer, 1200)
    m = explorer.map
    assert len(m.nodes) >= 8
    assert explorer.coverage > 0.6
    assert ("navigate" in [mode for _, mode in explorer.log.switches])
    assert explorer.log.goals_reached >= 3
    visits = [n.visits for n in m.nodes.values()]
    assert min(visits) >= 1  # navigation spreads the visits


def test_a_link_across_an_object_is_removed_when_the_robot_sticks_on_it():
    env = room(block=False)
    wall_x = 2.0
    col = int(wall_x / env.cell_m)
    env.occupied[:, col] = True  # a wall across the room from top to bottom...
    env.occupied[-7:-1, col] = False  # ...with a gap at the bottom (y from 0.125 to 0.875 m)
    env.__post_init__()
    m = TopoMap(delta_m=0.5)
    # a map with an illegal link straight through the wall, and a legal way round by the gap
    positions = {0: (1.2, 2.0), 1: (2.8, 2.0), 2: (1.2, 0.5), 3: (2.8, 0.5)}
    for n, (x, y) in positions.items():
        m.nodes[n] = Node(n, x, y, [1.0] * 8, visits=1)
    for a, b in [(0, 1), (0, 2), (2, 3), (1, 3)]:
        m.link(a, b)
    m.nodes[0].visits = 5  # start there; node 1 is the least visited: the goal
    m.current = 0
    sim = Simulator2D(env, (1.2, 2.0), seed=0)
    explorer = Explorer(m, coverage_to_navigate=0.0, seed=3)
    explorer.mode = "navigate"
    explorer.vectors = {n: (0.0, 0.0) for n in m.nodes}
    explorer.coverage = 1.0
    reading = sim.sense()
    for _ in range(400):
        d = explorer.step(reading.time_s, reading.x_m + 1.2, reading.y_m + 2.0, [None] * 8, power=0.25)
        reading = sim.act(Demand(d.direction_rad, d.power))
        if (0, 1) not in m.links and sim.x > wall_x:
            break
    assert (0, 1) in explorer.log.removed_links  # stuck on the wall: the link is removed
    assert (0, 1) not in m.links
    assert sim.x > wall_x  # and the robot went round by the gap
