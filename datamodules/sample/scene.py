"""Static scene and people's looks: what the renderer and the LiDAR ray-caster see.

World frame: z-up, the floor is z = 0, the room is the axis-aligned rectangle
``|x| <= half_x, |y| <= half_y`` centred on the robot's start. Everything solid is a *vertical*
primitive (an elliptic cylinder or a yawed box between two heights), which lets the ray-caster
solve each image column / LiDAR azimuth once in the ground plane (see ``raycast.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from datamodules.sample.config import SampleSetConfig

KIND_ELLIPSE = 0  # vertical elliptic cylinder: semi-axes half[0] along yaw, half[1] across
KIND_BOX = 1  # vertical box: half extents half[0] along yaw, half[1] across

PART_STATIC, PART_LEG, PART_TORSO, PART_HEAD, PART_ARM = 0, 1, 2, 3, 4

# texture patterns (functions of the surface's own angle and height, so they move with a person)
PATTERN_SOLID, PATTERN_HSTRIPES, PATTERN_VSTRIPES, PATTERN_CHECKER, PATTERN_TWOTONE = 0, 1, 2, 3, 4
PATTERN_HEAD = 5  # colour = skin, colour2 = hair (top and back of the head)
CLOTHING_PATTERNS = (
    PATTERN_SOLID,
    PATTERN_HSTRIPES,
    PATTERN_VSTRIPES,
    PATTERN_CHECKER,
    PATTERN_TWOTONE,
)

WALLS = ("x+", "x-", "y+", "y-")

SKIN_TONES = np.array(
    [
        [0.96, 0.80, 0.69],
        [0.90, 0.72, 0.58],
        [0.78, 0.57, 0.42],
        [0.62, 0.43, 0.30],
        [0.45, 0.30, 0.20],
        [0.33, 0.22, 0.15],
    ]
)
HAIR_COLOURS = np.array(
    [
        [0.08, 0.06, 0.05],
        [0.25, 0.16, 0.09],
        [0.45, 0.30, 0.15],
        [0.80, 0.65, 0.40],
        [0.55, 0.55, 0.55],
        [0.60, 0.25, 0.10],
    ]
)


@dataclass
class Primitives:
    """P vertical solids in the world frame (metres, radians, colours RGB in [0, 1]).

    kind: (P,) int KIND_*; centre: (P, 2) xy; z0, z1: (P,) bottom/top heights; half: (P, 2)
    semi-axes / half extents (along yaw, across); yaw: (P,); owner: (P,) person id (0 = static);
    part: (P,) PART_*; colour, colour2: (P, 3); pattern: (P,) PATTERN_*; freq: (P,) pattern
    cycles per metre (stripes in z) or per turn (stripes around); reflect: (P,) LiDAR
    reflectivity in [0, 1].
    """

    kind: np.ndarray
    centre: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    half: np.ndarray
    yaw: np.ndarray
    owner: np.ndarray
    part: np.ndarray
    colour: np.ndarray
    colour2: np.ndarray
    pattern: np.ndarray
    freq: np.ndarray
    reflect: np.ndarray

    def __len__(self) -> int:
        return len(self.kind)

    @staticmethod
    def concat(items: list[Primitives]) -> Primitives:
        names = Primitives.__dataclass_fields__.keys()
        return Primitives(**{n: np.concatenate([getattr(p, n) for p in items]) for n in names})

    @staticmethod
    def empty() -> Primitives:
        z = np.zeros(0)
        return Primitives(
            kind=np.zeros(0, np.int64), centre=np.zeros((0, 2)), z0=z, z1=z, half=np.zeros((0, 2)),
            yaw=z, owner=np.zeros(0, np.int64), part=np.zeros(0, np.int64),
            colour=np.zeros((0, 3)), colour2=np.zeros((0, 3)), pattern=np.zeros(0, np.int64),
            freq=z, reflect=z,
        )  # fmt: skip


@dataclass
class Room:
    """The room's walls, floor and ceiling, and the doors people use (world frame).

    doors: (D, 3) [x, y, width] door centres on the walls (at the wall line).
    """

    half_x: float
    half_y: float
    height: float
    ceiling: bool
    doors: np.ndarray
    floor_colours: np.ndarray  # (2, 3) checker tile colours
    tile: float  # floor tile size, metres
    wall_colour: np.ndarray  # (3,)
    wall_colour2: np.ndarray  # (3,) panel / stripe colour
    wall_panel: float  # wall panel width, metres
    ceiling_colour: np.ndarray  # (3,)
    sky_colour: np.ndarray  # (3,) above the walls when there is no ceiling


@dataclass
class Lighting:
    """Per-sequence lighting and sensor look of the panorama."""

    light_dir: np.ndarray  # (3,) unit vector towards the light, world frame
    ambient: float
    gain: float  # exposure
    cast: np.ndarray  # (3,) per-channel RGB gain
    noise_sigma: float
    blur_sigma: float


@dataclass
class Scene:
    room: Room
    static: Primitives
    lighting: Lighting


@dataclass
class PersonLook:
    """One person's body and clothing; fixed for their whole life (their identity)."""

    height: float  # top of head above the floor, metres
    shoulder: float  # torso semi-axis across the heading
    depth: float  # torso semi-axis along the heading
    head: float  # head radius
    leg: float  # leg radius
    arm: float  # arm radius
    short_sleeves: bool  # forearms show skin
    skin: np.ndarray
    hair: np.ndarray
    shirt: np.ndarray
    shirt2: np.ndarray
    shirt_pattern: int
    shirt_freq: float
    trousers: np.ndarray
    trousers2: np.ndarray
    trousers_pattern: int
    reflect: float  # LiDAR reflectivity of the clothes


