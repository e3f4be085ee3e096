"""One generated sequence in memory: scene + crowd simulation -> per-frame sensor data and labels."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.labels import (
    FrameLabels2D,
    FrameLabels3D,
    boxes_world_to_base,
    frame_labels_2d,
)
from datamodules.sample.lidar import Scan, scan
from datamodules.sample.motion import Crowd, simulate_crowd
from datamodules.sample.people import people_primitives, person_boxes_world
from datamodules.sample.raycast import cast_fan
from datamodules.sample.render import NoiseBank, finish_image, shade_fan
from datamodules.sample.rig import JRDB_LIDARS, base_to_world, panorama_fan, stitched_camera
from datamodules.sample.scene import Primitives, Scene, sample_scene


@dataclass
class FrameData:
    """One frame: image (H, W, 3) uint8 BGR panorama; scans {"upper"|"lower": Scan} in each
    scanner's frame; labels in the base frame / on the panorama; timestamp in seconds."""

    index: int
    image: np.ndarray
    scans: dict[str, Scan]
    labels_3d: FrameLabels3D
    labels_2d: FrameLabels2D
    timestamp: float


@dataclass
class SequenceSim:
    """The simulated world of one sequence (kept for previews and tests)."""

    scene: Scene
    crowd: Crowd


def sequence_rng(seed: int, index: int) -> np.random.Generator:
    """Sequence ``index``'s generator: independent of how many sequences are generated."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))


def simulate_sequence(rng: np.random.Generator, cfg: SampleSetConfig) -> SequenceSim:
    scene = sample_scene(rng, cfg)
    return SequenceSim(scene=scene, crowd=simulate_crowd(rng, cfg, scene))


def render_frames(
    rng: np.random.Generator, cfg: SampleSetConfig, sim: SequenceSim, t0: float = 0.0
) -> Iterator[FrameData]:
    """Render every frame of a simulated sequence (images, both scans, labels)."""
    camera = stitched_camera(cfg)
    scene, crowd = sim.scene, sim.crowd
    noise = NoiseBank(rng, (camera.height, camera.width, 3), scene.lighting.noise_sigma)
    for k, state in enumerate(crowd.frames):
        looks = [crowd.looks[int(i)] for i in state.ids]
        prims = Primitives.concat(
            [
                scene.static,
                people_primitives(
                    state.ids, looks, state.xy, state.heading, state.leg_phase, state.speed
                ),
            ]
        )
        world_from_base = base_to_world(crowd.robot[k], cfg.base_height)
        origin, azimuth, slope = panorama_fan(camera, world_from_base)
        hits = cast_fan(prims, scene.room, origin, azimuth, slope, silhouettes=True)
        image = finish_image(
            shade_fan(scene.room, prims, hits, origin, azimuth, slope, scene.lighting),
            scene.lighting,
            rng,
            noise,
        )
        scans = {m.name: scan(rng, cfg, scene, prims, m, world_from_base) for m in JRDB_LIDARS}

        boxes = boxes_world_to_base(
            person_boxes_world(looks, state.xy, state.heading, cfg.box_margin), world_from_base
        )
        distance = np.hypot(boxes[:, 0], boxes[:, 1])
        owners = np.concatenate([s.owner for s in scans.values()])
        counts = np.bincount(owners, minlength=int(state.ids.max(initial=0)) + 1)
        num_points = counts[state.ids] if len(state.ids) else np.zeros(0, np.int64)
        in_range = distance <= cfg.label_max_distance
        keep3d = in_range & (num_points >= cfg.min_points_3d)
        labels_3d = FrameLabels3D(
            ids=state.ids[keep3d],
            boxes=boxes[keep3d],
            num_points=num_points[keep3d].astype(np.int64),
            distance=distance[keep3d],
        )
        labels_2d = frame_labels_2d(
            camera,
            hits,
            prims,
            state.ids,
            boxes[:, :3],
            cfg.min_visible_pixels,
            cfg.occlusion_thresholds,
            in_range,
            cfg.box_2d_extent,
        )
        yield FrameData(k, image, scans, labels_3d, labels_2d, t0 + k / cfg.fps)
