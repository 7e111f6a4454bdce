"""The experiments' environments and floor types, as MJCF arenas the robot is attached into.

Every surface carries an acoustic roughness (the height of its irregularities, m) for the
sonar's Rayleigh criterion h < lambda / (8 cos gamma) (§7.3), stored in the geom's user data.
Floors carry the contact parameters that matter to the drive: sliding, torsional and rolling
friction. Floor geoms have priority over the robot's, so their parameters decide each contact.

Arena frame: origin at the centre of the floor area; for the rectangle, x along its 2.46 m
side and y along its 2.71 m side (CHOSEN: the thesis does not say which is which, §8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco

from model.fitted import FITTED
from model.geometry import yaw_quat, z_to_horizontal_quat
from model.mjcf import BUMPER_CONTACT, HULL_CONTACT, N_USER_GEOM, TYRE_CONTACT

CARDBOARD_ROUGHNESS_M = 0.003  # §7.3: corrugated cardboard with its backing removed, h = 3 mm
PAINTED_ROUGHNESS_M = 0.0002  # CHOSEN: painted plaster/wood, smooth at 50 kHz (§7.3)
EARTH_FIELD_OE = 0.5  # §6.4.7: the Earth's field in the UK is about 0.5 oersted


@dataclass(frozen=True)
class Surface:
    """What a wall or object is made of: acoustic roughness and look."""

    name: str
    roughness_m: float
    rgba: tuple[float, float, float, float]


CARDBOARD = Surface("cardboard", CARDBOARD_ROUGHNESS_M, (0.72, 0.58, 0.4, 1.0))
PAINTED = Surface("painted", PAINTED_ROUGHNESS_M, (0.9, 0.9, 0.88, 1.0))


@dataclass(frozen=True)
class FloorType:
    """A floor's contact parameters: ``friction`` = (sliding, spin m, rolling m).

    Sliding and rolling friction go into MuJoCo's contacts (condim 3, or 6 where there is
    rolling resistance). The spin coefficient (torque per newton of a tyre's load) is the tyre's
    scrub resistance to steering; the compiled loop's contact-patch model applies it at each
    tyre from that tyre's normal force (twin/tyre_patch.py, :func:`model.scene.apply_spin_friction`).
    On tile it is fitted by `twin calibrate` to the 57 mNm at the stepper of §6.3; the other
    floors' values are CHOSEN from it (:data:`FLOOR_TYPES`), fitted to nothing else.
    """

    name: str
    friction: tuple[float, float, float]
    roughness_m: float
    rgba: tuple[float, float, float, float]
    description: str

    @property
    def condim(self) -> int:
        return 6 if self.friction[2] > 0 else 3

    @property
    def contact_friction(self) -> list[float]:
        """MuJoCo's geom friction: none about the normal (the contact patches carry the spin
        resistance, or the shafts in the earlier model; :func:`model.scene.apply_spin_friction`)."""
        return [self.friction[0], MIN_CONTACT_SPIN_FRICTION, self.friction[2]]


MIN_CONTACT_SPIN_FRICTION = 1e-5  # MuJoCo's smallest friction coefficient (mjMINMU)
FLOOR_CLASS = "floor"  # the default class of the floor's geoms (and of the floor's bumps)


# The other floors' spin coefficients, CHOSEN, fitted to nothing (issue 24): a tyre's spin torque
# on a flat patch is about mu x N x (2/3 of the patch's radius), so it scales with the floor's grip
# and the patch's size.
# Carpet: 0.012 m, 1.2 times the tile's (its sliding coefficient is 1.33 times, but the pile's
# fibres bend under the tread's twist before they slide, so its grip in twist is less than its
# grip in traction); about 70 mNm at the stepper, within its 110 mNm pull-out torque (§6.3) with the
# margin a robot that steered on carpet had. Scaling the tile's value by the sliding coefficients
# alone (0.0136 m) stalls the stepper on a 90-degree turn (measured: 314 of 2700 counts).
CARPET_SPIN_M = 0.012
# Smooth: "much less on smooth floors" (§6.3): a quarter of the tile's torque at the stepper
# (about 14 mNm), a glazed or varnished surface whose dust film lets the tread slip in twist
# well below its sliding coefficient's share (0.35 / 0.6 would give 0.58 of the tile's).
SMOOTH_SPIN_M = 0.002

FLOOR_TYPES: dict[str, FloorType] = {
    "smooth": FloorType("smooth", (0.35, SMOOTH_SPIN_M, 0.0), 0.0001, (0.55, 0.55, 0.6, 1.0),
                        "smooth lino or varnished wood: low grip, little steering resistance"),
    # the tile's spin coefficient is fitted by `twin calibrate` to the 57 mNm of §6.3 (first guess 0.0095)
    "tile": FloorType("tile", (0.6, FITTED["floor.tile.spin_m"], 0.0), 0.0003, (0.75, 0.72, 0.65, 1.0),
                      "office floor tile: the §6.3 steering-torque reference floor"),
    "carpet": FloorType("carpet", (0.8, CARPET_SPIN_M, 0.0004), 0.004, (0.35, 0.3, 0.45, 1.0),
                        "short-pile carpet: high grip and rolling resistance"),
}


def with_tile_spin(floor: FloorType, tile_spin_m: float) -> FloorType:
    """``floor`` as it is when the tile's spin coefficient is ``tile_spin_m`` instead of the fitted
    one (a sample of the fit's interval, calibration/bands.py): the tile takes it; the other
    floors' CHOSEN values do not depend on the tile's."""
    if floor.name != "tile":
        return floor
    spin = tile_spin_m
    return FloorType(floor.name, (floor.friction[0], spin, floor.friction[2]), floor.roughness_m, floor.rgba,
                     floor.description)


@dataclass(frozen=True)
class Wall:
    """A straight wall. ``ends_enclosed``: both ends buried in other walls (a room's corners), so
    the robot can meet only its faces, never an end's edge (what decides which of the robot's
    geoms it can touch, :func:`surface_conaffinity`)."""

    name: str
    start: tuple[float, float]
    end: tuple[float, float]
    height_m: float = 0.5
    thickness_m: float = 0.02
    surface: Surface = CARDBOARD
    ends_enclosed: bool = False


@dataclass(frozen=True)
class Cylinder:
    name: str
    centre: tuple[float, float]
    radius_m: float
    height_m: float = 0.5
    surface: Surface = PAINTED


@dataclass(frozen=True)
class Bump:
    """A low obstacle on the floor: a cylinder lying along ``axis_deg`` with its top ``height_m`` up."""

    name: str
    centre: tuple[float, float]
    height_m: float
    length_m: float = 1.0
    axis_deg: float = 90.0


@dataclass(frozen=True)
class Arena:
    name: str
    description: str
    walls: tuple[Wall, ...] = ()
    cylinders: tuple[Cylinder, ...] = ()
    bumps: tuple[Bump, ...] = ()
    floor_half_size_m: float = 5.0
    magnetic_north_deg: float = 90.0  # CHOSEN: direction of the horizontal field in the arena frame
    field_oe: float = EARTH_FIELD_OE
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y (m), yaw (rad) of the robot at `home`
    extent_m: tuple[float, float] = field(default=(4.0, 4.0))  # what a plan view should show

    def blocks_segment(self, p: tuple[float, float], q: tuple[float, float]) -> bool:
        """Whether the straight segment p-q on the floor crosses a wall's face line or passes
        through a cylinder: a map link that no robot could drive (scoring only)."""
        for wall in self.walls:
            if _segments_cross(p, q, wall.start, wall.end):
                return True
        return any(_point_segment_distance(c.centre, p, q) < c.radius_m for c in self.cylinders)


def _segments_cross(a, b, c, d) -> bool:
    def side(p, q, r) -> float:
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    return side(a, b, c) * side(a, b, d) < 0 and side(c, d, a) * side(c, d, b) < 0


def _point_segment_distance(c, p, q) -> float:
    dx, dy = q[0] - p[0], q[1] - p[1]
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((c[0] - p[0]) * dx + (c[1] - p[1]) * dy) / length2))
    return math.hypot(p[0] + t * dx - c[0], p[1] + t * dy - c[1])


RECT_X_M = 2.46  # §8: the rectangle lined with corrugated cardboard
RECT_Y_M = 2.71
OBJECT_RADIUS_M = 0.60  # §8: the circular object at the centre


def rectangle_walls(width: float = RECT_X_M, depth: float = RECT_Y_M, surface: Surface = CARDBOARD) -> tuple[Wall, ...]:
    """Four walls whose inner faces bound a width x depth rectangle centred on the origin."""
    x, y = width / 2, depth / 2
    t = Wall("w", (0, 0), (0, 0)).thickness_m
    return (
        Wall("wall_south", (-x - t, -y - t / 2), (x + t, -y - t / 2), surface=surface, ends_enclosed=True),
        Wall("wall_north", (-x - t, y + t / 2), (x + t, y + t / 2), surface=surface, ends_enclosed=True),
        Wall("wall_west", (-x - t / 2, -y), (-x - t / 2, y), surface=surface, ends_enclosed=True),
        Wall("wall_east", (x + t / 2, -y), (x + t / 2, y), surface=surface, ends_enclosed=True),
    )


ARENAS: dict[str, Arena] = {
    "open": Arena("open", "an open floor with nothing in range"),
    "rectangle": Arena("rectangle", "the 2.46 m x 2.71 m rectangle lined with corrugated cardboard (§8)",
                       walls=rectangle_walls(), extent_m=(RECT_X_M + 0.2, RECT_Y_M + 0.2)),
    "rectangle-circle": Arena(
        "rectangle-circle", "the rectangle with a 60 cm-radius circular object at its centre (§8)",
        # CHOSEN (§8 gives no surface for the object): lined with the same corrugated cardboard as
        # the walls, which the thesis used so that the sonar sees the arena from every angle; a
        # painted object would echo only along its normals, and the map would take it for free space.
        walls=rectangle_walls(),
        cylinders=(Cylinder("circular_object", (0.0, 0.0), OBJECT_RADIUS_M, surface=CARDBOARD),),
        start_pose=(RECT_X_M / 2 - 0.35, -RECT_Y_M / 2 + 0.35, 0.0), extent_m=(RECT_X_M + 0.2, RECT_Y_M + 0.2)),
    # §5.5.1's asymmetric room as the 2-D simulator's simulator2d/maps/objects.txt draws it (6 m x
    # 5 m, its grid's origin at the bottom left, here at the centre), cardboard-lined throughout
    # (CHOSEN, as the Ch 8 rooms): a block in the top left corner, a wall up from the bottom, a
    # spur from the right wall, three round objects; the start in the open middle.
    "objects": Arena(
        "objects", "§5.5.1's 6 m x 5 m room with straight edges, sharp corners and three round objects",
        walls=rectangle_walls(6.0, 5.0) + (
            Wall("block_east", (-1.5, 1.3), (-1.5, 2.5)), Wall("block_south", (-3.0, 1.3), (-1.5, 1.3)),
            Wall("wall_up", (-1.0, -2.5), (-1.0, -1.0), thickness_m=0.25),
            Wall("spur", (1.5, 0.0), (3.0, 0.0), thickness_m=0.25)),
        cylinders=(Cylinder("object_1", (-1.8, -0.1), 0.40, surface=CARDBOARD),
                   Cylinder("object_2", (0.3, 0.9), 0.35, surface=CARDBOARD),
                   Cylinder("object_3", (1.2, -1.3), 0.50, surface=CARDBOARD)),
        start_pose=(-0.2, -0.5, 0.0), extent_m=(6.2, 5.2)),
}


class UnknownNameError(KeyError):
    """A name that is not in a registry; the message lists the known ones."""

    def __str__(self) -> str:  # KeyError quotes its message; print it plainly
        return str(self.args[0])


SONAR_FACE_RADIUS_M = 0.194  # the transducer faces' distance from the head's axis (model/robot.py)


def target_wall_arena(distance_m: float, angle_deg: float = 0.0, surface: Surface = CARDBOARD,
                      width_m: float = 3.0) -> Arena:
    """An open floor with one wall whose face is ``distance_m`` ahead of sonar 1 at `home` (on
    the robot's +x axis), its normal turned ``angle_deg`` from the sensor's axis (§7.3a)."""
    a = math.radians(angle_deg)
    thickness = Wall("w", (0, 0), (0, 0)).thickness_m
    cx = SONAR_FACE_RADIUS_M + distance_m + thickness / 2
    along = (-math.sin(a), math.cos(a))
    p0 = (cx - width_m / 2 * along[0], -width_m / 2 * along[1])
    p1 = (cx + width_m / 2 * along[0], width_m / 2 * along[1])
    return Arena("target-wall", f"a {surface.name} wall {distance_m:.2f} m ahead at {angle_deg:g} degrees",
                 walls=(Wall("target", p0, p1, surface=surface),))


def get_arena(name: str) -> Arena:
    try:
        return ARENAS[name]
    except KeyError:
        raise UnknownNameError(f"unknown arena {name!r}; known arenas: {', '.join(ARENAS)}") from None


def get_floor(name: str) -> FloorType:
    try:
        return FLOOR_TYPES[name]
    except KeyError:
        raise UnknownNameError(f"unknown floor type {name!r}; known floor types: {', '.join(FLOOR_TYPES)}") from None


# What a surface must be for only the robot's bumper ring to reach it (model/mjcf.py's contact
# bits; tests/test_collision_filter.py checks both against the robot): a round object of at least
# this radius reaches into the widest gap between two bumpers by at most its sagitta over the gap
# (2.6 mm at 0.3 m), less than every other part lies inside the ring; and a surface at least this
# tall covers the ring (the bumpers 133-153 mm up, the sonar housings above them to 198 mm).
SHIELDED_MIN_RADIUS_M = 0.3
SHIELDED_MIN_HEIGHT_M = 0.25


def surface_conaffinity(surface: Wall | Cylinder) -> int:
    """The robot geoms a wall or round object can meet (model/mjcf.py's contact bits): the bumper
    ring alone for a wall with enclosed ends or a round object of SHIELDED_MIN_RADIUS_M, both at
    least SHIELDED_MIN_HEIGHT_M tall; every collision geom otherwise (an exposed end's edge can
    reach between two bumpers)."""
    if isinstance(surface, Wall):
        shielded = surface.ends_enclosed
    else:
        shielded = surface.radius_m >= SHIELDED_MIN_RADIUS_M
    return BUMPER_CONTACT if shielded and surface.height_m >= SHIELDED_MIN_HEIGHT_M else HULL_CONTACT


def _surface_default(spec: mujoco.MjSpec, name: str, floor: FloorType) -> mujoco.MjsDefault:
    d = spec.add_default(name, spec.default)
    d.geom.contype = 0
    d.geom.conaffinity = HULL_CONTACT
    d.geom.priority = 1
    d.geom.condim = floor.condim
    d.geom.friction = floor.contact_friction
    return d


def arena_spec(arena: Arena, floor: FloorType, wheel_solref: list[float], wheel_solimp: list[float]) -> mujoco.MjSpec:
    """The arena alone: floor, walls, objects, lights, with the floor's contact parameters.

    Floor (and bump) contacts use the robot's deliberate wheel-contact stiffness, so the wheels
    sink no more than the model card states whatever the floor.
    """
    spec = mujoco.MjSpec()
    spec.modelname = f"arena_{arena.name}"
    spec.nuser_geom = N_USER_GEOM
    spec.compiler.degree = False
    floor_class = _surface_default(spec, FLOOR_CLASS, floor)
    floor_class.geom.solref = wheel_solref
    floor_class.geom.solimp = wheel_solimp
    wall_class = _surface_default(spec, "wall", FLOOR_TYPES["smooth"])

    spec.add_texture(name="floor_grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[c * 1.0 for c in floor.rgba[:3]], rgb2=[c * 0.85 for c in floor.rgba[:3]], width=512,
                     height=512, mark=mujoco.mjtMark.mjMARK_EDGE, markrgb=[0.3, 0.3, 0.3])
    spec.add_material(name="floor_material", textures=["", "floor_grid"], texrepeat=[10, 10], texuniform=True)
    world = spec.worldbody
    world.add_light(name="sun", pos=[0, 0, 4], dir=[0, 0, -1], diffuse=[0.7, 0.7, 0.7], castshadow=False)
    world.add_light(name="fill", pos=[2, -2, 3], dir=[-0.5, 0.5, -0.7], diffuse=[0.3, 0.3, 0.3], castshadow=False)
    s = arena.floor_half_size_m
    world.add_geom(default=floor_class, name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[s, s, 0.05],
                   material="floor_material", userdata=[floor.roughness_m], conaffinity=TYRE_CONTACT)
    for wall in arena.walls:
        (x0, y0), (x1, y1) = wall.start, wall.end
        length = math.hypot(x1 - x0, y1 - y0)
        yaw = math.atan2(y1 - y0, x1 - x0)
        world.add_geom(default=wall_class, name=wall.name, type=mujoco.mjtGeom.mjGEOM_BOX,
                       size=[length / 2, wall.thickness_m / 2, wall.height_m / 2],
                       pos=[(x0 + x1) / 2, (y0 + y1) / 2, wall.height_m / 2],
                       quat=list(yaw_quat(yaw)), rgba=list(wall.surface.rgba),
                       userdata=[wall.surface.roughness_m], conaffinity=surface_conaffinity(wall))
    for cyl in arena.cylinders:
        world.add_geom(default=wall_class, name=cyl.name, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                       size=[cyl.radius_m, cyl.height_m / 2, 0], pos=[cyl.centre[0], cyl.centre[1], cyl.height_m / 2],
                       rgba=list(cyl.surface.rgba), userdata=[cyl.surface.roughness_m],
                       conaffinity=surface_conaffinity(cyl))
    for bump in arena.bumps:
        # A cylinder of radius R lying with its axis at height (h - R): its top is h above the floor.
        radius = 0.02
        quat = list(z_to_horizontal_quat(math.radians(bump.axis_deg)))
        world.add_geom(default=floor_class, name=bump.name, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                       size=[radius, bump.length_m / 2, 0], pos=[bump.centre[0], bump.centre[1], bump.height_m - radius],
                       quat=quat, rgba=[0.4, 0.4, 0.45, 1], userdata=[floor.roughness_m])
    field_dir = math.radians(arena.magnetic_north_deg)
    spec.option.magnetic = [arena.field_oe * math.cos(field_dir), arena.field_oe * math.sin(field_dir), 0.0]
    return spec