def _u(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(lo_hi[0], lo_hi[1]))


def _i(rng: np.random.Generator, lo_hi: tuple[int, int]) -> int:
    return int(rng.integers(lo_hi[0], lo_hi[1] + 1))


def _hsv_colour(rng: np.random.Generator) -> np.ndarray:
    """A clothing colour: saturated or muted hue, or a neutral (black/grey/white/denim-ish)."""
    import colorsys

    if rng.random() < 0.3:
        g = rng.choice([0.08, 0.2, 0.45, 0.75, 0.92])
        return np.clip(np.array([g, g, g]) + rng.normal(0, 0.03, 3), 0, 1)
    h, s, v = rng.random(), rng.uniform(0.35, 0.95), rng.uniform(0.3, 0.95)
    return np.array(colorsys.hsv_to_rgb(h, s, v))


def sample_look(rng: np.random.Generator, cfg: SampleSetConfig) -> PersonLook:
    height = _u(rng, cfg.person_height)
    s = height / 1.75
    pattern = int(rng.choice(CLOTHING_PATTERNS, p=[0.4, 0.2, 0.15, 0.1, 0.15]))
    return PersonLook(
        height=height,
        shoulder=_u(rng, cfg.shoulder_half_width) * s,
        depth=_u(rng, cfg.torso_half_depth) * s,
        head=0.095 * s * rng.uniform(0.92, 1.08),
        leg=0.07 * s * rng.uniform(0.9, 1.15),
        arm=0.045 * s * rng.uniform(0.9, 1.15),
        short_sleeves=bool(rng.random() < 0.4),
        skin=np.clip(SKIN_TONES[rng.integers(len(SKIN_TONES))] + rng.normal(0, 0.03, 3), 0, 1),
        hair=np.clip(HAIR_COLOURS[rng.integers(len(HAIR_COLOURS))] + rng.normal(0, 0.03, 3), 0, 1),
        shirt=_hsv_colour(rng),
        shirt2=_hsv_colour(rng),
        shirt_pattern=pattern,
        shirt_freq=float(rng.uniform(5.0, 12.0)),
        trousers=_hsv_colour(rng) * rng.uniform(0.5, 1.0),
        trousers2=_hsv_colour(rng),
        trousers_pattern=int(rng.choice([PATTERN_SOLID, PATTERN_HSTRIPES], p=[0.85, 0.15])),
        reflect=float(rng.uniform(0.05, 0.4)),
    )


def _door_positions(rng: np.random.Generator, n: int, half_x: float, half_y: float) -> np.ndarray:
    doors = []
    for _ in range(n):
        wall = WALLS[rng.integers(4)]
        width = rng.uniform(1.2, 2.2)
        if wall[0] == "x":
            y = rng.uniform(-half_y + 1.5, half_y - 1.5)
            doors.append([half_x if wall[1] == "+" else -half_x, y, width])
        else:
            x = rng.uniform(-half_x + 1.5, half_x - 1.5)
            doors.append([x, half_y if wall[1] == "+" else -half_y, width])
    return np.array(doors, dtype=np.float64).reshape(-1, 3)


def _static_prim(kind, cx, cy, z0, z1, hx, hy, yaw, colour, colour2, pattern, freq, reflect):
    one = np.ones(1)
    return Primitives(
        kind=np.array([kind]), centre=np.array([[cx, cy]]), z0=one * z0, z1=one * z1,
        half=np.array([[hx, hy]]), yaw=one * yaw, owner=np.zeros(1, np.int64),
        part=np.zeros(1, np.int64), colour=np.asarray(colour)[None], colour2=np.asarray(colour2)[None],
        pattern=np.array([pattern]), freq=one * freq, reflect=one * reflect,
    )  # fmt: skip


def sample_scene(rng: np.random.Generator, cfg: SampleSetConfig) -> Scene:
    """A room with doors, pillars, tables and crates, kept clear of the robot and the doors."""
    room = _sample_room(rng, cfg)
    static = _sample_furniture(rng, cfg, room)
    return Scene(room=room, static=static, lighting=_sample_lighting(rng, cfg))


