"""Configuration of the generated JRDB-format sample set (every field documented where defined)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

# JRDB's stitched panorama at full resolution (derived from the real cameras.yaml / toolkit).
JRDB_STITCHED_WIDTH = 3760
JRDB_STITCHED_HEIGHT = 480
JRDB_FOCAL_V = 482.924
JRDB_V0 = 209.383

# JRDB mounting of the two Velodynes: p_base = Rz(theta) (p_lidar - t)  (jrdb_toolkit conventions).
JRDB_UPPER_LIDAR_T = (0.0, 0.0, -0.33529)
JRDB_UPPER_LIDAR_THETA = 0.085
JRDB_LOWER_LIDAR_T = (0.0, 0.0, 0.13511)
JRDB_LOWER_LIDAR_THETA = 0.0


@dataclass(frozen=True)
class SampleSetConfig:
    """What to generate. Ranges are ``(low, high)`` tuples sampled uniformly per sequence/person."""

    # --- set size and splits -------------------------------------------------------------------
    sequences: int = 6  # number of sequences (each a JRDB "location" folder)
    frames: int = 60  # frames per sequence, at ``fps``
    seed: int = 0  # root seed; sequence i uses SeedSequence([seed, i]) so sets nest by size
    fps: float = 15.0  # JRDB's frame rate
    val_fraction: float = 1 / 6  # share of sequences in "val" (at least one when sequences >= 3)
    test_fraction: float = 1 / 6  # share of sequences in "test" (at least one when sequences >= 3)
    name_prefix: str = "sample"  # sequence names are f"{name_prefix}-{i:03d}_0", JRDB-like

    # --- stitched panorama (JRDB cylindrical camera model, scaled to ``width``) ---------------
    width: int = 1128  # panorama width in pixels; height, focal_v and v0 scale with width / 3760
    jpeg_quality: int = 90  # JPEG quality of the written images
    noise_sigma: tuple[float, float] = (2.0, 6.0)  # per-sequence Gaussian sensor noise (0..255)
    blur_sigma: tuple[float, float] = (0.3, 0.8)  # per-sequence Gaussian blur sigma in pixels
    brightness: tuple[float, float] = (0.7, 1.2)  # per-sequence exposure gain
    colour_cast: float = 0.1  # per-sequence per-channel gain in 1 +- colour_cast

    # --- LiDAR (two VLP-16-like scanners with JRDB's mounting) --------------------------------
    lidar_rings: int = 16  # beams per scanner, evenly spaced over ``lidar_elevation_deg``
    lidar_elevation_deg: tuple[float, float] = (-15.0, 15.0)  # VLP-16 vertical field of view
    # Coarser than the real 0.2 deg so the default set stays small; far people still get few points.
    lidar_azimuth_step_deg: float = 1.0
    lidar_max_range: float = 30.0  # metres; no return beyond
    lidar_min_range: float = 0.4  # metres; no return closer
    lidar_range_noise: float = 0.015  # metres, Gaussian range noise (sigma)
    lidar_dropout: float = 0.05  # probability that a return is lost

    # --- scene ---------------------------------------------------------------------------------
    # Height of the base frame above the floor; measured on the real JRDB sample frame (floor at
    # z_base ~ -0.95 in both scans).
    base_height: float = 0.95
    room_half_x: tuple[float, float] = (8.0, 12.0)  # room half-extent along world x, metres
    room_half_y: tuple[float, float] = (6.0, 10.0)  # room half-extent along world y, metres
    room_height: tuple[float, float] = (3.0, 4.5)  # wall height, metres
    ceiling_probability: float = 0.7  # indoor hall with a ceiling, else an open plaza with sky
    doors: tuple[int, int] = (2, 4)  # number of doors people enter and leave by
    pillars: tuple[int, int] = (1, 4)  # cylindrical pillars (floor to ceiling)
    tables: tuple[int, int] = (2, 6)  # tables / counters (boxes ~0.75 m high)
    crates: tuple[int, int] = (0, 3)  # boxes / planters ~0.4-1.2 m high

    # --- people --------------------------------------------------------------------------------
    walkers: tuple[int, int] = (4, 9)  # goal-directed walkers present at the start
    groups: tuple[int, int] = (0, 2)  # standing conversation groups at the start
    group_size: tuple[int, int] = (2, 4)  # people per group
    standing: tuple[int, int] = (0, 3)  # lone stationary people
    spawn_rate: float = 0.4  # walkers entering through doors, per second (Poisson)
    person_height: tuple[float, float] = (1.5, 1.95)  # metres, top of head above the floor
    shoulder_half_width: tuple[float, float] = (0.18, 0.26)  # metres (torso ellipse, across)
    torso_half_depth: tuple[float, float] = (0.11, 0.16)  # metres (torso ellipse, along heading)
    walk_speed: tuple[float, float] = (0.8, 1.5)  # preferred walking speed, m/s
    box_margin: float = 0.05  # label boxes are the body's extent plus this margin, metres

    # --- robot ego-motion (labels stay in the base frame, as in JRDB) ------------------------
    ego_motion: bool = False  # drive the robot slowly through the room
    ego_speed: float = 0.4  # m/s when ego_motion is on

    # --- labels --------------------------------------------------------------------------------
    label_max_distance: float = 25.0  # people farther than this from the robot get no label
    min_points_3d: int = 1  # a 3D label needs at least this many LiDAR returns (both scanners)
    min_visible_pixels: int = 4  # a 2D label needs at least this many visible pixels
    # visible fraction thresholds -> JRDB occlusion categories (Fully_visible, Mostly_visible,
    # Severely_occluded, Fully_occluded)
    occlusion_thresholds: tuple[float, float, float] = (0.9, 0.5, 1e-9)
    # 2D box extent: "full" = the whole body's silhouette, occluded parts included (as JRDB's
    # annotators draw them); "visible" = only the unoccluded pixels (people hidden entirely get
    # no 2D label then)
    box_2d_extent: str = "full"

    # --- CLI/preview helpers -------------------------------------------------------------------
    write_generator_json: bool = True  # write generator.json (this config) at the dataset root
    extra: dict = field(default_factory=dict)  # free-form notes copied into generator.json

    @property
    def scale(self) -> float:
        return self.width / JRDB_STITCHED_WIDTH

    @property
    def height(self) -> int:
        return int(round(JRDB_STITCHED_HEIGHT * self.scale))

    @property
    def focal_v(self) -> float:
        return JRDB_FOCAL_V * self.scale

    @property
    def v0(self) -> float:
        return JRDB_V0 * self.scale

    def to_dict(self) -> dict:
        d = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @staticmethod
    def from_dict(d: dict) -> SampleSetConfig:
        names = {f.name: f for f in fields(SampleSetConfig)}
        unknown = set(d) - set(names)
        if unknown:
            raise ValueError(f"SampleSetConfig: unknown fields {sorted(unknown)}")
        kw: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        return SampleSetConfig(**kw)

    def validate(self) -> None:
        """Raise ValueError naming the field when a value cannot work."""
        if self.sequences < 1:
            raise ValueError(f"SampleSetConfig.sequences must be >= 1, got {self.sequences}")
        if self.frames < 1:
            raise ValueError(f"SampleSetConfig.frames must be >= 1, got {self.frames}")
        if self.width < 64 or self.width % 2:
            # JRDB's defaults.yaml puts straight ahead at column width / 2, an integer
            raise ValueError(
                f"SampleSetConfig.width must be even and >= 64 pixels, got {self.width}"
            )
        if not 0 <= self.val_fraction + self.test_fraction < 1:
            raise ValueError("SampleSetConfig.val_fraction + test_fraction must lie in [0, 1)")
        if self.lidar_azimuth_step_deg <= 0:
            raise ValueError("SampleSetConfig.lidar_azimuth_step_deg must be > 0")
        if self.box_2d_extent not in ("full", "visible"):
            raise ValueError(
                f"SampleSetConfig.box_2d_extent must be 'full' or 'visible', got {self.box_2d_extent!r}"
            )
        if not 0 <= self.lidar_dropout < 1:
            raise ValueError("SampleSetConfig.lidar_dropout must lie in [0, 1)")
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, tuple) and len(v) == 2 and v[0] > v[1]:
                raise ValueError(f"SampleSetConfig.{f.name}: low {v[0]} > high {v[1]}")
