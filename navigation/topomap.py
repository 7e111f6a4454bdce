"""The extrapolative topological map (Ch 5, spec algorithms.md): nodes linked into a mesh of
triangles, grown from the robot's own samples (its odometric position and sensor vector).

* Start: three nodes on an equilateral triangle centred on the robot's start (CHOSEN: side
  delta), linked, holding the sensor values seen at the start; none of them has a record of
  its own yet (below): a survey stands on each and fires (:meth:`TopoMap.record`).
* Each sample: the node nearest the estimated position adapts its sensor values towards the
  current ones by epsilon; nodes never move. With ``refer_to_node`` (an option, default off:
  the spec adapts towards the raw readings) the readings are first referred to the node's
  position, r_k + (p - p_node) . u_k, as the correction and the network error refer them, so
  that a node's data converge on what is seen at the node, not on its cell's average.
* Echoes: each of a node's ranges is flagged ``echoed``: whether it stands on an echo. A sensor
  whose module timed out (no echo, §7.3: the range timer's no-echo interrupt) says nothing of
  the distance in its direction, so a sample without an echo leaves the node's value alone, and
  a node's first echo in a direction replaces its no-echo value (as a new node takes its first
  values). A no-echo value holds the module's reach, so readers that ignore the flag see what
  the module reads. The coverage (navigation/coverage.py) counts only echoed directions.
* Growth: beyond delta from the nearest node, a new node with the current values, linked to the
  nearest node and to that node's neighbour closest to the new node: a new triangle.
* The first record: each node also keeps its data as first recorded at its own place (its
  ranges ``recorded_m``, None where a sensor gave nothing there, and its field): what a new or
  hand-made node is made with, or what a survey fires on it. The odometric correction reads it,
  not the adapted data: "corrections are made towards the node's data as first recorded: an
  error made when a node was created is frozen into the map" (spec algorithms.md, §8.2); the
  adapted data are the map's own (coverage, linking, the network error).
* Link on traverse: passing from node A to node B not linked, link them and complete a triangle
  with C, the neighbour of A closest to B (up to two new links).

Files (save/load): JSON, ``{"format": "durham-topomap", "version": 4, "delta_m": ..., "epsilon":
..., "refer_to_node": bool (new in version 2; false when absent), "arena": ..., "nodes": [{"id",
"x_m", "y_m", "ranges_m": [8], "echoed": [8 bools] (new in version 3; all true when absent),
"field": [h_x, h_y] or null, "recorded_m": [8 numbers or nulls], "recorded_field": [h_x, h_y] or
null (both new in version 4; when absent, the node's ranges and field, which older versions'
correction read), "visits"}], "links": [[a, b], ...], "triangles": [[a, b, c], ...]}``, written
atomically; versions 1 to 4 are read.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import os
from dataclasses import dataclass, field
from pathlib import Path

FORMAT = "durham-topomap"
VERSION = 4
SENSORS = 8
MAX_MAP_BYTES = 16 * 2**20  # CHOSEN: a map of thousands of nodes is well under 1 MB; more is not a map file


def shifted_ranges(ranges: list[float], dx: float, dy: float) -> list[float]:
    """Readings taken at an offset (dx, dy) from a node referred to the node itself, to first
    order: r_k + d . u_k (sensor k facing k x 45 degrees in the odometric frame), as the network
    error and the correction shift them."""
    return [float(r) + dx * math.cos(2 * math.pi * k / SENSORS) + dy * math.sin(2 * math.pi * k / SENSORS)
            for k, r in enumerate(ranges)]


def _distances(ranges: list[float]) -> list[float]:
    """Ranges a node may hold: distances, so never below 0 (a reading referred to a node that
    lies, by the odometry's error, beyond the surface it saw would otherwise go negative)."""
    return [r if r > 0.0 else 0.0 for r in ranges]


def referred_ranges(ranges: list[float], dx: float, dy: float) -> list[float]:
    """Readings taken at (dx, dy) from a node referred to it (:func:`shifted_ranges`), as the
    distances a node may hold (never below 0: a robot that stops within the arrival radius short
    of a surface it touches reads 0, and a node a little beyond would otherwise hold a negative range)."""
    return _distances(shifted_ranges(ranges, dx, dy))


class MapFileError(ValueError):
    """A map file that cannot be read: corrupted, of a newer version, or for another arena."""


@dataclass
class Node:
    id: int
    x_m: float
    y_m: float
    ranges_m: list[float]
    field: list[float] | None = None  # magnetic field (h_x, h_y), Oe, where the robot has a magnetometer
    visits: int = 0
    # per range: whether it stands on an echo (module doc); dataclasses.field, as `field` names a member here
    echoed: list[bool] = dataclasses.field(default_factory=lambda: [True] * SENSORS)
    # the data as first recorded at the node's own place (module doc), the correction's reference;
    # None per range where nothing was recorded. Left out: what the node is made with
    recorded_m: list[float | None] | None = None
    recorded_field: list[float] | None = None

    def __post_init__(self) -> None:
        if self.recorded_m is None:
            self.recorded_m = [float(r) for r in self.ranges_m]
            if self.recorded_field is None and self.field is not None:
                self.recorded_field = [float(h) for h in self.field]

    def distance_to(self, x: float, y: float) -> float:
        return math.hypot(self.x_m - x, self.y_m - y)


def _edge(a: int, b: int) -> tuple[int, int]:
    return (a, b) if a < b else (b, a)


@dataclass
class TopoMap:
    delta_m: float
    epsilon: float = 0.1
    arena: str | None = None
    nodes: dict[int, Node] = field(default_factory=dict)
    links: set[tuple[int, int]] = field(default_factory=set)
    triangles: set[tuple[int, int, int]] = field(default_factory=set)
    current: int | None = None  # the node nearest the robot at the last sample
    refer_to_node: bool = False  # adapt towards the readings referred to the node (module doc)

    def __post_init__(self) -> None:
        if not (self.delta_m > 0 and math.isfinite(self.delta_m)):
            raise ValueError(f"delta must be a positive distance, got {self.delta_m}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"epsilon is an adaptation rate in [0, 1], got {self.epsilon}")

    # ------------------------------------------------------------------ structure

    def neighbours(self, node: int) -> list[int]:
        return [b if a == node else a for a, b in self.links if node in (a, b)]

    def _new_node(self, x: float, y: float, ranges: list[float], field_oe: list[float] | None,
                  echoed: list[bool] | None = None) -> int:
        if len(ranges) != SENSORS:
            raise ValueError(f"a sensor vector has {SENSORS} ranges, got {len(ranges)}")
        node_id = max(self.nodes, default=-1) + 1
        self.nodes[node_id] = Node(node_id, float(x), float(y), [float(r) for r in ranges],
                                   None if field_oe is None else [float(v) for v in field_oe],
                                   echoed=_echo_flags(echoed))
        return node_id

    def link(self, a: int, b: int) -> bool:
        """Add the link a-b; whether it was new."""
        if a == b:
            raise ValueError("a node cannot link to itself")
        edge = _edge(a, b)
        if edge in self.links:
            return False
        self.links.add(edge)
        return True

    def unlink(self, a: int, b: int) -> bool:
        """Remove the link a-b and the triangles on it (a link that crossed an object); whether
        it was there."""
        edge = _edge(a, b)
        if edge not in self.links:
            return False
        self.links.discard(edge)
        self.triangles = {t for t in self.triangles if not {a, b} <= set(t)}
        return True

    def _close_triangles(self, a: int, b: int, c: int) -> None:
        if {_edge(a, b), _edge(b, c), _edge(a, c)} <= self.links:
            self.triangles.add(tuple(sorted((a, b, c))))

    def start(self, x: float, y: float, ranges: list[float], field_oe: list[float] | None = None,
              echoed: list[bool] | None = None) -> None:
        """Three nodes on an equilateral triangle (side delta) centred on the start, linked, holding
        the start's readings (referred to each node with ``refer_to_node``), checked as
        :meth:`update`'s are. None has a first record: the readings were taken at the triangle's
        centre, a circumradius from each (§8.2's triangle is surveyed: :meth:`record`)."""
        _check_sample(x, y, ranges, field_oe, "TopoMap.start")
        if self.nodes:
            raise ValueError("the map has already started")
        radius = self.delta_m / math.sqrt(3.0)
        ids = []
        for a in (math.pi / 2, math.pi / 2 + 2 * math.pi / 3, math.pi / 2 + 4 * math.pi / 3):
            nx, ny = x + radius * math.cos(a), y + radius * math.sin(a)
            held = _distances(shifted_ranges(ranges, x - nx, y - ny)) if self.refer_to_node else ranges
            ids.append(self._new_node(nx, ny, held, field_oe, echoed))
            self.nodes[ids[-1]].recorded_m, self.nodes[ids[-1]].recorded_field = [None] * SENSORS, None
        for i in range(3):
            self.link(ids[i], ids[(i + 1) % 3])
        self._close_triangles(*ids)
        self.current = self.nearest(x, y)

    def nearest(self, x: float, y: float) -> int:
        if not self.nodes:
            raise ValueError("the map is empty")
        return min(self.nodes.values(), key=lambda n: (n.distance_to(x, y), n.id)).id

    def least_visited(self, exclude: int | None = None) -> int | None:
        """The node visited least (the lowest id among equals), other than ``exclude``: the
        navigation mode's next destination (§5.4, §8.3); None when there is no other node."""
        candidates = [n for n in self.nodes.values() if n.id != exclude]
        if not candidates:
            return None
        return min(candidates, key=lambda n: (n.visits, n.id)).id

    def add_node(self, x: float, y: float, ranges: list[float], field_oe: list[float] | None = None) -> int:
        """A node made by hand (a survey, §8.2's triangle), not by the delta rule; its id. Its
        position and readings are checked as :meth:`update`'s are."""
        _check_sample(x, y, ranges, field_oe, "TopoMap.add_node")
        return self._new_node(x, y, ranges, field_oe)

    def record(self, node: int, x: float, y: float, ranges: list[float], field_oe: list[float] | None = None) -> None:
        """Readings fired at rest at (x, y), within the arrival tolerance of ``node``, taken as the
        node's own (a survey: §8.2's triangle, the start triangle of §8.3 and §8.4): its data and
        its first record, referred to the node over the small offset to first order
        (:func:`shifted_ranges`); the field (odometric frame) likewise, where one is given."""
        _check_sample(x, y, ranges, field_oe, "TopoMap.record")
        n = self.nodes[node]
        n.ranges_m = referred_ranges(ranges, x - n.x_m, y - n.y_m)
        n.recorded_m = list(n.ranges_m)
        if field_oe is not None:
            n.field, n.recorded_field = [float(h) for h in field_oe], [float(h) for h in field_oe]

    def close_triangle(self, a: int, b: int, c: int) -> bool:
        """Record the triangle a-b-c if its three links are in the map; whether it is."""
        self._close_triangles(a, b, c)
        return tuple(sorted((a, b, c))) in self.triangles

    # -------------------------------------------------------------------- growth

    def update(self, x: float, y: float, ranges: list[float], field_oe: list[float] | None = None,
               echoed: list[bool] | None = None) -> int | None:
        """One sample at the estimated position (x, y); returns the id of a node made, if any.
        ``echoed`` flags the ranges that stand on an echo (all, when None; the module doc). A
        position or range that is not a finite number (a range is also at least 0) is refused:
        it would poison the map and could not be saved as JSON."""
        _check_sample(x, y, ranges, field_oe)
        echoed = _echo_flags(echoed)
        if not self.nodes:
            self.start(x, y, ranges, field_oe, echoed)
            return None
        nearest = self.nearest(x, y)
        made = None
        if self.nodes[nearest].distance_to(x, y) > self.delta_m:
            made = self._grow(nearest, x, y, ranges, field_oe, echoed)
            nearest = made
        else:
            n = self.nodes[nearest]
            referred = _distances(shifted_ranges(ranges, x - n.x_m, y - n.y_m)) if self.refer_to_node else ranges
            self._adapt(nearest, referred, field_oe, echoed)
        if self.current is not None and nearest != self.current and made is None:
            self._link_on_traverse(self.current, nearest)
        if nearest != self.current:
            self.nodes[nearest].visits += 1
        self.current = nearest
        return made

    def _adapt(self, node: int, ranges: list[float], field_oe: list[float] | None, echoed: list[bool]) -> None:
        """Move the node's data towards the sample by epsilon; a direction without an echo is
        left alone, and a node's first echo in a direction replaces its no-echo value."""
        n, e = self.nodes[node], self.epsilon
        n.ranges_m = [old if not heard else old + e * (new - old) if had else float(new)
                      for old, new, heard, had in zip(n.ranges_m, ranges, echoed, n.echoed)]
        n.echoed = [had or heard for had, heard in zip(n.echoed, echoed)]
        if field_oe is not None and n.field is not None:
            n.field = [old + e * (new - old) for old, new in zip(n.field, field_oe)]

    def _grow(self, nearest: int, x: float, y: float, ranges: list[float], field_oe: list[float] | None,
              echoed: list[bool]) -> int:
        new = self._new_node(x, y, ranges, field_oe, echoed)
        self.link(new, nearest)
        candidates = self.neighbours(nearest)
        candidates = [c for c in candidates if c != new]
        if candidates:
            third = min(candidates, key=lambda c: (self.nodes[c].distance_to(x, y), c))
            self.link(new, third)
            self._close_triangles(new, nearest, third)
        return new

    def _link_on_traverse(self, a: int, b: int) -> None:
        if _edge(a, b) in self.links:
            return
        self.link(a, b)
        bx, by = self.nodes[b].x_m, self.nodes[b].y_m
        others = [c for c in self.neighbours(a) if c != b]
        if others:
            c = min(others, key=lambda n: (self.nodes[n].distance_to(bx, by), n))
            self.link(b, c)
            self._close_triangles(a, b, c)

    # ---------------------------------------------------------------- checking

    def check(self, every_node_in_a_triangle: bool = True) -> None:
        """Raise if the map is not a valid mesh: links between known nodes, triangles made of
        links, and (as grown; navigation may remove links since) every node in a triangle."""
        for a, b in self.links:
            if a not in self.nodes or b not in self.nodes or a == b:
                raise ValueError(f"bad link {a}-{b}")
        in_triangle = set()
        for t in self.triangles:
            a, b, c = t
            if not {_edge(a, b), _edge(b, c), _edge(a, c)} <= self.links:
                raise ValueError(f"triangle {t} is not made of links")
            in_triangle |= set(t)
        lonely = set(self.nodes) - in_triangle
        if every_node_in_a_triangle and lonely:
            raise ValueError(f"nodes in no triangle: {sorted(lonely)}")

    # ------------------------------------------------------------------- files

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "delta_m": self.delta_m, "epsilon": self.epsilon,
                "refer_to_node": self.refer_to_node, "arena": self.arena,
                "nodes": [{"id": n.id, "x_m": n.x_m, "y_m": n.y_m, "ranges_m": n.ranges_m, "echoed": n.echoed,
                           "field": n.field, "recorded_m": n.recorded_m, "recorded_field": n.recorded_field,
                           "visits": n.visits}
                          for n in sorted(self.nodes.values(), key=lambda n: n.id)],
                "links": sorted([list(e) for e in self.links]),
                "triangles": sorted([list(t) for t in self.triangles])}

    def save(self, path: Path) -> Path:
        """Write the map as JSON (atomically: a temporary file replaced into place; no NaN)."""
        path = Path(path)
        text = json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n"
        tmp = path.with_suffix(path.suffix + ".tmp")
        try:
            tmp.write_text(text)
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
        return path

    @classmethod
    def load(cls, path: Path, arena: str | None = None) -> "TopoMap":
        """Read a map file; anything but a well-formed map of a known version is a
        :class:`MapFileError` naming the file and what is wrong."""
        path = Path(path)
        try:
            with open(path, "rb") as file:
                raw = file.read(MAX_MAP_BYTES + 1)  # a device or a runaway file is not read without bound
            if len(raw) > MAX_MAP_BYTES:
                raise MapFileError(f"{path}: not a map file (larger than {MAX_MAP_BYTES // 2**20} MB)")
            text = raw.decode("utf-8")
        except OSError as error:
            raise MapFileError(f"{path}: cannot read it ({error.strerror})") from None
        except UnicodeDecodeError:
            raise MapFileError(f"{path}: not a map file (not UTF-8 text)") from None
        try:
            data = json.loads(text, parse_constant=_refuse_constant)
        except json.JSONDecodeError as error:
            raise MapFileError(f"{path}: not a map file (corrupted JSON at line {error.lineno})") from None
        except RecursionError:
            raise MapFileError(f"{path}: not a map file (its JSON is nested too deeply)") from None
        except ValueError as error:
            raise MapFileError(f"{path}: corrupted map ({error})") from None
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise MapFileError(f"{path}: not a {FORMAT} file")
        version = data.get("version")
        if isinstance(version, bool) or not isinstance(version, int):
            raise MapFileError(f"{path}: the map format version must be a whole number, got {version!r}")
        if not 1 <= version <= VERSION:
            raise MapFileError(f"{path}: map format version {version} is not one this twin reads (1 to {VERSION})")
        if arena is not None and data.get("arena") not in (None, arena):
            raise MapFileError(f"{path}: the map is of arena {data.get('arena')!r}, not {arena!r}")
        try:
            return cls._from_dict(data)
        except (KeyError, TypeError, ValueError) as error:
            raise MapFileError(f"{path}: corrupted map ({error})") from None

    @classmethod
    def _from_dict(cls, data: dict) -> "TopoMap":
        delta, epsilon = _number(data["delta_m"], "delta_m"), _number(data["epsilon"], "epsilon")
        if delta <= 0 or not 0 <= epsilon <= 1:
            raise ValueError(f"delta_m must be positive and epsilon within 0..1, got {delta}, {epsilon}")
        m = cls(delta, epsilon, data.get("arena"))
        refer = data.get("refer_to_node", False)
        if not isinstance(refer, bool):
            raise ValueError(f"refer_to_node must be true or false, got {refer!r}")
        m.refer_to_node = refer
        if not isinstance(data["nodes"], list):
            raise ValueError("nodes must be a list")
        for n in data["nodes"]:
            node_id = _whole(n["id"], "a node id")
            if node_id in m.nodes:
                raise ValueError(f"node id {node_id} appears twice")
            ranges = n["ranges_m"]
            if not isinstance(ranges, list) or len(ranges) != SENSORS:
                raise ValueError(f"node {node_id} must have {SENSORS} ranges")
            ranges = [_number(r, f"a range of node {node_id}") for r in ranges]
            if any(r < 0 for r in ranges):
                raise ValueError(f"node {node_id} has a negative range")
            echoed = n.get("echoed", [True] * SENSORS)
            if (not isinstance(echoed, list) or len(echoed) != SENSORS
                    or not all(isinstance(flag, bool) for flag in echoed)):
                raise ValueError(f"node {node_id}'s echoed must list {SENSORS} true/false flags")
            field = _field(n.get("field"), f"node {node_id}'s field")
            if "recorded_m" in n:
                recorded = n["recorded_m"]
                if not isinstance(recorded, list) or len(recorded) != SENSORS:
                    raise ValueError(f"node {node_id}'s recorded_m must list {SENSORS} ranges or nulls")
                recorded = [None if r is None else _number(r, f"a recorded range of node {node_id}") for r in recorded]
                if any(r is not None and r < 0 for r in recorded):
                    raise ValueError(f"node {node_id} has a negative recorded range")
                recorded_field = _field(n.get("recorded_field"), f"node {node_id}'s recorded_field")
            else:  # before version 4: the correction read the node's data
                recorded, recorded_field = list(ranges), None if field is None else list(field)
            visits = _whole(n.get("visits", 0), f"node {node_id}'s visits")
            if visits < 0:
                raise ValueError(f"node {node_id}'s visits must be at least 0")
            m.nodes[node_id] = Node(node_id, _number(n["x_m"], f"node {node_id}'s x_m"),
                                    _number(n["y_m"], f"node {node_id}'s y_m"), ranges, field, visits, echoed,
                                    recorded, recorded_field)
        m.links = {_edge(*(_node_id(v, "a link") for v in _tuple(e, 2, "a link"))) for e in data["links"]}
        m.triangles = {tuple(sorted(_node_id(v, "a triangle") for v in _tuple(t, 3, "a triangle")))
                       for t in data["triangles"]}
        m.check(every_node_in_a_triangle=False)
        return m


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not a number a map may hold")


def _field(value, what: str) -> list[float] | None:
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != 2:
        raise ValueError(f"{what} must be null or [h_x, h_y]")
    return [_number(h, what) for h in value]


def _number(value, what: str) -> float:
    if not finite_number(value):
        raise ValueError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def _whole(value, what: str) -> int:
    if not whole_number(value):
        raise ValueError(f"{what} must be a whole number, got {value!r}")
    return value


def _tuple(value, size: int, what: str) -> list:
    if not isinstance(value, list) or len(value) != size:
        raise ValueError(f"{what} must list {size} node ids, got {value!r}")
    return value


def _node_id(value, what: str) -> int:
    """A node id in a link or triangle (that the node exists, TopoMap.check tells)."""
    return _whole(value, f"{what}'s node id")


def _echo_flags(echoed: list[bool] | None) -> list[bool]:
    """A sample's echo flags, all True when it gives none."""
    if echoed is None:
        return [True] * SENSORS
    if len(echoed) != SENSORS:
        raise ValueError(f"a sensor vector has {SENSORS} echo flags, got {len(echoed)}")
    return [bool(flag) for flag in echoed]


def _check_sample(x: float, y: float, ranges, field_oe, caller: str = "TopoMap.update") -> None:
    for name, value in (("x", x), ("y", y)):
        if not finite_number(value):
            raise ValueError(f"{caller}: {name} must be a finite number, got {value!r}")
    for k, r in enumerate(ranges):
        if not finite_number(r) or r < 0:
            raise ValueError(f"{caller}: range {k} must be a finite number of metres, at least 0, got {r!r}")
    for k, h in enumerate(field_oe or ()):
        if not finite_number(h):
            raise ValueError(f"{caller}: field component {k} must be a finite number, got {h!r}")


def finite_number(value) -> bool:
    """A real number, not a bool, neither NaN nor infinite (model/checks.py's test: the robot's
    software imports nothing of the model, so it keeps its own copy of these two lines)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def whole_number(value) -> bool:
    """An integer, not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def snapshot(time_s: float, topomap) -> tuple[float, list, list]:
    """The map at a moment, for :func:`log_map_growth`: node positions and links as position pairs."""
    nodes = {n.id: (n.x_m, n.y_m) for n in topomap.nodes.values()}
    return time_s, list(nodes.values()), [(nodes[a], nodes[b]) for a, b in topomap.links]