def _sample_room(rng: np.random.Generator, cfg: SampleSetConfig) -> Room:
    """The room's size, doors and surface colours (floor tiles, walls, ceiling, sky)."""
    hx, hy = _u(rng, cfg.room_half_x), _u(rng, cfg.room_half_y)
    height = _u(rng, cfg.room_height)
    doors = _door_positions(rng, _i(rng, cfg.doors), hx, hy)
    base_floor = rng.uniform(0.25, 0.7)
    floor = np.clip(
        np.array(
            [base_floor, base_floor * rng.uniform(0.85, 1.1), base_floor * rng.uniform(0.75, 1.0)]
        )[None]
        * np.array([[1.0], [rng.uniform(0.65, 0.85)]]),
        0,
        1,
    )
    room = Room(
        half_x=hx, half_y=hy, height=height, ceiling=bool(rng.random() < cfg.ceiling_probability),
        doors=doors, floor_colours=floor, tile=float(rng.uniform(0.5, 1.2)),
        wall_colour=np.clip(rng.uniform(0.45, 0.9) + rng.normal(0, 0.05, 3), 0, 1),
        wall_colour2=np.clip(rng.uniform(0.2, 0.7) + rng.normal(0, 0.08, 3), 0, 1),
        wall_panel=float(rng.uniform(1.0, 3.0)),
        ceiling_colour=np.clip(rng.uniform(0.7, 0.95) + rng.normal(0, 0.02, 3), 0, 1),
        sky_colour=np.array([0.55, 0.7, 0.9]) * rng.uniform(0.8, 1.1),
    )  # fmt: skip
    return room


def _sample_furniture(rng: np.random.Generator, cfg: SampleSetConfig, room: Room) -> Primitives:
    """Pillars, tables and crates at free spots (clear of the robot at the origin, the doors and
    each other); a piece that finds no spot in 50 draws is left out."""
    hx, hy, height, doors = room.half_x, room.half_y, room.height, room.doors
    items: list[Primitives] = []
    taken: list[tuple[float, float, float]] = [(0.0, 0.0, 1.8)]  # keep the robot's spot free
    taken += [(d[0], d[1], 2.0) for d in doors]

    def place(radius: float) -> tuple[float, float] | None:
        for _ in range(50):
            x = rng.uniform(-hx + radius + 0.3, hx - radius - 0.3)
            y = rng.uniform(-hy + radius + 0.3, hy - radius - 0.3)
            if all(np.hypot(x - a, y - b) > radius + r + 0.9 for a, b, r in taken):
                taken.append((x, y, radius))
                return x, y
        return None

    for _ in range(_i(rng, cfg.pillars)):
        r = rng.uniform(0.2, 0.4)
        if (xy := place(r)) is not None:
            c = np.clip(rng.uniform(0.4, 0.85) + rng.normal(0, 0.05, 3), 0, 1)
            items.append(
                _static_prim(
                    KIND_ELLIPSE,
                    *xy,
                    0.0,
                    height,
                    r,
                    r,
                    0.0,
                    c,
                    c * 0.8,
                    PATTERN_HSTRIPES,
                    0.7,
                    0.5,
                )
            )
    for _ in range(_i(rng, cfg.tables)):
        half = (rng.uniform(0.35, 0.9), rng.uniform(0.3, 0.5))
        if (xy := place(float(np.hypot(*half)))) is not None:
            c = np.array([0.45, 0.3, 0.18]) * rng.uniform(0.6, 1.6)
            items.append(
                _static_prim(KIND_BOX, *xy, 0.0, rng.uniform(0.72, 0.78), *half, rng.uniform(-np.pi, np.pi),
                             np.clip(c, 0, 1), np.clip(c * 0.6, 0, 1), PATTERN_TWOTONE, 0.0, 0.3)
            )  # fmt: skip
    for _ in range(_i(rng, cfg.crates)):
        half = (rng.uniform(0.25, 0.5), rng.uniform(0.25, 0.5))
        if (xy := place(float(np.hypot(*half)))) is not None:
            c = _hsv_colour(rng)
            items.append(
                _static_prim(KIND_BOX, *xy, 0.0, rng.uniform(0.4, 1.2), *half, rng.uniform(-np.pi, np.pi),
                             c, c * 0.7, PATTERN_CHECKER, 3.0, 0.6)
            )  # fmt: skip
    return Primitives.concat(items) if items else Primitives.empty()


def _sample_lighting(rng: np.random.Generator, cfg: SampleSetConfig) -> Lighting:
    """Sun direction, ambient level, gain, colour cast and the camera's noise and blur."""
    elev = rng.uniform(0.5, 1.2)
    az = rng.uniform(-np.pi, np.pi)
    return Lighting(
        light_dir=np.array([np.cos(az) * np.cos(elev), np.sin(az) * np.cos(elev), np.sin(elev)]),
        ambient=float(rng.uniform(0.45, 0.65)),
        gain=_u(rng, cfg.brightness),
        cast=1.0 + rng.uniform(-cfg.colour_cast, cfg.colour_cast, 3),
        noise_sigma=_u(rng, cfg.noise_sigma),
        blur_sigma=_u(rng, cfg.blur_sigma),
    )
