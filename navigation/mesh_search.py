"""The exhaustive mesh search (§8.4, spec algorithms.md): it takes full control of the robot
until the environment is mapped, then hands control back.

Every link of every triangle has a candidate vertex: the apex of the equilateral triangle on
that link, on the side away from the triangle's third node, with a status: TRIANGLE_PRESENT,
OBJECT_IN_THE_WAY or POTENTIAL. The free-space test takes, from each of the link's two nodes,
the free range it saw towards the vertex (its readings, see free_range); the vertex is POTENTIAL
only if both exceed the spacing plus the clearance. The loop: choose the POTENTIAL vertex closest to the
robot, navigate through the map (A*) to the nearer of its link's nodes, drive to the vertex.
Arrival makes a node (with the ranges sensed there) and a triangle, whose two new links get
their candidates; a collision marks the vertex OBJECT_IN_THE_WAY and the robot goes back to the
node it left: the loop's own way of finding an object the ranges did not show (a wall inside the
long mode's 40 cm minimum range reads no echo, sensors.md), so a collision while mapping is no
failure of the search. A collision is counted once per contact, however many rounds the bumper
stays pressed while the wheels turn to back away. No POTENTIAL vertex left: the search is complete.

Two parameters only (§8.4): the spacing (the map's density) and the clearance (a margin chosen
from the positional error). How the free-space test reads a node's ranges (which beam
"overlays" the vertex, and whether a range runs from the transducer's face or the robot's
centre) is ``FreeSpaceReading``; its default is the reading adopted, its alternatives are
swept by benchmarks/mesh_search_readings.py. The search sees only its ranges, odometry and
collisions: the same code runs on the 2-D simulator and on the twin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from navigation.astar import NoRoute, astar
from navigation.behaviours import DriveDemand
from navigation.topomap import SENSORS, TopoMap, referred_ranges

TRIANGLE_PRESENT = "triangle present"
OBJECT_IN_THE_WAY = "object in the way"
POTENTIAL = "potential new vertex"

ARRIVAL_SPACINGS = 0.12  # CHOSEN: a node or vertex is reached within this fraction of the spacing
MERGE_SPACINGS = 0.5  # CHOSEN: where the search's arms meet, a node this close to a vertex is "there"
SLOW_SPACINGS = 0.5  # CHOSEN: the demand's power falls off within this fraction of the spacing...
MIN_POWER_FRACTION = 0.3  # ...to no less than this fraction of the maximum
SETTLE_ROUNDS = 4  # CHOSEN: rounds stood still on arrival before a node takes its readings ("firing the
# sensors on arrival", §8.4): EERUF rejects many readings on the move, and the last valid ones go stale
ESCAPE_ROUNDS = 3  # CHOSEN: rounds driven away from the nearest obstacle after a collision off the vertex leg
MAX_RANGE_M = 10.0  # the Polaroid's reach (twin/sensors/sonar.py): spacing + clearance must fit under it


class MeshSearchError(ValueError):
    """A spacing or clearance the search cannot work with."""


@dataclass
class Candidate:
    link: tuple[int, int]
    opposite: int  # the triangle's third node: the vertex lies on the other side of the link
    x_m: float
    y_m: float
    status: str


@dataclass
class Collision:
    """A collision (one contact): when, in which phase of the loop, and the vertex driven to
    (None off a vertex leg)."""

    time_s: float
    phase: str
    vertex: tuple[float, float] | None


@dataclass
class Meeting:
    """A candidate vertex found where a node already stood (where the search's arms meet): the
    candidate's link (a, b) is linked to that node, closing the triangle (a, b, node)."""

    time_s: float
    link: tuple[int, int]
    node: int


@dataclass
class MeshSearchLog:
    vertices_made: int = 0
    collisions: int = 0  # contacts: a round with a collision after one without
    bumps: list[Collision] = field(default_factory=list)
    meetings: list[Meeting] = field(default_factory=list)
    history: list[tuple[float, int, int]] = field(default_factory=list)  # (time, nodes, potential vertices)


def apex(topomap: TopoMap, a: int, b: int, opposite: int) -> tuple[float, float]:
    """The apex of the equilateral triangle on link a-b, on the side away from ``opposite``."""
    na, nb, nc = topomap.nodes[a], topomap.nodes[b], topomap.nodes[opposite]
    mx, my = (na.x_m + nb.x_m) / 2, (na.y_m + nb.y_m) / 2
    dx, dy = nb.x_m - na.x_m, nb.y_m - na.y_m
    length = math.hypot(dx, dy)
    px, py = -dy / length, dx / length
    if (nc.x_m - mx) * px + (nc.y_m - my) * py > 0:
        px, py = -px, -py
    h = length * math.sqrt(3) / 2
    return mx + h * px, my + h * py


BEAMS = ("polygon", "nearest", "flanking-min")  # which reading "overlays" the vertex (FreeSpaceReading.beam)
RANGE_ORIGINS = ("face", "centre")  # where a stored range is measured from (FreeSpaceReading.range_from)


@dataclass(frozen=True)
class FreeSpaceReading:
    """How §8.4's free-space test reads a node's ranges: the alternatives the thesis's text
    allows (issue 25 item 3; the sweep is benchmarks/mesh_search_readings.py).

    ``beam``: which reading is "the range reading whose beam overlays the candidate vertex"
    (the lattice's vertices lie at multiples of 60 degrees, the sensors' axes at 45): "polygon",
    the line through the two flanking readings' ends, met along the vertex's bearing; "nearest",
    the one sensor whose axis is nearest the bearing; "flanking-min", the smaller of the two
    flanking readings. ``range_from``: "face", a reading as the module gives it, from the
    transducer's face, compared with the vertex's distance from the node plus the clearance; or
    "centre", the reading plus ``face_m`` (the face's distance from the robot's centre), the
    surface's distance from the node's centre. ``face_m``: the transducers' faces from the
    robot's centre (the twin: ``RobotConstants.sonar_face_m``; the 2-D simulator: its robot's
    radius, its ranges running from the point robot to the walls grown by the radius).

    The default, "polygon" from the "face", is the reading adopted (issue 25 item 3). From the
    face, because §8.4's "if the error bound stays below the clearance, navigation is collision
    free" holds only so: a node then stands the clearance plus the face's 19.4 cm (about the
    robot's 20 cm radius) from a surface its test beam saw, as the thesis's own simulator's
    ranges run to walls grown by the radius (Ch 3); from the centre a node may stand 5 cm from a
    wall, inside the robot (the sweep: nodes 15 cm from a surface, 8-20 collisions round the
    circle). The polygon, because the text names one beam and only two of the lattice's six
    bearings lie on a sensor's axis (0 and 180 degrees, where all three readings are that
    beam's); the other four lie 15 degrees off one axis and 30 off the next, outside both main
    lobes (the piston's first null at 12.6 degrees, twin/sensors/sonar.py), so the text leaves
    the reading there open and the polygon takes both flanking beams as the geometry between them
    allows. The flanking minimum stops the search at its start round the circle (5 nodes); the
    nearest beam maps the circle as the polygon does (18 nodes against 20, no arm meeting either)
    but leaves the rectangle's search unfinished at 300 s. The sweep's table: navigation/README.md.
    """

    beam: str = "polygon"
    range_from: str = "face"
    face_m: float = 0.0

    def __post_init__(self) -> None:
        if self.beam not in BEAMS:
            raise MeshSearchError(f"unknown free-space beam {self.beam!r}: use one of {', '.join(BEAMS)}")
        if self.range_from not in RANGE_ORIGINS:
            raise MeshSearchError(f"unknown range origin {self.range_from!r}: use one of {', '.join(RANGE_ORIGINS)}")
        if not (self.face_m >= 0 and math.isfinite(self.face_m)):
            raise MeshSearchError(f"the transducers' face distance must be zero or more, got {self.face_m}")

    @property
    def offset_m(self) -> float:
        """What a stored reading needs added to be a distance from the node's centre."""
        return self.face_m if self.range_from == "centre" else 0.0


ADOPTED = FreeSpaceReading()


def free_range(topomap: TopoMap, node: int, x: float, y: float, origin: tuple[float, float] | None = None,
               reading: FreeSpaceReading = ADOPTED) -> float:
    """How far the node saw free space in the bearing of (x, y) from ``origin``, where its
    readings were taken (default the node itself; the start triangle's three nodes all hold the
    readings taken at its centre, spec algorithms.md), read as ``reading`` says
    (FreeSpaceReading): along a sensor's axis its stored reading; between two sensors the polygon
    through the two readings' ends (adopted: eight beams of about 25 degrees leave gaps, and the
    lattice's vertices lie at 60 degrees where the sensors are 45 apart), the nearer axis's
    reading or the smaller of the two."""
    n = topomap.nodes[node]
    ox, oy = origin if origin is not None else (n.x_m, n.y_m)
    bearing = math.atan2(y - oy, x - ox) % (2 * math.pi)
    step = 2 * math.pi / SENSORS
    k = int(bearing // step) % SENSORS
    k1 = (k + 1) % SENSORS
    ra, rb = n.ranges_m[k] + reading.offset_m, n.ranges_m[k1] + reading.offset_m
    if reading.beam == "nearest":
        return ra if bearing - k * step <= step / 2 else rb
    if reading.beam == "flanking-min":
        return min(ra, rb)
    ax, ay = ra * math.cos(k * step), ra * math.sin(k * step)
    bx, by = rb * math.cos(k1 * step), rb * math.sin(k1 * step)
    ux, uy = math.cos(bearing), math.sin(bearing)
    denominator = ux * (by - ay) - uy * (bx - ax)
    if abs(denominator) < 1e-12:
        return min(ra, rb)
    return (ax * by - ay * bx) / denominator


def free_space(topomap: TopoMap, a: int, b: int, x: float, y: float, clearance_m: float,
               origins: dict[int, tuple[float, float]] | None = None, reading: FreeSpaceReading = ADOPTED) -> bool:
    """Both nodes saw free space towards the vertex beyond its distance (the spacing, from a
    node's own readings) plus the clearance."""
    origins = origins or {}
    for n in (a, b):
        node = topomap.nodes[n]
        ox, oy = origins.get(n, (node.x_m, node.y_m))
        if free_range(topomap, n, x, y, (ox, oy), reading) <= math.hypot(x - ox, y - oy) + clearance_m:
            return False
    return True


class MeshSearch:
    """The search as the robot's behaviour: ``step`` once per sensing round gives the demand."""

    def __init__(self, spacing_m: float, clearance_m: float, arena: str | None = None,
                 reading: FreeSpaceReading = ADOPTED):
        if not (spacing_m > 0 and math.isfinite(spacing_m)):
            raise MeshSearchError(f"the spacing must be a positive distance, got {spacing_m}")
        if not (clearance_m >= 0 and math.isfinite(clearance_m)):
            raise MeshSearchError(f"the clearance must be zero or more, got {clearance_m}")
        if spacing_m + clearance_m >= MAX_RANGE_M:
            raise MeshSearchError(f"spacing + clearance ({spacing_m + clearance_m:.2f} m) must be under the sonar's "
                                  f"reach ({MAX_RANGE_M:.1f} m): no vertex could ever pass the free-space test")
        self.spacing = spacing_m
        self.clearance = clearance_m
        self.reading = reading
        self.map = TopoMap(delta_m=spacing_m, epsilon=0.0, arena=arena)
        self.candidates: dict[tuple[int, int, int], Candidate] = {}
        self.target: Candidate | None = None
        self.route: list[int] = []
        self.previous: int | None = None  # the node the robot left for the vertex
        self.phase = "choose"  # survey | choose | route | vertex | retreat | done
        self._node_ranges: list[float] = []  # this round's readings for a node's record (step)
        self._pending: list[tuple[int, int, int]] = []  # triangles closed where arms met, awaiting candidates
        self.log = MeshSearchLog()
        self.time_s = 0.0
        self.escape = 0
        self.escape_direction = 0.0
        self.settle = 0
        self.pressed = False  # last round's collision: a held bumper is the same contact
        self.origins: dict[int, tuple[float, float]] = {}  # where each node's readings were taken
        self.field: list[float] | None = None  # the last magnetic field read (odometric frame), if any

    # ------------------------------------------------------------------ the map

    @property
    def complete(self) -> bool:
        return self.phase == "done"

    def potential(self) -> list[Candidate]:
        return [c for c in self.candidates.values() if c.status == POTENTIAL]

    def _add_candidates(self, triangle: tuple[int, int, int]) -> None:
        a, b, c = triangle
        for link, opposite in (((a, b), c), ((b, c), a), ((a, c), b)):
            key = (*sorted(link), opposite)
            if key in self.candidates:
                continue
            x, y = apex(self.map, *key[:2], opposite)
            self.candidates[key] = Candidate(tuple(sorted(link)), opposite, x, y, self._status(key[0], key[1], x, y))

    def _status(self, a: int, b: int, x: float, y: float) -> str:
        for t in self.map.triangles:
            if a in t and b in t:
                third = next(n for n in t if n not in (a, b))
                if self.map.nodes[third].distance_to(x, y) < MERGE_SPACINGS * self.spacing:
                    return TRIANGLE_PRESENT
        near = [n for n in self.map.nodes.values() if n.id not in (a, b)
                and n.distance_to(x, y) < MERGE_SPACINGS * self.spacing]
        if near:  # the arms of the search meet: close the triangle on the node already there
            d = min(near, key=lambda n: n.distance_to(x, y)).id
            self.map.link(a, d)
            self.map.link(b, d)
            triangle = tuple(sorted((a, b, d)))
            if triangle not in self.map.triangles:
                self.map.triangles.add(triangle)
                self._pending.append(triangle)
                self.log.meetings.append(Meeting(self.time_s, (a, b), d))
            return TRIANGLE_PRESENT
        if free_space(self.map, a, b, x, y, self.clearance, self.origins, self.reading):
            return POTENTIAL
        return OBJECT_IN_THE_WAY

    def _refresh(self) -> None:
        """Re-test the potential vertices (a node or triangle made since may be there now) and
        give the triangles closed meanwhile their candidates."""
        for key, c in list(self.candidates.items()):
            if c.status == POTENTIAL:
                c.status = self._status(key[0], key[1], c.x_m, c.y_m)
        while self._pending:
            self._add_candidates(self._pending.pop())

    # ------------------------------------------------------------------- acting

    def step(self, time_s: float, x: float, y: float, ranges: list[float], collided: bool = False,
             power: float = 1.0, field_oe: list[float] | None = None,
             node_ranges: list[float] | None = None) -> DriveDemand:
        """One round at the estimated position (x, y) with the current ranges (head at 0) and,
        where the robot reads one, the magnetic field in the odometric frame (stored at nodes).
        ``node_ranges``: this round's own readings, for a node's record (default ``ranges``): a
        node's readings are those fired on it at rest (§8.4), not values carried from elsewhere."""
        self.time_s = time_s
        self.field = field_oe
        self._node_ranges = ranges if node_ranges is None else node_ranges
        if not self.map.nodes:
            self.map.start(x, y, list(ranges), field_oe)
            self.origins = {n: (x, y) for n in self.map.nodes}
            self.route, self.phase = sorted(self.map.nodes), "survey"  # stand on each start node first
            self._add_candidates(next(iter(self.map.triangles)))
            self.previous = self.map.current = self.map.nearest(x, y)
        if collided and not self.pressed:
            self.log.collisions += 1
            vertex = (self.target.x_m, self.target.y_m) if self.phase == "vertex" else None
            self.log.bumps.append(Collision(time_s, self.phase, vertex))
        self.pressed = collided
        if collided:
            self.settle = 0
            if self.phase == "vertex":
                self.target.status = OBJECT_IN_THE_WAY
                self.phase, self.target = "retreat", None
            # back off, away from the nearest reading, before making for the node again
            k = min(range(SENSORS), key=lambda i: ranges[i])
            self.escape, self.escape_direction = ESCAPE_ROUNDS, 2 * math.pi * k / SENSORS + math.pi
        if self.escape > 0 and self.phase != "done":
            self.escape -= 1
            return DriveDemand(self.escape_direction, power * MIN_POWER_FRACTION)
        if self.phase == "survey":
            demand = self._follow_route(x, y, ranges, power)
            if self.phase == "survey":
                return demand
        if self.phase == "choose":
            self._choose(x, y)
        if self.phase == "route":
            return self._follow_route(x, y, ranges, power)
        if self.phase == "vertex":
            return self._to_vertex(x, y, ranges, power)
        if self.phase == "retreat":
            node = self.map.nodes[self.previous]
            if node.distance_to(x, y) < ARRIVAL_SPACINGS * self.spacing:
                self.map.current = self.previous
                self.phase = "choose"
                return DriveDemand(0.0, 0.0)
            return self._towards(x, y, node.x_m, node.y_m, power)
        return DriveDemand(0.0, 0.0)

    def _choose(self, x: float, y: float) -> None:
        self._refresh()
        options = self.potential()
        self.log.history.append((self.time_s, len(self.map.nodes), len(options)))
        if not options:
            self.phase = "done"
            return
        self.target = min(options, key=lambda c: (math.hypot(c.x_m - x, c.y_m - y), c.link))
        a, b = self.target.link
        entry = min((a, b), key=lambda n: self.map.nodes[n].distance_to(x, y))
        here = self.map.nearest(x, y)
        try:
            self.route = astar(self.map, here, entry)
        except NoRoute:
            self.route = [entry]  # the map's links came apart: go straight to it (it is in view)
        self.phase = "route"

    def _follow_route(self, x: float, y: float, ranges: list[float], power: float) -> DriveDemand:
        while self.route and self.map.nodes[self.route[0]].distance_to(x, y) < ARRIVAL_SPACINGS * self.spacing:
            if self._needs_readings(self.route[0]):
                self.settle += 1
                if self.settle <= SETTLE_ROUNDS:
                    return DriveDemand(0.0, 0.0)
                self.settle = 0
                self._record_at(self.route[0], x, y, self._node_ranges)
            self.previous = self.map.current = self.route.pop(0)
        if not self.route:
            if self.target is None:  # the survey of the start triangle is done
                self.phase = "choose"
                return DriveDemand(0.0, 0.0)
            self.phase = "vertex"
            return self._towards(x, y, self.target.x_m, self.target.y_m, power)
        node = self.map.nodes[self.route[0]]
        return self._towards(x, y, node.x_m, node.y_m, power)

    def _to_vertex(self, x: float, y: float, ranges: list[float], power: float) -> DriveDemand:
        t = self.target
        if self.settle == 0 and math.hypot(t.x_m - x, t.y_m - y) >= ARRIVAL_SPACINGS * self.spacing:
            return self._towards(x, y, t.x_m, t.y_m, power)
        self.settle += 1
        if self.settle <= SETTLE_ROUNDS:
            return DriveDemand(0.0, 0.0)
        self.settle = 0
        # arrival: a new node at the vertex with the ranges sensed here referred to it, and its
        # triangle
        new = self.map.add_node(t.x_m, t.y_m, referred_ranges(self._node_ranges, x - t.x_m, y - t.y_m), self.field)
        self.origins[new] = (t.x_m, t.y_m)
        a, b = t.link
        self.map.link(a, new)
        self.map.link(b, new)
        triangle = tuple(sorted((a, b, new)))
        self.map.triangles.add(triangle)
        self.map.nodes[new].visits += 1
        t.status = TRIANGLE_PRESENT
        self._add_candidates(triangle)
        while self._pending:
            self._add_candidates(self._pending.pop())
        self.log.vertices_made += 1
        self.previous = self.map.current = new
        self.target = None
        self.phase = "choose"
        return DriveDemand(0.0, 0.0)

    def _needs_readings(self, node: int) -> bool:
        n = self.map.nodes[node]
        ox, oy = self.origins.get(node, (n.x_m, n.y_m))
        return math.hypot(ox - n.x_m, oy - n.y_m) > ARRIVAL_SPACINGS * self.spacing

    def _record_at(self, node: int, x: float, y: float, ranges: list[float]) -> None:
        """The start triangle's nodes hold the readings taken at its centre; the search first
        stands on each and records the node's own (CHOSEN: the odometric correction compares a
        node's readings with those sensed on it, and the centre's are a node's circumradius,
        29 cm at 50 cm spacing, off)."""
        self.map.record(node, x, y, ranges, self.field)
        n = self.map.nodes[node]
        self.origins[node] = (n.x_m, n.y_m)

    def _towards(self, x: float, y: float, tx: float, ty: float, power: float) -> DriveDemand:
        d = math.hypot(tx - x, ty - y)
        scale = max(MIN_POWER_FRACTION, min(1.0, d / (SLOW_SPACINGS * self.spacing)))
        return DriveDemand(math.atan2(ty - y, tx - x), power * scale)
