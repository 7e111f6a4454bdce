"""The mapping behaviours on the robot (§8.3, §8.4): behaviour-based exploration (avoid plus
coverage, the same explorer as on the 2-D simulator) and the exhaustive mesh search, each the
host's behaviour hook driving the chips (navigation/onboard/behaviour.py)."""

from __future__ import annotations

from dataclasses import replace

from navigation.behaviours import DriveDemand, Gains
from navigation.explorer import Explorer
from navigation.mesh_search import ADOPTED, FreeSpaceReading, MeshSearch
from navigation.onboard.behaviour import BACK_OFF_ROUNDS, ChipBehaviour, away_from_bumper
from navigation.topomap import TopoMap, snapshot

# CHOSEN weights; §8.3: avoid plus coverage, no wander. The avoid gain goes with the sonar mode:
# avoid sums 1/r repulsions, and the short mode reads walls from 8 cm where the long mode stops
# at 40 cm (§7.3), so its repulsion near a wall is up to five times the long mode's. At 0.25 in
# the short mode the robot turned back and forth in the 63 cm passages between the object and
# the walls (4 nodes in 240 s); at 0.1 it goes round the object. At 0.1 in the long mode it
# hits the walls it cannot see inside 40 cm (64 bumps in 240 s against none at 0.25).
AVOID_GAIN = {"long": 0.25, "short": 0.1}
# CHOSEN (the spec gives no value): each sample moves the nearest node's data a tenth of the way
# to what is sensed, referred to the node's position (TopoMap.refer_to_node): the nodes are the
# odometric correction's references later (experiments/suite/behaviour_navigation.py), and raw readings from
# anywhere in a 40 cm cell would pull a node's data to its cell's average, 10-20 cm off the node
# (measured on the twin), as would the start triangle's nodes holding the start's own readings.
EPSILON = 0.1
# CHOSEN, a departure from §3.4 kept on purpose: the demand drives at full power whatever the fused
# vector's length (the spec's power factor). Measured on the twin with the length as the power:
# the drive register resolves §8.3's 8.5 cm/s in 2 counts, so a sum under 0.75 drives at half
# speed, and the stuck rule (navigation/explorer.py: 16 rounds within a quarter of delta) then
# takes a robot crossing the rectangle at half speed for stuck; the rectangle's seed 0 made 4
# nodes in 240 s against 12. A power factor wants a stuck rule on velocity first.
FULL_POWER = 1.0


class BehaviourMapper(ChipBehaviour):
    """The host's behaviour hook: the shared explorer (navigation/explorer.py, the
    same code as on the 2-D simulator) in exploration only, plus the robot's collision handling
    (back away from the bumper hit); its demand sets the steering chip's position and the drive
    chip's integral velocity at §8.3's 8.5 cm/s (navigation/onboard/behaviour.py)."""

    def __init__(self, robot, delta_m: float, arena: str, seed: int = 0, gains: Gains | None = None):
        """``gains`` default to §8.3's: avoid (by the sonar mode) plus coverage, no wander."""
        super().__init__(robot)
        topomap = TopoMap(delta_m=delta_m, epsilon=EPSILON, arena=arena, refer_to_node=True)  # arena: the room's name
        if gains is None:
            gains = Gains(wander=0.0, avoid=AVOID_GAIN[robot.constants.sonar_mode], coverage=1.0)
        self.explorer = Explorer(topomap, gains, navigate=False, seed=seed)
        self.back_off = 0
        self.direction = 0.0
        self.history: list[dict] = []
        self.snapshots: list[tuple[float, list, list]] = []  # the map at each new node, for the recording

    @property
    def map(self) -> TopoMap:
        return self.explorer.map

    @property
    def vectors(self) -> dict:
        return self.explorer.vectors

    @property
    def coverage(self) -> float:
        return self.explorer.coverage

    def demand(self, sv, ranges: list[float], collided: bool) -> DriveDemand:
        # the ranges are what a node stores; the field in the chassis frame is the odometric
        # frame's: the mapping never turns theta
        demand = self.explorer.step(sv.time_s, sv.x_m, sv.y_m, ranges, sv.valid, sv.sensor_heading_rad,
                                    field_oe=self.field.latest, echoed=list(self.ranges.echoed))
        if collided:
            self.direction, self.back_off = away_from_bumper(sv), BACK_OFF_ROUNDS
        elif self.back_off > 0:
            self.back_off -= 1
        elif demand.power > 0:
            self.direction = demand.direction_rad
        self.history.append({"t": sv.time_s, "nodes": len(self.map.nodes), "coverage": self.coverage})
        if not self.snapshots or len(self.map.nodes) != len(self.snapshots[-1][1]):
            self.snapshots.append(snapshot(sv.time_s, self.map))
        return DriveDemand(self.direction, FULL_POWER)


class SearchBehaviour(ChipBehaviour):
    """The exhaustive mesh search (navigation/mesh_search.py) in full control: its demand through the chips."""

    def __init__(self, robot, spacing_m: float, clearance_m: float, arena: str, reading: FreeSpaceReading = ADOPTED):
        """``reading``: how the free-space test reads the ranges (its ``face_m`` is set here, from
        where the robot's transducers stand)."""
        super().__init__(robot)
        reading = replace(reading, face_m=robot.constants.sonar_face_m)
        self.search = MeshSearch(spacing_m, clearance_m, arena=arena, reading=reading)  # arena: the room's name
        self.snapshots: list[tuple[float, list, list]] = []

    def demand(self, sv, ranges, collided):
        # the field in the chassis frame is the odometric frame's: the mapping never turns theta.
        # A node records what its own round fired (at rest): an echo EERUF accepted, or the
        # module's reach where no echo came; only a rejected reading keeps the carried value
        reach = self.robot.constants.sonar_reach_m
        fired = [reach if r is None else r if ok else carried
                 for r, ok, carried in zip(sv.ranges_m, sv.valid, ranges)]
        d = self.search.step(sv.time_s, sv.x_m, sv.y_m, ranges, collided, field_oe=self.field.latest,
                             node_ranges=fired)
        if not self.snapshots or len(self.search.map.nodes) != len(self.snapshots[-1][1]):
            self.snapshots.append(snapshot(sv.time_s, self.search.map))  # for the recording
        return d
